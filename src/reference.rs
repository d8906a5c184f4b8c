//! Known answers the validation cases and tests compare against: series and 1D solutions of
//! channel flows, the Martin & Moyce (1952) dam-break data, Archimedes. SI units, f64.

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
}
