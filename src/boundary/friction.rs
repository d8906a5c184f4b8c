//! Coulomb friction boundary condition, eq. 22, as a bound on the wall's tangential impulse.

use bevy::math::Vec3;

/// What a particle sees of the Coulomb-friction walls (samples of bodies with μ > 0) in its
/// support: the kernel-weighted wall normal (unit, into the fluid), wall velocity (m/s) and
/// μ, and the wall's normal velocity change on it in the step (m/s; negative: no contact).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallContact {
    /// Wall normal (unit, into the fluid).
    pub normal: Vec3,
    /// Wall velocity (m/s).
    pub velocity: Vec3,
    /// Friction coefficient μ.
    pub mu: f32,
    /// Normal velocity change the wall gave the particle in the step (m/s), ≥ 0; −1 when no
    /// friction sample is in its support.
    pub push: f32,
}

impl Default for WallContact {
    fn default() -> Self {
        Self {
            normal: Vec3::ZERO,
            velocity: Vec3::ZERO,
            mu: 0.0,
            push: -1.0,
        }
    }
}

/// Eq. 22 with a given bound: the normal part of `u` (velocity relative to the wall, `n` the
/// unit wall normal into the fluid) is kept; the tangential part uₜ changes by at most `bound`
/// (m/s) against its direction: it stops (static friction, zero relative slip) when
/// |uₜ| ≤ bound, else it is scaled by 1 − bound/|uₜ| (kinetic friction).
#[inline]
pub fn coulomb_friction(u: Vec3, n: Vec3, bound: f32) -> Vec3 {
    let un = u.dot(n);
    let ut = u - un * n;
    let t = ut.length();
    if t <= 1e-12 || !(bound > 0.0) {
        return u;
    }
    if t <= bound {
        un * n
    } else {
        un * n + ut * (1.0 - bound / t)
    }
}

/// The Coulomb law on a fluid particle at a wall with friction coefficient `mu`, as Bridson
/// et al. 2002 (the paper's ref. 26) apply it: the wall's tangential velocity change in a step
/// is at most μ times its normal one, Δvₙ = `dv_n` (what the wall pushed the particle away
/// with in the step, ≥ 0) plus any approach −u·n still to be stopped. `u` is the velocity relative to the wall after
/// the pressure solve. Returns the new relative velocity and the next step's grip.
///
/// The state is each particle's grip s ∈ [0, 1], the share of the no-slip viscous wall term
/// it feels (inside the viscosity solve, so a held layer holds the fluid above it without a
/// splitting lag); `drag` is the tangential change that term gave it this step, and the grip
/// of the next step is returned:
/// - |dragₜ| ≤ μΔvₙ: static friction; the rest of the bound, μΔvₙ − |dragₜ|, stops any slip
///   left ([`coulomb_friction`]); the grip grows back towards 1 (s·μΔvₙ/|dragₜ|);
/// - |dragₜ| > μΔvₙ: the wall cannot hold the fluid; it slips, and the grip becomes
///   s·μΔvₙ/|dragₜ|, so that the next step's drag comes near μΔvₙ. A particle already
///   sliding (s < 1) gets the excess of this step's drag back, so the wall's tangential change
///   is exactly μΔvₙ (kinetic friction). At the step a held particle lets go (s = 1) the
///   excess stands: it is the no-slip hold on all the fluid above, which an implicit solve
///   spread over it, and giving it back to the wall layer alone made that layer run ahead of
///   the fluid (a sheet with μ > tan θ never came to rest).
///
/// Departure from the text, which bounds the change by μ|u·n|, the approach speed left after
/// the pressure projection: the pressure removes that approach first, so fluid that the
/// pressure holds against a wall felt almost no friction, and the bound depended on the solver
/// tolerance and the step rather than on μ.
#[inline]
pub fn wall_friction(u: Vec3, n: Vec3, mu: f32, dv_n: f32, drag: Vec3, grip: f32) -> (Vec3, f32) {
    let bound = mu * (dv_n.max(0.0) + (-u.dot(n)).max(0.0));
    if !bound.is_finite() {
        return (u, grip);
    }
    let drag_t = drag - drag.dot(n) * n;
    let d = drag_t.length();
    if d <= bound {
        // Static: the rest of the bound stops what slip is left; the grip recovers.
        let grip = if d > 0.0 {
            (grip * bound / d).min(1.0)
        } else {
            1.0
        };
        (coulomb_friction(u, n, bound - d), grip)
    } else {
        // The no-slip drag exceeds μΔvₙ: the wall lets the fluid slip, and its grip shrinks
        // so that the next step's drag meets the bound.
        // Sliding already (grip < 1): the excess of the lagged drag is given back, so the
        // wall's tangential change is μΔvₙ. Not at the step a held particle lets go, when the
        // full no-slip drag of the fluid above would be returned to it alone.
        let u = if grip < 1.0 {
            u + drag_t * (bound / d - 1.0)
        } else {
            u
        };
        (u, grip * bound / d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tangential_change_is_bounded_by_mu_times_the_normal_one() {
        let n = Vec3::Y;
        let slide = |u: Vec3, mu: f32, dv_n: f32| wall_friction(u, n, mu, dv_n, Vec3::ZERO, 1.0);
        // A push of 1 m/s, μ = 1: a slip of 0.5 m/s stops (static friction).
        assert_eq!(slide(Vec3::new(0.5, 0.0, 0.0), 1.0, 1.0), (Vec3::ZERO, 1.0));
        // A slip of 4 m/s loses μΔvₙ = 1 m/s.
        let (u, _) = slide(Vec3::new(4.0, 0.2, 0.0), 1.0, 1.0);
        assert!((u.x - 3.0).abs() < 1e-6 && (u.y - 0.2).abs() < 1e-6);
        // μ = 0.5, a push of 1 m/s and an approach of 1 m/s left: bound 1 m/s.
        let (u, _) = slide(Vec3::new(0.0, -1.0, 3.0), 0.5, 1.0);
        assert!((u.z - 2.0).abs() < 1e-6 && (u.y + 1.0).abs() < 1e-6);
        // No push, leaving the wall: untouched.
        let u = Vec3::new(4.0, 1.0, 0.0);
        assert_eq!(slide(u, 1.0, 0.0).0, u);
        // A viscous drag of 0.4 m/s against a bound of 1 m/s: the rest, 0.6 m/s, stops a slip
        // of 0.5 m/s; a drag of 4 m/s is over the bound: no change, the grip drops to ¼.
        let grip = |drag: f32| {
            wall_friction(
                Vec3::new(0.5, 0.0, 0.0),
                n,
                1.0,
                1.0,
                Vec3::new(-drag, 0.0, 0.0),
                1.0,
            )
        };
        assert_eq!(grip(0.4), (Vec3::ZERO, 1.0));
        assert_eq!(grip(4.0), (Vec3::new(0.5, 0.0, 0.0), 0.25));
    }
}
