//! Sampling static solids into boundary particles at the fluid spacing, and the sample
//! volumes of eq. 14–15.
//!
//! Two samplings:
//! * [`BoundarySampling::Surface`]: one layer (Akinci et al. 2012, the paper's §4.1.1). The
//!   volume is eq. 14, V_b = 1/Σ_k W_bk over the body's own samples.
//! * [`BoundarySampling::Lattice`]: `layers` layers of the fluid's cubic lattice continued into
//!   the solid. Eq. 14 is then evaluated on the complete lattice, V_b = 1/Σ_lattice W ≈ Δ³, so a
//!   fluid particle beside a wall sees exactly the density of the bulk and the wall surface lies
//!   half a spacing beyond the last samples (departure from the single-layer text: it makes the
//!   rest state exact at walls, which the validation cases need).

use bevy::math::{IVec3, Quat, Vec3};
use bevy::prelude::{Component, ReflectComponent, Transform};
use bevy::reflect::Reflect;

use crate::config::{Domain, SphConfig};
use crate::error::SphError;
use crate::kernel::Kernel;
use crate::neighbours::{Grid, Periodic};

/// Shape of a static solid, axis-aligned (m).
#[derive(Clone, Copy, Debug, PartialEq, Reflect)]
pub enum BoundaryShape {
    /// A container whose inside `min..max` holds fluid; walls are sampled outside it on every
    /// face whose axis is not periodic (so with periodic x and z, two plates normal to y).
    Tank {
        /// Lowest corner of the inside (m).
        min: Vec3,
        /// Highest corner of the inside (m).
        max: Vec3,
    },
    /// A solid box `min..max`; fluid stays outside; sampled inward from its faces.
    Cuboid {
        /// Lowest corner of the box (m).
        min: Vec3,
        /// Highest corner of the box (m).
        max: Vec3,
    },
}

/// How a solid is turned into samples.
#[derive(Clone, Copy, Debug, PartialEq, Reflect)]
pub enum BoundarySampling {
    /// One layer with eq. 14 volumes (Akinci et al. 2012).
    Surface,
    /// `layers` (≥ 2) layers of the fluid lattice with the lattice volume.
    Lattice {
        /// Number of lattice layers (≥ 2).
        layers: u32,
    },
}

/// Most lattice cells (Δ³) the box of one lattice-sampled boundary may span (its padded
/// volume over Δ³); past it the box is refused before it is walked.
pub const MAX_LATTICE_CELLS: f64 = 2.0e8;

/// A static solid boundary. Spawn it as a component; the plugin samples it once, placed by
/// the entity's `Transform` (translation only, see [`Self::placed`]).
#[derive(Component, Clone, Debug, PartialEq, Reflect)]
#[reflect(Component)]
#[require(Transform)]
pub struct StaticBoundary {
    /// Shape and position of the solid (m).
    pub shape: BoundaryShape,
    /// How the solid is turned into samples ([`Self::tank`] and [`Self::cuboid`]: two lattice
    /// layers).
    pub sampling: BoundarySampling,
    /// Coulomb friction coefficient μ ≥ 0 (eq. 22); 0 turns the friction pass off.
    pub friction: f32,
    /// Velocity of the solid's surface (m/s) while the solid itself stays in place, as a
    /// conveyor belt: the wall terms (viscosity, friction, divergence) see it. Meant to be
    /// tangential (a sliding plate in Couette flow); zero for a still wall.
    pub surface_velocity: Vec3,
    /// Fixed surface temperature (K) for fluids with a [`crate::ThermalModel`]; `None`:
    /// insulated.
    pub temperature: Option<f32>,
}

impl StaticBoundary {
    /// A closed tank with two lattice layers (exact rest density at the walls), no friction.
    pub fn tank(min: Vec3, max: Vec3) -> Self {
        Self {
            shape: BoundaryShape::Tank { min, max },
            sampling: BoundarySampling::Lattice { layers: 2 },
            friction: 0.0,
            surface_velocity: Vec3::ZERO,
            temperature: None,
        }
    }

    /// A solid box with two lattice layers, no friction.
    pub fn cuboid(min: Vec3, max: Vec3) -> Self {
        Self {
            shape: BoundaryShape::Cuboid { min, max },
            sampling: BoundarySampling::Lattice { layers: 2 },
            friction: 0.0,
            surface_velocity: Vec3::ZERO,
            temperature: None,
        }
    }

    /// The boundary moved by `placement`, the entity's `Transform` (a required component,
    /// identity by default): its translation moves the box; the lattice walls stay
    /// axis-aligned, so a rotation other than the identity is an error (scale is ignored).
    pub fn placed(&self, placement: &Transform) -> Result<Self, SphError> {
        let t = placement.translation;
        if !t.is_finite() {
            return Err(SphError::Boundary(format!(
                "static boundary: its Transform's translation must be finite, got {t}"
            )));
        }
        if placement.rotation.angle_between(Quat::IDENTITY) > 1e-6 {
            return Err(SphError::Boundary(format!(
                "static boundary: a Tank or Cuboid is axis-aligned; its Transform may translate it but not rotate it (rotation {}); use a collider with SphBoundary for a rotated solid",
                placement.rotation
            )));
        }
        let mut b = self.clone();
        b.shape = match b.shape {
            BoundaryShape::Tank { min, max } => BoundaryShape::Tank {
                min: min + t,
                max: max + t,
            },
            BoundaryShape::Cuboid { min, max } => BoundaryShape::Cuboid {
                min: min + t,
                max: max + t,
            },
        };
        Ok(b)
    }

    /// The surface is held at temperature `t` (K), see [`Self::temperature`].
    pub fn with_temperature(mut self, t: f32) -> Self {
        self.temperature = Some(t);
        self
    }

    /// The solid is sampled with `sampling`.
    pub fn with_sampling(mut self, sampling: BoundarySampling) -> Self {
        self.sampling = sampling;
        self
    }

    /// The wall has Coulomb friction μ = `mu` ≥ 0 (eq. 22), see [`Self::friction`].
    pub fn with_friction(mut self, mu: f32) -> Self {
        self.friction = mu;
        self
    }

    /// The surface slides at `v` (m/s), see [`Self::surface_velocity`].
    pub fn with_surface_velocity(mut self, v: Vec3) -> Self {
        self.surface_velocity = v;
        self
    }

    /// Samples (position, normal into the fluid, volume, depth) at the config's spacing.
    pub fn sample(&self, config: &SphConfig) -> Result<Vec<(Vec3, Vec3, f32, f32)>, SphError> {
        crate::error::non_negative("boundary.friction", self.friction)?;
        if let Some(t) = self.temperature {
            crate::error::positive("boundary.temperature", t)?;
        }
        if !self.surface_velocity.is_finite() {
            return Err(SphError::Boundary(format!(
                "boundary.surface_velocity must be finite, got {}",
                self.surface_velocity
            )));
        }
        let layers = match self.sampling {
            BoundarySampling::Surface => 1,
            BoundarySampling::Lattice { layers } if layers >= 2 => layers as i32,
            BoundarySampling::Lattice { layers } => {
                return Err(SphError::param(
                    "boundary.sampling.layers",
                    layers as f64,
                    "a lattice needs >= 2 layers (use Surface for one)",
                ));
            }
        };
        let (min, max, inside) = match self.shape {
            BoundaryShape::Tank { min, max } => (min, max, false),
            BoundaryShape::Cuboid { min, max } => (min, max, true),
        };
        if !(min.is_finite() && max.is_finite() && max.cmpgt(min).all()) {
            return Err(SphError::Boundary(format!(
                "boundary box [{min}, {max}] must be finite with max > min"
            )));
        }
        let dx = config.spacing;
        // Refused before the lattice is walked: the walk visits every cell of the padded box.
        let cells = ((max - min).as_dvec3() / dx as f64 + 2.0 * layers as f64)
            .max(bevy::math::DVec3::ONE)
            .element_product();
        if cells.is_nan() || cells > MAX_LATTICE_CELLS {
            return Err(SphError::TooLarge {
                what: "lattice cells (MAX_LATTICE_CELLS)",
                amount: cells,
                limit: MAX_LATTICE_CELLS,
                input: format!("boundary box [{min}, {max}] at spacing {dx} m"),
            });
        }
        let n = ((max - min) / dx).round().as_ivec3();
        if inside && n.min_element() < 1 {
            return Err(SphError::Boundary(format!(
                "boundary box [{min}, {max}] is thinner than one spacing ({dx} m) and cannot be sampled"
            )));
        }
        let periodic = config.domain.periodic;
        let (lo, hi) = if inside {
            (IVec3::ZERO, n)
        } else {
            let pad = |a: usize| if periodic[a] { 0 } else { layers };
            let p = IVec3::new(pad(0), pad(1), pad(2));
            (-p, n + p)
        };
        let mut out = Vec::new();
        for z in lo.z..hi.z {
            for y in lo.y..hi.y {
                for x in lo.x..hi.x {
                    let p = min + (Vec3::new(x as f32, y as f32, z as f32) + 0.5) * dx;
                    if let Some((normal, depth)) = self.classify(p, min, max, layers, dx, inside) {
                        out.push((p, normal, 0.0, depth));
                    }
                }
            }
        }
        if out.is_empty() {
            return Err(SphError::Boundary(format!(
                "boundary box [{min}, {max}] gives no sample (all its faces are periodic?)"
            )));
        }
        let kernel = config.smoothing_kernel();
        match self.sampling {
            BoundarySampling::Surface => surface_volumes(&mut out, &config.domain, &kernel),
            BoundarySampling::Lattice { .. } => {
                let v = kernel.lattice_volume(dx);
                out.iter_mut().for_each(|s| s.2 = v);
            }
        }
        Ok(out)
    }

    /// Normal (into the fluid) and depth of lattice point `p`, or `None` if not a sample.
    fn classify(
        &self,
        p: Vec3,
        min: Vec3,
        max: Vec3,
        layers: i32,
        dx: f32,
        inside: bool,
    ) -> Option<(Vec3, f32)> {
        let depth_max = layers as f32 * dx;
        if inside {
            // Distance to the nearest face; keep the outer `layers` layers.
            let dmin = p - min;
            let dmax = max - p;
            let mut best = (f32::MAX, Vec3::ZERO);
            for a in 0..3 {
                let mut e = Vec3::ZERO;
                if dmin[a] < best.0 {
                    e[a] = -1.0;
                    best = (dmin[a], e);
                }
                let mut e = Vec3::ZERO;
                if dmax[a] < best.0 {
                    e[a] = 1.0;
                    best = (dmax[a], e);
                }
            }
            (best.0 < depth_max).then_some((best.1, best.0))
        } else {
            let q = p.clamp(min, max);
            let d = q - p;
            if d == Vec3::ZERO {
                return None;
            }
            let cheb = d.abs().max_element();
            (cheb < depth_max).then(|| (d.normalize(), d.length()))
        }
    }
}

/// Eq. 14 over the samples themselves: V_b = 1/Σ_k W_bk, self included.
fn surface_volumes(samples: &mut [(Vec3, Vec3, f32, f32)], domain: &Domain, kernel: &Kernel) {
    let pts: Vec<Vec3> = samples.iter().map(|s| s.0).collect();
    for (s, v) in samples.iter_mut().zip(eq14_volumes(&pts, domain, kernel)) {
        s.2 = v;
    }
}

/// Eq. 14, V_b = 1/Σ_k W(x_b − x_k) over `points` (self included), the samples of one body
/// (m³). `domain` gives the periodic axes; points outside it see only themselves.
pub fn eq14_volumes(points: &[Vec3], domain: &Domain, kernel: &Kernel) -> Vec<f32> {
    let mut grid = Grid::new(domain, kernel.support());
    grid.build(points);
    let per = Periodic::new(domain);
    points
        .iter()
        .map(|&p| {
            let mut sum = 0.0f64;
            grid.for_each_near(p, |_, xj| {
                sum += kernel.w(per.delta(p, xj).length()) as f64;
            });
            if sum == 0.0 {
                sum = kernel.w_zero() as f64;
            }
            (1.0 / sum) as f32
        })
        .collect()
}

/// Eq. 14 for the samples of a body in its own frame: the grid covers their bounding box.
pub fn local_volumes(points: &[Vec3], kernel: &Kernel) -> Vec<f32> {
    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    for &p in points {
        lo = lo.min(p);
        hi = hi.max(p);
    }
    if points.is_empty() {
        return Vec::new();
    }
    let pad = Vec3::splat(kernel.support());
    eq14_volumes(points, &Domain::new(lo - pad, hi + pad), kernel)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lattice_volume_is_spacing_cubed() {
        let dx = 0.05;
        let v = Kernel::cubic(2.0 * dx).lattice_volume(dx);
        assert!((v / (dx * dx * dx) - 1.0).abs() < 1e-3, "{v}");
    }

    #[test]
    fn tank_samples_have_inward_normals() {
        let config = SphConfig {
            spacing: 0.1,
            domain: Domain::new(Vec3::splat(-1.0), Vec3::splat(2.0)),
            ..Default::default()
        };
        let tank = StaticBoundary::tank(Vec3::ZERO, Vec3::ONE)
            .with_sampling(BoundarySampling::Lattice { layers: 2 });
        let s = tank.sample(&config).unwrap();
        // 2 layers around a 10³ box: 14³ − 10³ samples.
        assert_eq!(s.len(), 14 * 14 * 14 - 1000);
        for (p, n, _, d) in &s {
            // Stepping along the normal by the depth lands on the box surface.
            let q = *p + *n * *d;
            assert!((q.clamp(Vec3::ZERO, Vec3::ONE) - q).length() < 1e-4);
        }
    }
}
