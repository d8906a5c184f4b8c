//! Thin Bevy systems around the pure passes; one per [`crate::SphSystems`] variant.

use std::time::Instant;

use bevy::prelude::*;
use rayon::prelude::*;

use crate::boundary::adhesion::boundary_adhesion;
use crate::boundary::artificial_viscosity::boundary_artificial_viscosity;
use crate::boundary::contact::{CONTACT_CFL, CONTACT_GAP, limit_wall_approach};
use crate::boundary::friction::{WallContact, wall_friction};
use crate::boundary::{BodyKind, BoundarySamples, StaticBoundary};
use crate::config::{ConfigCheck, SphConfig};
use crate::density::{FluidView, StartRates, StepView, density_and_factor};
use crate::diagnostics::{SphDiagnostics, StepStats, debug_assert_finite};
use crate::fluid::relax::PendingRelaxation;
use crate::fluid::{FluidBlock, FluidBlockError, FluidBlockSpawned, FluidParticles};
use crate::heat::{conduct_heat, diffusivities, heat_substeps};
use crate::integration::integrate_positions;
use crate::neighbours::z_order;
use crate::pressure::{SolverBuffers, SolverInput, Start, solve_density, solve_divergence};
use crate::schedule::SphTimeStep;
use crate::solver_state::SolverState;
use crate::viscosity::{
    ImplicitSolve, Rheology, ViscousState, WallGrip, friction_wall_drag, implicit_viscosity,
    strain_rate, viscous_acceleration, viscous_wall_loads,
};

/// Marker: this [`StaticBoundary`] was sampled, into body `index` of [`BoundarySamples`] at the
/// time (`usize::MAX`: it could not be). Indices shift when bodies are removed: look a body up
/// with [`BoundarySamples::body_of`].
#[derive(Component, Clone, Copy, Debug)]
pub struct BoundarySampled {
    /// Index of the body in [`BoundarySamples::bodies`] at sampling time (`usize::MAX`: not
    /// sampled).
    pub index: usize,
}

/// Turns new [`FluidBlock`]s into particles; a bad block gets [`FluidBlockError`] and a log line.
pub fn spawn_fluid_blocks(
    mut commands: Commands,
    blocks: Query<
        (Entity, &FluidBlock, Option<&Transform>),
        (Without<FluidBlockSpawned>, Without<FluidBlockError>),
    >,
    config: Res<SphConfig>,
    check: Res<ConfigCheck>,
    mut particles: ResMut<FluidParticles>,
    mut diag: ResMut<SphDiagnostics>,
    mut relax: ResMut<PendingRelaxation>,
    mut spawned: MessageWriter<crate::diagnostics::FluidSpawned>,
) {
    if blocks.is_empty() || !check.is_ok() {
        return;
    }
    for (entity, block, placement) in &blocks {
        let placement = placement.copied().unwrap_or_default();
        match block.spawn_placed(&mut particles, &config, &placement) {
            Ok(count) => {
                relax.0 |= count > 0;
                let moved = particles.separate_coincident(config.spacing);
                if moved > 0 {
                    warn!(
                        "bevy_viscous_sph: {moved} particles of fluid block {entity} sat exactly on others; moved apart by a quarter spacing"
                    );
                }
                commands.entity(entity).insert(FluidBlockSpawned { count });
                spawned.write(crate::diagnostics::FluidSpawned {
                    block: entity,
                    count,
                });
            }
            Err(e) => {
                error!("bevy_viscous_sph: fluid block {entity}: {e}");
                commands.entity(entity).insert(FluidBlockError(e.clone()));
                diag.error = Some(e);
            }
        }
    }
}

/// Samples new [`StaticBoundary`]s into [`BoundarySamples`], and removes the samples of those
/// despawned (or whose `StaticBoundary` was removed).
pub fn sample_static_boundaries(
    mut commands: Commands,
    new: Query<(Entity, &StaticBoundary, Option<&Transform>), Without<BoundarySampled>>,
    mut removed: RemovedComponents<StaticBoundary>,
    config: Res<SphConfig>,
    check: Res<ConfigCheck>,
    mut samples: ResMut<BoundarySamples>,
    mut diag: ResMut<SphDiagnostics>,
) {
    for entity in removed.read() {
        if let Some(i) = samples.body_of(entity) {
            samples.remove_body(i);
        }
        if let Ok(mut e) = commands.get_entity(entity) {
            e.remove::<BoundarySampled>();
        }
    }
    if new.is_empty() || !check.is_ok() {
        return;
    }
    for (entity, boundary, placement) in &new {
        let placement = placement.copied().unwrap_or_default();
        match boundary.placed(&placement).and_then(|b| b.sample(&config)) {
            Ok(s) => {
                let index = samples.add_body(Some(entity), BodyKind::Static, boundary.friction, s);
                let range = samples.bodies[index].samples.clone();
                samples.velocity[range].fill(boundary.surface_velocity);
                samples.bodies[index].temperature = boundary.temperature;
                commands.entity(entity).insert(BoundarySampled { index });
            }
            Err(e) => {
                warn!("bevy_viscous_sph: boundary {entity} cannot be sampled: {e}");
                commands
                    .entity(entity)
                    .insert(BoundarySampled { index: usize::MAX });
                diag.error = Some(e);
            }
        }
    }
}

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
    if boundary.dirty || rebuilt {
        st.boundary_grid.build(&boundary.position);
        boundary.dirty = false;
    }
    let bgrid = (!boundary.is_empty()).then_some(&st.boundary_grid);
    st.lists.build(
        &particles.position,
        &st.grid,
        bgrid,
        &geo.kernel,
        &geo.periodic,
    );
    st.loads.begin(&boundary);
    diag.passes.neighbour_search += 1;
    diag.seconds.neighbour_search += t0.elapsed().as_secs_f64();
}

/// [`crate::SphSystems::Density`]: eq. 16, α factors, then the divergence-free solve.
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
        &p.position,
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
    let t0 = Instant::now();
    diag.passes.density += 1;
    if !boundary.is_empty() {
        diag.passes.boundary += 1;
    }
    if config.divergence_solver {
        let input = SolverInput {
            lists: &st.lists,
            geo: &geo,
            dt: time_step.dt,
            x: &p.position,
            density: &p.density,
            rest_density: rho0,
            factor: &p.factor,
            xb: &boundary.position,
            vb: &boundary.velocity,
            volb: &boundary.volume,
            tolerance: config.divergence_tolerance,
            max_tolerance: config.max_error_factor * config.divergence_tolerance,
            min_iterations: 1,
            max_iterations: config.max_divergence_iterations,
            max_correction: config.max_density_correction,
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
                v_tmp: &mut st.v_tmp,
            },
        );
        st.pending.divergence_iterations = r.iterations;
        debug_assert_finite("divergence solve", "velocity", &p.velocity);
        diag.seconds.divergence_solve += t0.elapsed().as_secs_f64();
        diag.passes.divergence_solve += 1;
    }
}

/// [`crate::SphSystems::Viscosity`], before the viscosity: heat conduction over the step
/// ([`crate::heat`]), sub-cycled at its own stability limit. Runs when a material has a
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

/// [`crate::SphSystems::Viscosity`], first half: shear rate and ν (eq. 10, 3, 4).
pub fn strain_rate_pass(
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
    strain_rate(
        StepView {
            lists: &st.lists,
            geo: &geo,
            dt: 0.0, // not read
            rest_density: rho0,
        },
        FluidView {
            x: &p.position,
            v: &p.velocity,
            density: &p.density,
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
    let state = ViscousState {
        position: &p.position,
        velocity: &p.velocity,
        density: &p.density,
        viscosity: &p.viscosity,
        gradient: &st.velocity_gradient,
    };
    let step = StepView {
        lists: &st.lists,
        geo: &geo,
        dt: time_step.dt,
        rest_density: rho0,
    };
    if time_step.implicit_viscosity {
        let r = implicit_viscosity(
            step,
            state,
            &boundary,
            grip,
            ImplicitSolve {
                gravity: config.gravity,
                tolerance: config.viscosity_tolerance,
                max_iterations: config.max_viscosity_iterations,
                coarse_correction: config.viscosity_coarse_correction,
            },
            &mut st.implicit,
            &mut p.viscous_change,
            &mut p.accel,
        );
        st.pending.viscosity_iterations = r.iterations;
        st.pending.viscosity_residual = r.residual;
        st.pending.viscosity_unconverged = !r.converged;
        st.pending.viscosity_warm_started = r.warm_started;
        st.pending.viscosity_coarse = r.coarse;
        diag.passes.implicit_viscosity += 1;
    } else {
        viscous_acceleration(step, config.gravity, state, &boundary, grip, &mut p.accel);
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
    std::mem::swap(&mut p.velocity, &mut p.accel);
    debug_assert_finite("viscosity", "velocity", &p.velocity);
    diag.passes.viscosity += 1;
    diag.seconds.viscosity += t0.elapsed().as_secs_f64();
}

/// [`crate::SphSystems::Viscosity`], last: boundary friction from artificial viscosity
/// (eq. 18) on v*; runs only when a body has δ > 0.
pub fn artificial_viscosity_pass(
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
    st.v_tmp.resize(p.len(), Vec3::ZERO);
    boundary_artificial_viscosity(
        StepView {
            lists: &st.lists,
            geo: &geo,
            dt: time_step.dt,
            rest_density: rho0,
        },
        config.sound_speed,
        FluidView {
            x: &p.position,
            v: &p.velocity,
            density: &p.density,
        },
        &boundary,
        &mut st.v_tmp,
        &mut st.loads,
    );
    std::mem::swap(&mut p.velocity, &mut st.v_tmp);
    debug_assert_finite("artificial viscosity", "velocity", &p.velocity);
    diag.passes.artificial_viscosity += 1;
    diag.seconds.viscosity += t0.elapsed().as_secs_f64();
}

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
    let input = SolverInput {
        lists: &st.lists,
        geo: &geo,
        dt: time_step.dt,
        x: &p.position,
        density: &p.density,
        rest_density: rho0,
        factor: &p.factor,
        xb: &boundary.position,
        vb: &boundary.velocity,
        volb: &boundary.volume,
        tolerance: config.density_tolerance,
        max_tolerance: config.max_error_factor * config.density_tolerance,
        min_iterations: config.min_pressure_iterations,
        max_iterations: config.max_pressure_iterations,
        max_correction: config.max_density_correction,
    };
    // The warm start's "compressed now" estimate: the start error at the velocities of the
    // divergence solve (or of the step's start) plus gravity, without the viscous change.
    let dt = time_step.dt;
    st.density_gate
        .par_iter_mut()
        .zip(st.start_rate.par_iter())
        .for_each(|(g, &r)| *g += dt * r);
    let r = solve_density(
        &input,
        Start::WarmWhere(&st.density_gate),
        &mut p.velocity,
        SolverBuffers {
            kappa: &mut p.kappa,
            delta: &mut p.scratch,
            errors: &mut st.solve_errors,
            v_tmp: &mut st.v_tmp,
        },
    );
    // Eq. 17 and its reaction (eq. 19): the two solves changed vᵢ by
    // −dt(κᵢ + κᵛᵢ)Σ_k V_k∇W_ik through the samples (both with this step's positions), so
    // sample k carries mᵢ(κᵢ + κᵛᵢ)V_k∇W_ik.
    {
        let (kappa, kappa_v, x) = (&p.kappa, &p.kappa_v, &p.position);
        let mass = rho0 * geo.fluid_volume;
        let b = &*boundary;
        st.loads.add_pairs(&st.lists, b, |i, nb, sink| {
            let k = mass * (kappa[i] + kappa_v[i]);
            if k != 0.0 {
                for (&s, &g) in nb.boundary.iter().zip(nb.boundary_g) {
                    let s = s as usize;
                    let d = geo.periodic.delta(x[i], b.position[s]);
                    sink.add(s, d * (k * b.volume[s] * g));
                }
            }
        });
    }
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
    // Both solvers apply Δv = −dt Σ V(κᵢ + κⱼ)∇W in one step: the pressure is their sum.
    p.pressure
        .par_iter_mut()
        .zip(p.kappa.par_iter().zip(p.kappa_v.par_iter()))
        .zip(p.density.par_iter())
        .for_each(|((pr, (k, kv)), rho)| *pr = (k + kv) * rho * rho / rho0);
    debug_assert_finite("pressure", "velocity", &p.velocity);
    debug_assert_finite("pressure", "pressure", &p.pressure);
    st.pending.pressure_iterations = r.iterations;
    st.pending.avg_density_error = r.avg_error;
    st.pending.max_density_error = r.max_error;
    diag.passes.pressure_solve += 1;
    diag.seconds.pressure_solve += t0.elapsed().as_secs_f64();
}

/// [`crate::SphSystems::Friction`]: eq. 22 as a bound on the wall's whole tangential impulse
/// ([`wall_friction`]), against the kernel-weighted wall normal, wall velocity and μ of the
/// particle's boundary neighbours with μ > 0. The normal velocity change the wall delivered
/// is the pressure push of these samples in both solves of the step,
/// −dt(κᵢ + κᵛᵢ)Σ_k V_k∇W_ik (eq. 17), along that normal; the tangential one already given is
/// the viscous wall drag of the viscosity pass (no-slip), which this pass cuts back to μ times
/// the normal change where it exceeds it (the wall slips) and tops up with eq. 22's static
/// friction where it does not.
pub fn friction_pass(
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
    let v = &p.velocity;
    let dt = time_step.dt;
    let (x, kappa, kappa_v) = (&p.position, &p.kappa, &p.kappa_v);
    // The wall's normal velocity change on each particle in contact (−1: none): the pressure
    // push of both solves plus the normal part of the viscous wall drag (which carries much
    // of the load under a held, very viscous sheet: counting the pressure alone gave half the
    // normal load and a sheet that crept at 30 mm/s with μ > tan θ). Then its kernel average
    // over the contact layer, so that the bound follows the wall's normal stress rather than
    // particle-to-particle noise in the pressure (seen as a quarter of a wall layer below 30 %
    // of the mean pressure).
    st.friction_wall_drag.resize(v.len(), Vec3::ZERO);
    let drag = &st.friction_wall_drag;
    st.friction_contact.resize(v.len(), WallContact::default());
    st.lists.par_map(&mut st.friction_contact, |i, nb| {
        let (mut n, mut vw, mut mu, mut wsum) = (Vec3::ZERO, Vec3::ZERO, 0.0f32, 0.0f32);
        let mut push = Vec3::ZERO;
        for ((&b, &w), &g) in nb.boundary.iter().zip(nb.boundary_w).zip(nb.boundary_g) {
            let b = b as usize;
            let m = boundary.friction_of(b);
            if m > 0.0 {
                n += boundary.normal[b] * w;
                vw += boundary.velocity[b] * w;
                mu += m * w;
                wsum += w;
                push += geo.periodic.delta(x[i], boundary.position[b]) * (boundary.volume[b] * g);
            }
        }
        if wsum <= 0.0 || n.length_squared() < 1e-12 {
            return WallContact::default();
        }
        // The pressure push of both solves and the normal part of the viscous wall drag.
        let n = n.normalize();
        let push = (push * (-dt * (kappa[i] + kappa_v[i]))).dot(n) + drag[i].dot(n).max(0.0);
        WallContact {
            normal: n,
            velocity: vw / wsum,
            mu: mu / wsum,
            push: push.max(0.0),
        }
    });
    let contact = &st.friction_contact;
    let w0 = geo.kernel.w_zero();
    st.v_tmp.resize(v.len(), Vec3::ZERO);
    let grip_old = &p.wall_grip;
    st.grip_tmp.resize(v.len(), 1.0);
    st.lists.par_map2(&mut st.v_tmp, &mut st.grip_tmp, |i, nb| {
        let c = contact[i];
        if c.push < 0.0 {
            return (v[i], 1.0);
        }
        let (mut push, mut weight) = (c.push * w0, w0);
        for (&j, &w) in nb.fluid.iter().zip(nb.fluid_w) {
            let pj = contact[j as usize].push;
            if pj >= 0.0 {
                push += pj * w;
                weight += w;
            }
        }
        let (u, grip) = wall_friction(
            v[i] - c.velocity,
            c.normal,
            c.mu,
            push / weight,
            drag[i],
            grip_old[i],
        );
        (c.velocity + u, grip)
    });
    std::mem::swap(&mut p.wall_grip, &mut st.grip_tmp);
    if st.loads.active {
        // Reaction of the friction impulse mᵢΔvᵢ, shared among the friction samples by the
        // same kernel weights that averaged their normals.
        let mass = p.rest_density() * geo.fluid_volume / time_step.dt;
        let (b, v_new) = (&*boundary, &st.v_tmp);
        st.loads.add_pairs(&st.lists, b, |i, nb, sink| {
            let dv = v_new[i] - v[i];
            if dv == Vec3::ZERO {
                return;
            }
            // The kernel weights W_ik stored in the lists, of friction samples only.
            let weight = |s: usize, w: f32| {
                if b.friction_of(s) > 0.0 { w } else { 0.0 }
            };
            let pairs = || nb.boundary.iter().zip(nb.boundary_w);
            let wsum: f32 = pairs().map(|(&s, &w)| weight(s as usize, w)).sum();
            if wsum > 0.0 {
                for (&s, &w) in pairs() {
                    let s = s as usize;
                    sink.add(s, dv * (-mass * weight(s, w) / wsum));
                }
            }
        });
    }
    std::mem::swap(&mut p.velocity, &mut st.v_tmp);
    debug_assert_finite("friction", "velocity", &p.velocity);
    diag.passes.friction += 1;
    diag.seconds.friction += t0.elapsed().as_secs_f64();
}

/// [`crate::SphSystems::Integration`]: wall contact ([`limit_wall_approach`], only for
/// CFL factors above [`CONTACT_CFL`]), positions,
/// escapes, non-finite values, statistics.
pub fn integration_pass(
    config: Res<SphConfig>,
    time_step: Res<SphTimeStep>,
    mut particles: ResMut<FluidParticles>,
    boundary: Res<BoundarySamples>,
    mut state: ResMut<SolverState>,
    mut diag: ResMut<SphDiagnostics>,
) {
    let t0 = Instant::now();
    let st = &mut *state;
    if !boundary.is_empty() && config.cfl > CONTACT_CFL {
        let geo = st.geometry();
        let p = &mut *particles;
        st.v_tmp.resize(p.len(), Vec3::ZERO);
        limit_wall_approach(
            StepView {
                lists: &st.lists,
                geo: &geo,
                dt: time_step.dt,
                rest_density: p.rest_density(),
            },
            CONTACT_GAP * config.spacing,
            &p.position,
            &p.velocity,
            &boundary,
            &mut st.v_tmp,
        );
        std::mem::swap(&mut p.velocity, &mut st.v_tmp);
    }
    let s = integrate_positions(&mut particles, &config, time_step.dt, &mut st.keep);
    debug_assert_finite("integration", "position", &particles.position);
    if s.nan_count > 0 {
        warn!(
            "bevy_viscous_sph: removed {} particles with non-finite position or velocity",
            s.nan_count
        );
    }
    st.max_speed = s.max_speed;
    let mut stats = st.pending;
    stats.dt = time_step.dt;
    stats.max_speed = s.max_speed;
    stats.kinetic_energy = s.kinetic_energy;
    stats.escaped = s.escaped;
    stats.nan_count += s.nan_count;
    diag.record(stats);
    diag.passes.integration += 1;
    diag.seconds.integration += t0.elapsed().as_secs_f64();
}
