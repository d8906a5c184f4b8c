//! # bevy_viscous_sph
//!
//! Non-Newtonian SPH fluids for Bevy, after Wang et al. (2018), *Fluid-Solid Boundary Handling
//! Using Pairwise Interaction Model for Non-Newtonian Fluid*: cubic B-spline SPH, Cross-model
//! shear-thinning viscosity, boundary particles with volume contribution Ψ, Coulomb friction at
//! walls, and a DFSPH density solver.
//!
//! ## Equation map
//! | paper | here |
//! |---|---|
//! | cubic B-spline, h = 2Δ (Table 1); Wendland C2 as an option | [`kernel::Kernel`], [`kernel::KernelShape`] |
//! | eq. 2–4, 10–11 (Cross viscosity) | [`non_pressure::viscosity`], [`fluid::CrossModel`] |
//! | eq. 12 (free surface, no tension) | [`dfsph`] (κ ≥ 0) |
//! | eq. 13–16 (boundary Ψ, density) | [`boundary::sampling`], [`density`] |
//! | eq. 17–21 (pairwise fluid–solid forces, body force and torque) | [`coupling`], [`coupling::loads`] |
//! | eq. 22 (Coulomb friction) | [`boundary::friction`] |
//! | ref. 22 (Poisson-disk sampling of colliders) | [`boundary::poisson`], [`boundary::collider`] |
//! | eq. 23–33 (DFSPH) | [`dfsph`] |
//! | eq. 30 (positions), time step | [`integration`] |
//! | exp. 5 (melting; no model in the paper): heat conduction, ν(T) | [`non_pressure::heat`], [`fluid::ThermalModel`] |
//!
//! ## Layout
//! A folder per stage of the step, in the order the substep runs them; each has a thin
//! `systems.rs` that gathers the views, calls the pure functions and records the figures.
//!
//! | stage ([`SphSystems`]) | module | what it holds |
//! |---|---|---|
//! | frame: new blocks, static solids | [`fluid`], [`boundary`] | particles (struct of arrays), materials, blocks, emitters, sinks; boundary samples, sampling, friction, artificial viscosity, adhesion, contact |
//! | `NeighbourSearch` | [`neighbours`] | the grid and z-order, the SIMD candidate gather, CSR lists and their parallel maps, periodic images |
//! | `Density` | [`density`] | eq. 16, the α factors, the step's geometry and the views every pass takes |
//! | `DivergenceSolve`, `Pressure` | [`dfsph`] | both DFSPH solvers and the solver state kept between steps |
//! | `Heat`, `Viscosity` | [`non_pressure`] | heat conduction, the shear rate and ν, explicit and implicit viscosity |
//! | `Friction` | [`boundary`] | Coulomb friction (eq. 22) |
//! | `Integration` | [`integration`] | positions, escapes, statistics |
//! | `Coupling` | [`coupling`] | loads on bodies (eq. 20–21), the added-mass predictor, kinematic bodies |
//!
//! Around them: [`plugin`] and [`schedule`] (the plugin, its sets and time step), [`config`],
//! [`diagnostics`], [`error`], [`scene`], [`probes`], [`export`], [`snapshot`], [`reference`](mod@reference)
//! (analytic solutions), [`kernel`], [`testing`].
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
pub mod density;
pub mod dfsph;
pub mod diagnostics;
pub mod error;
pub mod export;
pub mod fluid;
pub mod integration;
pub mod kernel;
pub mod kinematic;
pub mod neighbours;
pub mod non_pressure;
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
pub use config::{ConfigCheck, Domain, SphConfig, ViscositySolver};
pub use coupling::FluidForces;
pub use diagnostics::{FluidError, FluidEscaped, FluidSpawned, SphDiagnostics, StepStats};
pub use error::SphError;
pub use export::{ExportAttributes, ExportFormat, FluidExport};
pub use fluid::{
    CrossModel, FluidBlock, FluidBlockError, FluidEmitter, FluidMaterial, FluidParticles,
    FluidSink, SinkCount, ThermalModel,
};
pub use kernel::KernelShape;
pub use kinematic::{KinematicMotion, Motion};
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
        FluidSpawned, KernelShape, KinematicMotion, Motion, Probe, ProbeRecorder, SceneError,
        SceneFile, SinkCount, SnapshotError, SphBoundary, SphConfig, SphDiagnostics, SphError,
        SphFrameSystems, SphPlugin, SphSubstep, SphSystems, StaticBoundary, ThermalModel,
        ViscositySolver,
    };
}
