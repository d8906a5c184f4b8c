//! [`FluidEmitter`]: a source that pours fluid, one lattice layer at a time.

use bevy::math::Vec3;
use bevy::prelude::*;

use super::block::FluidBlock;
use super::material::FluidMaterial;
use crate::config::SphConfig;
use crate::diagnostics::SphDiagnostics;
use crate::error::SphError;

/// Pours fluid through the axis-aligned box `min..max` (m) at `velocity` (m/s): whenever the
/// last layer has moved on by one spacing Δ, a new [`FluidBlock`] one layer thick is spawned
/// at the box's upstream face, from simulated time `start` to `stop` (s). The velocity must
/// point along one axis of the box (the layer is normal to it); the box's other two extents
/// give the cross-section of the stream. The box and the velocity are in the frame of the
/// entity's `Transform` (a required component, identity by default), which places the layers
/// (translation and rotation).
#[derive(Component, Clone, Debug, PartialEq, Reflect)]
#[reflect(Component)]
#[require(Transform, EmitterState)]
pub struct FluidEmitter {
    /// Lowest corner of the box, in the entity's frame (m).
    pub min: Vec3,
    /// Highest corner of the box, in the entity's frame (m).
    pub max: Vec3,
    /// Velocity of the stream (m/s), non-zero along exactly one axis.
    pub velocity: Vec3,
    /// Rest density, rheology and thermal model of the poured fluid.
    pub material: FluidMaterial,
    /// Simulated time at which pouring starts (s).
    pub start: f64,
    /// Simulated time at which pouring stops (s); must be after `start`.
    pub stop: f64,
}

/// Progress of an emitter: simulated time of its last layer (s).
#[derive(Component, Clone, Copy, Debug, Default)]
pub struct EmitterState {
    /// Simulated time of the last layer (s); `None` before the first.
    pub last: Option<f64>,
    /// Layers spawned so far.
    pub layers: u32,
}

impl FluidEmitter {
    /// The emitter's flow axis (index of the velocity's only non-zero component).
    pub fn axis(&self) -> Result<usize, SphError> {
        let v = self.velocity;
        if !v.is_finite() || !self.min.is_finite() || !self.max.is_finite() {
            return Err(SphError::FluidEmitter(
                "fluid emitter: min, max and velocity must be finite".into(),
            ));
        }
        let nonzero: Vec<usize> = (0..3).filter(|&a| v[a] != 0.0).collect();
        if nonzero.len() != 1 {
            return Err(SphError::FluidEmitter(format!(
                "fluid emitter: velocity {v} must be non-zero along exactly one axis"
            )));
        }
        if self.stop.partial_cmp(&self.start) != Some(std::cmp::Ordering::Greater) {
            return Err(SphError::FluidEmitter(format!(
                "fluid emitter: stop {} must be after start {}",
                self.stop, self.start
            )));
        }
        Ok(nonzero[0])
    }

    /// The one-layer block emitted now, at spacing `dx`.
    fn layer(&self, axis: usize, dx: f32) -> FluidBlock {
        let (mut min, mut max) = (self.min, self.max);
        if self.velocity[axis] > 0.0 {
            max[axis] = min[axis] + dx;
        } else {
            min[axis] = max[axis] - dx;
        }
        FluidBlock {
            velocity: self.velocity,
            ..FluidBlock::new(min, max, self.material)
        }
    }
}

/// Spawns the due layers of every [`FluidEmitter`].
pub fn run_emitters(
    mut commands: Commands,
    config: Res<SphConfig>,
    mut diag: ResMut<SphDiagnostics>,
    mut emitters: Query<(Entity, &FluidEmitter, &mut EmitterState, Option<&Transform>)>,
) {
    let t = diag.simulated_seconds;
    for (entity, e, mut state, placement) in &mut emitters {
        let axis = match e.axis() {
            Ok(axis) => axis,
            Err(err) => {
                error!("bevy_viscous_sph: emitter {entity}: {err}");
                commands.entity(entity).remove::<FluidEmitter>();
                diag.error = Some(err);
                continue;
            }
        };
        if t < e.start || t > e.stop {
            continue;
        }
        let period = (config.spacing / e.velocity[axis].abs()) as f64;
        if state.last.is_some_and(|last| t < last + period) {
            continue;
        }
        state.last = Some(state.last.map_or(t, |last| last + period).max(t - period));
        state.layers += 1;
        commands.spawn((
            e.layer(axis, config.spacing),
            placement.copied().unwrap_or_default(),
        ));
    }
}
