//! Time step size (CFL and viscous limit) and the position update (eq. 30).

use rayon::prelude::*;

use crate::config::{PressureStart, SphConfig, ViscositySolver};
use crate::fluid::FluidParticles;
use crate::neighbours::Periodic;

pub(crate) mod systems;

/// [`ViscositySolver::Auto`] solves viscosity implicitly when the CFL step is more than this
/// many times the explicit limit, with the ½ warm start and the cold start. An implicit step
/// costs about as much as an explicit one, so a lower ratio would be cheaper; but below it
/// the step stays at the explicit limit, where bodies in a moderately viscous fluid rest: a
/// floating box (ν = 0.01 m²/s, Δ = 0.03 m, explicit limit 1.8 ms) rests at its draft within
/// 0.1 % explicit, floats 3 % deep implicit at the same step (the no-slip walls' drag takes
/// part of dt·g in the implicit solve, whose right-hand side carries no pressure with these
/// starts) and 11 % deep, still bobbing, at the 5 ms implicit step a ratio of 2 gives
/// (`docs/quiet_rest.md`, fourteenth and fifteenth sessions).
pub const AUTO_IMPLICIT_RATIO: f32 = 10.0;

/// [`AUTO_IMPLICIT_RATIO`] with [`PressureStart::ForceBalance`], whose carried pressure the
/// implicit solve's right-hand side holds beside gravity, so that no wall drag takes up the
/// weight: the same box rests implicit at 5 ms (2.8 times its limit) within 0.9 % of its
/// draft, and every coupling test passes there.
pub const AUTO_IMPLICIT_RATIO_FORCE_BALANCE: f32 = 2.0;

/// The ratio at which [`ViscositySolver::Auto`] goes implicit with `config`'s pressure start.
pub fn auto_implicit_ratio(config: &SphConfig) -> f32 {
    match config.pressure_start {
        PressureStart::ForceBalance => AUTO_IMPLICIT_RATIO_FORCE_BALANCE,
        PressureStart::HalfWhereCompressed | PressureStart::Cold => AUTO_IMPLICIT_RATIO,
    }
}

/// Largest stable step (s) and whether it needs the implicit viscosity solve:
/// dt ≤ λΔ/v_max (CFL), and dt ≤ C·h²/ν_max (explicit viscosity) unless the step is
/// implicit, clamped to [min_dt, max_dt]. `max_speed` is the last step's largest speed; the
/// speed gained from gravity over one max_dt is added so a resting fluid does not take a step
/// too large for the fall that starts it. [`ViscositySolver::Auto`] goes implicit when the
/// explicit limit is below 1/[`auto_implicit_ratio`] of the CFL step, or below `min_dt`
/// (which the step is never taken below, so an explicit step would exceed its limit).
pub fn stable_time_step(config: &SphConfig, max_speed: f32, max_viscosity: f32) -> (f32, bool) {
    let v = max_speed + config.gravity.length() * config.max_dt;
    let mut dt = config.max_dt;
    if v > 0.0 {
        dt = dt.min(config.cfl * config.spacing / v);
    }
    let viscous = explicit_viscous_limit(config, max_viscosity);
    let implicit = match config.viscosity_solver {
        ViscositySolver::Explicit => false,
        ViscositySolver::Implicit => true,
        ViscositySolver::Auto => {
            viscous * auto_implicit_ratio(config) < dt || viscous < config.min_dt
        }
    };
    if !implicit {
        dt = dt.min(viscous);
    }
    (dt.max(config.min_dt), implicit)
}

/// The explicit viscosity step's limit C·h²/ν (s) for the largest viscosity `max_viscosity`
/// (m²/s); unbounded for an inviscid fluid.
fn explicit_viscous_limit(config: &SphConfig, max_viscosity: f32) -> f32 {
    let h = config.support_radius();
    if max_viscosity > 0.0 {
        config.viscous_dt_factor * h * h / max_viscosity
    } else {
        f32::INFINITY
    }
}

/// Outcome of [`integrate_positions`].
#[derive(Clone, Copy, Debug, Default)]
pub struct IntegrationStats {
    /// Largest speed of the kept particles (m/s).
    pub max_speed: f32,
    /// Kinetic energy ½Σm|v|² of the kept particles (J).
    pub kinetic_energy: f64,
    /// Particles removed for leaving the domain.
    pub escaped: u32,
    /// Particles removed for a non-finite position or velocity.
    pub nan_count: u32,
}

/// x ← x + dt·v (eq. 30), wrapping periodic axes. Particles more than h outside the domain
/// (escaped: a wall at the domain's edge lies within h of it) or
/// with a non-finite position or velocity are removed and counted, so neither spreads. A
/// settling particle ([`crate::FluidBlock::settled`]) then has its velocity damped by
/// exp(−dt/τ), τ = [`crate::fluid::SETTLE_DAMPING_TIME`], and its settling time counted down
/// by dt (the returned speeds and energy are those it moved with).
pub fn integrate_positions(
    particles: &mut FluidParticles,
    config: &SphConfig,
    dt: f32,
    keep: &mut Vec<bool>,
) -> IntegrationStats {
    let per = Periodic::new(&config.domain);
    let h = config.support_radius();
    let domain = config.domain;
    let mass = particles.particle_mass(config) as f64;
    let n = particles.len();
    keep.clear();
    keep.resize(n, true);
    let damping = (-dt / crate::fluid::SETTLE_DAMPING_TIME).exp();
    let (max_speed, ke, escaped, nan) = particles
        .position
        .par_iter_mut()
        .zip(particles.velocity.par_iter_mut())
        .zip(keep.par_iter_mut().zip(particles.settling.par_iter_mut()))
        .map(|((x, v), (k, settling))| {
            if !(v.is_finite() && x.is_finite()) {
                *k = false;
                return (0.0f32, 0.0f64, 0u32, 1u32);
            }
            let p = per.wrap(*x + *v * dt, domain.min);
            *x = p;
            let inside = (0..3).all(|a| {
                domain.periodic[a] || (p[a] >= domain.min[a] - h && p[a] <= domain.max[a] + h)
            });
            if !inside {
                *k = false;
                return (0.0, 0.0, 1, 0);
            }
            let s2 = v.length_squared();
            if *settling > 0.0 {
                *v *= damping;
                *settling = (*settling - dt).max(0.0);
            }
            (s2.sqrt(), 0.5 * mass * s2 as f64, 0, 0)
        })
        .reduce(
            || (0.0, 0.0, 0, 0),
            |a, b| (a.0.max(b.0), a.1 + b.1, a.2 + b.2, a.3 + b.3),
        );
    if escaped + nan > 0 {
        particles.retain(keep);
    }
    IntegrationStats {
        max_speed,
        kinetic_energy: ke,
        escaped,
        nan_count: nan,
    }
}

/// Largest ν the explicit step must resolve (m²/s): ν0 of every material (ν ≤ ν0), times the
/// thermal factor at the coldest particle for materials with a [`crate::ThermalModel`].
pub fn max_viscosity(particles: &FluidParticles) -> f32 {
    let coldest = if particles.any_thermal() {
        particles
            .temperature
            .iter()
            .copied()
            .fold(f32::INFINITY, f32::min)
    } else {
        f32::INFINITY
    };
    particles
        .materials
        .iter()
        .map(|m| m.viscosity(0.0, coldest))
        .fold(0.0, f32::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `Auto` takes the explicit step only within its limit: a `min_dt` above the explicit
    /// limit (honey, ν = 2 m²/s at Δ = 0.1 m: C·h²/ν = 1e-4 s) makes the step implicit
    /// instead of an explicit step 2.5–10 times past its limit (which grew to 0.3 m/s within
    /// 1.5 s in a resting tank, `docs/quiet_rest.md`, twelfth session).
    #[test]
    fn auto_goes_implicit_where_min_dt_exceeds_the_explicit_limit() {
        let base = SphConfig {
            spacing: 0.1,
            max_dt: 2.5e-4,
            ..SphConfig::default()
        };
        let limit = explicit_viscous_limit(&base, 2.0);
        let (dt, implicit) = stable_time_step(&base, 0.0, 2.0);
        assert!(!implicit && (dt - limit).abs() <= 1e-9, "{dt} {implicit}");
        let clamped = SphConfig {
            min_dt: 2.5e-4,
            ..base
        };
        let (dt, implicit) = stable_time_step(&clamped, 0.0, 2.0);
        assert!(implicit && dt == 2.5e-4, "{dt} {implicit}");
        let explicit = SphConfig {
            viscosity_solver: ViscositySolver::Explicit,
            ..clamped
        };
        assert!(!stable_time_step(&explicit, 0.0, 2.0).1);
    }

    /// `Auto` switches at [`auto_implicit_ratio`] (10 with the ½ warm start, 2 with
    /// `ForceBalance`): with the CFL step (here `max_dt`) ¾ of the ratio times the explicit
    /// limit the step is explicit and that limit long; at 1½ times the ratio it is implicit and
    /// the CFL step long.
    #[test]
    fn auto_goes_implicit_above_the_ratio() {
        for (start, ratio) in [
            (PressureStart::HalfWhereCompressed, AUTO_IMPLICIT_RATIO),
            (PressureStart::Cold, AUTO_IMPLICIT_RATIO),
            (
                PressureStart::ForceBalance,
                AUTO_IMPLICIT_RATIO_FORCE_BALANCE,
            ),
        ] {
            let at = |r: f32| {
                let probe = SphConfig {
                    spacing: 0.1,
                    pressure_start: start,
                    ..SphConfig::default()
                };
                let limit = explicit_viscous_limit(&probe, 2.0);
                let config = SphConfig {
                    max_dt: r * limit,
                    ..probe
                };
                (stable_time_step(&config, 0.0, 2.0), limit)
            };
            let ((dt, implicit), limit) = at(0.75 * ratio);
            assert!(
                !implicit && (dt - limit).abs() <= 1e-9,
                "{start:?}: {dt} {implicit}"
            );
            let ((dt, implicit), limit) = at(1.5 * ratio);
            let expected = 1.5 * ratio * limit;
            assert!(
                implicit && (dt - expected).abs() <= 1e-9,
                "{start:?}: {dt} {implicit}"
            );
        }
    }
}
