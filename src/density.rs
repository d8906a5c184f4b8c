//! Density with fluid and boundary contributions (eq. 16) and the DFSPH factor αᵢ.

use bevy::math::Vec3;

use crate::kernel::CubicSpline;
use crate::neighbours::{NeighbourLists, Periodic};

/// Geometry shared by every pass of one step: kernel, periodic images, rest volume.
#[derive(Clone, Copy, Debug)]
pub struct StepGeometry {
    pub kernel: CubicSpline,
    pub periodic: Periodic,
    /// Rest volume of a fluid particle V = m/ρ0 = Δ³ (m³).
    pub fluid_volume: f32,
}

/// Eq. 16 divided by ρ0, with Ψ = ρ0·V_b (eq. 15):
/// ρᵢ/ρ0 = V·W(0) + Σⱼ V·Wᵢⱼ + Σ_k V_k·W_ik, and the DFSPH factor
/// αᵢ = 1 / (|Σⱼ V∇Wᵢⱼ + Σ_k V_k∇W_ik|² + Σⱼ |V∇Wᵢⱼ|²) (m²),
/// the paper's eq. 33 without the density error term (Bender & Koschier 2017, eq. 9, in
/// volume form; zero for a particle without neighbours).
/// Writes `density` (kg/m³) and `factor`.
#[allow(clippy::too_many_arguments)]
pub fn density_and_factor(
    lists: &NeighbourLists,
    geo: &StepGeometry,
    rest_density: f32,
    x: &[Vec3],
    xb: &[Vec3],
    vb: &[f32],
    density: &mut [f32],
    factor: &mut [f32],
) {
    let k = &geo.kernel;
    let v = geo.fluid_volume;
    lists.par_map2(density, factor, |i, nb| {
        let xi = x[i];
        let mut rho = v as f64 * k.w_zero() as f64;
        let mut sum = Vec3::ZERO;
        let mut sum2 = 0.0f32;
        let mut sum_w = 0.0f32;
        for ((&j, &w), &g) in nb.fluid.iter().zip(nb.fluid_w).zip(nb.fluid_g) {
            let d = geo.periodic.delta(xi, x[j as usize]);
            sum_w += w;
            let gw = d * (g * v);
            sum += gw;
            sum2 += gw.length_squared();
        }
        rho += (v * sum_w) as f64;
        let mut sum_b = 0.0f32;
        for ((&b, &w), &g) in nb.boundary.iter().zip(nb.boundary_w).zip(nb.boundary_g) {
            let d = geo.periodic.delta(xi, xb[b as usize]);
            let vk = vb[b as usize];
            sum_b += vk * w;
            sum += d * (g * vk);
        }
        rho += sum_b as f64;
        let denom = sum.length_squared() + sum2;
        let alpha = if denom > 1e-9 / (k.support() * k.support()) {
            1.0 / denom
        } else {
            0.0
        };
        ((rho * rest_density as f64) as f32, alpha)
    });
}
