//! [`SolverState`]: grids, neighbour lists and reused buffers that live between steps.

use bevy::math::{Mat3, Mat3A, Vec3, Vec3A};
use bevy::prelude::Resource;

use crate::config::{Domain, SphConfig};
use crate::coupling::BodyLoads;
use crate::density::StepGeometry;
use crate::dfsph::walls::WallConstraints;
use crate::diagnostics::StepStats;
use crate::fluid::particles::PermuteScratch;
use crate::neighbours::{BoundaryGrids, Grid, NeighbourLists, Periodic};
use crate::non_pressure::viscosity::ImplicitScratch;

/// Solver working state. Everything here is reused from step to step, so a steady-state step
/// allocates nothing.
#[derive(Resource, Default, Debug)]
pub struct SolverState {
    pub(crate) grid: Grid,
    pub(crate) boundary_grids: BoundaryGrids,
    /// Neighbour lists of the current step.
    pub lists: NeighbourLists,
    pub(crate) geometry: Option<StepGeometry>,
    built_for: Option<(f32, Domain, crate::KernelShape)>,
    pub(crate) permute: PermuteScratch,
    pub(crate) keys: Vec<(u64, u32)>,
    pub(crate) perm: Vec<u32>,
    pub(crate) v_tmp: Vec<Vec3>,
    /// The fluid positions of the current step as [`Vec3A`], the copy the hot loops read
    /// (filled by the neighbour search; positions do not change until the integration).
    pub(crate) position_a: Vec<Vec3A>,
    /// The density and divergence solves' velocity buffers.
    pub(crate) solve_velocities: crate::dfsph::SolveVelocities,
    /// Per particle, this step: the velocity change the viscous wall term gave it through
    /// Coulomb-friction samples (μ > 0), which the friction pass bounds.
    pub(crate) friction_wall_drag: Vec<Vec3>,
    /// Per particle, this step: the velocity gradient ∇v (column j = ∂v/∂x_j) of the
    /// strain-rate pass, read by the viscous term's (∇v)ᵀ part.
    pub(crate) velocity_gradient: Vec<Mat3>,
    /// The same transposed, as [`Mat3A`] (the explicit viscous term's hot loop).
    pub(crate) velocity_gradient_t: Vec<Mat3A>,
    /// Per particle, this step: the velocities as [`Vec3A`] and 1/ρ, for the viscous passes
    /// ([`crate::non_pressure::viscosity::FluidLanes`]).
    pub(crate) velocity_a: Vec<Vec3A>,
    pub(crate) inv_density: Vec<f32>,
    /// Per particle, this step: the Laplacian correction tensor of the strain-rate pass
    /// ([`crate::ViscousLaplacian::TensorCorrected`]); empty with Morris's form.
    pub(crate) laplacian_correction: Vec<Mat3>,
    /// The friction pass's wall contact of each particle.
    pub(crate) friction_contact: Vec<crate::boundary::friction::WallContact>,
    /// The wall grip of the next step, written by the friction pass.
    pub(crate) grip_tmp: Vec<f32>,
    /// Density rate per particle at the step's start, then after the divergence solve (1/s).
    pub(crate) start_rate: Vec<f32>,
    /// The density solve's estimate of its start error (fraction), for its warm start.
    pub(crate) density_gate: Vec<f32>,
    /// The density solve's raw errors at its end (fraction).
    pub(crate) solve_errors: Vec<f32>,
    pub(crate) implicit: ImplicitScratch,
    /// Per particle, this step: dt times the carried force-balance pressure's acceleration,
    /// which the implicit viscosity's right-hand side carries (empty when it does not).
    pub(crate) viscous_balance: Vec<Vec3>,
    pub(crate) keep: Vec<bool>,
    /// Heat pass buffers: diffusivity per particle, the next temperatures, and the fixed
    /// temperature per boundary sample (NaN: insulated).
    pub(crate) heat_diffusivity: Vec<f32>,
    pub(crate) heat_tmp: Vec<f32>,
    pub(crate) sample_temperature: Vec<f32>,
    pub(crate) steps_since_sort: u32,
    /// Largest speed after the last step (m/s), for the CFL condition.
    pub max_speed: f32,
    /// Figures gathered by the passes of the current step.
    pub(crate) pending: StepStats,
    /// Pairwise reactions on boundary bodies gathered by the passes of the current step.
    pub loads: BodyLoads,
    /// Static lattice wall samples as density constraints (see [`crate::dfsph::walls`]).
    pub walls: WallConstraints,
    /// κ_k + κᵛ_k per sample of the last solve (m²/s²), for the reaction and the friction.
    pub(crate) wall_kappa: Vec<f32>,
    pub(crate) wall_scratch: Vec<f32>,
    /// The particle count of the last density solve, for the settling of the carried force
    /// balance when a block is added ([`crate::PressureStart::ForceBalance`]).
    pub(crate) force_balance_count: usize,
    /// Iterations of the last density solve.
    pub(crate) last_density_iterations: u32,
}

impl SolverState {
    /// (Re)creates the grids when spacing, domain or kernel changed. Returns the step geometry and
    /// whether the grids were recreated (the boundary grid then has to be rebuilt).
    pub(crate) fn ensure(&mut self, config: &SphConfig) -> (StepGeometry, bool) {
        let key = (config.spacing, config.domain, config.kernel);
        let rebuilt = self.built_for != Some(key);
        if rebuilt {
            let h = config.support_radius();
            self.grid = Grid::new(&config.domain, h);
            self.boundary_grids = BoundaryGrids::new(&config.domain, h);
            let d = config.domain;
            let extent = d.min.abs().max(d.max.abs()).max_element();
            self.geometry = Some(
                StepGeometry::new(
                    config.smoothing_kernel(),
                    Periodic::new(&config.domain),
                    config.spacing,
                )
                .with_position_extent(extent),
            );
            self.built_for = Some(key);
            self.steps_since_sort = 0;
        }
        (self.geometry.unwrap(), rebuilt)
    }

    /// Geometry of the current step (set by the neighbour search, which runs first).
    pub(crate) fn geometry(&self) -> StepGeometry {
        self.geometry
            .expect("geometry is set by the neighbour search")
    }
}
