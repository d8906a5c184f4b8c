//! Boxes and balls of several densities dropped into a tank of water: the light ones float at
//! their Archimedes draft, the heavy ones sink. Two-way coupling with bevy_rapier3d.
//!
//! `cargo run --release --example floating -- [--headless] [--seconds S] [--spacing M]
//! [--report PATH] [--screenshot PATH]`; the report lists every body (position, rotation,
//! velocities, fluid force and torque).

mod common;

use bevy::prelude::*;
use bevy_rapier3d::prelude::*;
use bevy_viscous_sph::prelude::*;
use common::Flags;

/// Tank inside (m) and water depth (m).
const TANK: Vec3 = Vec3::new(2.0, 1.2, 1.0);
const DEPTH: f32 = 0.5;
/// Water, a little more viscous than real water so that the bodies settle within seconds.
const NU: f32 = 1.0e-3;

/// (name, shape, density relative to water, x position)
const BODIES: [(&str, BodyShape, f32, f32); 6] = [
    (
        "box 0.3",
        BodyShape::Box(Vec3::new(0.12, 0.08, 0.12)),
        0.3,
        0.3,
    ),
    ("ball 0.5", BodyShape::Ball(0.1), 0.5, 0.62),
    (
        "box 0.5",
        BodyShape::Box(Vec3::new(0.12, 0.08, 0.12)),
        0.5,
        0.94,
    ),
    ("ball 0.8", BodyShape::Ball(0.1), 0.8, 1.26),
    (
        "box 1.5",
        BodyShape::Box(Vec3::new(0.1, 0.08, 0.1)),
        1.5,
        1.52,
    ),
    ("ball 2.0", BodyShape::Ball(0.08), 2.0, 1.78),
];

#[derive(Clone, Copy, Debug)]
enum BodyShape {
    Box(Vec3),
    Ball(f32),
}

/// The shape of a body, for drawing it.
#[derive(Component, Clone, Copy, Debug)]
struct Drawn(BodyShape);

fn spawn_scene(app: &mut App) {
    let world = app.world_mut();
    world.spawn((
        StaticBoundary::tank(Vec3::ZERO, TANK),
        FluidForces::default(),
    ));
    world.spawn(FluidBlock::new(
        Vec3::ZERO,
        Vec3::new(TANK.x, DEPTH, TANK.z),
        FluidMaterial::newtonian(1000.0, NU),
    ));
    // Rapier's floor (the bodies' contact with the tank floor; the fluid sees the tank).
    world.spawn((
        RigidBody::Fixed,
        Collider::cuboid(TANK.x, 0.1, TANK.z),
        Transform::from_xyz(0.5 * TANK.x, -0.1, 0.5 * TANK.z),
    ));
    for (name, shape, density, x) in BODIES {
        let collider = match shape {
            BodyShape::Box(h) => Collider::cuboid(h.x, h.y, h.z),
            BodyShape::Ball(r) => Collider::ball(r),
        };
        world.spawn((
            Name::new(name),
            RigidBody::Dynamic,
            collider,
            ColliderMassProperties::Density(1000.0 * density),
            SphBoundary::default(),
            Drawn(shape),
            Transform::from_xyz(x, DEPTH + 0.2, 0.5 * TANK.z),
        ));
    }
}

fn main() {
    let flags = match Flags::parse(4.0) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    let config = SphConfig {
        spacing: flags.spacing.unwrap_or(0.04),
        domain: Domain::new(Vec3::ZERO, TANK),
        ..default()
    };
    let mut app = if flags.headless {
        common::headless_app(config)
    } else {
        {
            let mut app = common::window::windowed_app(
                config,
                &flags,
                "floating",
                Vec3::new(0.5 * TANK.x, 0.3, 0.5 * TANK.z),
                2.6,
            );
            app.add_systems(Update, draw_bodies);
            app
        }
    };
    spawn_scene(&mut app);
    if flags.headless {
        common::run_headless(app, "floating", &flags);
    } else {
        app.run();
    }
}

/// Gives each new body a mesh (windowed runs).
fn draw_bodies(
    mut commands: Commands,
    new: Query<(Entity, &Drawn), Without<Mesh3d>>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    for (e, d) in &new {
        let mesh = match d.0 {
            BodyShape::Box(h) => meshes.add(Cuboid::new(2.0 * h.x, 2.0 * h.y, 2.0 * h.z)),
            BodyShape::Ball(r) => meshes.add(Sphere::new(r)),
        };
        commands.entity(e).insert((
            Mesh3d(mesh),
            MeshMaterial3d(materials.add(StandardMaterial {
                base_color: Color::srgb(0.85, 0.55, 0.2),
                perceptual_roughness: 0.6,
                ..default()
            })),
        ));
    }
}
