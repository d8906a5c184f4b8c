//! [`SphDiagnostics`]: per-step figures, run totals and which passes ran.

use bevy::prelude::ReflectResource;
use bevy::prelude::Resource;
use bevy::reflect::Reflect;

use crate::error::SphError;

/// The instruction set of the neighbour search's distance test on this machine: `"avx512"`,
/// `"avx2"` or `"sse"` on x86-64 (the widest the CPU has, capped by the environment variable
/// `BEVY_VISCOUS_SPH_ROW_TEST` = `sse` or `avx2`, read once), `"portable"` elsewhere (plain
/// loops that the compiler vectorises, NEON on aarch64). Every path keeps the same neighbours,
/// so results do not depend on it.
pub fn neighbour_row_test() -> &'static str {
    crate::neighbours::row_test_name()
}

/// Figures of the last step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Reflect)]
pub struct StepStats {
    /// Time step (s).
    pub dt: f32,
    /// Mean predicted density error max(ρ*/ρ0 − 1, 0) at the end of the density solve
    /// (fraction), over the particles and the wall constraints. The solve's error counts at
    /// most [`crate::SphConfig::max_density_correction`] of a particle's existing
    /// compression ρ/ρ0 − 1 (the rest is left for later steps).
    pub avg_density_error: f32,
    /// Largest predicted density error of the density solve (fraction), as
    /// `avg_density_error`.
    pub max_density_error: f32,
    /// `avg_density_error` with the whole existing compression: larger where particles
    /// start more than `max_density_correction` compressed (fraction).
    pub avg_density_error_uncapped: f32,
    /// `max_density_error` with the whole existing compression (fraction).
    pub max_density_error_uncapped: f32,
    /// Iterations of the density (pressure) solve.
    pub pressure_iterations: u32,
    /// Iterations of the divergence-free solve (0 when it is off).
    pub divergence_iterations: u32,
    /// Conjugate-gradient iterations and final relative residual of the implicit viscosity
    /// solve (0 when the step was explicit).
    pub viscosity_iterations: u32,
    /// Final relative residual of the implicit viscosity solve.
    pub viscosity_residual: f32,
    /// The implicit viscosity solve stopped on its cap above the tolerance.
    pub viscosity_unconverged: bool,
    /// The implicit viscosity solve started from the last solve's viscous change.
    pub viscosity_warm_started: bool,
    /// The implicit viscosity solve used the coarse correction (a stiff fluid).
    pub viscosity_coarse: bool,
    /// Largest particle speed (m/s) and kinetic energy ½Σm|v|² (J) after the step.
    pub max_speed: f32,
    /// Kinetic energy ½Σm|v|² of the fluid after the step (J).
    pub kinetic_energy: f64,
    /// Non-finite positions or velocities found (and removed) in this step: must stay 0.
    pub nan_count: u32,
    /// Particles that left the domain in this step (removed).
    pub escaped: u32,
}

/// How many times each pass ran (counts of substeps).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Reflect)]
pub struct PassCounts {
    /// Neighbour searches (grid and neighbour lists rebuilt).
    pub neighbour_search: u64,
    /// Z-order sorts of the particles (every `sort_interval` steps).
    pub z_order_sort: u64,
    /// Density and α-factor passes (eq. 16).
    pub density: u64,
    /// Steps in which boundary samples contributed (any sample exists).
    pub boundary: u64,
    /// Divergence-free solves.
    pub divergence_solve: u64,
    /// Shear-rate and viscosity passes (eq. 10, 3, 4).
    pub strain_rate: u64,
    /// Viscous velocity updates, explicit or implicit.
    pub viscosity: u64,
    /// Steps whose viscosity was solved implicitly (a subset of `viscosity`).
    pub implicit_viscosity: u64,
    /// Density (pressure) solves.
    pub pressure_solve: u64,
    /// Wall friction passes (eq. 22).
    pub friction: u64,
    /// Position integrations (eq. 30).
    pub integration: u64,
    /// Fluid–solid coupling passes (loads handed to bodies).
    pub coupling: u64,
    /// Boundary artificial viscosity (eq. 18).
    pub artificial_viscosity: u64,
    /// Adhesion at boundaries (negative-pressure attraction kept).
    pub adhesion: u64,
    /// Heat conduction (fluids with a thermal model), and its sub-steps in all.
    pub heat: u64,
    /// Heat sub-steps over all heat passes.
    pub heat_substeps: u64,
}

/// Wall time spent in each pass since start (s), for profiling.
#[derive(Clone, Copy, Debug, Default, PartialEq, Reflect)]
pub struct PassSeconds {
    /// Z-order sort, grid and neighbour lists.
    pub neighbour_search: f64,
    /// Density, α factors and boundary density (eq. 16).
    pub density: f64,
    /// Divergence-free solve.
    pub divergence_solve: f64,
    /// Shear rate, viscosity and boundary artificial viscosity.
    pub viscosity: f64,
    /// Density (pressure) solve, adhesion included.
    pub pressure_solve: f64,
    /// Wall friction (eq. 22).
    pub friction: f64,
    /// Wall contact limit and position integration.
    pub integration: f64,
    /// Heat conduction.
    pub heat: f64,
}

/// Diagnostics of the fluid solver, updated every substep.
#[derive(Resource, Clone, Debug, Default, Reflect)]
#[reflect(Resource)]
pub struct SphDiagnostics {
    /// Figures of the last step.
    pub last: StepStats,
    /// Steps taken since start.
    pub steps: u64,
    /// Simulated time (s).
    pub simulated_seconds: f64,
    /// Frame time dropped by the frame clamp and the substep cap (s).
    pub dropped_seconds: f64,
    /// Sum over steps of the mean density error (fraction); see [`Self::avg_density_error`].
    pub sum_avg_density_error: f64,
    /// Largest density error of any step (fraction).
    pub max_density_error: f32,
    /// Sum over steps of the mean density error with the whole existing compression
    /// (fraction); see [`Self::avg_density_error_uncapped`].
    pub sum_avg_density_error_uncapped: f64,
    /// Largest density error of any step with the whole existing compression (fraction).
    pub max_density_error_uncapped: f32,
    /// Density-solver iterations over the run.
    pub sum_pressure_iterations: u64,
    /// Divergence-solver iterations over the run.
    pub sum_divergence_iterations: u64,
    /// Implicit viscosity iterations over the run.
    pub sum_viscosity_iterations: u64,
    /// Most iterations one step took in the density, divergence and implicit viscosity
    /// solves (equal to the config's cap when a solve stopped on the cap).
    pub peak_pressure_iterations: u32,
    /// Most iterations one step took in the divergence solve.
    pub peak_divergence_iterations: u32,
    /// Most iterations one step took in the implicit viscosity solve.
    pub peak_viscosity_iterations: u32,
    /// Implicit viscosity solves that stopped on the iteration cap.
    pub unconverged_viscosity_solves: u64,
    /// Implicit viscosity solves that started from the last solve's viscous change.
    pub warm_viscosity_solves: u64,
    /// Implicit viscosity solves preconditioned with the coarse correction.
    pub coarse_viscosity_solves: u64,
    /// Largest particle speed of any step (m/s).
    pub max_speed: f32,
    /// Non-finite particles found and removed over the run.
    pub nan_count: u64,
    /// Particles that left the domain over the run (removed).
    pub escaped: u64,
    /// How many times each pass ran.
    pub passes: PassCounts,
    /// Wall time spent in each pass (s).
    pub seconds: PassSeconds,
    /// The last configuration or scene error; while set for the config, the solver does not step.
    pub error: Option<SphError>,
}

impl SphDiagnostics {
    /// Mean over steps of the mean density error (fraction).
    pub fn avg_density_error(&self) -> f64 {
        if self.steps == 0 {
            0.0
        } else {
            self.sum_avg_density_error / self.steps as f64
        }
    }

    /// Mean over steps of [`StepStats::avg_density_error_uncapped`] (fraction): at least
    /// [`Self::avg_density_error`], larger when particles were more than
    /// `max_density_correction` compressed.
    pub fn avg_density_error_uncapped(&self) -> f64 {
        if self.steps == 0 {
            0.0
        } else {
            self.sum_avg_density_error_uncapped / self.steps as f64
        }
    }

    /// Mean density-solver iterations per step.
    pub fn avg_pressure_iterations(&self) -> f64 {
        if self.steps == 0 {
            0.0
        } else {
            self.sum_pressure_iterations as f64 / self.steps as f64
        }
    }

    /// Mean divergence-solver iterations per step.
    pub fn avg_divergence_iterations(&self) -> f64 {
        if self.steps == 0 {
            0.0
        } else {
            self.sum_divergence_iterations as f64 / self.steps as f64
        }
    }

    /// Mean time step over the run (s); 0 before the first step.
    pub fn mean_dt(&self) -> f64 {
        if self.steps == 0 {
            0.0
        } else {
            self.simulated_seconds / self.steps as f64
        }
    }

    /// Mean implicit-viscosity iterations per implicit step.
    pub fn avg_viscosity_iterations(&self) -> f64 {
        if self.passes.implicit_viscosity == 0 {
            0.0
        } else {
            self.sum_viscosity_iterations as f64 / self.passes.implicit_viscosity as f64
        }
    }

    pub(crate) fn record(&mut self, s: StepStats) {
        self.last = s;
        self.steps += 1;
        self.simulated_seconds += s.dt as f64;
        self.sum_avg_density_error += s.avg_density_error as f64;
        self.max_density_error = self.max_density_error.max(s.max_density_error);
        self.sum_avg_density_error_uncapped += s.avg_density_error_uncapped as f64;
        self.max_density_error_uncapped = self
            .max_density_error_uncapped
            .max(s.max_density_error_uncapped);
        self.sum_pressure_iterations += s.pressure_iterations as u64;
        self.sum_divergence_iterations += s.divergence_iterations as u64;
        self.sum_viscosity_iterations += s.viscosity_iterations as u64;
        self.peak_pressure_iterations = self.peak_pressure_iterations.max(s.pressure_iterations);
        self.peak_divergence_iterations =
            self.peak_divergence_iterations.max(s.divergence_iterations);
        self.peak_viscosity_iterations = self.peak_viscosity_iterations.max(s.viscosity_iterations);
        self.unconverged_viscosity_solves += s.viscosity_unconverged as u64;
        self.warm_viscosity_solves += s.viscosity_warm_started as u64;
        self.coarse_viscosity_solves += s.viscosity_coarse as u64;
        self.max_speed = self.max_speed.max(s.max_speed);
        self.nan_count += s.nan_count as u64;
        self.escaped += s.escaped as u64;
    }
}

/// Debug builds: panics naming `pass` and the particle when a value it wrote is not finite,
/// so a broken value is caught in the pass that made it. Release builds compile it away (the
/// step start and the integration remove non-finite particles, counted in `nan_count`).
#[inline(always)]
pub(crate) fn debug_assert_finite<T: Finite>(pass: &str, what: &str, values: &[T]) {
    if cfg!(debug_assertions)
        && let Some(i) = values.iter().position(|x| !x.finite())
    {
        panic!("bevy_viscous_sph: the {pass} pass wrote a non-finite {what} at particle {i}");
    }
}

/// Values [`debug_assert_finite`] can check.
pub(crate) trait Finite {
    fn finite(&self) -> bool;
}

impl Finite for f32 {
    fn finite(&self) -> bool {
        self.is_finite()
    }
}

impl Finite for bevy::math::Vec3 {
    fn finite(&self) -> bool {
        self.is_finite()
    }
}

/// Sent when the plugin reports a new error (also kept in [`SphDiagnostics::error`]): an
/// invalid config, a fluid block or boundary that cannot be spawned or sampled. The fluid does
/// not step while the config is invalid.
#[derive(bevy::prelude::Message, Clone, Debug, PartialEq)]
pub struct FluidError(pub SphError);

/// Sent after a frame in which particles left the domain (more than h beyond it) and were
/// removed: how many in that frame (also counted in [`SphDiagnostics::escaped`]).
#[derive(bevy::prelude::Message, Clone, Copy, Debug, PartialEq, Eq)]
pub struct FluidEscaped {
    /// Particles removed in the frame.
    pub count: u64,
}

/// Sent when a [`crate::FluidBlock`] entity has become `count` particles.
#[derive(bevy::prelude::Message, Clone, Copy, Debug, PartialEq, Eq)]
pub struct FluidSpawned {
    /// The [`crate::FluidBlock`] entity.
    pub block: bevy::prelude::Entity,
    /// Particles it became.
    pub count: usize,
}

/// Sends [`FluidError`] and [`FluidEscaped`] for what [`SphDiagnostics`] gained since the last
/// run (the frame's [`crate::SphFrameSystems::Handover`]).
pub(crate) fn send_diagnostic_messages(
    diag: bevy::prelude::Res<SphDiagnostics>,
    mut last: bevy::prelude::Local<(u64, Option<SphError>)>,
    mut errors: bevy::prelude::MessageWriter<FluidError>,
    mut escapes: bevy::prelude::MessageWriter<FluidEscaped>,
) {
    if diag.escaped > last.0 {
        escapes.write(FluidEscaped {
            count: diag.escaped - last.0,
        });
    }
    last.0 = diag.escaped;
    if diag.error != last.1 {
        if let Some(e) = &diag.error {
            errors.write(FluidError(e.clone()));
        }
        last.1 = diag.error.clone();
    }
}
