//! [`FluidBlock`]: a box of fluid spawned on a cubic lattice at the configured spacing.

use bevy::math::Vec3;
use bevy::prelude::{Component, ReflectComponent, Transform};
use bevy::reflect::Reflect;

use super::material::FluidMaterial;
use super::particles::FluidParticles;
use crate::config::SphConfig;
use crate::error::SphError;

/// Spawn this component to add a box of fluid from `min` to `max` (m), axis-aligned in the
/// entity's frame: the entity's `Transform` (a required component, identity by default: the
/// world frame) places it, with its translation and rotation (its scale is ignored; a parent's
/// transform is not applied). `min`, `max`, the sphere of [`Self::within_sphere`] and the
/// velocity are in that frame. Particles sit on a cubic lattice of spacing Δ, the first at
/// `min + Δ/2`, so the block holds ⌊(max − min)/Δ⌋ particles along each axis
/// ([`Self::within_sphere`] keeps only those inside a sphere, to fill a round container at
/// rest). The plugin turns the component into particles once (the entity keeps a
/// [`FluidBlockSpawned`] marker, or a [`FluidBlockError`] when the block is invalid).
#[derive(Component, Clone, Debug, PartialEq, Reflect)]
#[reflect(Component)]
#[require(Transform)]
pub struct FluidBlock {
    /// Lowest corner of the box, in the entity's frame (m).
    pub min: Vec3,
    /// Highest corner of the box, in the entity's frame (m).
    pub max: Vec3,
    /// Rest density, rheology and thermal model of the fluid.
    pub material: FluidMaterial,
    /// Initial velocity (m/s).
    pub velocity: Vec3,
    /// Initial temperature (K).
    pub temperature: f32,
    /// Keep only the lattice points inside this sphere (centre, radius in m).
    pub sphere: Option<(Vec3, f32)>,
}

/// Marker: the block's particles were added; `count` particles.
#[derive(Component, Clone, Copy, Debug)]
pub struct FluidBlockSpawned {
    /// Number of particles the block became.
    pub count: usize,
}

/// The block could not be spawned; the error says why.
#[derive(Component, Clone, Debug)]
pub struct FluidBlockError(pub SphError);

impl FluidBlock {
    /// A block from `min` to `max` (m) of `material`, at rest, at
    /// [`crate::fluid::DEFAULT_TEMPERATURE`] (293.15 K), without a sphere.
    pub fn new(min: Vec3, max: Vec3, material: FluidMaterial) -> Self {
        Self {
            min,
            max,
            material,
            velocity: Vec3::ZERO,
            temperature: crate::fluid::particles::DEFAULT_TEMPERATURE,
            sphere: None,
        }
    }

    /// The same block, keeping only the lattice points within `radius` (m) of `center`: with
    /// `radius` one half spacing short of a round container's wall, the fluid starts at rest
    /// in it instead of falling in as a box.
    pub fn within_sphere(mut self, center: Vec3, radius: f32) -> Self {
        self.sphere = Some((center, radius));
        self
    }

    /// The same block with initial velocity `v` (m/s).
    pub fn with_velocity(mut self, v: Vec3) -> Self {
        self.velocity = v;
        self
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
        let sphere = self.sphere;
        (0..n.x)
            .flat_map(move |x| {
                (0..n.y).flat_map(move |y| {
                    (0..n.z).map(move |z| start + Vec3::new(x as f32, y as f32, z as f32) * spacing)
                })
            })
            .filter(move |p| sphere.is_none_or(|(c, r)| p.distance_squared(c) <= r * r))
    }

    /// Validates the block against `config` and appends its particles in the world frame;
    /// returns how many.
    pub fn spawn_into(
        &self,
        particles: &mut FluidParticles,
        config: &SphConfig,
    ) -> Result<usize, SphError> {
        self.spawn_placed(particles, config, &Transform::IDENTITY)
    }

    /// [`Self::spawn_into`] with the block placed by `placement` (translation and rotation;
    /// scale ignored).
    pub fn spawn_placed(
        &self,
        particles: &mut FluidParticles,
        config: &SphConfig,
        placement: &Transform,
    ) -> Result<usize, SphError> {
        let (t, r) = (placement.translation, placement.rotation);
        if !(t.is_finite() && r.is_finite() && r.is_normalized()) {
            return Err(SphError::FluidBlock(format!(
                "fluid block: its Transform must be finite with a unit rotation, got {t}, {r}"
            )));
        }
        let place = |p: Vec3| t + r * p;
        if !(self.min.is_finite() && self.max.is_finite() && self.velocity.is_finite()) {
            return Err(SphError::FluidBlock(
                "fluid block: min, max and velocity must be finite".into(),
            ));
        }
        crate::error::positive("fluid block temperature", self.temperature)?;
        if let Some((c, r)) = self.sphere {
            if !c.is_finite() {
                return Err(SphError::FluidBlock(
                    "fluid block: the sphere's centre must be finite".into(),
                ));
            }
            crate::error::positive("fluid block sphere radius", r)?;
        }
        if !self.max.cmpgt(self.min).all() {
            return Err(SphError::FluidBlock(format!(
                "fluid block: max {} must exceed min {} on every axis",
                self.max, self.min
            )));
        }
        let d = &config.domain;
        let corners = (0..8).map(|c| {
            place(Vec3::new(
                if c & 1 == 0 { self.min.x } else { self.max.x },
                if c & 2 == 0 { self.min.y } else { self.max.y },
                if c & 4 == 0 { self.min.z } else { self.max.z },
            ))
        });
        if !corners.clone().all(|c| d.contains(c)) {
            return Err(SphError::FluidBlock(format!(
                "fluid block [{}, {}] (placed by its Transform: {}) lies outside the domain [{}, {}]",
                self.min,
                self.max,
                corners
                    .map(|c| c.to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
                d.min,
                d.max
            )));
        }
        let count = self.lattice(config.spacing).count();
        if count == 0 {
            return Err(SphError::FluidBlock(format!(
                "fluid block [{}, {}] holds no particle at spacing {} m",
                self.min, self.max, config.spacing
            )));
        }
        let mat = particles.add_material(self.material)?;
        particles.position.reserve(count);
        let velocity = r * self.velocity;
        for p in self.lattice(config.spacing) {
            particles.push_unchecked(place(p), velocity, mat, self.temperature);
        }
        Ok(count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sphere of radius 10Δ cut from a block around it keeps the lattice points inside it
    /// and only those: their count is the sphere's volume over Δ³ within 2 % (a lattice sum of
    /// a ball of radius 10 differs from 4π/3·1000 by the surface's rounding).
    #[test]
    fn within_sphere_keeps_the_points_inside_only() {
        let (dx, r, c) = (0.1f32, 1.0f32, Vec3::splat(1.5));
        let block = FluidBlock::new(Vec3::ZERO, Vec3::splat(3.0), FluidMaterial::water());
        let all: Vec<Vec3> = block.lattice(dx).collect();
        let inside: Vec<Vec3> = block.clone().within_sphere(c, r).lattice(dx).collect();
        assert!(inside.iter().all(|p| p.distance(c) <= r));
        let expected = all.iter().filter(|p| p.distance(c) <= r).count();
        assert_eq!(inside.len(), expected);
        let volume = 4.0 / 3.0 * std::f32::consts::PI * r.powi(3) / dx.powi(3);
        let ratio = inside.len() as f32 / volume;
        assert!(
            (ratio - 1.0).abs() < 0.02,
            "{} points, volume {volume}",
            inside.len()
        );
        let bad = block.within_sphere(c, -1.0);
        let e = bad
            .spawn_into(&mut FluidParticles::default(), &SphConfig::default())
            .unwrap_err();
        assert!(e.to_string().contains("sphere radius"), "{e}");
    }
}
