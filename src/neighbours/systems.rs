//! [`crate::SphSystems::NeighbourSearch`]: z-order, grids and neighbour lists of the step.

use std::time::Instant;

use bevy::prelude::*;

use crate::boundary::BoundarySamples;
use crate::config::SphConfig;
use crate::dfsph::state::SolverState;
use crate::diagnostics::{SphDiagnostics, StepStats};
use crate::fluid::FluidParticles;
use crate::neighbours::{fill_lanes, z_order};

/// [`crate::SphSystems::NeighbourSearch`].
pub fn neighbour_search(
    config: Res<SphConfig>,
    mut particles: ResMut<FluidParticles>,
    mut boundary: ResMut<BoundarySamples>,
    mut state: ResMut<SolverState>,
    mut diag: ResMut<SphDiagnostics>,
) {
    let t0 = Instant::now();
    let (geo, rebuilt) = state.ensure(&config);
    let st = &mut *state;
    st.pending = StepStats::default();
    let broken = particles.remove_non_finite(&mut st.keep);
    if broken > 0 {
        warn!("bevy_viscous_sph: removed {broken} particles made non-finite between steps");
        st.pending.nan_count = broken;
    }
    if st.steps_since_sort == 0 {
        z_order(&st.grid, &particles.position, &mut st.keys, &mut st.perm);
        particles.permute(&st.perm, &mut st.permute);
        diag.passes.z_order_sort += 1;
    }
    st.steps_since_sort = (st.steps_since_sort + 1) % config.sort_interval;
    st.grid.build(&particles.position);
    st.boundary_grids
        .build(&boundary, boundary.dirty || rebuilt);
    boundary.dirty = false;
    st.lists.build(
        &particles.position,
        &st.grid,
        &st.boundary_grids.grids(),
        &geo.kernel,
        &geo.periodic,
    );
    fill_lanes(&particles.position, &mut st.position_a);
    if config.wall_constraints {
        st.walls
            .update_layout(&boundary, boundary.layout, &st.boundary_grids.resting, &geo);
        st.walls
            .build(&st.lists, &particles.position, &boundary.position, &geo);
    }
    st.loads.begin(&boundary);
    diag.passes.neighbour_search += 1;
    diag.seconds.neighbour_search += t0.elapsed().as_secs_f64();
}
