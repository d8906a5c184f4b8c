//! Two-way coupling with bevy_rapier3d: floating and sinking boxes, Newton's third law, the
//! load on a tank, a kinematic paddle and a spinning cylinder, and a fast body.
//! `cargo test --release --test coupling -- --nocapture` prints the measured figures.

mod common;

use std::time::Duration;

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_rapier3d::prelude::*;
use bevy_viscous_sph::prelude::*;
use common::{FRAME, assert_clean, particles, start};

/// Headless app with rapier stepping in the fixed schedule at the same step as the fluid.
fn rapier_app(config: SphConfig) -> App {
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, TransformPlugin))
        .insert_resource(config)
        .insert_resource(Time::<Fixed>::from_duration(Duration::from_secs_f64(FRAME)))
        .insert_resource(TimeUpdateStrategy::FixedTimesteps(1))
        .insert_resource(TimestepMode::Fixed {
            dt: FRAME as f32,
            substeps: 1,
        })
        .add_plugins(RapierPhysicsPlugin::<NoUserData>::default().in_fixed_schedule())
        .add_plugins(SphPlugin::default());
    app
}

fn run_frames(app: &mut App, n: usize) {
    for _ in 0..n {
        app.update();
    }
}

const DX: f32 = 0.03;
const RHO: f32 = 1000.0;
/// A viscous liquid, so that a floating body comes to rest in a few seconds.
const NU: f32 = 0.01;

/// Tank 0.96 × 0.9 × 0.96 m with `depth` of liquid, its walls reporting their load, and a
/// fixed rapier ground for bodies to rest on.
fn tank_app(depth: f32) -> (App, Entity) {
    let size = Vec3::new(0.96, 0.9, 0.96);
    let config = SphConfig {
        spacing: DX,
        domain: Domain::new(Vec3::ZERO, size),
        ..default()
    };
    let mut app = rapier_app(config);
    let tank = app
        .world_mut()
        .spawn((
            StaticBoundary::tank(Vec3::ZERO, size),
            FluidForces::default(),
        ))
        .id();
    app.world_mut().spawn((
        RigidBody::Fixed,
        Collider::cuboid(2.0, 0.1, 2.0),
        Transform::from_xyz(0.5 * size.x, -0.1, 0.5 * size.z),
    ));
    app.world_mut().spawn(FluidBlock::new(
        Vec3::ZERO,
        Vec3::new(size.x, depth, size.z),
        FluidMaterial::newtonian(RHO, NU),
    ));
    (app, tank)
}

/// A dynamic box of half extents `half` and density `density` with its bottom at `bottom`.
fn spawn_box(app: &mut App, half: Vec3, density: f32, bottom: f32) -> Entity {
    app.world_mut()
        .spawn((
            RigidBody::Dynamic,
            Collider::cuboid(half.x, half.y, half.z),
            ColliderMassProperties::Density(density),
            SphBoundary::default(),
            Sleeping::disabled(),
            Transform::from_xyz(0.48, bottom + half.y, 0.48),
        ))
        .id()
}

/// Free-surface height away from the body: the mean height of the top particle of the
/// columns near the tank walls, plus half a spacing.
fn surface_level(p: &FluidParticles) -> f32 {
    let mut tops = std::collections::HashMap::<(i32, i32), f32>::new();
    for x in &p.position {
        let near_wall = x.x < 0.12 || x.x > 0.84 || x.z < 0.12 || x.z > 0.84;
        if near_wall {
            let key = ((x.x / DX) as i32, (x.z / DX) as i32);
            let t = tops.entry(key).or_insert(f32::MIN);
            *t = t.max(x.y);
        }
    }
    tops.values().sum::<f32>() / tops.len() as f32 + 0.5 * DX
}

/// A box of density 0.5 ρ0 floats with the draft Archimedes predicts (5 %) and comes to rest;
/// the tank then carries the weight of the liquid and the box (1 %).
#[test]
fn light_box_floats_at_the_archimedes_draft() {
    let (mut app, tank) = tank_app(0.42);
    let half = Vec3::new(0.24, 0.12, 0.24);
    let density = 0.5 * RHO;
    let body = spawn_box(&mut app, half, density, 0.42 - 0.5 * 0.24 + 0.01);
    let n = start(&mut app);
    run_frames(&mut app, 160);
    let w = app.world();
    let t = w.get::<Transform>(body).unwrap();
    let v = w.get::<Velocity>(body).unwrap();
    let p = w.resource::<FluidParticles>();
    let level = surface_level(p);
    let draft = level - (t.translation.y - half.y);
    let expected = 2.0 * half.y * density / RHO;
    let err = (draft - expected).abs() / expected;
    let box_mass = density * 8.0 * half.x * half.y * half.z;
    let weight = (n as f32 * RHO * DX * DX * DX + box_mass) * 9.81;
    let load = w.get::<FluidForces>(tank).unwrap().force;
    let load_err = (load.y + weight).abs() / weight;
    println!(
        "floating box: draft {draft:.4} m (Archimedes {expected:.4} m, error {:.2} %), speed {:.2e} m/s, tilt {:.2e} rad; tank load {:.1} N vs weight {weight:.1} N (error {:.2} %)",
        err * 100.0,
        v.linear.length(),
        t.rotation.angle_between(Quat::IDENTITY),
        -load.y,
        load_err * 100.0
    );
    assert!(err < 0.05, "draft error {:.2} %", err * 100.0);
    assert!(
        v.linear.length() < 0.01,
        "box still moving at {:?}",
        v.linear
    );
    assert!(load_err < 0.01, "tank load error {:.2} %", load_err * 100.0);
    assert_clean(&app);
}

/// A box of density 2 ρ0 sinks to the floor.
#[test]
fn heavy_box_sinks_to_the_floor() {
    let (mut app, _) = tank_app(0.42);
    let half = Vec3::new(0.12, 0.09, 0.12);
    let body = spawn_box(&mut app, half, 2.0 * RHO, 0.3);
    start(&mut app);
    run_frames(&mut app, 120);
    let t = app.world().get::<Transform>(body).unwrap();
    let bottom = t.translation.y - half.y;
    println!("heavy box: bottom at {bottom:.4} m after 3 s");
    assert!(
        bottom < 0.02,
        "the box did not reach the floor: bottom at {bottom}"
    );
    assert_clean(&app);
}

/// Newton's third law: over a frame, the fluid's momentum changes by its weight plus minus
/// the load on all bodies (tank and box), to round-off.
#[test]
fn fluid_momentum_balances_the_body_loads() {
    let (mut app, tank) = tank_app(0.3);
    let half = Vec3::new(0.15, 0.09, 0.15);
    let body = spawn_box(&mut app, half, 0.6 * RHO, 0.32);
    let n = start(&mut app);
    run_frames(&mut app, 12);
    let momentum = |app: &App| -> Vec3 {
        let p = particles(app);
        let s = p
            .velocity
            .iter()
            .fold(bevy::math::DVec3::ZERO, |a, v| a + v.as_dvec3());
        (s * (RHO * DX * DX * DX) as f64).as_vec3()
    };
    let mut worst = 0.0f32;
    for _ in 0..8 {
        let (p0, t0) = (momentum(&app), common::diagnostics(&app).simulated_seconds);
        app.update();
        let (p1, t1) = (momentum(&app), common::diagnostics(&app).simulated_seconds);
        let dt = (t1 - t0) as f32;
        let w = app.world();
        let loads =
            w.get::<FluidForces>(tank).unwrap().force + w.get::<FluidForces>(body).unwrap().force;
        let weight = Vec3::new(0.0, -9.81, 0.0) * (n as f32 * RHO * DX * DX * DX);
        let residual = (p1 - p0) / dt - weight + loads;
        worst = worst.max(residual.length() / weight.length());
    }
    println!("third law: largest |dP/dt − W + Σ loads| / W over 8 frames = {worst:.2e}");
    assert!(worst < 1e-4, "momentum residual {worst}");
}

/// A kinematic paddle turning in resting liquid sets it moving, and the torque it reports
/// opposes its rotation.
#[test]
fn kinematic_paddle_stirs_and_feels_the_drag() {
    let (mut app, _) = tank_app(0.42);
    let omega = 3.0;
    let paddle = app
        .world_mut()
        .spawn((
            RigidBody::KinematicVelocityBased,
            Collider::cuboid(0.2, 0.2, 0.03),
            Velocity::angular(Vec3::new(0.0, omega, 0.0)),
            SphBoundary::default(),
            Transform::from_xyz(0.48, 0.3, 0.48),
        ))
        .id();
    start(&mut app);
    run_frames(&mut app, 20);
    let p = particles(&app);
    // Mean angular velocity of the liquid about the paddle axis, within 0.3 m of it.
    let (mut l, mut count) = (0.0f32, 0);
    for (x, v) in p.position.iter().zip(&p.velocity) {
        let r = Vec3::new(x.x - 0.48, 0.0, x.z - 0.48);
        if r.length() < 0.3 && r.length() > 0.05 {
            l += r.cross(*v).y / r.length_squared();
            count += 1;
        }
    }
    let spin = l / count as f32;
    let torque = app.world().get::<FluidForces>(paddle).unwrap().torque;
    println!("paddle: liquid spin {spin:.3} rad/s (paddle {omega} rad/s), torque {torque:?} N·m");
    assert!(
        spin > 0.1 * omega,
        "the liquid does not follow the paddle: {spin}"
    );
    assert!(
        torque.y < 0.0,
        "the drag torque must oppose the rotation: {torque:?}"
    );
    assert_clean(&app);
}

/// A spinning cylinder (no edges to push with) drags the liquid around through its surface
/// velocity ω × (x − x_cm) at world-space points.
#[test]
fn spinning_cylinder_drags_the_liquid() {
    let (mut app, _) = tank_app(0.42);
    let omega = 4.0;
    app.world_mut().spawn((
        RigidBody::KinematicVelocityBased,
        Collider::cylinder(0.3, 0.12),
        Velocity::angular(Vec3::new(0.0, omega, 0.0)),
        SphBoundary::default(),
        Transform::from_xyz(0.48, 0.3, 0.48),
    ));
    start(&mut app);
    run_frames(&mut app, 20);
    let p = particles(&app);
    let (mut s, mut count) = (0.0f32, 0);
    for (x, v) in p.position.iter().zip(&p.velocity) {
        let r = Vec3::new(x.x - 0.48, 0.0, x.z - 0.48);
        if r.length() > 0.12 && r.length() < 0.12 + 2.0 * DX && x.y < 0.35 {
            // Tangential speed in the sense of rotation, relative to the wall speed.
            s += Vec3::Y.cross(r.normalize()).dot(*v) / (omega * 0.12);
            count += 1;
        }
    }
    let ratio = s / count as f32;
    println!(
        "spinning cylinder: liquid within 2Δ moves at {:.0} % of the wall speed",
        ratio * 100.0
    );
    assert!(ratio > 0.2, "the liquid is not dragged around: {ratio}");
    assert_clean(&app);
}

#[test]
#[ignore]
fn debug_floating() {
    let (mut app, _tank) = tank_app(0.42);
    let half = Vec3::new(0.24, 0.12, 0.24);
    let body = spawn_box(&mut app, half, 0.5 * RHO, 0.42 - 0.12 + 0.01);
    for _ in 0..4 {
        app.update();
        let w = app.world();
        println!(
            "pre: n {} y {:.5} v {:?} sim {}",
            w.resource::<FluidParticles>().len(),
            w.get::<Transform>(body).unwrap().translation.y,
            w.get::<Velocity>(body).map(|v| v.linear),
            common::diagnostics(&app).simulated_seconds
        );
    }
    for f in 0..40 {
        app.update();
        let d = common::diagnostics(&app);
        let w = app.world();
        let t = w.get::<Transform>(body).unwrap();
        let v = w.get::<Velocity>(body).unwrap();
        let ff = w.get::<FluidForces>(body).unwrap();
        let mp = w.get::<ReadMassProperties>(body).unwrap().get().mass;
        let sb = w.resource::<BoundarySamples>();
        let bm = sb
            .bodies
            .iter()
            .find(|b| b.entity == Some(body))
            .unwrap()
            .motion
            .unwrap();
        println!(
            "frame {f}: steps {} box y {:.5} v {:.4} pred y {:.5} v {:.4} F {:.1} W {:.1} imp {:?} rot {:?} angvel {:?} com {:?}",
            d.steps,
            t.translation.y,
            v.linear.y,
            bm.translation.y,
            bm.linvel.y,
            ff.force.y,
            mp * 9.81,
            w.get::<ExternalForce>(body).unwrap(),
            t.rotation,
            v.angular,
            w.get::<ReadMassProperties>(body)
                .unwrap()
                .get()
                .local_center_of_mass
        );
    }
}

#[test]
#[ignore]
fn debug_rapier_alone() {
    let (mut app, _tank) = tank_app(0.12);
    let body = app
        .world_mut()
        .spawn((
            RigidBody::Dynamic,
            Collider::cuboid(0.1, 0.1, 0.1),
            Velocity::default(),
            ExternalImpulse::default(),
            Transform::from_xyz(0.48, 0.6, 0.48),
        ))
        .id();
    if std::env::var_os("WITH_SPH").is_some() {
        app.world_mut()
            .entity_mut(body)
            .insert(SphBoundary::default());
    }
    start(&mut app);
    for f in 0..10 {
        app.update();
        let w = app.world();
        let t = w.get::<Transform>(body).unwrap();
        let v = w.get::<Velocity>(body).unwrap();
        let sb = w.resource::<BoundarySamples>();
        let pred = sb
            .bodies
            .iter()
            .find(|b| b.entity == Some(body))
            .and_then(|b| b.motion)
            .map(|m| (m.translation.y, m.linvel.y));
        println!(
            "frame {f}: y {:.5} v {:.5} pred {pred:?} imp {:?}",
            t.translation.y,
            v.linear.y,
            w.get::<ExternalForce>(body).unwrap().force
        );
    }
}

#[test]
#[ignore]
fn debug_rapier_impulse() {
    let (mut app, _tank) = tank_app(0.12);
    let body = app
        .world_mut()
        .spawn((
            RigidBody::Dynamic,
            Collider::cuboid(0.1, 0.1, 0.1),
            ColliderMassProperties::Density(500.0),
            Velocity::default(),
            ExternalImpulse::default(),
            ReadMassProperties::default(),
            Transform::from_xyz(0.48, 0.6, 0.48),
        ))
        .id();
    app.add_systems(
        FixedUpdate,
        |mut q: Query<(&mut ExternalImpulse, &ReadMassProperties)>| {
            for (mut i, m) in &mut q {
                i.impulse += Vec3::Y * (m.get().mass * 9.81 * FRAME as f32);
            }
        },
    );
    for f in 0..8 {
        app.update();
        let w = app.world();
        let t = w.get::<Transform>(body).unwrap();
        let v = w.get::<Velocity>(body).unwrap();
        println!("frame {f}: y {:.5} v {:.5}", t.translation.y, v.linear.y);
    }
}
