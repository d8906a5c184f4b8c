//! [`crate::SphSystems::Density`]: densities and α factors.

use std::time::Instant;

use bevy::prelude::*;

use crate::boundary::BoundarySamples;
use crate::config::SphConfig;
use crate::density::{StartRates, StepView, density_and_factor};
use crate::dfsph::state::SolverState;
use crate::diagnostics::{SphDiagnostics, debug_assert_finite};
use crate::fluid::FluidParticles;
use crate::schedule::SphTimeStep;

/// [`crate::SphSystems::Density`]: eq. 16 and the α factors, with the start rates of the
/// divergence-free solve.
pub fn density_pass(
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
    let n = p.len();
    st.start_rate.resize(n, 0.0);
    st.density_gate.resize(n, 0.0);
    st.solve_errors.resize(n, 0.0);
    density_and_factor(
        StepView {
            lists: &st.lists,
            geo: &geo,
            dt: time_step.dt,
            rest_density: rho0,
        },
        &st.position_a,
        &boundary,
        &mut p.density,
        &mut p.factor,
        Some(StartRates {
            v: &p.velocity,
            gravity: config.gravity,
            dt: time_step.dt,
            max_correction: config.max_density_correction,
            rate: &mut st.start_rate,
            gate_base: &mut st.density_gate,
        }),
    );
    debug_assert_finite("density", "density", &p.density);
    debug_assert_finite("density", "factor α", &p.factor);
    diag.seconds.density += t0.elapsed().as_secs_f64();
    diag.passes.density += 1;
    if !boundary.is_empty() {
        diag.passes.boundary += 1;
    }
}
