//! Boundary systems: static solids sampled into [`BoundarySamples`] (frame), the boundary
//! friction of artificial viscosity (eq. 18) and Coulomb friction (eq. 22) in the substep.

use std::time::Instant;

use bevy::prelude::*;

use crate::boundary::artificial_viscosity::boundary_artificial_viscosity;
use crate::boundary::friction::{
    FrictionState, WallPush, bounded_friction, friction_reaction, wall_contacts,
};
use crate::boundary::{BodyKind, BoundarySamples, BoundarySampling, StaticBoundary};
use crate::config::{ConfigCheck, SphConfig};
use crate::density::{FluidView, StepView};
use crate::dfsph::state::SolverState;
use crate::diagnostics::{SphDiagnostics, debug_assert_finite};
use crate::fluid::FluidParticles;
use crate::schedule::SphTimeStep;

/// Marker: this [`StaticBoundary`] was sampled, into body `index` of [`BoundarySamples`] at the
/// time (`usize::MAX`: it could not be). Indices shift when bodies are removed: look a body up
/// with [`BoundarySamples::body_of`].
#[derive(Component, Clone, Copy, Debug)]
pub struct BoundarySampled {
    /// Index of the body in [`BoundarySamples::bodies`] at sampling time (`usize::MAX`: not
    /// sampled).
    pub index: usize,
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
                samples.bodies[index].lattice =
                    matches!(boundary.sampling, BoundarySampling::Lattice { .. });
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
    let step = StepView {
        lists: &st.lists,
        geo: &geo,
        dt,
        rest_density: p.rest_density(),
    };
    st.friction_wall_drag.resize(v.len(), Vec3::ZERO);
    let push = WallPush {
        kappa: &p.kappa,
        kappa_v: &p.kappa_v,
        drag: &st.friction_wall_drag,
        wall_kappa: &st.wall_kappa,
    };
    wall_contacts(
        step,
        &p.position,
        &push,
        &boundary,
        &mut st.friction_contact,
    );
    bounded_friction(
        step,
        &st.friction_contact,
        FrictionState {
            v,
            drag: &st.friction_wall_drag,
            grip: &p.wall_grip,
        },
        &mut st.v_tmp,
        &mut st.grip_tmp,
    );
    std::mem::swap(&mut p.wall_grip, &mut st.grip_tmp);
    friction_reaction(step, &boundary, v, &st.v_tmp, &mut st.loads);
    std::mem::swap(&mut p.velocity, &mut st.v_tmp);
    debug_assert_finite("friction", "velocity", &p.velocity);
    diag.passes.friction += 1;
    diag.seconds.friction += t0.elapsed().as_secs_f64();
}
