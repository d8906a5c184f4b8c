//! Known answers the validation cases and tests compare against: series and 1D solutions of
//! channel flows and of circular Couette flow, the Martin & Moyce (1952) dam-break data,
//! Archimedes. SI units, f64.

use crate::fluid::CrossModel;

const PI: f64 = std::f64::consts::PI;

/// Terms summed in the start-up series (the n-th term decays as 1/n³ or faster).
const SERIES_TERMS: usize = 400;

/// Plane Poiseuille start-up (Morris et al. 1997): walls at y = 0 and `l` (m), fluid at rest
/// at t = 0, body force `force` (m/s²) along the channel, kinematic viscosity `nu` (m²/s):
/// u(y,t) = F/(2ν)·y(L−y) − Σ_{n≥0} 4FL²/(νπ³(2n+1)³)·sin((2n+1)πy/L)·exp(−(2n+1)²π²νt/L²).
pub fn poiseuille_start_up(y: f64, t: f64, force: f64, l: f64, nu: f64) -> f64 {
    let mut u = force / (2.0 * nu) * y * (l - y);
    for n in 0..SERIES_TERMS {
        let k = (2 * n + 1) as f64;
        u -= 4.0 * force * l * l / (nu * PI.powi(3) * k.powi(3))
            * (k * PI * y / l).sin()
            * (-(k * k) * PI * PI * nu * t / (l * l)).exp();
    }
    u
}

/// Plane Couette start-up (Morris et al. 1997): the wall at y = 0 still, the wall at y = `l`
/// sliding at `v0` (m/s) from t = 0:
/// u = V0·y/L + Σ_{n≥1} 2V0/(nπ)·(−1)ⁿ·sin(nπy/L)·exp(−νn²π²t/L²).
pub fn couette_start_up(y: f64, t: f64, v0: f64, l: f64, nu: f64) -> f64 {
    let mut u = v0 * y / l;
    for n in 1..=SERIES_TERMS {
        let k = n as f64;
        let sign = if n % 2 == 0 { 1.0 } else { -1.0 };
        u += 2.0 * v0 / (k * PI)
            * sign
            * (k * PI * y / l).sin()
            * (-nu * k * k * PI * PI * t / (l * l)).exp();
    }
    u
}

/// Steady plane Poiseuille velocity of a generalised Newtonian (Cross) fluid at `y` (m from a
/// wall) in a channel of width `l` with body force `force`: the shear stress is linear,
/// ν(γ̇)·γ̇ = F·|s| with s measured from the centre, solved for γ̇ by bisection, and
/// u(y) = ∫_{|s|}^{L/2} γ̇ ds (trapezoid rule, 4000 intervals). For simple shear the paper's
/// M (eq. 3) equals |u′|, so this is the 1D form of eq. 2–4.
pub fn shear_thinning_poiseuille(model: CrossModel, force: f64, l: f64, y: f64) -> f64 {
    let half = 0.5 * l;
    let shear = |s: f64| -> f64 {
        let target = force * s;
        let (mut lo, mut hi) = (0.0f64, 1.0e9f64);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if model.viscosity(mid as f32) as f64 * mid < target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    };
    let s0 = (y - half).abs().min(half);
    let n = 4000;
    let ds = (half - s0) / n as f64;
    (0..n)
        .map(|k| {
            let a = s0 + k as f64 * ds;
            0.5 * (shear(a) + shear(a + ds)) * ds
        })
        .sum()
}

/// Steady circular Couette flow of a generalised Newtonian (Cross) fluid between an inner
/// cylinder of radius `r_inner` (m) turning at `omega` (rad/s) and a fixed outer one of radius
/// `r_outer`: the full viscous stress in 1D. The torque balance makes ν(γ̇)·γ̇·r² = K a constant
/// (γ̇ = −r·dΩ/dr, Ω the angular velocity, ν from eq. 4 with M = γ̇ in simple shear); K is found
/// by bisection so that ∫_{r_inner}^{r_outer} γ̇(r)/r dr = ω. The torque on the inner cylinder
/// per unit length is 2π·ρ0·K (N·m/m).
#[derive(Clone, Copy, Debug)]
pub struct CircularCouette {
    /// The Cross (or Newtonian) model of the fluid.
    pub model: CrossModel,
    /// Inner (turning) and outer (fixed) radius (m).
    pub r_inner: f64,
    /// Outer, fixed, radius (m).
    pub r_outer: f64,
    /// The stress constant K = ν(γ̇)·γ̇·r² (m⁴/s²).
    pub stress_constant: f64,
}

impl CircularCouette {
    /// Solves for the stress constant of the flow with the inner cylinder at `omega` (rad/s).
    pub fn solve(model: CrossModel, r_inner: f64, r_outer: f64, omega: f64) -> Self {
        let mut flow = Self {
            model,
            r_inner,
            r_outer,
            stress_constant: 0.0,
        };
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        while flow.with_constant(hi).angular_velocity(r_inner) < omega && hi < 1e30 {
            hi *= 2.0;
        }
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if flow.with_constant(mid).angular_velocity(r_inner) < omega {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        flow.stress_constant = 0.5 * (lo + hi);
        flow
    }

    fn with_constant(&self, k: f64) -> Self {
        Self {
            stress_constant: k,
            ..*self
        }
    }

    /// Shear rate γ̇ (1/s) at radius `r`: ν(γ̇)·γ̇ = K/r², by bisection.
    pub fn shear_rate(&self, r: f64) -> f64 {
        let target = self.stress_constant / (r * r);
        let (mut lo, mut hi) = (0.0f64, 1.0e9f64);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if self.model.viscosity(mid as f32) as f64 * mid < target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }

    /// Angular velocity Ω(r) = ∫_r^{r_outer} γ̇(s)/s ds (rad/s; trapezoid rule, 2000 intervals).
    pub fn angular_velocity(&self, r: f64) -> f64 {
        let r = r.clamp(self.r_inner, self.r_outer);
        let n = 2000;
        let ds = (self.r_outer - r) / n as f64;
        (0..n)
            .map(|k| {
                let (a, b) = (r + k as f64 * ds, r + (k + 1) as f64 * ds);
                0.5 * (self.shear_rate(a) / a + self.shear_rate(b) / b) * ds
            })
            .sum()
    }

    /// Azimuthal velocity r·Ω(r) (m/s).
    pub fn velocity(&self, r: f64) -> f64 {
        r * self.angular_velocity(r)
    }

    /// Torque of the fluid on the inner cylinder per unit length (N·m/m) for rest density
    /// `rest_density` (kg/m³): 2π·ρ0·K.
    pub fn torque_per_length(&self, rest_density: f64) -> f64 {
        2.0 * PI * rest_density * self.stress_constant
    }
}

/// Martin & Moyce (1952), column width a = 2.25 in, height 2a: surge front Z = x/a against
/// T = t·√(2g/a), as (T, Z).
pub const MARTIN_MOYCE: [(f64, f64); 10] = [
    (0.832, 1.217),
    (1.219, 1.474),
    (1.997, 2.292),
    (2.547, 2.995),
    (3.345, 4.134),
    (4.034, 4.944),
    (4.418, 5.881),
    (5.091, 6.980),
    (5.685, 7.945),
    (6.306, 8.966),
];

/// The Martin & Moyce front Z at `t_dimless` = t·√(2g/a), linear between the data points;
/// `None` outside their range.
pub fn martin_moyce_front(t_dimless: f64) -> Option<f64> {
    MARTIN_MOYCE.windows(2).find_map(|w| {
        let ((t0, z0), (t1, z1)) = (w[0], w[1]);
        (t_dimless >= t0 && t_dimless <= t1).then(|| z0 + (z1 - z0) * (t_dimless - t0) / (t1 - t0))
    })
}

/// Draft (m) of a floating upright prism of height `height`, density `body_density`, in a
/// liquid of `rest_density` (Archimedes: the displaced volume weighs what the body weighs).
pub fn archimedes_draft(body_density: f64, rest_density: f64, height: f64) -> f64 {
    height * body_density / rest_density
}

/// Hydrostatic pressure gradient magnitude ρ0·g (Pa/m).
pub fn hydrostatic_slope(rest_density: f64, gravity: f64) -> f64 {
    rest_density * gravity
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn series_start_at_rest_and_reach_the_steady_profile() {
        let (l, nu, f) = (1e-3, 1e-6, 2e-4);
        let u_max = f * l * l / (8.0 * nu);
        assert!(poiseuille_start_up(0.5 * l, 0.0, f, l, nu).abs() < 1e-3 * u_max);
        assert!((poiseuille_start_up(0.5 * l, 10.0, f, l, nu) - u_max).abs() < 1e-9);
        let v0 = 1.25e-5;
        assert!(couette_start_up(0.5 * l, 1e-6, v0, l, nu).abs() < 0.01 * v0);
        assert!((couette_start_up(0.25 * l, 10.0, v0, l, nu) - 0.25 * v0).abs() < 1e-9 * v0);
    }

    #[test]
    fn newtonian_cross_model_gives_the_parabola() {
        let (l, nu, f) = (1e-3, 1e-6, 2e-4);
        let u = shear_thinning_poiseuille(CrossModel::newtonian(nu as f32), f, l, 0.5 * l);
        assert!((u - f * l * l / (8.0 * nu)).abs() < 1e-3 * u, "{u}");
    }

    #[test]
    fn martin_moyce_interpolates_inside_the_data_only() {
        assert_eq!(martin_moyce_front(0.5), None);
        assert!((martin_moyce_front(1.997).unwrap() - 2.292).abs() < 1e-12);
        let mid = martin_moyce_front(0.5 * (0.832 + 1.219)).unwrap();
        assert!((mid - 0.5 * (1.217 + 1.474)).abs() < 1e-12);
    }

    #[test]
    fn circular_couette_is_the_newtonian_solution_and_thins_the_cross_fluid() {
        // Newtonian: Ω(r) = ω(1/r² − 1/R2²)/(1/R1² − 1/R2²), K = 2νω/(1/R1² − 1/R2²).
        let (r1, r2, omega, nu) = (0.5, 1.0, 2.0, 0.1);
        let flow = CircularCouette::solve(CrossModel::newtonian(nu as f32), r1, r2, omega);
        let d = 1.0 / (r1 * r1) - 1.0 / (r2 * r2);
        let k = 2.0 * nu * omega / d;
        assert!(
            (flow.stress_constant - k).abs() < 1e-4 * k,
            "{} vs {k}",
            flow.stress_constant
        );
        for r in [0.5, 0.6, 0.75, 0.9, 1.0] {
            let exact = omega * (1.0 / (r * r) - 1.0 / (r2 * r2)) / d;
            let got = flow.angular_velocity(r);
            assert!(
                (got - exact).abs() < 1e-4 * omega,
                "Ω({r}) = {got}, exact {exact}"
            );
        }
        // A shear-thinning fluid: a lower torque than the Newtonian one at its zero-shear ν0,
        // and a profile whose shear concentrates at the rotor (Ω falls faster near r1).
        let cross = CrossModel::shear_thinning(1.0, 0.01, 1.0, 0.5);
        let thin = CircularCouette::solve(cross, r1, r2, omega);
        let thick = CircularCouette::solve(CrossModel::newtonian(1.0), r1, r2, omega);
        assert!(thin.torque_per_length(1000.0) < thick.torque_per_length(1000.0));
        assert!((thin.angular_velocity(r1) - omega).abs() < 1e-3 * omega);
        assert!(thin.angular_velocity(0.6) < thick.angular_velocity(0.6));
    }
}
