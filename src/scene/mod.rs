//! Scenes as data: a RON file ([`SceneFile`]) describing fluid, solids, gravity, domain,
//! solver settings, duration and probes; [`SceneFile::parse`] reads it (errors give the line,
//! column and field), [`SceneFile::apply`] puts it into an `App`.
//!
//! Every field is listed in the README with a complete example (`assets/scenes/dam_break.ron`).
//! Vectors are `(x, y, z)` in metres, velocities in m/s, times in seconds, viscosities in m²/s.

#[cfg(feature = "asset")]
pub mod asset;
mod load;
mod spawn;

pub use load::SceneError;

use serde::{Deserialize, Serialize};

use crate::probes::Probe;
use load::{
    checked, checked_list, checked_opt, finite3, fraction_opt, non_negative, positive,
    positive_f64, positive_opt, unit_interval,
};

/// A whole scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename = "Scene", deny_unknown_fields)]
pub struct SceneFile {
    /// Shown in reports.
    #[serde(default)]
    pub name: String,
    /// Simulated seconds a full run lasts.
    #[serde(deserialize_with = "positive_f64")]
    pub duration: f64,
    /// m/s², default (0, −9.81, 0).
    #[serde(default = "default_gravity", deserialize_with = "finite3")]
    pub gravity: [f32; 3],
    /// The simulation box.
    #[serde(deserialize_with = "checked")]
    pub domain: SceneDomain,
    /// Solver settings; every field optional.
    #[serde(default)]
    pub solver: SceneSolver,
    /// Fluid blocks and emitters.
    #[serde(default, deserialize_with = "checked_list")]
    pub fluids: Vec<SceneFluid>,
    /// Solids: tanks, static boxes and rapier bodies.
    #[serde(default, deserialize_with = "checked_list")]
    pub bodies: Vec<SceneBody>,
    /// Probes and their sampling interval; default none.
    #[serde(default, deserialize_with = "checked")]
    pub probes: SceneProbes,
    /// Drains: boxes that remove the fluid entering them ([`crate::FluidSink`]); default none.
    #[serde(default, deserialize_with = "checked_list")]
    pub sinks: Vec<SceneSink>,
    /// Particle frames written while the scene runs ([`crate::FluidExport`]); default none.
    #[serde(default, deserialize_with = "checked_opt")]
    pub export: Option<SceneExport>,
}

/// A drain: the box `min..max` (world frame, m) removes the fluid that enters it and counts
/// it in its entity's [`crate::SinkCount`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneSink {
    /// Lowest corner (m).
    #[serde(deserialize_with = "finite3")]
    pub min: [f32; 3],
    /// Highest corner (m).
    #[serde(deserialize_with = "finite3")]
    pub max: [f32; 3],
}

/// Particle frames: every `interval` s of simulated time (0: every frame) into `dir`
/// (relative to the scene file), as `Vtk` (legacy binary polydata, the default) or `Ply`,
/// with every attribute (velocity, density, viscosity, pressure, temperature).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneExport {
    /// Directory of the frames, relative to the scene file's directory.
    pub dir: String,
    /// Simulated time between frames (s), ≥ 0.
    pub interval: f64,
    /// `Vtk` or `Ply`; default `Vtk`.
    #[serde(default)]
    pub format: SceneExportFormat,
}

/// Where each step's density solve starts, [`crate::PressureStart`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum ScenePressureStart {
    /// Half of the last step's stiffness where compressed (SPlisHSPlasH's warm start).
    #[default]
    HalfWhereCompressed,
    /// Zero stiffness at every step's start.
    Cold,
    /// The carried stiffness that balances the non-pressure forces.
    ForceBalance,
}

impl From<ScenePressureStart> for crate::PressureStart {
    fn from(s: ScenePressureStart) -> Self {
        match s {
            ScenePressureStart::HalfWhereCompressed => Self::HalfWhereCompressed,
            ScenePressureStart::Cold => Self::Cold,
            ScenePressureStart::ForceBalance => Self::ForceBalance,
        }
    }
}

/// The viscous term's discrete Laplacian, [`crate::ViscousLaplacian`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum SceneViscousLaplacian {
    /// Morris et al.'s pairwise form.
    #[default]
    Morris,
    /// Morris's form with the per-particle tensor correction.
    TensorCorrected,
}

impl From<SceneViscousLaplacian> for crate::ViscousLaplacian {
    fn from(s: SceneViscousLaplacian) -> Self {
        match s {
            SceneViscousLaplacian::Morris => Self::Morris,
            SceneViscousLaplacian::TensorCorrected => Self::TensorCorrected,
        }
    }
}

/// Shape of the smoothing kernel, [`crate::KernelShape`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum SceneKernel {
    /// The paper's cubic B-spline.
    #[default]
    CubicSpline,
    /// Wendland C2.
    WendlandC2,
}

impl From<SceneKernel> for crate::KernelShape {
    fn from(k: SceneKernel) -> Self {
        match k {
            SceneKernel::CubicSpline => Self::CubicSpline,
            SceneKernel::WendlandC2 => Self::WendlandC2,
        }
    }
}

/// File format of [`SceneExport`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum SceneExportFormat {
    /// Legacy VTK polydata, binary (ParaView).
    #[default]
    Vtk,
    /// Binary little-endian PLY (Blender, MeshLab).
    Ply,
}

fn default_gravity() -> [f32; 3] {
    [0.0, -9.81, 0.0]
}

/// The simulation box; particles leaving it are removed and counted as escaped.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneDomain {
    /// Lowest corner (m).
    #[serde(deserialize_with = "finite3")]
    pub min: [f32; 3],
    /// Highest corner (m).
    #[serde(deserialize_with = "finite3")]
    pub max: [f32; 3],
    /// Periodic axes (x, y, z), default none.
    #[serde(default)]
    pub periodic: [bool; 3],
}

/// Solver settings; every field is optional and defaults to [`crate::SphConfig::default`].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SceneSolver {
    /// Particle spacing Δ (m); `--spacing` of the runner overrides it.
    #[serde(deserialize_with = "positive_opt")]
    pub spacing: Option<f32>,
    /// CFL factor λ (dt ≤ λΔ/v_max).
    #[serde(deserialize_with = "positive_opt")]
    pub cfl: Option<f32>,
    /// Density tolerance θ (mean density error, fraction).
    #[serde(deserialize_with = "positive_opt")]
    pub density_tolerance: Option<f32>,
    /// Divergence solve tolerance (fraction); `divergence_solver: Some(false)` turns it off.
    #[serde(deserialize_with = "positive_opt")]
    pub divergence_tolerance: Option<f32>,
    /// Divergence-free solve on or off.
    pub divergence_solver: Option<bool>,
    /// Lattice wall samples as density constraints ([`crate::SphConfig::wall_constraints`]).
    pub wall_constraints: Option<bool>,
    /// Smoothing kernel ([`crate::SphConfig::kernel`]): `CubicSpline` (default) or
    /// `WendlandC2`.
    pub kernel: Option<SceneKernel>,
    /// Where each step's density solve starts ([`crate::SphConfig::pressure_start`]):
    /// `HalfWhereCompressed` (default), `Cold` or `ForceBalance`.
    pub pressure_start: Option<ScenePressureStart>,
    /// Relaxation ω of the density solve's iterations within the tolerance
    /// ([`crate::SphConfig::pressure_relaxation`]), 0 < ω ≤ 1; default 1.
    #[serde(deserialize_with = "fraction_opt")]
    pub pressure_relaxation: Option<f32>,
    /// The viscous term's Laplacian ([`crate::SphConfig::viscous_laplacian`]): `Morris`
    /// (default) or `TensorCorrected`.
    pub viscous_laplacian: Option<SceneViscousLaplacian>,
    /// Largest time step (s).
    #[serde(deserialize_with = "positive_opt")]
    pub max_dt: Option<f32>,
    /// Most substeps per frame.
    pub max_substeps: Option<u32>,
    /// Viscous limit factor C of the explicit step (dt ≤ C·h²/ν_max).
    #[serde(deserialize_with = "positive_opt")]
    pub viscous_dt_factor: Option<f32>,
    /// How viscosity is integrated.
    pub viscosity: Option<ViscosityMethod>,
    /// Implicit viscosity: relative residual at which conjugate gradients stop.
    #[serde(deserialize_with = "positive_opt")]
    pub viscosity_tolerance: Option<f32>,
}

/// Viscosity integration, as [`crate::ViscositySolver`]: `Auto` (the default: implicit only
/// when the explicit limit would shorten the step), `Explicit`, `Implicit`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum ViscosityMethod {
    /// Implicit only when the explicit limit would shorten the step.
    #[default]
    Auto,
    /// Always explicit; the step obeys the viscous limit.
    Explicit,
    /// Always implicit; no viscous step limit.
    Implicit,
}

impl From<ViscosityMethod> for crate::ViscositySolver {
    fn from(m: ViscosityMethod) -> Self {
        match m {
            ViscosityMethod::Auto => Self::Auto,
            ViscosityMethod::Explicit => Self::Explicit,
            ViscosityMethod::Implicit => Self::Implicit,
        }
    }
}

/// Rheology of a fluid (eq. 2–4).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum SceneMaterial {
    /// Constant kinematic viscosity `nu` (m²/s), rest density `density` (kg/m³).
    Newtonian {
        /// Rest density ρ0 (kg/m³).
        #[serde(deserialize_with = "positive")]
        density: f32,
        /// Kinematic viscosity ν (m²/s).
        nu: f32,
        /// Temperature dependence (heat conduction, viscosity rising below the melting point).
        #[serde(default)]
        thermal: Option<SceneThermal>,
    },
    /// Cross model ν = ν∞ + (ν0 − ν∞)/(1 + (I·M)ⁿ); `i` is I (s), `n` is n.
    Cross {
        /// Rest density ρ0 (kg/m³).
        #[serde(deserialize_with = "positive")]
        density: f32,
        /// Zero-shear viscosity ν0 (m²/s).
        nu0: f32,
        /// Infinite-shear viscosity ν∞ (m²/s), at most ν0.
        nu_inf: f32,
        /// Time constant I (s).
        i: f32,
        /// Exponent n.
        n: f32,
        /// Temperature dependence (heat conduction, viscosity rising below the melting point).
        #[serde(default)]
        thermal: Option<SceneThermal>,
    },
}

/// [`crate::ThermalModel`] of a material: diffusivity (m²/s), melting point (K), hardening
/// (1/K) and the largest viscosity factor.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneThermal {
    /// Thermal diffusivity a (m²/s).
    pub diffusivity: f32,
    /// Melting point T_m (K).
    pub melting_point: f32,
    /// Growth rate b of the viscosity factor below T_m (1/K).
    pub hardening: f32,
    /// Largest viscosity factor f_max ≥ 1.
    pub max_factor: f32,
}

/// Fluid in the scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum SceneFluid {
    /// A box of fluid on the cubic lattice, `min..max`, with an initial velocity.
    Block {
        /// Lowest corner (m).
        #[serde(deserialize_with = "finite3")]
        min: [f32; 3],
        /// Highest corner (m).
        #[serde(deserialize_with = "finite3")]
        max: [f32; 3],
        /// The fluid's material.
        #[serde(deserialize_with = "checked")]
        material: SceneMaterial,
        /// Initial velocity (m/s); default zero.
        #[serde(default, deserialize_with = "finite3")]
        velocity: [f32; 3],
        /// Initial temperature (K); default 293.15.
        #[serde(default)]
        temperature: Option<f32>,
        /// Keep only the lattice points inside this sphere (to fill a round container).
        #[serde(default)]
        within: Option<SceneSphere>,
        /// Seconds the block settles after it is spawned (`FluidBlock::settled`); default 0.
        #[serde(default)]
        settle: Option<f32>,
    },
    /// A stream poured through the box `min..max` at `velocity` (along one axis) from
    /// `start` to `stop` (s).
    Emitter {
        /// Lowest corner of the box (m).
        #[serde(deserialize_with = "finite3")]
        min: [f32; 3],
        /// Highest corner of the box (m).
        #[serde(deserialize_with = "finite3")]
        max: [f32; 3],
        /// The fluid's material.
        #[serde(deserialize_with = "checked")]
        material: SceneMaterial,
        /// Velocity of the stream (m/s), non-zero along exactly one axis.
        #[serde(deserialize_with = "finite3")]
        velocity: [f32; 3],
        /// Time pouring starts (s); default 0.
        #[serde(default)]
        start: f64,
        /// Time pouring stops (s); after `start`.
        stop: f64,
    },
}

/// A sphere, `center` and `radius` (m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneSphere {
    /// Centre (m).
    #[serde(deserialize_with = "finite3")]
    pub center: [f32; 3],
    /// Radius (m).
    pub radius: f32,
}

/// A solid in the scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneBody {
    /// Name in reports and `Body` probes.
    #[serde(default)]
    pub name: String,
    /// Shape of the body.
    pub shape: SceneShape,
    /// Position of the body's origin (the shape's centre), m.
    #[serde(default, deserialize_with = "finite3")]
    pub position: [f32; 3],
    /// Orientation: rotation by `angle` degrees about `axis`.
    #[serde(default)]
    pub rotation: Option<SceneRotation>,
    /// Static, kinematic or dynamic; default static.
    #[serde(default)]
    pub body: SceneBodyType,
    /// Coulomb friction μ (eq. 22).
    #[serde(default, deserialize_with = "non_negative")]
    pub friction: f32,
    /// Artificial viscosity δ (eq. 18).
    #[serde(default, deserialize_with = "non_negative")]
    pub artificial_viscosity: f32,
    /// Adhesion a ∈ [0, 1].
    #[serde(default, deserialize_with = "unit_interval")]
    pub adhesion: f32,
    /// Prescribed motion of a `Kinematic` body.
    #[serde(default)]
    pub motion: Option<SceneMotion>,
    /// Fixed surface temperature (K) for heat conduction; default: insulated.
    #[serde(default)]
    pub temperature: Option<f32>,
    /// Sample spacing of a collider-sampled body relative to the default
    /// ([`crate::SphBoundary::spacing_factor`], 1); above 1 for a coarser, cheaper sampling
    /// where the fluid is shallow.
    #[serde(default = "one")]
    pub spacing_factor: f32,
}

/// Shapes. `Tank` is a closed container (static only, axis-aligned, lattice walls that give
/// the exact rest density at the walls); a `Cuboid` that is static and not rotated is
/// sampled the same way; everything else becomes a rapier collider sampled by Poisson disks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum SceneShape {
    /// Container whose inside is `min..max` (world frame; `position` and `rotation` unused).
    Tank {
        /// Lowest corner of the inside (m).
        min: [f32; 3],
        /// Highest corner of the inside (m).
        max: [f32; 3],
    },
    /// Box centred on the body's origin.
    Cuboid {
        /// Half the side lengths (m).
        half_extents: [f32; 3],
    },
    /// Sphere centred on the body's origin.
    Ball {
        /// Radius (m).
        radius: f32,
    },
    /// Along the body's y axis.
    Cylinder {
        /// Half the length of the cylinder (m).
        half_height: f32,
        /// Radius (m).
        radius: f32,
    },
    /// Along the body's y axis.
    Capsule {
        /// Half the length of the segment between the end centres (m).
        half_height: f32,
        /// Radius (m).
        radius: f32,
    },
    /// Triangle mesh from a Wavefront OBJ file (path relative to the scene file), scaled.
    Mesh {
        /// Path of the OBJ file, relative to the scene file.
        path: String,
        /// Factor on the vertex coordinates; default 1.
        #[serde(default = "one")]
        scale: f32,
    },
}

fn one() -> f32 {
    1.0
}

/// Rotation by `angle` degrees about `axis`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneRotation {
    /// Rotation axis (non-zero; normalised when used).
    pub axis: [f32; 3],
    /// Degrees.
    pub angle: f32,
}

/// How the body moves.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum SceneBodyType {
    /// Fixed in place.
    #[default]
    Static,
    /// Moved by its `motion` (or at rest without one); pushes the fluid, reports its load.
    Kinematic,
    /// Moved by rapier under gravity, contacts and the fluid's load; `density` in kg/m³.
    Dynamic {
        /// Density of the body (kg/m³).
        density: f32,
    },
}

/// Prescribed motion of a kinematic body, see [`crate::kinematic::Motion`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum SceneMotion {
    /// Rotation about the axis through `center` at `speed` rad/s, reached by a linear rise
    /// over the first `spin_up` s (default 0).
    Rotate {
        /// A point on the axis (m).
        center: [f32; 3],
        /// Direction of the axis.
        axis: [f32; 3],
        /// Full angular speed (rad/s).
        speed: f32,
        /// Duration of the linear rise to full speed (s); default 0.
        #[serde(default)]
        spin_up: f32,
    },
    /// Waypoints `(time, (x, y, z))`, linear between them; `repeat` starts over at the end.
    Path {
        /// Waypoints (time s, position m), times increasing.
        points: Vec<(f32, [f32; 3])>,
        /// Start over at the end; default false.
        #[serde(default)]
        repeat: bool,
    },
}

/// Probes and their sampling interval (s of simulated time).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SceneProbes {
    /// Sampling interval of simulated time (s); default 0.05.
    pub interval: f64,
    /// The probes; default none.
    pub list: Vec<Probe>,
}

impl Default for SceneProbes {
    fn default() -> Self {
        Self {
            interval: 0.05,
            list: Vec::new(),
        }
    }
}
