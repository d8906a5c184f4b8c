//! Two-way coupling with bevy_rapier3d: floating and sinking boxes, Newton's third law, the
//! load on a tank, a kinematic paddle and a spinning cylinder, and a fast body.
//! `cargo test --release --test coupling -- --nocapture` prints the measured figures.

mod common;

use std::time::Duration;

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_rapier3d::prelude::*;
use bevy_viscous_sph::prelude::*;
use common::{FRAME, assert_clean, build_app_with_rapier, particles, start};

/// A rapier app with a closed tank `0..size` (spacing DX, `gravity`).
fn tank_only(size: Vec3, gravity: Vec3) -> App {
    tank_only_with(size, gravity, |_| {})
}

/// [`tank_only`] with the solver settings changed by `tweak`.
fn tank_only_with(size: Vec3, gravity: Vec3, tweak: impl FnOnce(&mut SphConfig)) -> App {
    let mut config = SphConfig {
        spacing: DX,
        gravity,
        domain: Domain::new(Vec3::ZERO, size),
        ..default()
    };
    tweak(&mut config);
    let mut app = build_app_with_rapier(config);
    app.world_mut()
        .spawn(StaticBoundary::tank(Vec3::ZERO, size));
    app
}

const G: Vec3 = Vec3::new(0.0, -9.81, 0.0);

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
    tank_app_with(depth, |_| {})
}

/// [`tank_app`] with the solver settings changed by `tweak`.
fn tank_app_with(depth: f32, tweak: impl FnOnce(&mut SphConfig)) -> (App, Entity) {
    let size = Vec3::new(0.96, 0.9, 0.96);
    let mut app = tank_only_with(size, G, tweak);
    // The tank reports its load.
    let tank = app
        .world_mut()
        .query_filtered::<Entity, With<StaticBoundary>>()
        .single(app.world())
        .unwrap();
    app.world_mut()
        .entity_mut(tank)
        .insert(FluidForces::default());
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
    for x in p.positions() {
        let near_wall = x.x < 0.12 || x.x > 0.84 || x.z < 0.12 || x.z > 0.84;
        if near_wall {
            let key = ((x.x / DX) as i32, (x.z / DX) as i32);
            let t = tops.entry(key).or_insert(f32::MIN);
            *t = t.max(x.y);
        }
    }
    tops.values().sum::<f32>() / tops.len() as f32 + 0.5 * DX
}

/// How a floating box ended: draft error against Archimedes, its speed (m/s), the tank
/// load's error against the weight of liquid and box, the handed-over force's difference
/// from the fluid's load (fractions of the box's weight), and the run's diagnostics.
struct Floating {
    draft_error: f32,
    speed: f32,
    load_error: f32,
    handed_error: f32,
    diagnostics: SphDiagnostics,
}

/// A box of density 0.5 ρ0 (0.48 × 0.24 × 0.48 m) released just above 0.42 m of liquid in
/// [`tank_app_with`]'s tank, after 4 s (160 frames); prints what it measured under `label`.
fn floating_light_box(label: &str, tweak: impl FnOnce(&mut SphConfig)) -> Floating {
    let (mut app, tank) = tank_app_with(0.42, tweak);
    let half = Vec3::new(0.24, 0.12, 0.24);
    let density = 0.5 * RHO;
    let body = spawn_box(&mut app, half, density, 0.42 - 0.5 * 0.24 + 0.01);
    let n = start(&mut app);
    run_frames(&mut app, 160);
    let w = app.world();
    let t = w.get::<Transform>(body).unwrap();
    let v = w.get::<Velocity>(body).unwrap();
    let p = w.resource::<FluidParticles>();
    let bottom = t.translation.y - half.y;
    // Draft from the liquid's volume (N·Δ³ at the rest density) and the tank's area:
    // level = (N·Δ³ + A_box·draft)/A_tank, with level = bottom + draft.
    let (a_tank, a_box) = (0.96 * 0.96, 4.0 * half.x * half.z);
    let volume = p.len() as f32 * DX * DX * DX;
    let draft = (volume / a_tank - bottom) / (1.0 - a_box / a_tank);
    // The same from the free surface seen near the walls (reported only: the top layer of
    // a resting SPH liquid sits a fraction of a spacing low).
    let draft_surface = surface_level(p) - bottom;
    let expected = 2.0 * half.y * density / RHO;
    let err = (draft - expected).abs() / expected;
    let box_mass = density * 8.0 * half.x * half.y * half.z;
    let weight = (n as f32 * RHO * DX * DX * DX + box_mass) * 9.81;
    let load = w.get::<FluidForces>(tank).unwrap().force;
    let load_err = (load.y + weight).abs() / weight;
    // What rapier receives is the fluid's load once the body is at rest (the added-mass
    // predictor only delays it).
    let handed = w.get::<ExternalForce>(body).unwrap().force;
    let fluid = w.get::<FluidForces>(body).unwrap().force;
    let handed_err = (handed - fluid).length() / (box_mass * 9.81);
    let d = common::diagnostics(&app);
    println!(
        "{label}: rapier receives {handed:?} N, the fluid's load {fluid:?} N (difference {:.3} % of the weight)",
        handed_err * 100.0
    );
    println!(
        "{label}: draft {draft:.4} m (Archimedes {expected:.4} m, error {:.2} %; from the surface {draft_surface:.4} m), speed {:.2e} m/s, tilt {:.2e} rad; tank load {:.1} N vs weight {weight:.1} N (error {:.2} %); {} steps, mean dt {:.2e} s, {} implicit",
        err * 100.0,
        v.linear.length(),
        t.rotation.angle_between(Quat::IDENTITY),
        -load.y,
        load_err * 100.0,
        d.steps,
        d.mean_dt(),
        d.passes.implicit_viscosity,
    );
    assert_clean(&app);
    Floating {
        draft_error: err,
        speed: v.linear.length(),
        load_error: load_err,
        handed_error: handed_err,
        diagnostics: d,
    }
}

impl Floating {
    /// Asserts the draft, speed (m/s), tank-load and handed-over-force bounds (fractions).
    fn assert_within(&self, draft: f32, speed: f32, load: f32, handed: f32) {
        assert!(
            self.draft_error < draft,
            "draft error {:.2} %",
            self.draft_error * 100.0
        );
        assert!(self.speed < speed, "box still moving at {} m/s", self.speed);
        assert!(
            self.load_error < load,
            "tank load error {:.2} %",
            self.load_error * 100.0
        );
        assert!(
            self.handed_error < handed,
            "handed-over force off by {:.3} % of the weight",
            self.handed_error * 100.0
        );
    }
}

/// A box of density 0.5 ρ0 floats with the draft Archimedes predicts (5 %) and comes to rest;
/// the tank then carries the weight of the liquid and the box (1 %).
#[test]
fn light_box_floats_at_the_archimedes_draft() {
    floating_light_box("floating box", |_| {}).assert_within(0.05, 0.01, 0.01, 0.005);
}

/// The same box at 2.8 times the liquid's explicit viscous step limit (1.8 ms): `max_dt` =
/// 5 ms with `PressureStart::ForceBalance`, where `Auto` goes implicit (above 2 times the
/// limit) and the implicit solve's right-hand side holds the carried pressure beside gravity,
/// so that no wall drag takes up the weight. Measured: draft +0.87 %, 1.2e-3 m/s, tank load
/// 0.00 %; asserted: draft 2 %, speed 5 mm/s, tank load 0.5 %, handed-over force 0.5 %.
/// With the ½ warm start the same run floats 11 % deep and bobs at 1e-2 m/s
/// (`docs/quiet_rest.md`, fourteenth and fifteenth sessions).
#[test]
fn light_box_rests_at_a_long_implicit_step_with_force_balance() {
    let f = floating_light_box("floating box, implicit at 5 ms, ForceBalance", |c| {
        c.pressure_start = PressureStart::ForceBalance;
        c.max_dt = 0.005;
    });
    let d = &f.diagnostics;
    assert_eq!(
        d.passes.implicit_viscosity, d.steps,
        "Auto goes implicit at every step"
    );
    assert!(
        d.mean_dt() > 0.004,
        "the step is {} s, not the long one",
        d.mean_dt()
    );
    f.assert_within(0.02, 0.005, 0.005, 0.005);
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
    let v = app.world().get::<Velocity>(body).unwrap().linear.length();
    println!(
        "heavy box: bottom at {bottom:.4} m ({:.2} Δ) after 3 s, speed {v:.2e} m/s",
        bottom / DX
    );
    // A film of one particle layer stays under the box (the resolution limit).
    assert!(
        bottom < DX,
        "the box did not reach the floor: bottom at {bottom}"
    );
    assert!(v < 0.01, "the box is still moving at {v} m/s");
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
            .velocities()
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
    for (x, v) in p.positions().iter().zip(p.velocities()) {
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
    for (x, v) in p.positions().iter().zip(p.velocities()) {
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

/// A light ball (0.3 ρ0) thrown into the liquid at 10 m/s: the coupling stays stable, no
/// particle centre ends more than Δ/4 inside it, and it comes back up to float.
#[test]
fn light_fast_ball_stays_stable() {
    let (mut app, _) = tank_app(0.36);
    let r = 0.09;
    let ball = app
        .world_mut()
        .spawn((
            RigidBody::Dynamic,
            Collider::ball(r),
            ColliderMassProperties::Density(0.3 * RHO),
            SphBoundary::default(),
            Velocity::linear(Vec3::new(0.0, -10.0, 0.0)),
            Transform::from_xyz(0.48, 0.36 + r + 0.02, 0.48),
        ))
        .id();
    start(&mut app);
    let mut deepest = f32::MAX;
    for _ in 0..80 {
        app.update();
        let y = app.world().get::<Transform>(ball).unwrap().translation.y;
        deepest = deepest.min(y);
    }
    let w = app.world();
    let c = w.get::<Transform>(ball).unwrap().translation;
    let pos = &w.resource::<FluidParticles>().positions();
    let inside = pos.iter().filter(|x| x.distance(c) < r).count();
    let nearest = pos.iter().map(|x| x.distance(c)).fold(f32::MAX, f32::min) - r;
    println!(
        "fast light ball: deepest centre {deepest:.3} m, centre after 2 s {:.3} m, {inside} particles inside, nearest particle {nearest:.4} m from the surface",
        c.y
    );
    // A particle is a blob of one spacing: its centre may touch the surface, not sink in.
    assert!(
        nearest > -0.25 * DX,
        "liquid {nearest} m inside the ball ({inside} particles)"
    );
    assert!(deepest < 0.3, "the ball did not enter the liquid");
    assert!(c.y > 0.3, "the light ball did not come back up: {}", c.y);
    assert_clean(&app);
}

/// A jet at 10 m/s against a fixed plate thinner than the particle spacing: nothing passes.
#[test]
fn jet_does_not_pass_a_thin_wall() {
    let mut app = tank_only(Vec3::new(1.2, 0.6, 0.6), Vec3::ZERO);
    // Plate normal to x, 1 cm thick (a third of the spacing), at x = 0.8.
    app.world_mut().spawn((
        RigidBody::Fixed,
        Collider::cuboid(0.005, 0.3, 0.3),
        SphBoundary::default(),
        Transform::from_xyz(0.8, 0.3, 0.3),
    ));
    let mut jet = FluidBlock::new(
        Vec3::new(0.1, 0.15, 0.15),
        Vec3::new(0.4, 0.45, 0.45),
        FluidMaterial::water(),
    );
    jet.velocity = Vec3::new(10.0, 0.0, 0.0);
    app.world_mut().spawn(jet);
    start(&mut app);
    run_frames(&mut app, 8);
    let p = particles(&app);
    let beyond = p.positions().iter().filter(|x| x.x > 0.8).count();
    let max_x = p.positions().iter().map(|x| x.x).fold(f32::MIN, f32::max);
    println!(
        "jet at 10 m/s: {beyond} particles beyond the plate, largest x {max_x:.3} m (plate at 0.8 m)"
    );
    assert_eq!(beyond, 0, "particles passed the plate");
    assert_clean(&app);
}

/// Liquid (a 0.3 × 0.12 × 0.3 m block of water) released on a 30° incline (gravity tilted)
/// in a 1.2 × 0.4 × 0.3 m channel whose floor `floor` spawns; returns the mean downhill
/// speed after 0.25 s and the number of eq. 18 passes that ran.
fn incline_speed(floor: impl FnOnce(&mut App, Vec3)) -> (f32, u64) {
    let size = Vec3::new(1.2, 0.4, 0.3);
    let angle = 30f32.to_radians();
    let config = SphConfig {
        spacing: DX,
        gravity: Vec3::new(angle.sin(), -angle.cos(), 0.0) * 9.81,
        domain: Domain::new(Vec3::new(0.0, -0.1, 0.0), size),
        ..default()
    };
    let mut app = build_app_with_rapier(config);
    floor(&mut app, size);
    app.world_mut().spawn(FluidBlock::new(
        Vec3::ZERO,
        Vec3::new(0.3, 0.12, 0.3),
        FluidMaterial::water(),
    ));
    start(&mut app);
    run_frames(&mut app, 10);
    let p = particles(&app);
    let speed = p.velocities().iter().map(|v| v.x).sum::<f32>() / p.len() as f32;
    (speed, common::diagnostics(&app).passes.artificial_viscosity)
}

/// Friction (the paper's experiment 2): liquid sliding down an incline moves slower over a
/// floor with μ = 0.6 than over one with μ = 0.
#[test]
fn friction_slows_liquid_on_an_incline() {
    let slide = |mu: f32| {
        incline_speed(|app, size| {
            app.world_mut()
                .spawn(StaticBoundary::tank(Vec3::ZERO, size).with_friction(mu));
        })
        .0
    };
    let (free, rough) = (slide(0.0), slide(0.6));
    println!(
        "incline: mean speed after 0.25 s {free:.3} m/s with μ = 0, {rough:.3} m/s with μ = 0.6"
    );
    assert!(
        rough < 0.8 * free,
        "friction does not slow the liquid: {rough} vs {free}"
    );
}

/// Bodies added, rescaled and removed at run time get, change and lose their samples; a shape
/// that cannot be sampled (a half-space) is skipped with a warning, never a panic.
#[test]
fn bodies_added_rescaled_and_removed_at_run_time() {
    let (mut app, _) = tank_app(0.15);
    start(&mut app);
    let count = |app: &App| {
        let s = app.world().resource::<BoundarySamples>();
        (s.len(), s.bodies().len())
    };
    let (n0, b0) = count(&app);
    let ball = app
        .world_mut()
        .spawn((
            RigidBody::Fixed,
            Collider::ball(0.1),
            SphBoundary::default(),
            Transform::from_xyz(0.48, 0.6, 0.48),
        ))
        .id();
    app.world_mut().spawn((
        RigidBody::Fixed,
        Collider::halfspace(Vec3::Y).unwrap(),
        SphBoundary::default(),
    ));
    run_frames(&mut app, 2);
    let (n1, b1) = count(&app);
    app.world_mut().entity_mut(ball).insert(Collider::ball(0.2));
    run_frames(&mut app, 2);
    let (n2, b2) = count(&app);
    app.world_mut().entity_mut(ball).despawn();
    run_frames(&mut app, 2);
    let (n3, b3) = count(&app);
    println!(
        "run-time bodies: samples {n0} → {n1} (ball r = 0.1) → {n2} (r = 0.2, ratio {:.2}) → {n3} (removed)",
        (n2 - n0) as f32 / (n1 - n0) as f32
    );
    assert_eq!(
        (b1, b2, b3),
        (b0 + 1, b0 + 1, b0),
        "bodies: the half-space must be skipped"
    );
    let ratio = (n2 - n0) as f32 / (n1 - n0) as f32;
    // Samples are drawn on the collider surface (then moved in): their number ∝ r².
    let expected = 4.0;
    assert!(
        (ratio / expected - 1.0).abs() < 0.15,
        "ratio {ratio} vs {expected}"
    );
    assert_eq!(n3, n0);
    assert_clean(&app);
}

/// A fixed collider that the game moves (its `Transform`) is felt where it is now: its samples
/// follow it, and the fluid it was moved into pushes on it. Fixed colliders' samples are
/// placed again and re-sorted only when they move, so this checks that a move is seen.
#[test]
fn a_fixed_collider_moved_by_the_game_is_felt_where_it_is_now() {
    let (mut app, _) = tank_app(0.3);
    start(&mut app);
    let ball = app
        .world_mut()
        .spawn((
            RigidBody::Fixed,
            Collider::ball(0.1),
            SphBoundary::default(),
            Transform::from_xyz(0.48, 0.7, 0.48),
        ))
        .id();
    let centre = |app: &App| {
        let s = app.world().resource::<BoundarySamples>();
        let b = s.bodies().iter().find(|b| b.entity == Some(ball)).unwrap();
        let x = &s.positions()[b.samples.clone()];
        x.iter().copied().sum::<Vec3>() / x.len() as f32
    };
    let force = |app: &App| app.world().get::<FluidForces>(ball).unwrap().force;
    run_frames(&mut app, 4);
    let (in_air, above) = (force(&app), centre(&app));
    let target = Vec3::new(0.48, 0.15, 0.48);
    app.world_mut()
        .get_mut::<Transform>(ball)
        .unwrap()
        .translation = target;
    run_frames(&mut app, 4);
    let (in_fluid, below) = (force(&app), centre(&app));
    println!(
        "fixed ball moved by the game: centre {above} → {below}, fluid force {in_air} → {in_fluid} N"
    );
    assert!(in_air.length() < 1e-3, "a ball in air feels {in_air} N");
    assert!(
        (above - Vec3::new(0.48, 0.7, 0.48)).length() < 0.01,
        "samples at {above}"
    );
    assert!(
        (below - target).length() < 0.01,
        "samples at {below}, not {target}"
    );
    assert!(
        in_fluid.length() > 1.0,
        "the ball moved into the fluid feels only {in_fluid} N"
    );
}

/// Eq. 18: a floor collider with boundary artificial viscosity δ > 0 slows liquid sliding
/// down an incline, and the pass runs only then.
#[test]
fn artificial_viscosity_slows_sliding_liquid() {
    let slide = |delta: f32| {
        incline_speed(|app, size| {
            // Tank walls at the sides (its floor lies below the collider floor).
            app.world_mut()
                .spawn(StaticBoundary::tank(Vec3::new(0.0, -0.1, 0.0), size));
            app.world_mut().spawn((
                RigidBody::Fixed,
                Collider::cuboid(0.6, 0.05, 0.15),
                SphBoundary {
                    artificial_viscosity: delta,
                    ..default()
                },
                Transform::from_xyz(0.6, -0.05, 0.15),
            ));
        })
    };
    let ((free, runs0), (damped, runs1)) = (slide(0.0), slide(0.5));
    println!(
        "artificial viscosity: mean speed after 0.25 s {free:.3} m/s with δ = 0, {damped:.3} m/s with δ = 0.5"
    );
    assert_eq!(runs0, 0, "the eq. 18 pass ran without δ");
    assert!(runs1 > 0);
    assert!(damped < 0.9 * free, "no effect: {damped} vs {free}");
}

/// Liquid resting on a rotating plate (kinematic, μ = 1) co-rotates with it.
#[test]
fn liquid_on_a_rotating_plate_co_rotates() {
    let mut app = tank_only(Vec3::new(0.96, 0.5, 0.96), G);
    let omega = 2.0;
    app.world_mut().spawn((
        RigidBody::KinematicVelocityBased,
        Collider::cylinder(0.02, 0.4),
        Velocity::angular(Vec3::new(0.0, omega, 0.0)),
        SphBoundary::with_friction(1.0),
        Transform::from_xyz(0.48, 0.1, 0.48),
    ));
    app.world_mut().spawn(FluidBlock::new(
        Vec3::new(0.33, 0.125, 0.33),
        Vec3::new(0.63, 0.2, 0.63),
        FluidMaterial::newtonian(RHO, NU),
    ));
    start(&mut app);
    run_frames(&mut app, 40);
    let p = particles(&app);
    let (mut spin, mut count) = (0.0f32, 0);
    for (x, v) in p.positions().iter().zip(p.velocities()) {
        let r = Vec3::new(x.x - 0.48, 0.0, x.z - 0.48);
        if r.length() > 0.05 && r.length() < 0.35 && x.y > 0.12 {
            spin += r.cross(*v).y / r.length_squared();
            count += 1;
        }
    }
    let spin = spin / count.max(1) as f32;
    println!(
        "rotating plate: liquid on it turns at {spin:.2} rad/s (plate {omega} rad/s, {count} particles)"
    );
    assert!(count > 100, "the liquid left the plate");
    assert!(spin > 0.5 * omega, "the liquid does not co-rotate: {spin}");
    assert_clean(&app);
}

/// Adhesion (the remark on eq. 17): liquid hanging under a ceiling plate with adhesion 1
/// stays partly attached, without adhesion it all falls; the pass runs only with adhesion.
#[test]
fn adhesion_holds_liquid_under_a_plate() {
    let hang = |adhesion: f32| {
        let mut app = tank_only(Vec3::new(0.6, 0.6, 0.3), G);
        // Plate from y = 0.45 to 0.51 across the tank; liquid just below it.
        app.world_mut().spawn((
            RigidBody::Fixed,
            Collider::cuboid(0.3, 0.03, 0.15),
            SphBoundary {
                adhesion,
                ..default()
            },
            Transform::from_xyz(0.3, 0.48, 0.15),
        ));
        app.world_mut().spawn(FluidBlock::new(
            Vec3::new(0.0, 0.39, 0.0),
            Vec3::new(0.6, 0.45, 0.3),
            FluidMaterial::water(),
        ));
        start(&mut app);
        run_frames(&mut app, 8);
        let p = particles(&app);
        let attached = p
            .positions()
            .iter()
            .filter(|x| x.y > 0.45 - 2.0 * DX)
            .count();
        (attached, common::diagnostics(&app).passes.adhesion, p.len())
    };
    let ((free, runs0, n), (held, runs1, _)) = (hang(0.0), hang(1.0));
    println!(
        "adhesion: {held} of {n} particles within 2Δ of the plate after 0.2 s with adhesion, {free} without"
    );
    assert_eq!(runs0, 0);
    assert!(runs1 > 0);
    assert!(
        free < n / 100,
        "without adhesion the liquid should fall: {free} of {n}"
    );
    assert!(
        held > n / 20,
        "adhesion does not hold the liquid: {held} of {n}"
    );
}

/// The handover holds with rapier in another timestep mode: rapier stepping every frame
/// (1/60 s, `TimestepMode::Variable` in `PostUpdate`) while the fluid runs in `FixedUpdate`
/// at 1/40 s (0 or 1 fluid step per frame). The light box still floats at its draft (5 %).
#[test]
fn floating_draft_with_rapier_variable_timestep() {
    let size = Vec3::new(0.96, 0.9, 0.96);
    let config = SphConfig {
        spacing: DX,
        domain: Domain::new(Vec3::ZERO, size),
        ..default()
    };
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, TransformPlugin))
        .insert_resource(config)
        .insert_resource(Time::<Fixed>::from_duration(Duration::from_secs_f64(FRAME)))
        .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(
            1.0 / 60.0,
        )))
        .insert_resource(TimestepMode::Variable {
            max_dt: 1.0 / 30.0,
            time_scale: 1.0,
            substeps: 1,
        })
        .add_plugins(RapierPhysicsPlugin::<NoUserData>::default())
        .add_plugins(SphPlugin::default());
    app.world_mut()
        .spawn(StaticBoundary::tank(Vec3::ZERO, size));
    app.world_mut().spawn((
        RigidBody::Fixed,
        Collider::cuboid(2.0, 0.1, 2.0),
        Transform::from_xyz(0.48, -0.1, 0.48),
    ));
    app.world_mut().spawn(FluidBlock::new(
        Vec3::ZERO,
        Vec3::new(size.x, 0.42, size.z),
        FluidMaterial::newtonian(RHO, NU),
    ));
    let half = Vec3::new(0.24, 0.12, 0.24);
    let body = spawn_box(&mut app, half, 0.5 * RHO, 0.42 - 0.12 + 0.01);
    start(&mut app);
    while common::diagnostics(&app).simulated_seconds < 4.0 {
        app.update();
    }
    let w = app.world();
    let t = w.get::<Transform>(body).unwrap();
    let v = w.get::<Velocity>(body).unwrap();
    let p = w.resource::<FluidParticles>();
    let bottom = t.translation.y - half.y;
    let (a_tank, a_box) = (0.96 * 0.96, 4.0 * half.x * half.z);
    let draft = (p.len() as f32 * DX * DX * DX / a_tank - bottom) / (1.0 - a_box / a_tank);
    let err = (draft - 0.12).abs() / 0.12;
    println!(
        "variable rapier step: draft {draft:.4} m (Archimedes 0.1200 m, error {:.2} %), speed {:.2e} m/s",
        err * 100.0,
        v.linear.length()
    );
    assert!(err < 0.05, "draft error {:.2} %", err * 100.0);
    assert!(v.linear.length() < 0.02);
    assert_clean(&app);
}

/// Gravity is gravity: a dynamic 500 kg/m³ box (an `SphBoundary`) dropped in air 1.1 m from a
/// pool falls at g (0.5 %), the plugin hands it no force at all while no fluid touches it,
/// and resting on a dry rapier floor it presses on it as hard as a twin box without the
/// plugin's boundary does (rapier's contact force event, 0.5 %; it reads 1.25 × m·g for both
/// at this step, rapier's own convention). A third box resting on its floor for 5.5 s (rapier
/// may let it sleep) is not predicted to move on: its samples stay within one frame of
/// gravity (g·frame), so the fluid's step is not cut by a body at rest.
#[test]
fn a_body_in_air_falls_at_g_and_rests_with_its_weight() {
    let size = Vec3::new(2.4, 2.0, 2.4);
    let mut app = tank_only(size, G);
    app.world_mut().spawn(FluidBlock::new(
        Vec3::ZERO,
        Vec3::new(0.6, 0.3, size.z),
        FluidMaterial::newtonian(RHO, NU),
    ));
    let half = 0.1;
    let density = 500.0;
    // Two dry rapier floors (not fluid boundaries), tops at y = 0.5, and a box above each:
    // one a fluid boundary, its twin not.
    let mut pairs = Vec::new();
    for (z, boundary) in [(0.4, true), (1.2, false), (2.0, true)] {
        let floor = app
            .world_mut()
            .spawn((
                RigidBody::Fixed,
                Collider::cuboid(0.3, 0.05, 0.3),
                Transform::from_xyz(1.8, 0.45, z),
            ))
            .id();
        let mut e = app.world_mut().spawn((
            RigidBody::Dynamic,
            Collider::cuboid(half, half, half),
            ColliderMassProperties::Density(density),
            ActiveEvents::CONTACT_FORCE_EVENTS,
            ContactForceEventThreshold(0.0),
            Transform::from_xyz(1.8, 1.5, z),
        ));
        if boundary {
            e.insert(SphBoundary::default());
        }
        if z < 2.0 {
            e.insert(Sleeping::disabled());
        }
        pairs.push((e.id(), floor));
    }
    let body = pairs[0].0;
    start(&mut app);
    let mut cursor = app
        .world()
        .resource::<Messages<ContactForceEvent>>()
        .get_cursor();
    let mut speeds = Vec::new();
    let mut largest_handed = 0.0f32;
    let mut contact = [Vec3::ZERO; 3];
    for _ in 0..60 {
        app.update();
        let w = app.world();
        speeds.push(w.get::<Velocity>(body).unwrap().linear);
        let ext = w.get::<ExternalForce>(body).unwrap();
        largest_handed = largest_handed.max(ext.force.length() + ext.torque.length());
        for e in cursor.read(w.resource::<Messages<ContactForceEvent>>()) {
            for (c, &(b, floor)) in contact.iter_mut().zip(&pairs) {
                if (e.collider1, e.collider2) == (b, floor) {
                    *c = e.total_force;
                } else if (e.collider1, e.collider2) == (floor, b) {
                    *c = -e.total_force;
                }
            }
        }
    }
    // Free fall over frames 2..10 (0.2 s, before the landing at about 0.43 s).
    let fall = (speeds[10].y - speeds[2].y) / (8.0 * FRAME as f32);
    let fall_err = (fall + 9.81).abs() / 9.81;
    let press_err = (contact[0].y - contact[1].y).abs() / contact[1].y.abs();
    let t = app.world().get::<Transform>(body).unwrap().translation;
    println!(
        "box in air: falls at {:.4} m/s² (g 9.81, error {:.3} %), largest handed force {largest_handed:.2e} N; resting at y {:.4} m, presses on the floor with {:.3} N (the twin without the plugin: {:.3} N, error {:.3} %)",
        -fall,
        fall_err * 100.0,
        t.y,
        -contact[0].y,
        -contact[1].y,
        press_err * 100.0
    );
    assert!(fall_err < 0.005, "the box falls at {fall} m/s²");
    assert_eq!(
        largest_handed, 0.0,
        "the plugin pushed a body no fluid touches"
    );
    assert!(
        (t.y - 0.6).abs() < 0.01,
        "the box is not resting on the floor: {t:?}"
    );
    assert!(contact[1].y.abs() > 0.0, "no contact force was read");
    assert!(
        press_err < 0.005,
        "the box presses with {:?} against {:?}",
        contact[0],
        contact[1]
    );
    // Within a frame a body is predicted with gravity but without rapier's contacts, so its
    // samples reach g·frame; rapier's next step puts it back. After rapier has let it fall
    // asleep (no more writes to its pose or velocity) that must still hold.
    run_frames(&mut app, 160);
    let sample_speed = app.world().resource::<BoundarySamples>().max_speed();
    let bound = 9.81 * FRAME as f32 * 1.01;
    println!(
        "after 5.5 s resting (rapier may let it sleep): fastest sample {sample_speed:.3} m/s (one frame of gravity: {:.3} m/s)",
        9.81 * FRAME
    );
    assert!(
        sample_speed < bound,
        "a resting body's samples move at {sample_speed} m/s"
    );
}

/// A sheet of very viscous liquid (ν = 10 m²/s, 0.15 m deep, periodic in x and z) released on
/// a 30° incline (gravity tilted) over a floor with Coulomb friction μ. At each of `times`
/// (s): the mean downhill speed, the mean downhill speed of the layer next to the floor, and
/// the floor's load (N).
fn sheet_on_incline(mu: f32, times: &[f64]) -> Vec<(f32, f32, Vec3)> {
    let size = Vec3::new(0.6, 0.5, 0.3);
    let angle = 30f32.to_radians();
    let config = SphConfig {
        spacing: DX,
        gravity: Vec3::new(angle.sin(), -angle.cos(), 0.0) * 9.81,
        domain: Domain::new(Vec3::ZERO, size).with_periodic(true, false, true),
        ..default()
    };
    let mut app = build_app_with_rapier(config);
    // Periodic in x and z, the tank is a floor and a ceiling.
    let floor = app
        .world_mut()
        .spawn((
            StaticBoundary::tank(Vec3::ZERO, size).with_friction(mu),
            FluidForces::default(),
        ))
        .id();
    app.world_mut().spawn(FluidBlock::new(
        Vec3::ZERO,
        Vec3::new(size.x, 0.15, size.z),
        FluidMaterial::newtonian(RHO, 10.0),
    ));
    start(&mut app);
    let mut out = Vec::new();
    for &t in times {
        common::run_until(&mut app, t);
        let p = particles(&app);
        let speed = p.velocities().iter().map(|v| v.x).sum::<f32>() / p.len() as f32;
        let bottom: Vec<f32> = p
            .positions()
            .iter()
            .zip(p.velocities())
            .filter(|(x, _)| x.y < DX)
            .map(|(_, v)| v.x)
            .collect();
        let slip = bottom.iter().sum::<f32>() / bottom.len() as f32;
        out.push((
            speed,
            slip,
            app.world().get::<FluidForces>(floor).unwrap().force,
        ));
    }
    assert_clean(&app);
    out
}

/// Coulomb friction is Coulomb friction (eq. 22): on a 30° incline (tan θ = 0.577) a viscous
/// sheet over a floor with μ = 0.9 is held: the layer on the floor does not slip (5 mm/s), the
/// sheet moves at 10 mm/s at most (a no-slip film of it creeps at 2.4 mm/s on average) and the
/// floor's tangential load is tan θ times its normal load (2 %). With μ = 0.3 it slides as a
/// block at a = g(sin θ − μ cos θ) = 2.356 m/s² (from 0.5 to 1 s, 5 %), the floor's tangential
/// load being μ times its normal one (5 %).
#[test]
fn coulomb_friction_holds_below_and_slides_above_the_friction_angle() {
    let angle = 30f32.to_radians();
    let held = sheet_on_incline(0.9, &[0.25, 1.0]);
    let slide = sheet_on_incline(0.3, &[0.5, 1.0]);
    let expected = 9.81 * (angle.sin() - 0.3 * angle.cos());
    let a = (slide[1].0 - slide[0].0) / 0.5;
    let ratio = |l: Vec3| -l.x / l.y;
    println!(
        "Coulomb incline (30°): μ = 0.9: mean {:.4} m/s at 0.25 s, {:.4} m/s at 1 s, floor layer {:.4} m/s, load ratio {:.3} (tan θ 0.577); μ = 0.3: mean {:.4} → {:.4} m/s from 0.5 to 1 s, a = {a:.3} m/s² (expected {expected:.3}, error {:.2} %), floor layer {:.4} m/s, load ratio {:.3} (μ 0.3)",
        held[0].0,
        held[1].0,
        held[1].1,
        ratio(held[1].2),
        slide[0].0,
        slide[1].0,
        (a - expected).abs() / expected * 100.0,
        slide[1].1,
        ratio(slide[1].2)
    );
    assert!(
        (ratio(held[1].2) - angle.tan()).abs() < 0.02 * angle.tan(),
        "tangential / normal floor load {} under the held sheet",
        ratio(held[1].2)
    );
    assert!(
        held[1].0.abs() < 0.05,
        "the held sheet moves at {} m/s",
        held[1].0
    );
    assert!(
        (a - expected).abs() < 0.2 * expected,
        "the sliding sheet accelerates at {a} m/s²"
    );
    assert!(
        (ratio(slide[1].2) - 0.3).abs() < 0.15 * 0.3,
        "tangential / normal floor load {} with μ = 0.3",
        ratio(slide[1].2)
    );
}

/// Every `SphBoundary` reports: a fixed plate (a rapier `Fixed` collider, nothing added but
/// `SphBoundary`) lying on the tank floor under 0.3 m of liquid has the required components
/// from its spawn, and its `FluidForces` carries the weight of the liquid above it,
/// ρ0·g·(depth − plate)·area (5 %; measured 3.3 % low).
#[test]
fn a_fixed_collider_reports_the_weight_of_the_liquid_above_it() {
    let (mut app, _) = tank_app(0.3);
    let half = Vec3::new(0.2, 0.02, 0.2);
    let plate = app
        .world_mut()
        .spawn((
            RigidBody::Fixed,
            Collider::cuboid(half.x, half.y, half.z),
            SphBoundary::default(),
            Transform::from_xyz(0.48, half.y, 0.48),
        ))
        .id();
    {
        let e = app.world().entity(plate);
        assert!(e.contains::<FluidForces>() && e.contains::<ExternalForce>());
        assert!(e.contains::<Velocity>() && e.contains::<ReadMassProperties>());
    }
    start(&mut app);
    run_frames(&mut app, 40);
    let load = app.world().get::<FluidForces>(plate).unwrap().force;
    let expected = RHO * 9.81 * (0.3 - 2.0 * half.y) * 4.0 * half.x * half.z;
    println!(
        "fixed plate under 0.3 m: load {load:?} N, expected {expected:.1} N downwards (error {:.1} %)",
        (-load.y - expected) / expected * 100.0
    );
    assert!(
        (-load.y - expected).abs() < 0.05 * expected,
        "the plate reports {load:?}"
    );
}
