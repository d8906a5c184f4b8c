//! # bevy_viscous_sph
//!
//! Non-Newtonian SPH fluids for Bevy, after Wang et al. (2018), *Fluid-Solid Boundary Handling
//! Using Pairwise Interaction Model for Non-Newtonian Fluid*: cubic B-spline SPH, Cross-model
//! shear-thinning viscosity, boundary particles with volume contribution Ψ, Coulomb friction at
//! walls, and a DFSPH density solver.
//!
//! ## Equation map
//! Where each part of the paper is implemented; the paths are source files under `src/`,
//! and each function's doc names its equation and where it departs from the paper.
//!
//! | paper | source | user-facing |
//! |---|---|---|
//! | cubic B-spline, h = 2Δ (Table 1); Wendland C2 as an option | `kernel.rs` | [`KernelShape`] |
//! | eq. 2–4, 10–11 (Cross viscosity) | `non_pressure/viscosity/` | [`CrossModel`], [`ViscositySolver`] |
//! | eq. 12 (free surface, no tension) | `dfsph/solvers.rs` (κ ≥ 0) | |
//! | eq. 13–16 (boundary Ψ, density) | `boundary/sampling.rs`, `density/` | [`BoundarySampling`] |
//! | eq. 17–21 (pairwise fluid–solid forces, body force and torque) | `coupling/loads.rs`, `coupling/bodies.rs` | [`FluidForces`], [`coupling`] (the scheme) |
//! | eq. 22 (Coulomb friction) | `boundary/friction.rs` | [`SphBoundary::friction`] |
//! | ref. 22 (Poisson-disk sampling of colliders) | `boundary/poisson.rs`, `boundary/collider.rs` | [`SphBoundary`] |
//! | eq. 23–33 (DFSPH) | `dfsph/` | [`SphConfig::density_tolerance`] |
//! | eq. 30 (positions), time step | `integration/` | [`SphConfig::cfl`], [`SphTimeStep`] |
//! | exp. 5 (melting; no model in the paper): heat conduction, ν(T) | `non_pressure/heat.rs` | [`ThermalModel`] |
//!
//! ## Layout
//! A folder per stage of the step, in the order the substep runs them; each has a thin
//! `systems.rs` that gathers the views, calls the pure functions and records the figures.
//! The stages are internal to the crate; what they read and write is reached through the
//! resources and components below.
//!
//! | stage ([`SphSystems`]) | source | what it holds |
//! |---|---|---|
//! | frame: new blocks, static solids | `fluid/`, `boundary/` | particles (struct of arrays), materials, blocks, emitters, sinks; boundary samples, sampling, friction, artificial viscosity, adhesion, contact |
//! | `NeighbourSearch` | `neighbours/` | the grid and z-order, the SIMD candidate gather, CSR lists and their parallel maps, periodic images |
//! | `Density` | `density/` | eq. 16, the α factors, the step's geometry and the views every pass takes |
//! | `DivergenceSolve`, `Pressure` | `dfsph/` | both DFSPH solvers and the solver state kept between steps |
//! | `Heat`, `Viscosity` | `non_pressure/` | heat conduction, the shear rate and ν, explicit and implicit viscosity |
//! | `Friction` | `boundary/` | Coulomb friction (eq. 22) |
//! | `Integration` | `integration/` | positions, escapes, statistics |
//! | `Coupling` | `coupling/` | loads on bodies (eq. 20–21), the added-mass predictor, kinematic bodies |
//!
//! ## Public API
//! - the plugin and its schedule: [`SphPlugin`], [`SphSystems`], [`SphFrameSystems`],
//!   [`SphSubstep`], [`SphTimeStep`], [`SphThreadPool`] ([`plugin`], [`schedule`]);
//! - configuration: [`SphConfig`], [`Domain`], [`KernelShape`], [`PressureStart`],
//!   [`ViscositySolver`], [`ViscousLaplacian`] ([`config`]);
//! - fluid: [`FluidBlock`], [`FluidEmitter`], [`FluidSink`], [`FluidMaterial`] and its models,
//!   and the particle storage [`FluidParticles`] (read through slices, changed in place;
//!   [`fluid`]);
//! - solids: [`StaticBoundary`], [`SphBoundary`], [`KinematicMotion`], the samples
//!   [`BoundarySamples`] (read-only; [`boundary`]) and the loads [`FluidForces`] ([`coupling`]);
//! - results: [`SphDiagnostics`] and its messages ([`diagnostics`]), [`Probe`]s
//!   ([`probes`]), [`FluidExport`] ([`export`]), [`FluidSnapshot`] ([`snapshot`]);
//! - scene files: [`SceneFile`] and the asset ([`scene`]); analytic solutions
//!   ([`reference`](mod@reference)); errors ([`SphError`], [`error`]); the headless test
//!   harness ([`testing`]).
//!
//! Drawing (feature `render`): `render::SphRenderPlugin` shows the fluid as particles in one
//! draw or as a reconstructed surface, in each material's look or a colour map, with gizmos.
//!
//! ## Use
//! ```no_run
//! use bevy::prelude::*;
//! use bevy_viscous_sph::prelude::*;
//!
//! let mut app = App::new();
//! app.add_plugins((MinimalPlugins, TransformPlugin, SphPlugin::default()))
//!     .insert_resource(SphConfig {
//!         spacing: 0.05,
//!         domain: Domain::new(Vec3::ZERO, Vec3::new(2.0, 2.0, 1.0)),
//!         ..default()
//!     });
//! app.world_mut().spawn(StaticBoundary::tank(Vec3::ZERO, Vec3::new(2.0, 2.0, 1.0)));
//! app.world_mut().spawn(FluidBlock::new(Vec3::ZERO, Vec3::new(0.5, 1.0, 1.0), FluidMaterial::water()));
//! app.update();
//! ```

#![warn(missing_docs)]

pub mod boundary;
pub mod config;
pub mod coupling;
pub(crate) mod density;
pub(crate) mod dfsph;
pub mod diagnostics;
pub mod error;
pub mod export;
pub mod fluid;
pub(crate) mod integration;
pub(crate) mod kernel;
pub(crate) mod kinematic;
pub(crate) mod neighbours;
pub(crate) mod non_pressure;
pub mod plugin;
pub mod probes;
pub mod reference;
#[cfg(feature = "render")]
pub mod render;
pub mod scene;
pub mod schedule;
pub mod snapshot;
pub mod testing;

pub use boundary::{BoundarySamples, BoundarySampling, BoundaryShape, SphBoundary, StaticBoundary};
pub use config::{
    ConfigCheck, Domain, PressureStart, SphConfig, ViscositySolver, ViscousLaplacian,
};
pub use coupling::FluidForces;
pub use diagnostics::{FluidError, FluidEscaped, FluidSpawned, SphDiagnostics, StepStats};
pub use error::SphError;
pub use export::{ExportAttributes, ExportFormat, FluidExport};
pub use fluid::{
    CrossModel, FluidBlock, FluidBlockError, FluidEmitter, FluidMaterial, FluidParticles,
    FluidSink, SinkCount, ThermalModel,
};
pub use kernel::KernelShape;
pub use kinematic::{KinematicMotion, MAX_KINEMATIC_SPEED, Motion};
pub use plugin::SphPlugin;
pub use probes::{Probe, ProbeRecorder, ProbeSeries};
pub use scene::{SceneError, SceneFile};
pub use schedule::{SphFrameSystems, SphSubstep, SphSystems, SphThreadPool, SphTimeStep};
pub use snapshot::{FluidSnapshot, SnapshotError};

/// Everything a game needs to add fluid.
pub mod prelude {
    #[cfg(feature = "render")]
    pub use crate::render::{ColourBy, FluidRender, RenderStyle, SphGizmos, SphRenderPlugin};
    pub use crate::{
        BoundarySamples, BoundarySampling, BoundaryShape, CrossModel, Domain, ExportAttributes,
        ExportFormat, FluidBlock, FluidBlockError, FluidEmitter, FluidError, FluidEscaped,
        FluidExport, FluidForces, FluidMaterial, FluidParticles, FluidSink, FluidSnapshot,
        FluidSpawned, KernelShape, KinematicMotion, Motion, PressureStart, Probe, ProbeRecorder,
        SceneError, SceneFile, SinkCount, SnapshotError, SphBoundary, SphConfig, SphDiagnostics,
        SphError, SphFrameSystems, SphPlugin, SphSubstep, SphSystems, StaticBoundary, ThermalModel,
        ViscositySolver, ViscousLaplacian,
    };
}
