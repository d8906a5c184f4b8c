//! [`FluidParticles`]: the struct-of-arrays particle storage.

use bevy::math::Vec3;
use bevy::prelude::Resource;

use super::material::FluidMaterial;
use crate::config::SphConfig;
use crate::error::SphError;

/// Temperature of fluid spawned without one (K): 20 °C.
pub const DEFAULT_TEMPERATURE: f32 = 293.15;

/// All fluid particles, one array per quantity (SoA). Index `i` is the same particle in
/// every array; the order changes when the solver re-sorts particles in z-order.
/// Mass is uniform per material: mᵢ = ρ0·V, V = [`crate::SphConfig::particle_volume`] (Δ³ for
/// the cubic B-spline).
///
/// The arrays are read through slices ([`Self::positions`], [`Self::velocities`], …) and
/// changed in place through [`Self::positions_mut`], [`Self::velocities_mut`] and
/// [`Self::temperatures_mut`]; particles are added with [`Self::push`] (or a
/// [`crate::FluidBlock`] or [`crate::FluidEmitter`]) and removed by a [`crate::FluidSink`] or
/// [`Self::clear`], so every array always has one entry per particle.
#[derive(Resource, Default, Debug, Clone)]
pub struct FluidParticles {
    /// Position x (m).
    pub(crate) position: Vec<Vec3>,
    /// Velocity v (m/s).
    pub(crate) velocity: Vec<Vec3>,
    /// Density ρ (kg/m³), eq. 16.
    pub(crate) density: Vec<f32>,
    /// Kinematic viscosity ν (m²/s) from the Cross model, eq. 4.
    pub(crate) viscosity: Vec<f32>,
    /// Shear rate M (1/s), eq. 3 (zero when no material is shear-dependent).
    pub(crate) shear_rate: Vec<f32>,
    /// Temperature T (K); changes only for materials with a [`super::ThermalModel`].
    pub(crate) temperature: Vec<f32>,
    /// Pressure p (Pa) of the last step, p = c(κ + κᵛ)ρ²/ρ0 from both DFSPH solvers, c the
    /// gradient moment (`dfsph::pressures`), smoothed at the frame's end
    /// (`dfsph::smooth_pressures`) (diagnostic).
    pub(crate) pressure: Vec<f32>,
    /// Index into [`Self::materials`].
    pub(crate) material: Vec<u16>,
    /// DFSPH factor αᵢ (m²), eq. 33 without the density error (see [`crate::density`]).
    pub(crate) factor: Vec<f32>,
    /// Density-solver stiffness κᵢ = pᵢρ0/ρᵢ² (m²/s²), kept for the warm start.
    pub(crate) kappa: Vec<f32>,
    /// Divergence-solver stiffness κᵛᵢ (m²/s²), kept for the warm start.
    pub(crate) kappa_v: Vec<f32>,
    /// The part of κᵢ that balances the non-pressure forces (m²/s²), carried whole from step to
    /// step by [`crate::PressureStart::ForceBalance`]; zero with the other starts.
    pub(crate) kappa_force: Vec<f32>,
    /// Seconds of settling left (s): while above zero the particle's velocity is damped each
    /// step ([`crate::FluidBlock::settled`]); zero for a live particle.
    pub(crate) settling: Vec<f32>,
    /// Grip on Coulomb-friction walls (1: held by static friction, 0: sliding), see
    /// [`crate::non_pressure::viscosity::WallGrip`].
    pub(crate) wall_grip: Vec<f32>,
    /// Scratch: predicted density ratio ρ*/ρ0 or density rate.
    pub(crate) scratch: Vec<f32>,
    /// Scratch: acceleration (m/s²).
    pub(crate) accel: Vec<Vec3>,
    /// Viscous acceleration of the last implicit viscosity solve (m/s²), the next one's start.
    pub(crate) viscous_change: Vec<Vec3>,
    /// Materials in use (at most u16::MAX). All share one rest density.
    pub(crate) materials: Vec<FluidMaterial>,
}

impl FluidParticles {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Positions x (m), one per particle.
    pub fn positions(&self) -> &[Vec3] {
        &self.position
    }

    /// Velocities v (m/s).
    pub fn velocities(&self) -> &[Vec3] {
        &self.velocity
    }

    /// Densities ρ (kg/m³) of the last step, eq. 16.
    pub fn densities(&self) -> &[f32] {
        &self.density
    }

    /// Kinematic viscosities ν (m²/s) of the last step, from the Cross model (eq. 4).
    pub fn viscosities(&self) -> &[f32] {
        &self.viscosity
    }

    /// Shear rates M (1/s) of the last step, eq. 3 (zero when no material is shear-dependent).
    pub fn shear_rates(&self) -> &[f32] {
        &self.shear_rate
    }

    /// Temperatures T (K); they change only for materials with a [`super::ThermalModel`].
    pub fn temperatures(&self) -> &[f32] {
        &self.temperature
    }

    /// Pressures p (Pa) of the last step, p = c(κ + κᵛ)ρ²/ρ0 from both DFSPH solvers, c the
    /// particle arrangement's gradient moment: 0.950 with Wendland C2 (its rest lattice's),
    /// 1 with the cubic B-spline (`dfsph::pressures`); at the end of each frame
    /// smoothed by two linear-exact least-squares passes over the neighbours
    /// (`dfsph::smooth_pressures`), which take out a layer-to-layer alternation that
    /// exerts no force (a frame cut short by `SphConfig::frame_budget` keeps the raw values).
    pub fn pressures(&self) -> &[f32] {
        &self.pressure
    }

    /// Seconds of settling each particle has left (s; 0 once it is live), see
    /// [`crate::FluidBlock::settled`].
    pub fn settling(&self) -> &[f32] {
        &self.settling
    }

    /// Each particle's material, an index into [`Self::materials`].
    pub fn material_indices(&self) -> &[u16] {
        &self.material
    }

    /// The materials in use (at most `u16::MAX`); all share one rest density.
    pub fn materials(&self) -> &[FluidMaterial] {
        &self.materials
    }

    /// Positions to move particles by hand (m). A particle moved to a non-finite place is
    /// dropped at the next step's start; one moved outside the domain escapes there.
    pub fn positions_mut(&mut self) -> &mut [Vec3] {
        &mut self.position
    }

    /// Velocities to set by hand (m/s); a non-finite one drops its particle at the next
    /// step's start.
    pub fn velocities_mut(&mut self) -> &mut [Vec3] {
        &mut self.velocity
    }

    /// Temperatures to set by hand (K); the viscosity follows at the next step for thermal
    /// materials.
    pub fn temperatures_mut(&mut self) -> &mut [f32] {
        &mut self.temperature
    }

    /// Removes every particle (the materials stay registered).
    pub fn clear(&mut self) {
        self.position.clear();
        self.velocity.clear();
        self.density.clear();
        self.viscosity.clear();
        self.shear_rate.clear();
        self.temperature.clear();
        self.pressure.clear();
        self.material.clear();
        self.factor.clear();
        self.kappa.clear();
        self.kappa_v.clear();
        self.kappa_force.clear();
        self.settling.clear();
        self.wall_grip.clear();
        self.scratch.clear();
        self.accel.clear();
        self.viscous_change.clear();
    }

    /// Rest density ρ0 shared by all materials (kg/m³); 1000 if none yet.
    pub fn rest_density(&self) -> f32 {
        self.materials.first().map_or(1000.0, |m| m.rest_density)
    }

    /// Mass of one particle, ρ0·V (kg).
    pub fn particle_mass(&self, config: &SphConfig) -> f32 {
        self.rest_density() * config.particle_volume()
    }

    /// Total mass (kg), summed in f64.
    pub fn total_mass(&self, config: &SphConfig) -> f64 {
        self.len() as f64 * self.particle_mass(config) as f64
    }

    /// Whether any particle's viscosity depends on the shear rate (the strain-rate pass runs).
    pub fn any_shear_dependent(&self) -> bool {
        self.materials
            .iter()
            .any(|m| m.rheology.is_shear_dependent())
    }

    /// Whether any material has a viscosity (ν0 or ν∞ > 0): the strain-rate pass runs, for
    /// the velocity gradient of the viscous stress's (∇v)ᵀ part.
    pub fn any_viscous(&self) -> bool {
        self.materials
            .iter()
            .any(|m| m.rheology.nu0 > 0.0 || m.rheology.nu_inf > 0.0)
    }

    /// Whether any material has a temperature dependence (the heat pass runs).
    pub fn any_thermal(&self) -> bool {
        self.materials.iter().any(|m| m.thermal.is_some())
    }

    /// Registers `material` (validated) and returns its index.
    pub fn add_material(&mut self, material: FluidMaterial) -> Result<u16, SphError> {
        material.validate()?;
        if let Some(first) = self.materials.first()
            && first.rest_density != material.rest_density
        {
            return Err(SphError::param(
                "material.rest_density",
                material.rest_density as f64,
                "all fluids must share one rest density (multiphase is not supported)",
            ));
        }
        if let Some(i) = self.materials.iter().position(|m| *m == material) {
            return Ok(i as u16);
        }
        if self.materials.len() >= u16::MAX as usize {
            return Err(SphError::TooManyMaterials {
                limit: u16::MAX as usize,
            });
        }
        self.materials.push(material);
        Ok((self.materials.len() - 1) as u16)
    }

    /// Appends one particle of the registered material `material` (from
    /// [`Self::add_material`]) at rest state (ρ = ρ0, ν = ν0) and [`DEFAULT_TEMPERATURE`];
    /// returns its index. Refuses an unknown material or a position or velocity that is not
    /// finite.
    pub fn push(
        &mut self,
        position: Vec3,
        velocity: Vec3,
        material: u16,
    ) -> Result<usize, SphError> {
        self.push_at(position, velocity, material, DEFAULT_TEMPERATURE)
    }

    /// Like [`Self::push`] at temperature `temperature` (K, finite and > 0); ν = ν(0, T).
    pub fn push_at(
        &mut self,
        position: Vec3,
        velocity: Vec3,
        material: u16,
        temperature: f32,
    ) -> Result<usize, SphError> {
        if material as usize >= self.materials.len() {
            return Err(SphError::param(
                "material",
                material as f64,
                "must be an index returned by FluidParticles::add_material",
            ));
        }
        if !position.is_finite() {
            return Err(SphError::param("position", f64::NAN, "must be finite"));
        }
        if !velocity.is_finite() {
            return Err(SphError::param("velocity", f64::NAN, "must be finite"));
        }
        if !(temperature.is_finite() && temperature > 0.0) {
            return Err(SphError::param(
                "temperature",
                temperature as f64,
                "must be finite and above 0 K",
            ));
        }
        self.push_unchecked(position, velocity, material, temperature);
        Ok(self.len() - 1)
    }

    /// [`Self::push_at`] for inputs already checked (a validated block or emitter).
    pub(crate) fn push_unchecked(
        &mut self,
        position: Vec3,
        velocity: Vec3,
        material: u16,
        temperature: f32,
    ) {
        let m = self.materials[material as usize];
        self.position.push(position);
        self.velocity.push(velocity);
        self.density.push(m.rest_density);
        self.viscosity.push(m.viscosity(0.0, temperature));
        self.shear_rate.push(0.0);
        self.temperature.push(temperature);
        self.pressure.push(0.0);
        self.material.push(material);
        self.factor.push(0.0);
        self.kappa.push(0.0);
        self.kappa_v.push(0.0);
        self.kappa_force.push(0.0);
        self.settling.push(0.0);
        self.wall_grip.push(1.0);
        self.scratch.push(0.0);
        self.accel.push(Vec3::ZERO);
        self.viscous_change.push(Vec3::ZERO);
    }

    /// Applies `perm` (new index k holds old particle perm[k]) to every array that carries
    /// state between steps, using `tmp` buffers so that steady-state sorting allocates nothing.
    /// `scratch` and `accel` are rewritten in every step before they are read: not permuted.
    pub(crate) fn permute(&mut self, perm: &[u32], tmp: &mut PermuteScratch) {
        fn apply<T: Copy>(v: &mut Vec<T>, perm: &[u32], buf: &mut Vec<T>) {
            buf.clear();
            buf.extend(perm.iter().map(|&p| v[p as usize]));
            std::mem::swap(v, buf);
        }
        apply(&mut self.position, perm, &mut tmp.v3);
        apply(&mut self.velocity, perm, &mut tmp.v3);
        apply(&mut self.density, perm, &mut tmp.f);
        apply(&mut self.viscosity, perm, &mut tmp.f);
        apply(&mut self.shear_rate, perm, &mut tmp.f);
        apply(&mut self.temperature, perm, &mut tmp.f);
        apply(&mut self.pressure, perm, &mut tmp.f);
        apply(&mut self.factor, perm, &mut tmp.f);
        apply(&mut self.kappa, perm, &mut tmp.f);
        apply(&mut self.kappa_v, perm, &mut tmp.f);
        apply(&mut self.kappa_force, perm, &mut tmp.f);
        apply(&mut self.settling, perm, &mut tmp.f);
        apply(&mut self.wall_grip, perm, &mut tmp.f);
        apply(&mut self.viscous_change, perm, &mut tmp.v3);
        apply(&mut self.material, perm, &mut tmp.u);
    }

    /// Moves apart particles that sit exactly on top of each other (two blocks spawned in the
    /// same place, say): every repeat of a position after the first is displaced by Δ/4 in a
    /// direction of its own (a spherical Fibonacci sequence), which the density solve then
    /// resolves as an ordinary overlap. Coincident particles have no direction between them,
    /// so without this they would stay fused, at twice the rest density, forever. Runs when
    /// particles are added (O(n log n)), never inside a step. Returns how many were moved.
    pub fn separate_coincident(&mut self, spacing: f32) -> usize {
        let key = |p: Vec3| (p.x.to_bits(), p.y.to_bits(), p.z.to_bits());
        let mut order: Vec<u32> = (0..self.len() as u32).collect();
        order.sort_unstable_by_key(|&i| key(self.position[i as usize]));
        let mut moved = 0;
        let mut repeat = 0u32;
        for w in 1..order.len() {
            let (a, b) = (order[w - 1] as usize, order[w] as usize);
            if key(self.position[a]) == key(self.position[b]) {
                repeat += 1;
                // Golden-angle spiral on the unit sphere, one direction per repeat.
                let k = repeat as f32;
                let z = 1.0 - 2.0 * ((k * 0.618_034).fract());
                let phi = k * 2.399_963;
                let r = (1.0 - z * z).max(0.0).sqrt();
                let dir = Vec3::new(r * phi.cos(), r * phi.sin(), z);
                self.position[b] += dir * (0.25 * spacing);
                moved += 1;
            } else {
                repeat = 0;
            }
        }
        moved
    }

    /// Removes the particles that are not finite (position or velocity) and returns how many;
    /// the step start calls it so that a value broken between steps (by user code, say) is
    /// dropped before any pass reads it and cannot spread to neighbours.
    pub(crate) fn remove_non_finite(&mut self, keep: &mut Vec<bool>) -> u32 {
        use rayon::prelude::*;
        let bad = self
            .position
            .par_iter()
            .zip(self.velocity.par_iter())
            .filter(|(x, v)| !(x.is_finite() && v.is_finite()))
            .count();
        if bad > 0 {
            keep.clear();
            keep.extend(
                self.position
                    .iter()
                    .zip(&self.velocity)
                    .map(|(x, v)| x.is_finite() && v.is_finite()),
            );
            self.retain(keep);
        }
        bad as u32
    }

    /// Removes the particles whose `keep` flag is false (escaped ones), keeping order.
    pub(crate) fn retain(&mut self, keep: &[bool]) {
        fn filt<T: Copy>(v: &mut Vec<T>, keep: &[bool]) {
            let mut k = 0;
            for i in 0..v.len() {
                if keep[i] {
                    v[k] = v[i];
                    k += 1;
                }
            }
            v.truncate(k);
        }
        filt(&mut self.position, keep);
        filt(&mut self.velocity, keep);
        filt(&mut self.accel, keep);
        filt(&mut self.density, keep);
        filt(&mut self.viscosity, keep);
        filt(&mut self.shear_rate, keep);
        filt(&mut self.temperature, keep);
        filt(&mut self.pressure, keep);
        filt(&mut self.factor, keep);
        filt(&mut self.kappa, keep);
        filt(&mut self.kappa_v, keep);
        filt(&mut self.kappa_force, keep);
        filt(&mut self.settling, keep);
        filt(&mut self.wall_grip, keep);
        filt(&mut self.viscous_change, keep);
        filt(&mut self.scratch, keep);
        filt(&mut self.material, keep);
    }
}

/// Reusable buffers for [`FluidParticles::permute`].
#[derive(Default, Debug)]
pub(crate) struct PermuteScratch {
    v3: Vec<Vec3>,
    f: Vec<f32>,
    u: Vec<u16>,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The storage keeps one entry per particle in every array: particles come in through
    /// the checked `push` (which refuses an unknown material and non-finite input, naming the
    /// field) and leave through `clear`; values change in place through the `_mut` slices.
    #[test]
    fn storage_keeps_one_entry_per_particle_in_every_array() {
        let mut p = FluidParticles::default();
        let field = |e: SphError| match e {
            SphError::InvalidParameter { field, .. } => field,
            other => panic!("unexpected error {other}"),
        };
        assert_eq!(
            field(p.push(Vec3::ZERO, Vec3::ZERO, 0).unwrap_err()),
            "material"
        );
        let water = p.add_material(FluidMaterial::water()).unwrap();
        assert_eq!(p.push(Vec3::ZERO, Vec3::X, water).unwrap(), 0);
        assert_eq!(p.push(Vec3::Y, Vec3::ZERO, water).unwrap(), 1);
        assert_eq!(
            field(p.push(Vec3::NAN, Vec3::ZERO, water).unwrap_err()),
            "position"
        );
        assert_eq!(
            field(p.push(Vec3::ZERO, Vec3::INFINITY, water).unwrap_err()),
            "velocity"
        );
        assert_eq!(
            field(p.push_at(Vec3::ZERO, Vec3::ZERO, water, -1.0).unwrap_err()),
            "temperature"
        );
        let lengths = |p: &FluidParticles| {
            [
                p.positions().len(),
                p.velocities().len(),
                p.densities().len(),
                p.viscosities().len(),
                p.shear_rates().len(),
                p.temperatures().len(),
                p.pressures().len(),
                p.material_indices().len(),
                p.factor.len(),
                p.kappa.len(),
                p.kappa_v.len(),
                p.kappa_force.len(),
                p.settling.len(),
                p.wall_grip.len(),
                p.scratch.len(),
                p.accel.len(),
                p.viscous_change.len(),
            ]
        };
        assert_eq!(lengths(&p), [2; 17]);
        assert_eq!(p.densities()[1], 1000.0);
        assert_eq!(p.temperatures()[0], DEFAULT_TEMPERATURE);
        p.velocities_mut()[1] = Vec3::Z;
        p.positions_mut()[0] = Vec3::splat(0.5);
        p.temperatures_mut()[1] = 300.0;
        assert_eq!(p.velocities(), &[Vec3::X, Vec3::Z]);
        assert_eq!(p.positions()[0], Vec3::splat(0.5));
        assert_eq!(p.temperatures()[1], 300.0);
        p.clear();
        assert_eq!(lengths(&p), [0; 17]);
        assert_eq!(p.materials().len(), 1, "materials stay registered");
    }
}
