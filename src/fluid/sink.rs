//! [`FluidSink`]: a region that removes the fluid entering it and counts what it removed (a
//! drain, an outflow, a pit).

use bevy::math::Vec3;
use bevy::prelude::*;

use super::particles::FluidParticles;
use crate::config::SphConfig;

/// Removes every fluid particle whose centre lies in the box `min..max` (m, in the frame of
/// the entity's `Transform`: translation and rotation, scale ignored) after each substep's
/// integration, and adds it to the entity's [`SinkCount`]. A particle is removed in the
/// substep that carries it in, so a sink thinner than a substep's travel (CFL λ·Δ) still
/// catches it.
#[derive(Component, Clone, Debug, PartialEq, Reflect)]
#[reflect(Component)]
#[require(Transform, SinkCount)]
pub struct FluidSink {
    /// Lowest corner of the box, in the entity's frame (m).
    pub min: Vec3,
    /// Highest corner of the box, in the entity's frame (m).
    pub max: Vec3,
}

impl FluidSink {
    /// A sink over the box `min..max` (m).
    pub fn new(min: Vec3, max: Vec3) -> Self {
        Self { min, max }
    }
}

/// What a [`FluidSink`] has removed since it was spawned.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Reflect)]
#[reflect(Component)]
pub struct SinkCount {
    /// Particles removed.
    pub particles: u64,
    /// Their mass (kg).
    pub mass: f64,
    /// Their momentum when removed (kg·m/s), world frame.
    pub momentum: Vec3,
}

/// One sink as the removal sees it: world to box frame, and the box.
#[derive(Clone, Copy)]
pub(crate) struct SinkBox {
    origin: Vec3,
    inverse_rotation: Quat,
    min: Vec3,
    max: Vec3,
}

impl SinkBox {
    #[inline]
    fn contains(&self, x: Vec3) -> bool {
        let p = self.inverse_rotation * (x - self.origin);
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }
}

/// Removes the particles inside any of `boxes`, keeping order; `removed` receives per box the
/// count and the summed velocity of its particles; returns the total. `keep` is a reused
/// buffer.
fn remove_in_sinks(
    particles: &mut FluidParticles,
    boxes: &[SinkBox],
    keep: &mut Vec<bool>,
    removed: &mut Vec<(u64, Vec3)>,
) -> usize {
    removed.clear();
    removed.resize(boxes.len(), (0, Vec3::ZERO));
    keep.clear();
    keep.resize(particles.len(), true);
    let mut total = 0;
    for (i, (x, v)) in particles
        .position
        .iter()
        .zip(&particles.velocity)
        .enumerate()
    {
        if let Some(s) = boxes.iter().position(|b| b.contains(*x)) {
            keep[i] = false;
            removed[s].0 += 1;
            removed[s].1 += *v;
            total += 1;
        }
    }
    if total > 0 {
        particles.retain(keep);
    }
    total
}

/// Reused buffers of [`sink_pass`]: the boxes, the keep flags, the count and summed velocity
/// per sink.
type SinkScratch = (Vec<SinkBox>, Vec<bool>, Vec<(u64, Vec3)>);

/// [`crate::SphSystems::Integration`], last: removes the particles that entered a
/// [`FluidSink`] and counts them; runs only while a sink exists.
pub(crate) fn sink_pass(
    config: Res<SphConfig>,
    mut particles: ResMut<FluidParticles>,
    mut sinks: Query<(&FluidSink, &Transform, &mut SinkCount)>,
    mut scratch: Local<SinkScratch>,
) {
    let (boxes, keep, removed) = &mut *scratch;
    boxes.clear();
    for (sink, t, _) in &sinks {
        boxes.push(SinkBox {
            origin: t.translation,
            inverse_rotation: t.rotation.inverse(),
            min: sink.min.min(sink.max),
            max: sink.max.max(sink.min),
        });
    }
    if particles.is_empty() || remove_in_sinks(&mut particles, boxes, keep, removed) == 0 {
        return;
    }
    let mass = particles.particle_mass(&config);
    for ((_, _, mut count), (n, momentum)) in sinks.iter_mut().zip(removed.iter()) {
        if *n > 0 {
            count.particles += n;
            count.mass += *n as f64 * mass as f64;
            count.momentum += *momentum * mass;
        }
    }
}
