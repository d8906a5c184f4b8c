//! Boundary systems: static solids sampled into [`BoundarySamples`] (frame), the boundary
//! friction of artificial viscosity (eq. 18) and Coulomb friction (eq. 22) in the substep.

use std::time::Instant;

use bevy::prelude::*;

use crate::boundary::artificial_viscosity::boundary_artificial_viscosity;
use crate::boundary::friction::{WallContact, wall_friction};
use crate::boundary::{BodyKind, BoundarySamples, StaticBoundary};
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
