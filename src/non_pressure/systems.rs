//! [`crate::SphSystems::Heat`] (heat conduction) and [`crate::SphSystems::Viscosity`] (the
//! shear rate and ν, the viscous step).

use std::time::Instant;

use bevy::prelude::*;
use rayon::prelude::*;

use crate::boundary::BoundarySamples;
use crate::config::{PressureStart, SphConfig, ViscousLaplacian};
use crate::density::{FluidView, StepView};
use crate::dfsph::state::SolverState;
use crate::dfsph::{SolverInput, carried_pressure_step};
use crate::diagnostics::{SphDiagnostics, debug_assert_finite};
use crate::fluid::FluidParticles;
use crate::non_pressure::heat::{conduct_heat, diffusivities, heat_substeps};
use crate::non_pressure::viscosity::{
    FluidLanes, ImplicitOutput, ImplicitSolve, Rheology, ViscousState, WallGrip,
    friction_wall_drag, implicit_viscosity, laplacian_correction, strain_rate,
    viscous_acceleration, viscous_wall_loads,
};
use crate::schedule::SphTimeStep;

/// [`crate::SphSystems::Heat`]: heat conduction over the step
/// ([`crate::non_pressure::heat`]), sub-cycled at its own stability limit. Runs when a material has a
/// [`crate::ThermalModel`].
pub fn heat_pass(
    time_step: Res<SphTimeStep>,
    mut particles: ResMut<FluidParticles>,
    boundary: Res<BoundarySamples>,
    mut state: ResMut<SolverState>,
    mut diag: ResMut<SphDiagnostics>,
) {
    let t0 = Instant::now();
    let geo = state.geometry();
    let st = &mut *state;
    let p = &mut *particles;
    let rho0 = p.rest_density();
    diffusivities(&p.material, &p.materials, &mut st.heat_diffusivity);
    let a_max = st.heat_diffusivity.iter().copied().fold(0.0f32, f32::max);
    st.sample_temperature.clear();
    st.sample_temperature.extend(
        boundary
            .body
            .iter()
            .map(|&b| boundary.bodies[b as usize].temperature.unwrap_or(f32::NAN)),
    );
    let n = heat_substeps(time_step.dt, geo.kernel.support(), a_max);
    let dt = time_step.dt / n as f32;
    st.heat_tmp.resize(p.len(), 0.0);
    for _ in 0..n {
        conduct_heat(
            StepView {
                lists: &st.lists,
                geo: &geo,
                dt,
                rest_density: rho0,
            },
            FluidView {
                x: &p.position,
                v: &p.velocity,
                density: &p.density,
            },
            &st.heat_diffusivity,
            &p.temperature,
            &boundary,
            &st.sample_temperature,
            &mut st.heat_tmp,
        );
        std::mem::swap(&mut p.temperature, &mut st.heat_tmp);
    }
    debug_assert_finite("heat", "temperature", &p.temperature);
    diag.passes.heat += 1;
    diag.passes.heat_substeps += n as u64;
    diag.seconds.heat += t0.elapsed().as_secs_f64();
}

/// [`crate::SphSystems::Viscosity`], first half: shear rate and ν (eq. 10, 3, 4), and with
/// [`ViscousLaplacian::TensorCorrected`] the Laplacian correction tensors.
pub fn strain_rate_pass(
    config: Res<SphConfig>,
    mut particles: ResMut<FluidParticles>,
    boundary: Res<BoundarySamples>,
    mut state: ResMut<SolverState>,
    mut diag: ResMut<SphDiagnostics>,
) {
    let t0 = Instant::now();
    let geo = state.geometry();
    let p = &mut *particles;
    let rho0 = p.rest_density();
    let st = &mut *state;
    st.velocity_gradient.resize(p.len(), Mat3::ZERO);
    st.velocity_gradient_t.resize(p.len(), Mat3A::ZERO);
    FluidLanes::fill(
        &p.velocity,
        &p.density,
        &mut st.velocity_a,
        &mut st.inv_density,
    );
    let step = StepView {
        lists: &st.lists,
        geo: &geo,
        dt: 0.0, // not read
        rest_density: rho0,
    };
    let fluid = FluidView {
        x: &p.position,
        v: &p.velocity,
        density: &p.density,
    };
    if config.viscous_laplacian == ViscousLaplacian::TensorCorrected {
        st.laplacian_correction.resize(p.len(), Mat3::IDENTITY);
        laplacian_correction(step, fluid, &boundary, &mut st.laplacian_correction);
    } else {
        st.laplacian_correction.clear();
    }
    strain_rate(
        step,
        FluidLanes {
            x: &st.position_a,
            v: &st.velocity_a,
            inv_density: &st.inv_density,
        },
        Rheology {
            material: &p.material,
            materials: &p.materials,
            temperature: &p.temperature,
        },
        &boundary,
        &mut p.shear_rate,
        &mut p.viscosity,
        &mut st.velocity_gradient,
        &mut st.velocity_gradient_t,
    );
    debug_assert_finite("strain rate", "viscosity", &p.viscosity);
    diag.passes.strain_rate += 1;
    diag.seconds.viscosity += t0.elapsed().as_secs_f64();
}

/// [`crate::SphSystems::Viscosity`], second half: v* = v + dt(g + viscous acceleration),
/// explicit or implicit as [`SphTimeStep::implicit_viscosity`] says.
pub fn viscosity_pass(
    config: Res<SphConfig>,
    time_step: Res<SphTimeStep>,
    mut particles: ResMut<FluidParticles>,
    boundary: Res<BoundarySamples>,
    mut state: ResMut<SolverState>,
    mut diag: ResMut<SphDiagnostics>,
) {
    let t0 = Instant::now();
    let geo = state.geometry();
    let p = &mut *particles;
    let rho0 = p.rest_density();
    let st = &mut *state;
    let grip = WallGrip {
        grip: if boundary.any_friction() {
            &p.wall_grip
        } else {
            &[]
        },
        samples: &boundary,
    };
    // Inviscid fluids skip the strain-rate pass; their pair coefficients are zero.
    st.velocity_gradient.resize(p.len(), Mat3::ZERO);
    st.velocity_gradient_t.resize(p.len(), Mat3A::ZERO);
    let state = ViscousState {
        position: &p.position,
        velocity: &p.velocity,
        density: &p.density,
        viscosity: &p.viscosity,
        gradient: &st.velocity_gradient,
        // Left from an earlier step only if the strain-rate pass did not run (an inviscid
        // fluid, whose coefficients are zero); its length is checked all the same.
        correction: if config.viscous_laplacian == ViscousLaplacian::TensorCorrected
            && st.laplacian_correction.len() == p.len()
        {
            &st.laplacian_correction
        } else {
            &[]
        },
    };
    let step = StepView {
        lists: &st.lists,
        geo: &geo,
        dt: time_step.dt,
        rest_density: rho0,
    };
    // The carried force-balance pressure's velocity change dt·a(κᶠ), which the implicit
    // solve's right-hand side carries beside gravity (so that at rest the viscous solve sees
    // no net force and no wall drag takes up the weight) and which is taken out again below:
    // the density solve applies κᶠ itself.
    let balance = time_step.implicit_viscosity
        && config.pressure_start == PressureStart::ForceBalance
        && p.kappa_force.len() == p.len();
    if balance {
        let input = SolverInput::density_solve(
            &config,
            (&st.lists, &geo, time_step.dt),
            (&st.position_a, &p.density, rho0, &p.factor),
            &boundary,
        );
        let walls = (config.wall_constraints && st.walls.any()).then(|| st.walls.force_stiffness());
        st.viscous_balance.resize(p.len(), Vec3::ZERO);
        carried_pressure_step(
            &input,
            (&p.kappa_force, walls),
            &p.velocity,
            &mut st.viscous_balance,
        );
        st.viscous_balance
            .par_iter_mut()
            .zip(p.velocity.par_iter())
            .for_each(|(b, v)| *b -= *v);
    } else {
        st.viscous_balance.clear();
    }
    if time_step.implicit_viscosity {
        let r = implicit_viscosity(
            step,
            state,
            &boundary,
            grip,
            ImplicitSolve {
                gravity: config.gravity,
                balance: &st.viscous_balance,
                tolerance: config.viscosity_tolerance,
                max_iterations: config.max_viscosity_iterations,
                coarse_correction: config.viscosity_coarse_correction,
            },
            &mut st.implicit,
            ImplicitOutput {
                change: &mut p.viscous_change,
                v_new: &mut p.accel,
            },
        );
        st.pending.viscosity_iterations = r.iterations;
        st.pending.viscosity_residual = r.residual;
        st.pending.viscosity_unconverged = !r.converged;
        st.pending.viscosity_warm_started = r.warm_started;
        st.pending.viscosity_coarse = r.coarse;
        diag.passes.implicit_viscosity += 1;
    } else {
        FluidLanes::fill(
            &p.velocity,
            &p.density,
            &mut st.velocity_a,
            &mut st.inv_density,
        );
        let lanes = FluidLanes {
            x: &st.position_a,
            v: &st.velocity_a,
            inv_density: &st.inv_density,
        };
        viscous_acceleration(
            step,
            config.gravity,
            state,
            (lanes, &st.velocity_gradient_t),
            &boundary,
            grip,
            &mut p.accel,
        );
    }
    // The wall term used the old velocities (explicit) or the solved ones (implicit).
    let v_wall = if time_step.implicit_viscosity {
        &p.accel
    } else {
        &p.velocity
    };
    if boundary.any_friction() {
        st.friction_wall_drag.resize(p.len(), Vec3::ZERO);
        let state = ViscousState {
            velocity: v_wall,
            ..state
        };
        friction_wall_drag(step, state, &boundary, grip, &mut st.friction_wall_drag);
    }
    if st.loads.active {
        // The reaction of the viscous wall term on the samples, with the velocities the
        // wall term used.
        let state = ViscousState {
            velocity: v_wall,
            ..state
        };
        viscous_wall_loads(&mut st.loads, step, state, &boundary, grip);
    }
    if balance {
        p.accel
            .par_iter_mut()
            .zip(st.viscous_balance.par_iter())
            .for_each(|(v, b)| *v -= *b);
    }
    std::mem::swap(&mut p.velocity, &mut p.accel);
    debug_assert_finite("viscosity", "velocity", &p.velocity);
    diag.passes.viscosity += 1;
    diag.seconds.viscosity += t0.elapsed().as_secs_f64();
}
