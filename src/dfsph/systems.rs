//! The DFSPH solves: [`crate::SphSystems::DivergenceSolve`] and
//! [`crate::SphSystems::Pressure`] (the density solve and the pressures).

use std::time::Instant;

use bevy::prelude::*;
use rayon::prelude::*;

use crate::boundary::BoundarySamples;
use crate::boundary::adhesion::boundary_adhesion;
use crate::config::{PressureStart, SphConfig};
use crate::density::{FluidView, StepView};
use crate::dfsph::state::SolverState;
use crate::dfsph::{
    PRESSURE_SMOOTHING_PASSES, SettleBuffers, SolverBuffers, SolverInput, Start, pressure_reaction,
    pressures, settle_force_balance, smooth_pressures, solve_density, solve_divergence,
};
use crate::diagnostics::{SphDiagnostics, debug_assert_finite};
use crate::fluid::FluidParticles;
use crate::schedule::SphTimeStep;

/// Most iterations of the force-balance settling when particles are added.
const SETTLE_ITERATIONS: u32 = 2000;

/// [`crate::SphSystems::Pressure`]: the density solve; pressures pᵢ = (κᵢ + κᵛᵢ)ρᵢ²/ρ0.
pub fn pressure_pass(
    config: Res<SphConfig>,
    time_step: Res<SphTimeStep>,
    mut particles: ResMut<FluidParticles>,
    boundary: Res<BoundarySamples>,
    mut state: ResMut<SolverState>,
    mut diag: ResMut<SphDiagnostics>,
) {
    let t0 = Instant::now();
    let st = &mut *state;
    let geo = st.geometry();
    let p = &mut *particles;
    let rho0 = p.rest_density();
    let input = SolverInput::density_solve(
        &config,
        (&st.lists, &geo, time_step.dt),
        (&st.position_a, &p.density, rho0, &p.factor),
        &boundary,
    );
    // The warm start's "compressed now" estimate: the start error at the velocities of the
    // divergence solve (or of the step's start) plus gravity, without the viscous change. A
    // cold start needs none.
    let start = match config.pressure_start {
        PressureStart::HalfWhereCompressed | PressureStart::ForceBalance => {
            let dt = time_step.dt;
            st.density_gate
                .par_iter_mut()
                .zip(st.start_rate.par_iter())
                .for_each(|(g, &r)| *g += dt * r);
            if config.pressure_start == PressureStart::ForceBalance {
                Start::ForceBalance {
                    start_rate: &st.start_rate,
                    estimate: &st.density_gate,
                    // A solve that needed no more than its fewest iterations left no
                    // transient worth carrying.
                    carry: st.last_density_iterations > config.min_pressure_iterations,
                }
            } else {
                Start::WarmWhere(&st.density_gate)
            }
        }
        PressureStart::Cold => Start::Cold,
    };
    let force_balance = matches!(config.pressure_start, PressureStart::ForceBalance);
    // More than a tenth of the particles are new (a block was added, or the first step):
    // converge the carried force balance with the particles held, so that the block starts
    // with its pressure. A few new or removed particles (an emitter, a sink, escapes) are
    // left to the per-step refinement.
    if force_balance && p.len() > st.force_balance_count + st.force_balance_count / 10 {
        let mut walls =
            (config.wall_constraints && st.walls.any()).then(|| st.walls.density_solve());
        let (iterations, left) = settle_force_balance(
            &input,
            (&st.start_rate, &p.velocity),
            SettleBuffers {
                force: &mut p.kappa_force,
                walls: walls.as_mut(),
                velocities: &mut st.solve_velocities,
                next: &mut p.scratch,
            },
            SETTLE_ITERATIONS,
        );
        debug!(
            "settled the force balance of {} particles: {iterations} iterations, {left:.2e} left",
            p.len()
        );
    }
    st.force_balance_count = p.len();
    let walls = (config.wall_constraints && st.walls.any()).then(|| st.walls.density_solve());
    let with_walls = walls.is_some();
    let r = solve_density(
        &input,
        start,
        &mut p.velocity,
        SolverBuffers {
            kappa: &mut p.kappa,
            delta: &mut p.scratch,
            errors: &mut st.solve_errors,
            velocities: &mut st.solve_velocities,
            walls,
            wall_scratch: &mut st.wall_scratch,
            force: force_balance.then_some(&mut p.kappa_force[..]),
        },
    );
    if with_walls {
        st.walls.total_kappa(&mut st.wall_kappa);
    } else {
        st.wall_kappa.clear();
    }
    let step = StepView {
        lists: &st.lists,
        geo: &geo,
        dt: time_step.dt,
        rest_density: rho0,
    };
    pressure_reaction(
        step,
        &p.position,
        (&p.kappa, &p.kappa_v),
        &st.wall_kappa,
        &boundary,
        &mut st.loads,
    );
    if boundary.any_adhesion() {
        st.v_tmp.resize(p.len(), Vec3::ZERO);
        boundary_adhesion(
            StepView {
                lists: &st.lists,
                geo: &geo,
                dt: time_step.dt,
                rest_density: rho0,
            },
            FluidView {
                x: &p.position,
                v: &p.velocity,
                density: &p.density,
            },
            &p.factor,
            &boundary,
            &mut st.v_tmp,
            &mut st.loads,
        );
        std::mem::swap(&mut p.velocity, &mut st.v_tmp);
        diag.passes.adhesion += 1;
    }
    pressures(
        (&p.kappa, &p.kappa_v),
        &p.density,
        rho0,
        geo.pressure_moment,
        &mut p.pressure,
    );
    if time_step.last_of_frame {
        for _ in 0..PRESSURE_SMOOTHING_PASSES {
            smooth_pressures(
                &st.lists,
                &geo,
                &st.position_a,
                &mut p.pressure,
                &mut p.scratch,
            );
        }
    }
    debug_assert_finite("pressure", "velocity", &p.velocity);
    debug_assert_finite("pressure", "pressure", &p.pressure);
    st.pending.pressure_iterations = r.iterations;
    st.last_density_iterations = r.iterations;
    st.pending.avg_density_error = r.avg_error;
    st.pending.max_density_error = r.max_error;
    st.pending.avg_density_error_uncapped = r.avg_error_uncapped;
    st.pending.max_density_error_uncapped = r.max_error_uncapped;
    diag.passes.pressure_solve += 1;
    diag.seconds.pressure_solve += t0.elapsed().as_secs_f64();
}

/// [`crate::SphSystems::DivergenceSolve`]: the divergence-free solve (Bender & Koschier 2017)
/// from the start rates of the density pass; skipped when `SphConfig::divergence_solver` is
/// off.
pub fn divergence_pass(
    config: Res<SphConfig>,
    time_step: Res<SphTimeStep>,
    mut particles: ResMut<FluidParticles>,
    boundary: Res<BoundarySamples>,
    mut state: ResMut<SolverState>,
    mut diag: ResMut<SphDiagnostics>,
) {
    if !config.divergence_solver {
        let st = &mut *state;
        record_wall_start_rates(&config, &particles.velocity, &boundary, st);
        return;
    }
    let t0 = Instant::now();
    let st = &mut *state;
    let geo = st.geometry();
    let p = &mut *particles;
    let rho0 = p.rest_density();
    let input = SolverInput {
        lists: &st.lists,
        geo: &geo,
        dt: time_step.dt,
        x: &st.position_a,
        density: &p.density,
        rest_density: rho0,
        factor: &p.factor,
        xb: &boundary.position_a,
        vb: &boundary.velocity,
        volb: &boundary.volume,
        tolerance: config.divergence_tolerance,
        max_tolerance: config.max_error_factor * config.divergence_tolerance,
        min_iterations: 1,
        max_iterations: config.max_divergence_iterations,
        max_correction: config.max_density_correction,
        relaxation: 1.0,
    };
    // No warm start: the density pass gave the start errors, so one iteration (the
    // usual count) costs two sweeps instead of five. Measured in the dam break: 1.01
    // iterations instead of 1.00 and 3.83 density iterations instead of 3.77, the
    // divergence solve 40 % cheaper. After it `start_rate` holds the rates at the
    // solved velocities, for the density solve's warm start.
    let r = solve_divergence(
        &input,
        Start::ColdGiven,
        &mut p.velocity,
        SolverBuffers {
            kappa: &mut p.kappa_v,
            delta: &mut p.scratch,
            errors: &mut st.start_rate,
            velocities: &mut st.solve_velocities,
            walls: (config.wall_constraints && st.walls.any()).then(|| st.walls.divergence_solve()),
            wall_scratch: &mut st.wall_scratch,
            force: None,
        },
    );
    record_wall_start_rates(&config, &p.velocity, &boundary, st);
    st.pending.divergence_iterations = r.iterations;
    debug_assert_finite("divergence solve", "velocity", &p.velocity);
    diag.seconds.divergence_solve += t0.elapsed().as_secs_f64();
    diag.passes.divergence_solve += 1;
}

/// With [`PressureStart::ForceBalance`] and wall constraints: each constraint sample's density
/// rate at the velocities the non-pressure forces start from, for the force-balance update.
fn record_wall_start_rates(
    config: &SphConfig,
    v: &[Vec3],
    boundary: &BoundarySamples,
    st: &mut SolverState,
) {
    if config.pressure_start == PressureStart::ForceBalance
        && config.wall_constraints
        && st.walls.any()
    {
        let vol = st.geometry().fluid_volume;
        st.walls.record_start_rates(v, &boundary.velocity, vol);
    }
}
