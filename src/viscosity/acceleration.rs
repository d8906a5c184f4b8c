use bevy::math::Vec3;

use crate::density::StepGeometry;
use crate::neighbours::NeighbourLists;

use super::mirror_factor;

/// Predicted velocity v* = v + dt·(g + (1/ρ)∇·φ) (eq. 25), written to `v_star`.
///
/// The viscous term is eq. 11 in the pairwise form of Morris et al. (1997) for variable
/// viscosity, (1/ρ)∇·φᵢ ≈ Σⱼ (mⱼ/ρⱼ)(νᵢ + νⱼ) (xᵢⱼ·∇Wᵢⱼ)/(|xᵢⱼ|² + 0.01h²) vᵢⱼ, with νᵢ from
/// eq. 4 (φ = ρνM, eq. 2, and ∇·v = 0). Departure from the text's double sum of φ/ρ²: the
/// double sum has a 2h stencil that decouples odd-even modes and needs stresses at boundary
/// samples; the pairwise form has neither problem and reproduces ν∇²v to 1 % on a lattice with
/// h = 2Δ (Monaghan's form (vᵢⱼ·xᵢⱼ)∇W, tried first, gives only 70 % of it there).
///
/// Boundary samples are no-slip walls moving with the solid: vᵢ_k = β(vᵢ − v_k) with the
/// mirror factor β of [`mirror_factor`].
#[allow(clippy::too_many_arguments)]
pub fn viscous_acceleration(
    lists: &NeighbourLists,
    geo: &StepGeometry,
    rest_density: f32,
    spacing: f32,
    dt: f32,
    gravity: Vec3,
    x: &[Vec3],
    v: &[Vec3],
    density: &[f32],
    nu: &[f32],
    xb: &[Vec3],
    vb: &[Vec3],
    volb: &[f32],
    normalb: &[Vec3],
    depthb: &[f32],
    v_star: &mut [Vec3],
) {
    let h = geo.kernel.support();
    let eta2 = 0.01 * h * h;
    let mass = rest_density * geo.fluid_volume;
    let d_floor = 0.25 * spacing;
    lists.par_map(v_star, |i, nb| {
        let (xi, vi, nui) = (x[i], v[i], nu[i]);
        let mut acc = Vec3::ZERO;
        for (&j, &g) in nb.fluid.iter().zip(nb.fluid_g) {
            let j = j as usize;
            let d = geo.periodic.delta(xi, x[j]);
            let s = (nui + nu[j]) * (mass / density[j]) * g * d.length_squared()
                / (d.length_squared() + eta2);
            acc += (vi - v[j]) * s;
        }
        for (&b, &g) in nb.boundary.iter().zip(nb.boundary_g) {
            let b = b as usize;
            let d = geo.periodic.delta(xi, xb[b]);
            let beta = mirror_factor(d, normalb[b], depthb[b], d_floor);
            let s = 2.0 * nui * volb[b] * g * d.length_squared() / (d.length_squared() + eta2);
            acc += (vi - vb[b]) * (beta * s);
        }
        vi + dt * (gravity + acc)
    });
}
