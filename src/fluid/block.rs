//! [`FluidBlock`]: a box of fluid spawned on a cubic lattice at the configured spacing.

use bevy::math::Vec3;
use bevy::prelude::Component;

use super::material::FluidMaterial;
use super::particles::FluidParticles;
use crate::config::SphConfig;
use crate::error::SphError;

/// Spawn this component to add a box of fluid, axis-aligned from `min` to `max` (m).
/// Particles sit on a cubic lattice of spacing Δ, the first at `min + Δ/2`, so the block
/// holds ⌊(max − min)/Δ⌋ particles along each axis. The plugin turns the component into
/// particles once (the entity keeps a [`FluidBlockSpawned`] marker, or a
/// [`FluidBlockError`] when the block is invalid).
#[derive(Component, Clone, Debug, PartialEq)]
pub struct FluidBlock {
    pub min: Vec3,
    pub max: Vec3,
    pub material: FluidMaterial,
    /// Initial velocity (m/s).
    pub velocity: Vec3,
    /// Initial temperature (K).
    pub temperature: f32,
}

/// Marker: the block's particles were added; `count` particles.
#[derive(Component, Clone, Copy, Debug)]
pub struct FluidBlockSpawned {
    pub count: usize,
}

/// The block could not be spawned; the error says why.
#[derive(Component, Clone, Debug)]
pub struct FluidBlockError(pub SphError);

impl FluidBlock {
    pub fn new(min: Vec3, max: Vec3, material: FluidMaterial) -> Self {
        Self {
            min,
            max,
            material,
            velocity: Vec3::ZERO,
            temperature: crate::fluid::particles::DEFAULT_TEMPERATURE,
        }
    }

    /// The same block at temperature `t` (K).
    pub fn with_temperature(mut self, t: f32) -> Self {
        self.temperature = t;
        self
    }

    /// Lattice positions of the block at `spacing` (m), without touching any storage.
    pub fn lattice(&self, spacing: f32) -> impl Iterator<Item = Vec3> + '_ {
        let n = ((self.max - self.min) / spacing + Vec3::splat(1e-4))
            .floor()
            .max(Vec3::ZERO)
            .as_uvec3();
        let start = self.min + Vec3::splat(0.5 * spacing);
        (0..n.x).flat_map(move |x| {
            (0..n.y).flat_map(move |y| {
                (0..n.z).map(move |z| start + Vec3::new(x as f32, y as f32, z as f32) * spacing)
            })
        })
    }

    /// Validates the block against `config` and appends its particles; returns how many.
    pub fn spawn_into(
        &self,
        particles: &mut FluidParticles,
        config: &SphConfig,
    ) -> Result<usize, SphError> {
        if !(self.min.is_finite() && self.max.is_finite() && self.velocity.is_finite()) {
            return Err(SphError::InvalidScene(
                "fluid block: min, max and velocity must be finite".into(),
            ));
        }
        crate::error::positive("fluid block temperature", self.temperature)?;
        if !self.max.cmpgt(self.min).all() {
            return Err(SphError::InvalidScene(format!(
                "fluid block: max {} must exceed min {} on every axis",
                self.max, self.min
            )));
        }
        let d = &config.domain;
        if !(d.contains(self.min) && d.contains(self.max)) {
            return Err(SphError::InvalidScene(format!(
                "fluid block [{}, {}] lies outside the domain [{}, {}]",
                self.min, self.max, d.min, d.max
            )));
        }
        let count = self.lattice(config.spacing).count();
        if count == 0 {
            return Err(SphError::InvalidScene(format!(
                "fluid block [{}, {}] holds no particle at spacing {} m",
                self.min, self.max, config.spacing
            )));
        }
        let mat = particles.add_material(self.material)?;
        particles.position.reserve(count);
        for p in self.lattice(config.spacing) {
            particles.push_at(p, self.velocity, mat, self.temperature);
        }
        Ok(count)
    }
}
