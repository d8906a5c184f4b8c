//! Wall contact: no fluid particle passes a boundary surface within one step.

use bevy::math::Vec3;

use crate::boundary::{BodyKind, BoundarySamples};
use crate::density::StepView;

/// Closest distance to a wall surface a step may bring a particle to (0: up to the surface;
/// a gap of Δ/4 was tried and made the wall kick particles back harder).
pub const CONTACT_GAP: f32 = 0.0;

/// The contact limit runs only for CFL factors above this: at λ ≤ 0.5 a particle moves at
/// most Δ/2 per step and the density solve sees a wall in time (none of the suite's cases
/// leaks), so the default λ = 0.4 pays nothing for it.
pub const CONTACT_CFL: f32 = 0.5;

/// Limits each particle's velocity so that the coming position update x + v·dt stops `gap`
/// (m) in front of the boundary surface, relative to the surface's own motion.
/// Each static boundary neighbour's surface plane (point x_k + n_k·d_k, normal n_k) that the
/// particle is in front of holds on its own (so each wall of a corner does); only the
/// approaching normal component beyond what reaches the plane is removed (a perfectly
/// inelastic contact), so a particle resting at a wall or moving along it is untouched.
/// Writes `v_out`.
///
/// Not in the paper: at large CFL factors (λ ≥ 1, a particle moving Δ or more per step) the
/// density solve's linear prediction of the boundary term is too late and particles tunnel
/// through a two-layer wall (measured in the stability suite's column: 6 particles inside a
/// wall at λ = 1 and 235 escaped at λ = 2 without it; with a kernel-averaged wall plane 3
/// still escaped at λ = 2; with the per-sample planes none). Static solids only: a moving
/// body would need the contact impulse's reaction (tried on all bodies: a ball entering water
/// at 10 m/s gained 24 % energy).
pub fn limit_wall_approach(
    step: StepView<'_>,
    gap: f32,
    x: &[Vec3],
    v: &[Vec3],
    boundary: &BoundarySamples,
    v_out: &mut [Vec3],
) {
    let StepView { lists, geo, dt, .. } = step;
    lists.par_map(v_out, |i, nb| {
        let mut vi = v[i];
        for &b in nb.boundary {
            let b = b as usize;
            // Static solids only: a moving body would need the contact's reaction.
            if boundary.bodies[boundary.body[b] as usize].kind != BodyKind::Static {
                continue;
            }
            let n = boundary.normal[b];
            let to_sample = geo.periodic.delta(x[i], boundary.position[b]);
            // Distance in front of the sample's surface plane; planes the particle is behind
            // (beside a convex edge) do not hold it.
            let distance = to_sample.dot(n) - boundary.depth[b];
            if distance < 0.0 {
                continue;
            }
            let least = -(distance - gap).max(0.0) / dt;
            let approach = (vi - boundary.velocity[b]).dot(n);
            if approach < least {
                vi += n * (least - approach);
            }
        }
        vi
    });
}
