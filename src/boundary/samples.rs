//! [`BoundarySamples`]: boundary particles of every solid, stored as struct-of-arrays, with
//! the bodies that own contiguous ranges of them.

use std::ops::Range;

use bevy::math::{Quat, Vec3, Vec3A};
use bevy::prelude::{Entity, Resource};

/// How a boundary body moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BodyKind {
    /// Never moves; acts on the fluid only.
    Static,
    /// Moved by the game; moves the fluid and reports its load.
    Kinematic,
    /// Moved by rapier; receives the fluid's force and torque.
    Dynamic,
}

/// One solid: a range of samples and its surface parameters.
#[derive(Clone, Debug)]
pub struct BoundaryBody {
    /// Entity the body was sampled from (a [`crate::StaticBoundary`] or [`crate::SphBoundary`]);
    /// `None` for a body added without one.
    pub entity: Option<Entity>,
    /// How the body moves.
    pub kind: BodyKind,
    /// Indices of its samples in [`BoundarySamples`].
    pub samples: Range<usize>,
    /// Coulomb friction coefficient μ of eq. 22 (0: no friction pass for this body).
    pub friction: f32,
    /// Artificial-viscosity coefficient δ of eq. 18 (0: none for this body).
    pub artificial_viscosity: f32,
    /// Fraction of the negative-pressure attraction kept at this body (0: none).
    pub adhesion: f32,
    /// Fixed surface temperature (K) seen by the heat pass; `None`: insulated.
    pub temperature: Option<f32>,
    /// Whether its samples continue the fluid's lattice ([`crate::StaticBoundary`] sampled
    /// as [`crate::boundary::BoundarySampling::Lattice`]): such samples are density
    /// constraints of the pressure solves with [`crate::SphConfig::wall_constraints`].
    pub lattice: bool,
    /// Force and torque (about the centre of mass) of the fluid on the body in the last step
    /// (N, N·m), eq. 20–21.
    pub force: Vec3,
    /// Torque of the fluid on the body about its centre of mass in the last step (N·m), eq. 21.
    pub torque: Vec3,
    /// Whether the coupling pass sums this body's load (dynamic and kinematic bodies, and any
    /// body whose entity carries [`crate::coupling::FluidForces`]).
    pub report: bool,
    /// Pose and velocity of a collider body (None for [`crate::StaticBoundary`] solids).
    pub motion: Option<BodyMotion>,
    /// Impulse and angular impulse of the fluid since they were last handed to rapier
    /// (N·s, N·m·s), and the simulated time they cover (s).
    pub(crate) impulse: Vec3,
    /// Angular impulse of the fluid about the centre of mass since the last hand-over (N·m·s).
    pub(crate) angular_impulse: Vec3,
    /// Simulated time the accumulated impulses cover (s).
    pub(crate) impulse_time: f32,
    /// What is handed to rapier for these substeps (N·s, N·m·s): the fluid's impulse, or for
    /// a dynamic body in contact with fluid its added-mass-predicted share (see
    /// [`crate::coupling`]).
    pub(crate) handed_impulse: Vec3,
    /// Angular impulse handed to rapier for these substeps (N·m·s).
    pub(crate) handed_angular_impulse: Vec3,
    /// The force and torque handed over in the last substep (N, N·m): the added-mass
    /// predictor's memory of the body's last acceleration beyond gravity.
    pub(crate) handed_force: Vec3,
    /// The torque handed over in the last substep (N·m).
    pub(crate) handed_torque: Vec3,
    /// This plugin's share of the body's `ExternalForce` (N, N·m), replaced every frame.
    pub(crate) applied_force: Vec3,
    /// This plugin's share of the body's `ExternalForce` torque (N·m), replaced every frame.
    pub(crate) applied_torque: Vec3,
    /// Pose and velocity (translation, rotation, linear, angular) the samples were last
    /// placed at; `None` until they are.
    pub(crate) placed: Option<(Vec3, Quat, Vec3, Vec3)>,
}

/// Rigid motion of a collider body, as the substeps see it: the pose read from the entity's
/// `Transform` at the start of the frame, advanced through the substeps with the body's
/// velocity (and, for a dynamic body, with gravity and the fluid's load).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyMotion {
    /// Pose of the body frame (the samples' local frame) in the world.
    pub translation: Vec3,
    /// Orientation of the body frame in the world.
    pub rotation: Quat,
    /// Linear velocity of the centre of mass and angular velocity (m/s, rad/s).
    pub linvel: Vec3,
    /// Angular velocity (rad/s).
    pub angvel: Vec3,
    /// Centre of mass in the body frame (m).
    pub local_com: Vec3,
    /// Mass (kg; 0 while rapier has not computed it) and principal inertia (kg·m²) in the
    /// frame `inertia_frame` (body frame).
    pub mass: f32,
    /// Principal moments of inertia (kg·m²) in the frame `inertia_frame`.
    pub principal_inertia: Vec3,
    /// Rotation of the principal inertia frame relative to the body frame.
    pub inertia_frame: Quat,
    /// Gravity acting on the body (m/s², rapier's gravity × gravity scale).
    pub gravity: Vec3,
    /// Volume of the collider (m³), for the added-mass predictor of bodies in fluid.
    pub volume: f32,
    /// The `Transform` last read, to tell rapier's (or the game's) writes from our prediction.
    pub(crate) read_translation: Vec3,
    /// The rotation last read from the `Transform`.
    pub(crate) read_rotation: Quat,
    /// Simulated time since that read (s).
    pub(crate) elapsed: f32,
}

impl BodyMotion {
    /// A body at rest at `translation`, `rotation`.
    pub fn at(translation: Vec3, rotation: Quat) -> Self {
        Self {
            translation,
            rotation,
            linvel: Vec3::ZERO,
            angvel: Vec3::ZERO,
            local_com: Vec3::ZERO,
            mass: 0.0,
            principal_inertia: Vec3::ZERO,
            inertia_frame: Quat::IDENTITY,
            gravity: Vec3::ZERO,
            volume: 0.0,
            read_translation: translation,
            read_rotation: rotation,
            elapsed: 0.0,
        }
    }

    /// Centre of mass in the world (m).
    pub fn world_com(&self) -> Vec3 {
        self.translation + self.rotation * self.local_com
    }

    /// Velocity of the body at world point `p`: v + ω × (p − x_cm) (m/s).
    #[inline]
    pub fn point_velocity(&self, p: Vec3) -> Vec3 {
        self.linvel + self.angvel.cross(p - self.world_com())
    }

    /// Advances the pose by `dt` with the current velocities (rotation about the centre of
    /// mass).
    pub fn advance(&mut self, dt: f32) {
        let com = self.world_com();
        let angle = self.angvel.length() * dt;
        let turn = if angle > 0.0 {
            Quat::from_axis_angle(self.angvel.normalize(), angle)
        } else {
            Quat::IDENTITY
        };
        self.rotation = (turn * self.rotation).normalize();
        let new_com = com + self.linvel * dt;
        self.translation = new_com - self.rotation * self.local_com;
        self.elapsed += dt;
    }

    /// Applies `impulse` at the centre of mass and `angular` (about it) to the velocities
    /// (no-op while the mass is unknown).
    pub fn apply_impulse(&mut self, impulse: Vec3, angular: Vec3) {
        if self.mass > 0.0 {
            self.linvel += impulse / self.mass;
            // World inverse inertia: R I⁻¹ Rᵀ with R the world rotation of the principal frame.
            let r = self.rotation * self.inertia_frame;
            let local = r.inverse() * angular;
            let inv = Vec3::select(
                self.principal_inertia.cmpgt(Vec3::ZERO),
                self.principal_inertia.recip(),
                Vec3::ZERO,
            );
            self.angvel += r * (local * inv);
        }
    }
}

/// All boundary samples in world space. Index `k` is the same sample in every array. The
/// plugin builds and moves them from [`crate::StaticBoundary`] and [`crate::SphBoundary`]
/// entities; user code reads them through slices ([`Self::positions`], …, [`Self::bodies`]).
#[derive(Resource, Default, Debug, Clone)]
pub struct BoundarySamples {
    /// World position (m).
    pub(crate) position: Vec<Vec3>,
    /// The same as [`Vec3A`], the copy the hot loops read (kept with `position`).
    pub(crate) position_a: Vec<Vec3A>,
    /// Unit normal pointing from the solid into the fluid.
    pub(crate) normal: Vec<Vec3>,
    /// World velocity (m/s) of the solid at the sample.
    pub(crate) velocity: Vec<Vec3>,
    /// Volume V_b (m³), eq. 14; the density contribution is Ψ = ρ0·V_b (eq. 15).
    pub(crate) volume: Vec<f32>,
    /// Depth below the solid surface (m): 0 for surface samples, (l + ½)Δ for lattice layer l.
    pub(crate) depth: Vec<f32>,
    /// Index into [`Self::bodies`].
    pub(crate) body: Vec<u32>,
    /// Position and normal in the body frame (collider bodies; equal to the world values for
    /// static solids).
    pub(crate) local_position: Vec<Vec3>,
    /// Normal in the body frame.
    pub(crate) local_normal: Vec<Vec3>,
    /// Every solid, owning contiguous ranges of the samples.
    pub(crate) bodies: Vec<BoundaryBody>,
    /// Set when samples were added or removed or a resting solid moved: the grid of the
    /// resting samples is re-sorted (the moving bodies' grid is every step).
    pub(crate) dirty: bool,
    /// Counts the additions and removals of bodies (the sample layout), so that what is
    /// computed once per layout (the wall constraints' fluid shares) knows when to redo it.
    pub(crate) layout: u64,
}

impl BoundarySamples {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// World positions (m), one per sample.
    pub fn positions(&self) -> &[Vec3] {
        &self.position
    }

    /// Unit normals, from the solid into the fluid.
    pub fn normals(&self) -> &[Vec3] {
        &self.normal
    }

    /// World velocities of the solid at the samples (m/s).
    pub fn velocities(&self) -> &[Vec3] {
        &self.velocity
    }

    /// Volumes V_b (m³), eq. 14; a sample's density contribution is Ψ = ρ0·V_b (eq. 15).
    pub fn volumes(&self) -> &[f32] {
        &self.volume
    }

    /// Depths below the solid surface (m): 0 for surface samples, (l + ½)Δ for lattice layer l.
    pub fn depths(&self) -> &[f32] {
        &self.depth
    }

    /// Each sample's body, an index into [`Self::bodies`].
    pub fn body_indices(&self) -> &[u32] {
        &self.body
    }

    /// Every solid, each owning a contiguous range of the samples.
    pub fn bodies(&self) -> &[BoundaryBody] {
        &self.bodies
    }

    /// Whether any body has a fixed temperature.
    pub fn any_heated(&self) -> bool {
        self.bodies.iter().any(|b| b.temperature.is_some())
    }

    /// Coulomb friction coefficient μ of the body that owns sample `k`.
    #[inline(always)]
    pub fn friction_of(&self, k: usize) -> f32 {
        self.bodies[self.body[k] as usize].friction
    }

    /// Whether any body has friction μ > 0 (the friction pass runs).
    pub fn any_friction(&self) -> bool {
        self.bodies.iter().any(|b| b.friction > 0.0)
    }

    /// Largest speed |v + ω × (x_k − x_cm)| of a moving sample (m/s), for the CFL condition.
    /// Each sample's own speed, not the bound |v| + |ω|·reach: a spoon circling an axis
    /// outside its centre of mass moves its farthest sample at |ω| times that sample's distance
    /// from the axis, which the bound overstates (and with it shortens the step).
    pub fn max_speed(&self) -> f32 {
        self.bodies
            .iter()
            .filter_map(|b| {
                let m = b.motion?;
                let fastest = b
                    .samples
                    .clone()
                    .map(|k| m.point_velocity(self.position[k]).length_squared())
                    .fold(0.0f32, f32::max);
                Some(fastest.sqrt())
            })
            .fold(0.0, f32::max)
    }

    /// Whether any body has artificial viscosity δ > 0 (the eq. 18 pass runs).
    pub fn any_artificial_viscosity(&self) -> bool {
        self.bodies.iter().any(|b| b.artificial_viscosity > 0.0)
    }

    /// Whether any body keeps adhesion (the adhesion pass runs).
    pub fn any_adhesion(&self) -> bool {
        self.bodies.iter().any(|b| b.adhesion > 0.0)
    }

    /// Whether any body's load is summed (the coupling pass runs).
    pub fn any_report(&self) -> bool {
        self.bodies.iter().any(|b| b.report)
    }

    /// Whether any body moves (its samples are placed every substep).
    pub fn any_moving(&self) -> bool {
        self.bodies.iter().any(|b| b.kind != BodyKind::Static)
    }

    /// Index of the body sampled from `entity`.
    pub fn body_of(&self, entity: Entity) -> Option<usize> {
        self.bodies.iter().position(|b| b.entity == Some(entity))
    }

    /// Appends a body with its samples (position, normal, volume, depth); returns its index.
    pub fn add_body(
        &mut self,
        entity: Option<Entity>,
        kind: BodyKind,
        friction: f32,
        samples: impl IntoIterator<Item = (Vec3, Vec3, f32, f32)>,
    ) -> usize {
        let start = self.position.len();
        let body = self.bodies.len() as u32;
        for (p, n, v, d) in samples {
            self.position.push(p);
            self.position_a.push(p.into());
            self.normal.push(n);
            self.local_position.push(p);
            self.local_normal.push(n);
            self.velocity.push(Vec3::ZERO);
            self.volume.push(v);
            self.depth.push(d);
            self.body.push(body);
        }
        self.bodies.push(BoundaryBody {
            entity,
            kind,
            samples: start..self.position.len(),
            friction,
            artificial_viscosity: 0.0,
            adhesion: 0.0,
            temperature: None,
            lattice: false,
            force: Vec3::ZERO,
            torque: Vec3::ZERO,
            report: kind != BodyKind::Static,
            motion: None,
            impulse: Vec3::ZERO,
            angular_impulse: Vec3::ZERO,
            impulse_time: 0.0,
            handed_impulse: Vec3::ZERO,
            handed_angular_impulse: Vec3::ZERO,
            handed_force: Vec3::ZERO,
            handed_torque: Vec3::ZERO,
            applied_force: Vec3::ZERO,
            applied_torque: Vec3::ZERO,
            placed: None,
        });
        self.dirty = true;
        self.layout += 1;
        body as usize
    }

    /// Removes body `index` and its samples; later bodies move down by one.
    pub fn remove_body(&mut self, index: usize) {
        let range = self.bodies[index].samples.clone();
        let n = range.len();
        self.position.drain(range.clone());
        self.position_a.drain(range.clone());
        self.normal.drain(range.clone());
        self.local_position.drain(range.clone());
        self.local_normal.drain(range.clone());
        self.velocity.drain(range.clone());
        self.volume.drain(range.clone());
        self.depth.drain(range.clone());
        self.body.drain(range);
        self.bodies.remove(index);
        for b in &mut self.body {
            if *b as usize > index {
                *b -= 1;
            }
        }
        for body in &mut self.bodies[index..] {
            body.samples = body.samples.start - n..body.samples.end - n;
        }
        self.dirty = true;
        self.layout += 1;
    }

    /// Places the samples of every collider body at its current pose, with the body's
    /// velocity at each sample's world position (v + ω × (x − x_cm)). A resting body (a
    /// fixed collider) whose pose and velocity are those it was last placed at is left as it
    /// is; one that was moved marks the resting samples changed, so that their grid is
    /// re-sorted.
    pub fn place_moving_bodies(&mut self) {
        for body in &mut self.bodies {
            let Some(m) = body.motion else { continue };
            let pose = (m.translation, m.rotation, m.linvel, m.angvel);
            if body.kind == BodyKind::Static {
                if body.placed == Some(pose) {
                    continue;
                }
                self.dirty = true;
            }
            body.placed = Some(pose);
            let com = m.world_com();
            for k in body.samples.clone() {
                let p = m.translation + m.rotation * self.local_position[k];
                self.position[k] = p;
                self.position_a[k] = p.into();
                self.normal[k] = m.rotation * self.local_normal[k];
                self.velocity[k] = m.linvel + m.angvel.cross(p - com);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A rod from r = 1 to r = 3 m off a vertical axis, turning about that axis at 0.8 rad/s
    /// (the honey example's spoon): its fastest sample moves at 0.8 × 3 = 2.4 m/s. The bound
    /// |v_cm| + |ω|·reach would read 0.8 × 2 + 0.8 × 1 = 2.4 here too, so the rod is also
    /// tilted: its samples' reach from the centre of mass grows (to 1.41 m) while their
    /// distance from the axis does not (the bound: 2.73 m/s).
    #[test]
    fn the_fastest_sample_of_a_turning_body_moves_at_omega_times_its_distance_from_the_axis() {
        let omega = 0.8;
        let mut samples = BoundarySamples::default();
        let rod = (0..=20).map(|i| {
            let s = i as f32 / 20.0;
            (
                Vec3::new(1.0 + 2.0 * s, -1.0 + 2.0 * s, 0.0),
                Vec3::Y,
                1e-3,
                0.0,
            )
        });
        let body = samples.add_body(None, BodyKind::Kinematic, 0.0, rod);
        let com = Vec3::new(2.0, 0.0, 0.0);
        let mut motion = BodyMotion::at(Vec3::ZERO, Quat::IDENTITY);
        motion.local_com = com;
        motion.angvel = Vec3::Y * omega;
        motion.linvel = motion.angvel.cross(com);
        samples.bodies[body].motion = Some(motion);
        assert!((samples.max_speed() - omega * 3.0).abs() < 1e-5);
        let reach = 2f32.sqrt();
        let bound = motion.linvel.length() + omega * reach;
        assert!(bound > samples.max_speed() + 0.3, "the bound {bound} m/s");
    }

    /// The hot loops read the samples' positions from their `Vec3A` copy: it holds the same
    /// positions after samples are added, after a body moves and after a body is removed.
    #[test]
    fn the_vec3a_copy_of_the_positions_follows_every_change() {
        let same = |s: &BoundarySamples| {
            s.position.len() == s.position_a.len()
                && s.position
                    .iter()
                    .zip(&s.position_a)
                    .all(|(&p, &a)| Vec3::from(a) == p)
        };
        let plate =
            |y: f32| (0..10).map(move |i| (Vec3::new(i as f32 * 0.1, y, 0.0), Vec3::Y, 1e-3, 0.0));
        let mut samples = BoundarySamples::default();
        samples.add_body(None, BodyKind::Static, 0.0, plate(0.0));
        let moving = samples.add_body(None, BodyKind::Dynamic, 0.0, plate(1.0));
        samples.add_body(None, BodyKind::Kinematic, 0.0, plate(2.0));
        assert!(same(&samples));
        let mut motion = BodyMotion::at(Vec3::new(0.5, -0.25, 2.0), Quat::from_rotation_z(0.3));
        motion.angvel = Vec3::Z;
        samples.bodies[moving].motion = Some(motion);
        samples.place_moving_bodies();
        assert!(samples.position[15].distance(Vec3::new(0.5, 1.0, 0.0)) > 0.1);
        assert!(same(&samples));
        samples.remove_body(0);
        assert_eq!(samples.len(), 20);
        assert!(same(&samples));
    }
}
