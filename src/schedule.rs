//! The substep schedule, its system sets and the frame driver.
//!
//! | item | runs in | what |
//! |---|---|---|
//! | [`SphFrameSystems::Setup`] | the plugin's schedule (default `FixedUpdate`) | turns new [`crate::FluidBlock`] and [`crate::StaticBoundary`] components into particles and samples |
//! | [`SphFrameSystems::Advance`] | same, before rapier's `PhysicsSet::SyncBackend` | splits the frame time into substeps and runs [`SphSubstep`] for each |
//! | [`SphFrameSystems::Handover`] | same | hands the frame's fluid impulse to rapier |
//! | [`SphSystems`] | [`SphSubstep`] | the seven passes of one step, chained in this order |
//!
//! User code that pushes the fluid (e.g. moves a boundary) runs before `Advance`.

use bevy::ecs::schedule::ScheduleLabel;
use bevy::prelude::*;

use crate::boundary::BoundarySamples;
use crate::config::{ConfigCheck, SphConfig};
use crate::dfsph::state::SolverState;
use crate::diagnostics::SphDiagnostics;
use crate::error::SphError;
use crate::fluid::FluidParticles;
use crate::integration::{max_viscosity, stable_time_step};

/// The schedule of one fluid substep, run as many times per frame as the time step needs.
#[derive(ScheduleLabel, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct SphSubstep;

/// Passes of one substep, chained in this order inside [`SphSubstep`].
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SphSystems {
    /// Grid, z-order re-sort (every `sort_interval` steps) and CSR neighbour lists.
    NeighbourSearch,
    /// Density with boundary Ψ (eq. 16) and the DFSPH factors α.
    Density,
    /// The divergence-free solve (Bender & Koschier 2017); skipped when
    /// `SphConfig::divergence_solver` is off.
    DivergenceSolve,
    /// Heat conduction; skipped unless a material has a [`crate::ThermalModel`].
    Heat,
    /// Strain rate and Cross viscosity (eq. 10, 3, 4; skipped when no material is viscous or
    /// thermal), the predicted velocity v* with gravity and viscosity (eq. 25, 11), and the
    /// artificial-viscosity friction of boundaries (eq. 18) where a body has δ > 0.
    Viscosity,
    /// The DFSPH density solve (eq. 28–33).
    Pressure,
    /// Coulomb friction at boundaries (eq. 22); skipped when no boundary has μ > 0.
    Friction,
    /// Position update (eq. 30), escapes and non-finite values, step statistics.
    Integration,
    /// Fluid load on boundary bodies (eq. 20–21) and the bodies moved on to the next substep;
    /// skipped when no body reports its load (no dynamic or kinematic body, no
    /// [`crate::FluidForces`]).
    Coupling,
}

/// Frame-level sets in the plugin's schedule.
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SphFrameSystems {
    /// New fluid blocks and boundaries; collider sampling; body poses read.
    Setup,
    /// The substeps.
    Advance,
    /// The fluid's load handed to rapier (`ExternalForce`) and to [`crate::FluidForces`].
    Handover,
}

/// The current substep's time step (s), readable by systems in [`SphSubstep`].
#[derive(Resource, Clone, Copy, Debug, Default)]
pub struct SphTimeStep {
    /// Length of the substep (s).
    pub(crate) dt: f32,
    /// Whether this substep solves viscosity implicitly (see [`crate::config::ViscositySolver`]).
    pub(crate) implicit_viscosity: bool,
    /// Whether this is the frame's last substep (as planned: a frame cut short by
    /// [`crate::SphConfig::frame_budget`] ends before it), whose pressures are smoothed for
    /// the readout ([`crate::dfsph::smooth_pressures`]).
    pub(crate) last_of_frame: bool,
}

impl SphTimeStep {
    /// Length of the current substep (s).
    pub fn dt(&self) -> f32 {
        self.dt
    }

    /// Whether the current substep solves viscosity implicitly (see
    /// [`crate::config::ViscositySolver`]).
    pub fn implicit_viscosity(&self) -> bool {
        self.implicit_viscosity
    }
}

/// The next substep of the `remaining` frame time: the frame's rest split into equal steps no
/// longer than `dt_max` (up to a relative 1e-4, so a frame that is a whole number of steps
/// in exact arithmetic is not given one more by rounding).
///
/// Equal steps matter for the density solve: the stiffness that removes a compression left
/// over from the last step grows as 1/dt², so a step much shorter than the one before kicks
/// the liquid (a tank at rest split into 2.5 ms steps and two 1.25 ms ones per 25 ms frame
/// read 3× the hydrostatic pressure on the short steps and bounced once per frame).
pub(crate) fn next_substep(remaining: f32, dt_max: f32) -> f32 {
    if remaining <= dt_max {
        return remaining;
    }
    let steps = (remaining / dt_max * (1.0 - 1e-4)).ceil().max(1.0);
    remaining / steps
}

/// The fluid's own rayon pool when [`SphConfig::threads`] asks for one, built on first use
/// and rebuilt when the count changes.
#[derive(Resource, Default)]
pub struct SphThreadPool {
    pool: Option<std::sync::Arc<rayon::ThreadPool>>,
}

impl SphThreadPool {
    /// The pool for `threads` (`None`: the global pool), or why it could not be built.
    fn get(
        &mut self,
        threads: Option<usize>,
    ) -> Result<Option<std::sync::Arc<rayon::ThreadPool>>, SphError> {
        let Some(n) = threads else {
            self.pool = None;
            return Ok(None);
        };
        if let Some(pool) = self.pool.as_ref().filter(|p| p.current_num_threads() == n) {
            return Ok(Some(pool.clone()));
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .thread_name(|i| format!("sph-{i}"))
            .build()
            .map_err(|e| SphError::ThreadPool {
                threads: n,
                reason: e.to_string(),
            })?;
        Ok(Some(self.pool.insert(std::sync::Arc::new(pool)).clone()))
    }
}

/// Exclusive driver: clamps the frame time (a spike becomes at most `max_frame_time`) and
/// runs [`SphSubstep`] until the frame is covered, `max_substeps` is reached or the
/// `frame_budget` of wall time is spent. The substeps run on a rayon worker thread (of the
/// [`SphThreadPool`] or the global pool): systems added to [`SphSubstep`] must not use
/// non-`Send` resources.
pub(crate) fn advance_fluid(world: &mut World) {
    let frame = world.resource::<Time>().delta_secs();
    // Validated once per change: in Setup, and here if it changed since.
    if world.resource_ref::<SphConfig>().is_changed() {
        let error = world.resource::<SphConfig>().validate().err();
        world.resource_mut::<ConfigCheck>().error = error;
    }
    if let Some(e) = world.resource::<ConfigCheck>().error.clone() {
        return report_error(world, e);
    }
    let config = world.resource::<SphConfig>().clone();
    if world.resource::<FluidParticles>().is_empty() {
        // Nothing to step, but the scene's clock runs on (emitters and motions follow it).
        world.resource_mut::<SphDiagnostics>().simulated_seconds +=
            frame.min(config.max_frame_time) as f64;
        return;
    }
    let pool = match world.resource_mut::<SphThreadPool>().get(config.threads) {
        Ok(pool) => pool,
        Err(e) => return report_error(world, e),
    };
    // The substeps run on a pool worker (`rayon::scope` from outside a pool runs its body on
    // a global worker), so that each pass's parallel split stays inside the pool.
    match pool {
        Some(pool) => pool.install(|| run_substeps(world, frame, &config)),
        None => rayon::scope(|_| run_substeps(world, frame, &config)),
    }
}

/// Logs `e` once and keeps it in [`SphDiagnostics::error`]; the fluid does not step.
fn report_error(world: &mut World, e: SphError) {
    let mut diag = world.resource_mut::<SphDiagnostics>();
    if diag.error.as_ref() != Some(&e) {
        error!("bevy_viscous_sph: {e}; the fluid does not step until it is fixed");
        diag.error = Some(e);
    }
}

/// The substep loop of [`advance_fluid`].
fn run_substeps(world: &mut World, frame: f32, config: &SphConfig) {
    let mut remaining = frame.min(config.max_frame_time);
    let dropped = (frame - remaining).max(0.0) as f64;
    let mut substeps = 0;
    let started = std::time::Instant::now();
    while remaining > 1e-7 && substeps < config.max_substeps {
        if substeps > 0
            && config
                .frame_budget
                .is_some_and(|b| started.elapsed().as_secs_f32() >= b)
        {
            break;
        }
        let speed = world
            .resource::<SolverState>()
            .max_speed
            .max(world.resource::<BoundarySamples>().max_speed());
        let nu = max_viscosity(world.resource::<FluidParticles>());
        let (dt_max, implicit_viscosity) = stable_time_step(config, speed, nu);
        let dt = next_substep(remaining, dt_max);
        *world.resource_mut::<SphTimeStep>() = SphTimeStep {
            dt,
            implicit_viscosity,
            last_of_frame: remaining - dt <= 1e-7 || substeps + 1 >= config.max_substeps,
        };
        world.run_schedule(SphSubstep);
        remaining -= dt;
        substeps += 1;
        if world.resource::<FluidParticles>().is_empty() {
            break;
        }
    }
    world.resource_mut::<SphDiagnostics>().dropped_seconds += dropped + remaining.max(0.0) as f64;
}

#[cfg(test)]
mod tests {
    use super::next_substep;

    /// The substeps `next_substep` splits `frame` seconds into.
    fn split(frame: f32, dt_max: f32) -> Vec<f32> {
        let (mut remaining, mut steps) = (frame, Vec::new());
        while remaining > 1e-7 && steps.len() < 1000 {
            let dt = next_substep(remaining, dt_max);
            steps.push(dt);
            remaining -= dt;
        }
        steps
    }

    /// A frame is split into the fewest equal substeps no longer than `dt_max`; a frame that
    /// is a whole number of steps in exact arithmetic gets that number despite f32 rounding.
    #[test]
    fn a_frame_is_split_into_equal_substeps() {
        for (frame, dt_max, count) in [
            (0.025f32, 0.0025f32, 10usize),
            (0.025, 0.005, 5),
            (0.025, 0.001, 25),
            (1.0 / 60.0, 0.003, 6),
            (0.025, 0.0029, 9),
            (0.025, 1.0, 1),
        ] {
            let steps = split(frame, dt_max);
            assert_eq!(
                steps.len(),
                count,
                "{frame} s in steps ≤ {dt_max} s: {steps:?}"
            );
            let total: f32 = steps.iter().sum();
            assert!((total - frame).abs() <= 1e-6, "{steps:?} sum to {total}");
            let (lo, hi) = steps
                .iter()
                .fold((f32::MAX, 0.0f32), |(lo, hi), &d| (lo.min(d), hi.max(d)));
            assert!(hi - lo <= 1e-6 * frame, "unequal steps {steps:?}");
            assert!(hi <= dt_max * (1.0 + 1e-4), "{hi} above {dt_max}");
        }
    }
}
