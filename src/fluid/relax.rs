//! Overlap relaxation: particles spawned into each other are moved apart before they step.

use bevy::math::Vec3;
use bevy::prelude::*;

use crate::boundary::BoundarySamples;
use crate::boundary::contact::limit_wall_approach;
use crate::config::SphConfig;
use crate::density::{StepView, density_and_factor};
use crate::dfsph::state::SolverState;
use crate::dfsph::{SolveVelocities, SolverBuffers, SolverInput, Start, solve_density};
use crate::fluid::FluidParticles;
use crate::neighbours::fill_lanes;

/// Set when particles were added; [`relax_new_fluid`] then checks for overlaps once.
#[derive(Resource, Default, Debug)]
pub struct PendingRelaxation(pub bool);

/// Outcome of [`relax_overlaps`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Relaxation {
    /// Relaxation passes run.
    pub iterations: u32,
    /// Largest density error ρ/ρ0 − 1 before and after (fractions).
    pub max_error_before: f32,
    /// Largest density error ρ/ρ0 − 1 after relaxing (fraction).
    pub max_error_after: f32,
}

/// Largest compression left after relaxing (fraction).
const TARGET: f32 = 0.02;

/// Moves compressed particles apart by displacement, not by velocity, until no particle is
/// more than 2 % above the rest density (or after 200 passes): each pass runs the density
/// solve (eq. 28–33) with v = 0 and a unit time, taking at most 5 % of compression, and
/// adds the velocity it produced to the positions, each move capped at Δ/10 and kept Δ/2 off
/// every static wall plane the particle is in front of. Velocities are left as they were, so
/// no kinetic energy is created.
///
/// Not in the paper: a fluid spawned into itself (two blocks overlapping, coincident
/// particles) is at up to twice the rest density, and an incompressible solver would remove
/// that in one step with speeds ~Δ/dt (measured: particles at km/s, escaping through walls).
pub fn relax_overlaps(
    particles: &mut FluidParticles,
    boundary: &BoundarySamples,
    state: &mut SolverState,
    config: &SphConfig,
) -> Relaxation {
    let mut out = Relaxation::default();
    if particles.is_empty() {
        return out;
    }
    let (geo, _) = state.ensure(config);
    let rho0 = particles.rest_density();
    let n = particles.len();
    let st = &mut *state;
    st.boundary_grids.build(boundary, true);
    let mut displacement = vec![Vec3::ZERO; n];
    let mut kappa = vec![0.0f32; n];
    let mut scratch = vec![0.0f32; n];
    let mut errors = vec![0.0f32; n];
    let mut velocities = SolveVelocities::default();
    let mut x_lanes = Vec::new();
    let mut limited = Vec::new();
    for pass in 0..200 {
        let p = &mut *particles;
        st.grid.build(&p.position);
        st.lists.build(
            &p.position,
            &st.grid,
            &st.boundary_grids.grids(),
            &geo.kernel,
            &geo.periodic,
        );
        fill_lanes(&p.position, &mut x_lanes);
        density_and_factor(
            StepView {
                lists: &st.lists,
                geo: &geo,
                dt: 1.0,
                rest_density: rho0,
            },
            &x_lanes,
            boundary,
            &mut p.density,
            &mut p.factor,
            None,
        );
        let max = p
            .density
            .iter()
            .map(|r| r / rho0 - 1.0)
            .fold(0.0f32, f32::max);
        if pass == 0 {
            out.max_error_before = max;
        }
        out.max_error_after = max;
        if max <= TARGET {
            break;
        }
        displacement.fill(Vec3::ZERO);
        kappa.fill(0.0);
        let input = SolverInput {
            lists: &st.lists,
            geo: &geo,
            dt: 1.0,
            x: &x_lanes,
            density: &p.density,
            rest_density: rho0,
            factor: &p.factor,
            xb: &boundary.position_a,
            vb: &boundary.velocity,
            volb: &boundary.volume,
            tolerance: 1.0e-3,
            max_tolerance: TARGET,
            min_iterations: 1,
            max_iterations: 20,
            max_correction: 0.05,
            relaxation: 1.0,
        };
        solve_density(
            &input,
            Start::Cold,
            &mut displacement,
            SolverBuffers {
                kappa: &mut kappa,
                delta: &mut scratch,
                errors: &mut errors,
                velocities: &mut velocities,
                walls: None,
                wall_scratch: &mut Vec::new(),
                force: None,
            },
        );
        // No move brings a particle nearer than Δ/2 to a static wall's surface: the pressure
        // of a doubled density pushes the wall's neighbours into it (measured: 44 of 1024
        // coincident particles in a tank corner ended inside the walls without this, 14 with a
        // kernel-averaged wall plane, none with the per-sample planes).
        if !boundary.is_empty() {
            limited.resize(n, Vec3::ZERO);
            // The displacement as a velocity over a unit time (static walls do not move
            // along their normals, so their sliding surface velocity changes nothing).
            limit_wall_approach(
                StepView {
                    lists: &st.lists,
                    geo: &geo,
                    dt: 1.0,
                    rest_density: rho0,
                },
                0.5 * config.spacing,
                &p.position,
                &displacement,
                boundary,
                &mut limited,
            );
            std::mem::swap(&mut displacement, &mut limited);
        }
        let cap = 0.1 * config.spacing;
        for (x, d) in p.position.iter_mut().zip(&displacement) {
            let l = d.length();
            if l.is_finite() && l > 0.0 {
                *x += *d * (l.min(cap) / l);
            }
        }
        out.iterations = pass + 1;
    }
    // The solver's own state starts clean.
    particles.kappa.fill(0.0);
    particles.kappa_v.fill(0.0);
    particles.kappa_force.fill(0.0);
    particles.viscous_change.fill(Vec3::ZERO);
    state.steps_since_sort = 0;
    out
}

/// Runs [`relax_overlaps`] once after particles were added (Setup, after the boundaries).
pub fn relax_new_fluid(
    mut pending: ResMut<PendingRelaxation>,
    config: Res<SphConfig>,
    check: Res<crate::config::ConfigCheck>,
    mut particles: ResMut<FluidParticles>,
    boundary: Res<BoundarySamples>,
    mut state: ResMut<SolverState>,
) {
    if !pending.0 {
        return;
    }
    pending.0 = false;
    if !check.is_ok() {
        return;
    }
    let r = relax_overlaps(&mut particles, &boundary, &mut state, &config);
    if r.iterations > 0 {
        info!(
            "bevy_viscous_sph: overlapping particles relaxed in {} passes (largest compression {:.1} % → {:.1} %)",
            r.iterations,
            r.max_error_before * 100.0,
            r.max_error_after * 100.0
        );
    }
}
