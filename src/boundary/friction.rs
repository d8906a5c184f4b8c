//! Coulomb friction boundary condition, eq. 22.

use bevy::math::Vec3;

/// Eq. 22 for a fluid velocity `u` relative to the wall, wall normal `n` (unit, into the
/// fluid) and friction coefficient `mu`: the normal part is kept, the tangential part uₜ is
/// scaled by max(0, 1 − μ|u·n|/|uₜ|). Applied only when the particle moves into the wall
/// (u·n < 0), as in the paper's "u·n ≥ 0 is enforced" wording.
#[inline]
pub fn coulomb_friction(u: Vec3, n: Vec3, mu: f32) -> Vec3 {
    let un = u.dot(n);
    if un >= 0.0 {
        return u;
    }
    let ut = u - un * n;
    let t = ut.length();
    if t <= 1e-12 {
        return u;
    }
    let scale = (1.0 - mu * un.abs() / t).max(0.0);
    un * n + ut * scale
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn friction_stops_slow_tangential_motion() {
        let n = Vec3::Y;
        // |u·n| = 1, |uₜ| = 0.5, μ = 1: tangential motion stops.
        let u = coulomb_friction(Vec3::new(0.5, -1.0, 0.0), n, 1.0);
        assert!(u.x.abs() < 1e-6 && (u.y + 1.0).abs() < 1e-6);
        // |uₜ| = 4: scaled by 1 − 1/4.
        let u = coulomb_friction(Vec3::new(4.0, -1.0, 0.0), n, 1.0);
        assert!((u.x - 3.0).abs() < 1e-6);
        // Leaving the wall: untouched.
        assert_eq!(
            coulomb_friction(Vec3::new(4.0, 1.0, 0.0), n, 1.0),
            Vec3::new(4.0, 1.0, 0.0)
        );
    }
}
