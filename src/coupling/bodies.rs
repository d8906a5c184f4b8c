//! Systems of the rapier coupling (the scheme is described in [`crate::coupling`]).

use bevy::math::{Quat, Vec3};
use bevy::prelude::*;
use bevy_rapier3d::prelude::{
    Collider, ColliderMassProperties, ExternalForce, GravityScale, RapierConfiguration,
    RapierContextSimulation, ReadMassProperties, RigidBody, Velocity,
};

use rayon::prelude::*;

use super::FluidForces;
use crate::boundary::collider::{POISSON_RADIUS, sample_shape};
use crate::boundary::sampling::local_volumes;
use crate::boundary::{BodyKind, BoundarySamples, SphBoundary};
use crate::config::SphConfig;
use crate::dfsph::state::SolverState;
use crate::diagnostics::SphDiagnostics;
use crate::fluid::FluidParticles;
use crate::schedule::SphTimeStep;

/// What a collider's samples were made from: its shape (pointer of rapier's shared shape)
/// and scale. A `Changed<Collider>` with the same key (rapier re-writing an equal scale) does
/// not resample.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct SampledCollider {
    shape: usize,
    scale: Vec3,
}

fn kind_of(body: Option<&RigidBody>) -> BodyKind {
    match body {
        Some(RigidBody::Dynamic) => BodyKind::Dynamic,
        Some(RigidBody::KinematicPositionBased | RigidBody::KinematicVelocityBased) => {
            BodyKind::Kinematic
        }
        Some(RigidBody::Fixed) | None => BodyKind::Static,
    }
}

/// Samples colliders whose [`SphBoundary`] is new or whose shape or scale changed, and drops
/// the samples of removed ones. A shape that cannot be sampled is logged with its entity
/// and left out. (`ExternalForce`, `Velocity`, `ReadMassProperties` and [`FluidForces`] come
/// with `SphBoundary` as required components.)
#[allow(clippy::type_complexity)]
pub fn sync_collider_boundaries(
    mut commands: Commands,
    config: Res<SphConfig>,
    check: Res<crate::config::ConfigCheck>,
    changed: Query<
        (
            Entity,
            &SphBoundary,
            &Collider,
            Option<&RigidBody>,
            Option<&Transform>,
            Option<&SampledCollider>,
            Option<&ColliderMassProperties>,
        ),
        Or<(Added<SphBoundary>, Changed<Collider>)>,
    >,
    mut removed: RemovedComponents<SphBoundary>,
    mut samples: ResMut<BoundarySamples>,
    mut diag: ResMut<SphDiagnostics>,
) {
    for entity in removed.read() {
        if let Some(i) = samples.body_of(entity) {
            samples.remove_body(i);
        }
    }
    if changed.is_empty() || !check.is_ok() {
        return;
    }
    let kernel = config.smoothing_kernel();
    for (entity, boundary, collider, body, transform, sampled, mass_props) in &changed {
        let key = SampledCollider {
            shape: std::sync::Arc::as_ptr(&collider.raw.0) as *const () as usize,
            scale: collider.scale(),
        };
        if sampled == Some(&key) && samples.body_of(entity).is_some() {
            continue;
        }
        if let Err(e) = boundary.validate() {
            warn!("bevy_viscous_sph: boundary {entity}: {e}");
            diag.error = Some(e);
            continue;
        }
        let radius = POISSON_RADIUS * config.spacing * boundary.spacing_factor;
        let points = match sample_shape(collider.raw.as_ref(), radius) {
            Ok(p) => p,
            Err(e) => {
                warn!("bevy_viscous_sph: the collider of {entity} cannot be sampled: {e}");
                if matches!(e, crate::boundary::collider::SampleError::TooLarge(_)) {
                    diag.error = Some(crate::SphError::Boundary(format!(
                        "the collider of {entity} cannot be sampled: {e}"
                    )));
                }
                commands.entity(entity).insert(key);
                continue;
            }
        };
        // The layer sits `inset` below the surface (see SphBoundary::inset).
        let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        for &(p, _) in &points {
            lo = lo.min(p);
            hi = hi.max(p);
        }
        let inset = (boundary.inset.max(0.0) * config.spacing).min(0.25 * (hi - lo).min_element());
        let points: Vec<(Vec3, Vec3)> = points
            .into_iter()
            .map(|(p, n)| (p - n * inset, n))
            .collect();
        let local: Vec<Vec3> = points.iter().map(|p| p.0).collect();
        let volumes = local_volumes(&local, &kernel);
        if let Some(i) = samples.body_of(entity) {
            samples.remove_body(i);
        }
        let kind = kind_of(body);
        let index = samples.add_body(
            Some(entity),
            kind,
            boundary.friction,
            points
                .iter()
                .zip(&volumes)
                .map(|(&(p, n), &v)| (p, n, v, inset)),
        );
        let t = transform.copied().unwrap_or_default();
        let b = &mut samples.bodies[index];
        let mut motion = crate::boundary::BodyMotion::at(t.translation, t.rotation);
        motion.volume = collider.raw.mass_properties(1.0).mass();
        // Rapier's ReadMassProperties reads 0 until its first step: start from the same
        // figures computed here, so that the first frame already feels the fluid.
        let props = match mass_props.copied().unwrap_or_default() {
            ColliderMassProperties::Density(d) => Some(collider.raw.mass_properties(d)),
            ColliderMassProperties::Mass(m) if motion.volume > 0.0 => {
                Some(collider.raw.mass_properties(m / motion.volume))
            }
            _ => None,
        };
        if let Some(p) = props {
            motion.mass = p.mass();
            motion.local_com = p.local_com;
            motion.principal_inertia = p.principal_inertia();
            motion.inertia_frame = p.principal_inertia_local_frame;
        }
        b.motion = Some(motion);
        b.report = true;
        b.artificial_viscosity = boundary.artificial_viscosity;
        b.adhesion = boundary.adhesion;
        b.temperature = boundary.temperature;
        samples.place_moving_bodies();
        commands.entity(entity).insert(key);
    }
}

/// Reads, once per frame, the pose, velocity and mass of every collider body from its
/// entity (see the scheme in [`crate::coupling`]): whenever rapier has stepped since the last
/// read (its simulation context changed), and otherwise for bodies whose `Transform` or
/// `Velocity` was written (the game moved them). A body at rest, whose pose rapier leaves
/// unchanged, is so read again too: its prediction (gravity without rapier's contacts) does
/// not carry on past rapier's step. A kinematic position-based body gets its velocity from
/// the change of pose since the last read.
#[allow(clippy::type_complexity)]
pub fn read_body_states(
    config: Res<SphConfig>,
    mut samples: ResMut<BoundarySamples>,
    bodies: Query<(
        &Transform,
        Option<Ref<Velocity>>,
        Option<&ReadMassProperties>,
        Option<&GravityScale>,
        Option<&RigidBody>,
        Has<FluidForces>,
    )>,
    reporting: Query<(), With<FluidForces>>,
    rapier: Query<&RapierConfiguration>,
    simulation: Query<Ref<RapierContextSimulation>>,
) {
    let gravity = rapier.iter().next().map_or(config.gravity, |c| c.gravity);
    let rapier_stepped = simulation.iter().any(|s| s.is_changed());
    let mut moved_any = false;
    for body in &mut samples.bodies {
        let (Some(entity), Some(m)) = (body.entity, body.motion.as_mut()) else {
            // A StaticBoundary: its load is reported when its entity asks for it.
            if let Some(e) = body.entity {
                body.report = reporting.contains(e);
            }
            continue;
        };
        let Ok((t, vel, mass, scale, rb, has_forces)) = bodies.get(entity) else {
            continue;
        };
        body.report = body.kind != BodyKind::Static || has_forces;
        if let Some(mp) = mass.map(|m| m.get()).filter(|p| p.mass > 0.0) {
            m.mass = mp.mass;
            m.local_com = mp.local_center_of_mass;
            m.principal_inertia = mp.principal_inertia;
            m.inertia_frame = mp.principal_inertia_local_frame;
        }
        m.gravity = if body.kind == BodyKind::Dynamic {
            gravity * scale.map_or(1.0, |s| s.0)
        } else {
            Vec3::ZERO
        };
        let moved = t.translation != m.read_translation || t.rotation != m.read_rotation;
        let vel_changed = vel.as_ref().is_some_and(|v| v.is_changed());
        let stepped = rapier_stepped && body.kind == BodyKind::Dynamic;
        if !(moved || vel_changed || stepped) {
            continue;
        }
        moved_any = true;
        match (body.kind, rb) {
            (BodyKind::Static, _) => {
                m.linvel = Vec3::ZERO;
                m.angvel = Vec3::ZERO;
            }
            (BodyKind::Kinematic, Some(RigidBody::KinematicPositionBased)) => {
                if m.elapsed > 0.0 && moved {
                    let old_com = m.read_translation + m.read_rotation * m.local_com;
                    let new_com = t.translation + t.rotation * m.local_com;
                    m.linvel = (new_com - old_com) / m.elapsed;
                    m.angvel = rotation_rate(m.read_rotation, t.rotation, m.elapsed);
                }
            }
            _ => {
                if let Some(v) = &vel {
                    m.linvel = v.linear;
                    m.angvel = v.angular;
                }
            }
        }
        if moved || stepped {
            m.translation = t.translation;
            m.rotation = t.rotation;
            m.read_translation = t.translation;
            m.read_rotation = t.rotation;
            m.elapsed = 0.0;
        }
    }
    if moved_any {
        samples.place_moving_bodies();
    }
}

/// Angular velocity that turns `from` into `to` in `dt` seconds (rad/s).
fn rotation_rate(from: Quat, to: Quat, dt: f32) -> Vec3 {
    let mut d = to * from.inverse();
    if d.w < 0.0 {
        d = -d;
    }
    let (axis, angle) = d.to_axis_angle();
    if angle.is_finite() && angle > 1e-9 {
        axis * (angle / dt)
    } else {
        Vec3::ZERO
    }
}

/// First system of [`crate::SphSystems::NeighbourSearch`]: puts the samples of moving bodies
/// at their pose for this substep.
pub fn place_bodies(mut samples: ResMut<BoundarySamples>) {
    samples.place_moving_bodies();
}

/// [`crate::SphSystems::Coupling`]: turns the step's pairwise reactions into each body's
/// force and torque (eq. 20–21), adds them to the impulse handed to rapier, and moves the
/// bodies on to the next substep: kinematic ones with their velocity, dynamic ones with
/// gravity and the handed-over load (symplectic Euler).
///
/// A dynamic body that fluid touches gets its load through an added-mass predictor
/// ([`added_mass_predictor`]); a body in air gets exactly the fluid's load (none).
pub fn coupling_pass(
    time_step: Res<SphTimeStep>,
    particles: Res<FluidParticles>,
    mut samples: ResMut<BoundarySamples>,
    mut state: ResMut<SolverState>,
    mut diag: ResMut<SphDiagnostics>,
) {
    let dt = time_step.dt;
    let rho0 = particles.rest_density();
    let state = &mut *state;
    state.loads.measure_wetting(&state.lists, &samples);
    let loads = &state.loads;
    for (b, body) in samples.bodies.iter_mut().enumerate() {
        let (f, t) = (
            loads.force.get(b).copied().unwrap_or_default().as_vec3(),
            loads.torque.get(b).copied().unwrap_or_default().as_vec3(),
        );
        body.force = f;
        body.torque = t;
        body.impulse += f * dt;
        body.angular_impulse += t * dt;
        body.impulse_time += dt;
        let (mut handed, mut handed_angular) = (f * dt, t * dt);
        if let Some(m) = body.motion.as_mut() {
            match body.kind {
                BodyKind::Dynamic => {
                    let wetted = loads.wetted.get(b).copied().unwrap_or(0.0);
                    let ratio = if m.mass > 0.0 {
                        0.5 * rho0 * m.volume * wetted / m.mass
                    } else {
                        0.0
                    };
                    let (force, torque) = added_mass_predictor(
                        ratio,
                        (f, t),
                        (body.handed_force, body.handed_torque),
                    );
                    handed = force * dt;
                    handed_angular = torque * dt;
                    body.handed_force = force;
                    body.handed_torque = torque;
                    m.linvel += m.gravity * dt;
                    m.apply_impulse(handed, handed_angular);
                    m.advance(dt);
                }
                BodyKind::Kinematic => m.advance(dt),
                BodyKind::Static => {}
            }
        }
        body.handed_impulse += handed;
        body.handed_angular_impulse += handed_angular;
    }
    diag.passes.coupling += 1;
}

/// The force and torque handed to a dynamic body in a substep, from the fluid's load `(f, t)`
/// and what was handed in the last substep `(f_last, t_last)`:
/// `f_n = (f + k·f_last) / (1 + k)` and the same for the torque, with `k = m_a / m`.
///
/// This is the artificial-added-mass partitioned scheme (Idelsohn et al. 2009, Förster et al.
/// 2007's analysis of the added-mass instability): the body's substep acceleration solves
/// `(m + m_a)·a_n = F_n + m·g + m_a·a_{n−1}` (angular: `(I + k·I)·α_n = τ_n + k·I·α_{n−1}`),
/// where `m·a − m·g` is what is handed over. The explicit exchange (`k = 0`) is unstable when
/// the fluid a substep accelerates outweighs the body (`m_A > m`); this one is stable for
/// `m_a > (m_A − m)/2`. With `m_a = ½ρ0·V·(wetted fraction of the body's samples)`, the added
/// mass of a sphere when the body is submerged, it acts only through the fluid in contact: a
/// body in air, or once the load is steady, receives exactly the fluid's load. In between the
/// handed-over impulse lags the fluid's; the difference telescopes: over any run
/// `Σ(f_n − F_n)·dt = k·(f_0 − f_N)·dt` for a constant `k` and step, so no momentum is lost.
/// Not in the paper, which leaves the time integration of the bodies to the rigid solver.
pub fn added_mass_predictor(
    k: f32,
    (f, t): (Vec3, Vec3),
    (f_last, t_last): (Vec3, Vec3),
) -> (Vec3, Vec3) {
    if k.is_finite() && k > 0.0 {
        let s = 1.0 / (1.0 + k);
        ((f + k * f_last) * s, (t + k * t_last) * s)
    } else {
        (f, t)
    }
}

/// After the frame's substeps: sets each dynamic body's share of `ExternalForce` to the
/// frame's average handed-over load (impulse ÷ simulated time; for a body in fluid the
/// added-mass-predicted share, see [`added_mass_predictor`]), which rapier integrates over its step like gravity, and
/// writes the fluid's average load into [`FluidForces`]. Only this plugin's
/// share is replaced: a force the game adds to `ExternalForce` is kept.
pub fn push_loads_to_rapier(
    mut samples: ResMut<BoundarySamples>,
    mut targets: Query<(Option<&mut ExternalForce>, Option<&mut FluidForces>)>,
) {
    for body in &mut samples.bodies {
        if body.impulse_time <= 0.0 {
            continue;
        }
        let force = body.impulse / body.impulse_time;
        let torque = body.angular_impulse / body.impulse_time;
        if let Some(Ok((external, forces))) = body.entity.map(|e| targets.get_mut(e)) {
            if let Some(mut f) = forces {
                f.force = force;
                f.torque = torque;
            }
            if body.kind == BodyKind::Dynamic
                && let Some(mut ext) = external
            {
                let force = body.handed_impulse / body.impulse_time;
                let torque = body.handed_angular_impulse / body.impulse_time;
                ext.force += force - body.applied_force;
                ext.torque += torque - body.applied_torque;
                body.applied_force = force;
                body.applied_torque = torque;
            }
        }
        body.impulse = Vec3::ZERO;
        body.angular_impulse = Vec3::ZERO;
        body.handed_impulse = Vec3::ZERO;
        body.handed_angular_impulse = Vec3::ZERO;
        body.impulse_time = 0.0;
    }
}

/// Removes fluid particles inside a collider boundary or less than half a spacing from its
/// surface, whenever fluid or a body was added: fluid spawned into a body (or a body into
/// fluid) would otherwise be blown out by the pressure solve in the first step.
pub fn carve_fluid_from_bodies(
    config: Res<SphConfig>,
    mut particles: ResMut<FluidParticles>,
    samples: Res<BoundarySamples>,
    colliders: Query<(&Collider, &Transform), With<SphBoundary>>,
    mut seen: Local<(usize, usize)>,
    mut keep: Local<Vec<bool>>,
) {
    let key = (particles.len(), samples.bodies.len());
    if key.0 <= seen.0 && key.1 == seen.1 {
        *seen = key;
        return;
    }
    let gap = 0.5 * config.spacing;
    keep.clear();
    keep.resize(particles.len(), true);
    for (collider, t) in &colliders {
        let inv = t.rotation.inverse();
        let shape = collider.raw.as_ref();
        let aabb = shape.compute_local_aabb();
        let (lo, hi) = (aabb.mins - gap, aabb.maxs + gap);
        particles
            .position
            .par_iter()
            .zip(keep.par_iter_mut())
            .for_each(|(&p, k)| {
                let local = inv * (p - t.translation);
                if *k && local.cmpge(lo).all() && local.cmple(hi).all() {
                    let proj = shape.project_local_point(local, false);
                    if proj.is_inside || proj.point.distance(local) < gap {
                        *k = false;
                    }
                }
            });
    }
    let removed = keep.iter().filter(|k| !**k).count();
    if removed > 0 {
        particles.retain(&keep);
        info!("bevy_viscous_sph: removed {removed} fluid particles inside collider boundaries");
    }
    *seen = (particles.len(), samples.bodies.len());
}
