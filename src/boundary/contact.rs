//! Wall contact: no fluid particle passes a boundary surface within one step.

use bevy::math::Vec3;

use crate::boundary::{BodyKind, BoundarySamples};
use crate::density::StepGeometry;
use crate::neighbours::NeighbourLists;

/// Closest distance to a wall surface a step may bring a particle to (0: up to the surface;
/// a gap of Δ/4 was tried and made the wall kick particles back harder).
pub const CONTACT_GAP: f32 = 0.0;

/// The contact limit runs only for CFL factors above this: at λ ≤ 0.5 a particle moves at
/// most Δ/2 per step and the density solve sees a wall in time (none of the suite's cases
/// leaks), so the default λ = 0.4 pays nothing for it.
pub const CONTACT_CFL: f32 = 0.5;

/// Limits each particle's velocity so that the coming position update x + v·dt stops `gap`
/// (m) in front of the boundary surface, relative to the surface's own motion.
/// The surface seen by particle i is the kernel-weighted mean of its boundary neighbours'
/// surface points x_k + n_k·d_k and normals n_k (as the friction pass averages them); only
/// the approaching normal component is removed (a perfectly inelastic contact), so a
/// particle resting at a wall or moving along it is untouched. Returns how many particles
/// were limited. Writes `v_out`.
///
/// Not in the paper: at large CFL factors (λ ≥ 1, a particle moving Δ or more per step) the
/// density solve's linear prediction of the boundary term is too late and particles tunnel
/// through a two-layer wall (measured in the stability suite's column: 6 particles inside a
/// wall at λ = 1 without it, none with it). Static solids only: a moving body would need the
/// contact impulse's reaction (tried on all bodies: a ball entering water at 10 m/s gained
/// 24 % energy).
#[allow(clippy::too_many_arguments)]
pub fn limit_wall_approach(
    lists: &NeighbourLists,
    geo: &StepGeometry,
    gap: f32,
    dt: f32,
    x: &[Vec3],
    v: &[Vec3],
    boundary: &BoundarySamples,
    v_out: &mut [Vec3],
) {
    lists.par_map(v_out, |i, nb| {
        let vi = v[i];
        if nb.boundary.is_empty() {
            return vi;
        }
        let (mut n, mut surface, mut vw, mut wsum) = (Vec3::ZERO, Vec3::ZERO, Vec3::ZERO, 0.0f32);
        for (&b, &w) in nb.boundary.iter().zip(nb.boundary_w) {
            let b = b as usize;
            // Static solids only: a moving body would need the contact's reaction.
            if boundary.bodies[boundary.body[b] as usize].kind != BodyKind::Static {
                continue;
            }
            let nk = boundary.normal[b];
            n += nk * w;
            // Periodic images: the surface point relative to the particle.
            let d = geo.periodic.delta(x[i], boundary.position[b]);
            surface += (nk * boundary.depth[b] - d) * w;
            vw += boundary.velocity[b] * w;
            wsum += w;
        }
        let len = n.length();
        if wsum <= 0.0 || len < 1e-6 * wsum {
            return vi;
        }
        let n = n / len;
        // Distance from the particle to the mean surface along n (surface is relative to xᵢ).
        let distance = -(surface / wsum).dot(n);
        let vw = vw / wsum;
        let approach = (vi - vw).dot(n);
        if approach >= 0.0 {
            return vi;
        }
        let allowed = ((distance - gap) / dt).min(0.0);
        if approach < allowed {
            vi + n * (allowed - approach)
        } else {
            vi
        }
    });
}
