//! [`KinematicMotion`]: a prescribed motion for a kinematic rapier body (a spoon stirring, a
//! paddle, a moving plate), as scene files describe them.

use bevy::prelude::*;
use bevy_rapier3d::prelude::Velocity;

use crate::diagnostics::SphDiagnostics;
use crate::error::SphError;

/// Fastest a kinematic [`Motion::Path`] may move (m/s), faster than sound in water (1480 m/s).
/// The time step follows the fastest boundary (CFL), so a faster path would take millions of
/// substeps; it is refused with an error naming this limit.
pub const MAX_KINEMATIC_SPEED: f32 = 2000.0;

/// How a kinematic body moves, from its pose when the motion starts (t = 0).
#[derive(Clone, Debug, PartialEq, Reflect)]
pub enum Motion {
    /// Rigid rotation about the axis through `center` (m) along `axis`, at `speed` rad/s
    /// (right-handed), reached by a linear rise over the first `spin_up` seconds (0: at full
    /// speed from the start). A body off the axis travels on a circle and turns with it.
    Rotate {
        /// A point on the rotation axis (m).
        center: Vec3,
        /// Direction of the rotation axis (non-zero; normalised when used).
        axis: Vec3,
        /// Full angular speed (rad/s).
        speed: f32,
        /// Duration of the linear rise to full speed (s), ≥ 0.
        spin_up: f32,
    },
    /// Translation through the waypoints (time s, position m), linear between them; the body
    /// rests at the last one, or starts over when `repeat`.
    Path {
        /// Waypoints (time s, position m), times increasing.
        points: Vec<(f32, Vec3)>,
        /// Start over at the first waypoint after the last one.
        repeat: bool,
    },
}

/// Drives a `RigidBody::KinematicVelocityBased` body along its [`Motion`]: each frame the
/// velocity is set so that the body reaches the pose the motion prescribes at the frame's
/// end (so errors do not accumulate).
#[derive(Component, Clone, Debug, PartialEq, Reflect)]
#[reflect(Component)]
pub struct KinematicMotion {
    /// The prescribed motion.
    pub motion: Motion,
    /// Pose at t = 0 (taken from the `Transform` at the first frame).
    pub origin: Option<Transform>,
}

impl KinematicMotion {
    /// Drives the body along `motion`, starting from its pose at the first frame.
    pub fn new(motion: Motion) -> Self {
        Self {
            motion,
            origin: None,
        }
    }

    /// Checks the motion's parameters; the error names the bad one.
    pub fn validate(&self) -> Result<(), SphError> {
        match &self.motion {
            Motion::Rotate {
                center,
                axis,
                speed,
                spin_up,
            } => {
                for (field, ok) in [
                    ("Rotate.center", center.is_finite()),
                    ("Rotate.axis", axis.is_finite()),
                ] {
                    if !ok {
                        return Err(SphError::param(field, f64::NAN, "must be finite"));
                    }
                }
                if !speed.is_finite() {
                    return Err(SphError::param(
                        "Rotate.speed",
                        *speed as f64,
                        "must be finite",
                    ));
                }
                if !(spin_up.is_finite() && *spin_up >= 0.0) {
                    return Err(SphError::param(
                        "Rotate.spin_up",
                        *spin_up as f64,
                        "must be finite and >= 0 s",
                    ));
                }
                if axis.length_squared() < 1e-12 {
                    return Err(SphError::param(
                        "Rotate.axis",
                        axis.length() as f64,
                        "must be non-zero",
                    ));
                }
            }
            Motion::Path { points, .. } => {
                if points.is_empty() {
                    return Err(SphError::param(
                        "Path.points",
                        0.0,
                        "needs at least one point",
                    ));
                }
                if points.iter().any(|(t, p)| !t.is_finite() || !p.is_finite()) {
                    return Err(SphError::param(
                        "Path.points",
                        f64::NAN,
                        "times and positions must be finite",
                    ));
                }
                if points.windows(2).any(|w| w[1].0 <= w[0].0) {
                    return Err(SphError::param(
                        "Path.points",
                        f64::NAN,
                        "times must increase",
                    ));
                }
                // Refused before it is stepped: the CFL step follows the body's speed.
                for w in points.windows(2) {
                    let speed = w[1].1.distance(w[0].1) / (w[1].0 - w[0].0);
                    if speed.is_nan() || speed > MAX_KINEMATIC_SPEED {
                        return Err(SphError::param(
                            "Path.points",
                            speed as f64,
                            "a segment's speed must be at most MAX_KINEMATIC_SPEED (2000 m/s)",
                        ));
                    }
                }
            }
        }
        Ok(())
    }

    /// The pose at time `t` (s) from `origin`.
    pub fn pose(&self, origin: &Transform, t: f32) -> Transform {
        match &self.motion {
            Motion::Rotate {
                center,
                axis,
                speed,
                spin_up,
            } => {
                let q =
                    Quat::from_axis_angle(axis.normalize(), rotation_angle(*speed, *spin_up, t));
                Transform {
                    translation: *center + q * (origin.translation - *center),
                    rotation: q * origin.rotation,
                    scale: origin.scale,
                }
            }
            Motion::Path { points, repeat } => {
                let (t0, t1) = (points[0].0, points[points.len() - 1].0);
                let mut s = t;
                if *repeat && t1 > t0 && s > t1 {
                    s = t0 + (s - t0).rem_euclid(t1 - t0);
                }
                let p = if s <= t0 {
                    points[0].1
                } else if s >= t1 {
                    points[points.len() - 1].1
                } else {
                    let k = points.windows(2).position(|w| s <= w[1].0).unwrap_or(0);
                    let ((ta, pa), (tb, pb)) = (points[k], points[k + 1]);
                    pa.lerp(pb, (s - ta) / (tb - ta))
                };
                Transform {
                    translation: p,
                    ..*origin
                }
            }
        }
    }
}

/// Angle (rad) turned by time `t` (s) at `speed` rad/s reached by a linear rise over
/// `spin_up` s: ωt²/(2T) during the rise, ω(t − T/2) after it.
pub fn rotation_angle(speed: f32, spin_up: f32, t: f32) -> f32 {
    if t < spin_up {
        speed * t * t / (2.0 * spin_up)
    } else {
        speed * (t - 0.5 * spin_up)
    }
}

/// Sets each kinematic body's `Velocity` for the coming frame of length `Time::delta`.
pub fn drive_kinematic_bodies(
    time: Res<Time>,
    diag: Res<SphDiagnostics>,
    mut bodies: Query<(&mut KinematicMotion, &Transform, &mut Velocity)>,
) {
    let dt = time.delta_secs();
    if dt <= 0.0 {
        return;
    }
    let t = diag.simulated_seconds as f32;
    for (mut km, transform, mut vel) in &mut bodies {
        if km.validate().is_err() {
            continue;
        }
        let origin = *km.origin.get_or_insert(*transform);
        let target = km.pose(&origin, t + dt);
        vel.linear = (target.translation - transform.translation) / dt;
        let mut d = target.rotation * transform.rotation.inverse();
        if d.w < 0.0 {
            d = -d;
        }
        let (axis, angle) = d.to_axis_angle();
        vel.angular = if angle.is_finite() && angle.abs() > 1e-9 {
            axis * (angle / dt)
        } else {
            Vec3::ZERO
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The spin-up: angle ωT/8 at T/2, ωT/2 at T, then at full speed; speed (by finite
    /// differences) rising linearly and continuous at T; a negative spin-up is refused.
    #[test]
    fn rotation_spins_up_linearly() {
        let (w, big_t) = (2.0f32, 0.8f32);
        assert!((rotation_angle(w, big_t, 0.5 * big_t) - w * big_t / 8.0).abs() < 1e-6);
        assert!((rotation_angle(w, big_t, big_t) - w * big_t / 2.0).abs() < 1e-6);
        assert!((rotation_angle(w, big_t, 2.0 * big_t) - 1.5 * w * big_t).abs() < 1e-6);
        let rate = |t: f32| {
            (rotation_angle(w, big_t, t + 1e-3) - rotation_angle(w, big_t, t - 1e-3)) / 2e-3
        };
        assert!((rate(0.25 * big_t) - 0.25 * w).abs() < 1e-2);
        assert!((rate(big_t) - w).abs() < 2e-2);
        assert!((rate(3.0 * big_t) - w).abs() < 1e-2);
        assert_eq!(rotation_angle(w, 0.0, 1.5), w * 1.5);
        let bad = KinematicMotion::new(Motion::Rotate {
            center: Vec3::ZERO,
            axis: Vec3::Y,
            speed: 1.0,
            spin_up: -1.0,
        });
        assert!(bad.validate().unwrap_err().to_string().contains("spin_up"));
    }
}
