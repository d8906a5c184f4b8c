//! Two-way coupling with bevy_rapier3d (paper §4.2, eq. 17–21).
//!
//! | source (`src/coupling/`) | what |
//! |---|---|
//! | `loads.rs` | pairwise reactions summed into force and torque per body (eq. 19–21) |
//! | `bodies.rs` | the systems: sampling colliders, reading poses, placing samples each substep, handing the load to rapier |
//!
//! ## The coupling scheme
//! * **Poses are read once per frame**, in [`crate::SphFrameSystems::Setup`], from each body's
//!   `Transform` (rapier's writeback; `GlobalTransform` lags a step) and `Velocity`. A pose
//!   that did not change since the last read (rapier has not stepped in between, e.g. two
//!   fixed steps in one frame) is not read again: the prediction below carries on.
//! * **Within the frame's substeps the body moves on its own prediction**: kinematic bodies
//!   with their velocity, dynamic bodies with gravity plus the fluid load of each substep
//!   (symplectic Euler, rapier's mass and inertia from `ReadMassProperties`). Every substep
//!   places the samples at the predicted pose, with velocities v + ω × (x − x_cm) at their
//!   world positions, before the neighbour search.
//! * **The load goes to rapier as a force**: the fluid's impulse and angular impulse summed
//!   over the frame's substeps, divided by the simulated time, become this plugin's share of
//!   the body's `ExternalForce` (which persists until changed). Rapier integrates it over its
//!   internal substeps exactly as it integrates gravity, so a floating body balances. (An
//!   `ExternalImpulse` would be exact in momentum, but rapier adds it to the velocity before
//!   its substeps while gravity ramps in over them: a body held by the fluid then drifts by
//!   3/8·J/m·dt per step — measured 2.3 mm per 1/40 s step here.) With rapier in the fixed
//!   schedule at the fluid's fixed step (`TimestepMode::Fixed`), the momentum handed over is
//!   exactly what the fluid lost; with other timestep modes it is the last frame's average
//!   load times rapier's step.
//! * [`FluidForces`] on an entity holds the frame's average load (impulse ÷ simulated time).

pub(crate) mod bodies;
pub(crate) mod loads;

use bevy::math::Vec3;
use bevy::prelude::Component;
use bevy::prelude::ReflectComponent;
use bevy::reflect::Reflect;

pub(crate) use loads::BodyLoads;

/// The fluid's load on a boundary body, averaged over the substeps of the last frame that
/// advanced the fluid: force (N) and torque about the body's centre of mass (N·m; static
/// solids: about the world origin). Every [`crate::SphBoundary`] entity has it (a required
/// component); add it to a [`crate::StaticBoundary`] to have that solid's load computed too.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Reflect)]
#[reflect(Component)]
pub struct FluidForces {
    /// Force of the fluid on the body (N).
    pub force: Vec3,
    /// Torque of the fluid about the body's centre of mass, or about the world origin for a
    /// static solid (N·m).
    pub torque: Vec3,
}
