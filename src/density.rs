//! Density with fluid and boundary contributions (eq. 16) and the DFSPH factor αᵢ.

use bevy::math::Vec3;

use crate::kernel::CubicSpline;
use crate::neighbours::{NeighbourLists, Neighbours, Periodic};

/// Geometry shared by every pass of one step: kernel, periodic images, rest volume.
#[derive(Clone, Copy, Debug)]
pub struct StepGeometry {
    pub kernel: CubicSpline,
    pub periodic: Periodic,
    /// Rest volume of a fluid particle V = m/ρ0 = Δ³ (m³).
    pub fluid_volume: f32,
}

/// What [`density_and_factor`] can also compute, in the same sweep, for the solves that
/// follow it in the step (so that they need no sweep of their own to start).
pub struct StartRates<'a> {
    /// Fluid and boundary-sample velocities at the start of the step (m/s).
    pub v: &'a [Vec3],
    pub vb: &'a [Vec3],
    /// Gravity (m/s²), the step (s) and the density solve's cap on the existing
    /// compression ([`crate::SphConfig::max_density_correction`]).
    pub gravity: Vec3,
    pub dt: f32,
    pub max_correction: f32,
    /// Out: Dρᵢ/Dt/ρ0 = Σⱼ V(vᵢ − vⱼ)·∇Wᵢⱼ + Σ_k V_k(vᵢ − v_k)·∇W_ik at `v` (1/s): the
    /// divergence solve's start error.
    pub rate: &'a mut [f32],
    /// Out: min(ρᵢ/ρ0 − 1, cap) + dt²·g·Σ_k V_k∇W_ik: the density solve's start error, less
    /// dt × the density rate, for velocities that have gained dt·g (gravity changes the rate
    /// only against the boundary) and whatever else the rate says.
    pub gate_base: &'a mut [f32],
}

/// Eq. 16 divided by ρ0, with Ψ = ρ0·V_b (eq. 15):
/// ρᵢ/ρ0 = V·W(0) + Σⱼ V·Wᵢⱼ + Σ_k V_k·W_ik, and the DFSPH factor
/// αᵢ = 1 / (|Σⱼ V∇Wᵢⱼ + Σ_k V_k∇W_ik|² + Σⱼ |V∇Wᵢⱼ|²) (m²),
/// the paper's eq. 33 without the density error term (Bender & Koschier 2017, eq. 9, in
/// volume form; zero for a particle without neighbours).
/// Writes `density` (kg/m³) and `factor`, and with `rates` the [`StartRates`] outputs.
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
    rates: Option<StartRates<'_>>,
) {
    match rates {
        None => lists.par_map2(density, factor, |i, nb| {
            let t = terms::<false>(geo, x, xb, vb, &[], &[], i, nb);
            ((t.rho * rest_density as f64) as f32, t.alpha)
        }),
        Some(r) => {
            let (g, dt, cap) = (r.gravity, r.dt, r.max_correction);
            lists.par_map4((density, factor, r.rate, r.gate_base), |i, nb| {
                let t = terms::<true>(geo, x, xb, vb, r.v, r.vb, i, nb);
                let compression = (t.rho as f32 - 1.0).min(cap);
                (
                    (t.rho * rest_density as f64) as f32,
                    t.alpha,
                    t.rate,
                    compression + dt * dt * g.dot(t.boundary_gradient),
                )
            })
        }
    }
}

/// One particle's sums for [`density_and_factor`].
struct Terms {
    /// ρᵢ/ρ0.
    rho: f64,
    alpha: f32,
    rate: f32,
    /// Σ_k V_k∇W_ik (1/m).
    boundary_gradient: Vec3,
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn terms<const RATE: bool>(
    geo: &StepGeometry,
    x: &[Vec3],
    xb: &[Vec3],
    volb: &[f32],
    v: &[Vec3],
    vb: &[Vec3],
    i: usize,
    nb: Neighbours<'_>,
) -> Terms {
    let k = &geo.kernel;
    let vol = geo.fluid_volume;
    let xi = x[i];
    let vi = if RATE { v[i] } else { Vec3::ZERO };
    let mut rho = vol as f64 * k.w_zero() as f64;
    let mut sum = Vec3::ZERO;
    let mut sum2 = 0.0f32;
    let mut sum_w = 0.0f32;
    let mut rate = 0.0f32;
    for ((&j, &w), &g) in nb.fluid.iter().zip(nb.fluid_w).zip(nb.fluid_g) {
        let grad = geo.periodic.delta(xi, x[j as usize]) * g;
        sum_w += w;
        let gw = grad * vol;
        sum += gw;
        sum2 += gw.length_squared();
        if RATE {
            rate += (vi - v[j as usize]).dot(grad);
        }
    }
    rho += (vol * sum_w) as f64;
    rate *= vol;
    let mut sum_b = 0.0f32;
    let mut boundary_gradient = Vec3::ZERO;
    for ((&b, &w), &g) in nb.boundary.iter().zip(nb.boundary_w).zip(nb.boundary_g) {
        let grad = geo.periodic.delta(xi, xb[b as usize]) * g;
        let vk = volb[b as usize];
        sum_b += vk * w;
        boundary_gradient += grad * vk;
        if RATE {
            rate += (vi - vb[b as usize]).dot(grad) * vk;
        }
    }
    sum += boundary_gradient;
    rho += sum_b as f64;
    let denom = sum.length_squared() + sum2;
    let alpha = if denom > 1e-9 / (k.support() * k.support()) {
        1.0 / denom
    } else {
        0.0
    };
    Terms {
        rho,
        alpha,
        rate,
        boundary_gradient,
    }
}
