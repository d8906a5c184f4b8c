use bevy::math::Vec3;

use crate::density::StepGeometry;
use crate::neighbours::NeighbourLists;

/// Predicted velocity v* = v + dt·(g + (1/ρ)∇·φ) (eq. 25), written to `v_star`.
///
/// The viscous term is eq. 11 in the pairwise form of Monaghan (2005) for a divergence-free
/// flow, (1/ρ)∇·φᵢ ≈ 2(d+2) Σⱼ (mⱼ/ρⱼ) ν̄ᵢⱼ (vᵢⱼ·xᵢⱼ)/(|xᵢⱼ|² + 0.01h²) ∇Wᵢⱼ with
/// ν̄ᵢⱼ = ½(νᵢ + νⱼ) from eq. 4. Departure from the text's double sum of φ/ρ²: the pairwise form
/// acts along xᵢⱼ, so it conserves linear and angular momentum (a rigidly spinning blob feels
/// no viscous torque), has no odd-even decoupling, and needs no stress at boundary samples.
///
/// Boundary samples are no-slip walls moving with the solid: vᵢ_k = β(vᵢ − v_k). For lattice
/// walls β = 1 + d_k/dᵢ mirrors the velocity linearly through the wall surface (Morris et al.
/// 1997), d_k the sample's depth and dᵢ the particle's distance to the surface (floored at
/// Δ/4, β ≤ 2 for stability of the explicit step); for surface samples (d_k = 0) β = 1.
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
    const FACTOR: f32 = 2.0 * (3.0 + 2.0);
    lists.par_map(v_star, |i, nb| {
        let (xi, vi, nui) = (x[i], v[i], nu[i]);
        let mut acc = Vec3::ZERO;
        for (&j, &g) in nb.fluid.iter().zip(nb.fluid_g) {
            let j = j as usize;
            let d = geo.periodic.delta(xi, x[j]);
            let vij = vi - v[j];
            let s = 0.5 * (nui + nu[j]) * (mass / density[j]) * vij.dot(d)
                / (d.length_squared() + eta2);
            acc += d * (s * g);
        }
        for (&b, &g) in nb.boundary.iter().zip(nb.boundary_g) {
            let b = b as usize;
            let d = geo.periodic.delta(xi, xb[b]);
            let depth = depthb[b];
            let beta = if depth > 0.0 {
                let di = (d.dot(normalb[b]) - depth).max(d_floor);
                (1.0 + depth / di).min(2.0)
            } else {
                1.0
            };
            let vik = (vi - vb[b]) * beta;
            let s = nui * volb[b] * vik.dot(d) / (d.length_squared() + eta2);
            acc += d * (s * g);
        }
        vi + dt * (gravity + FACTOR * acc)
    });
}
