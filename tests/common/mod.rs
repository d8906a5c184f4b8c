//! Shared headless app for the integration tests: MinimalPlugins, TransformPlugin, the
//! fluid plugin in FixedUpdate, and exact fixed steps per `app.update()`.
#![allow(dead_code)]

use bevy::prelude::*;
use bevy_viscous_sph::prelude::*;

#[allow(unused_imports)]
pub use bevy_viscous_sph::testing::{
    FRAME, headless_app as build_app, headless_app_with_rapier as build_app_with_rapier,
};

/// The channel suite's Cross fluid: ν0 = 2e-6, ν∞ = 2e-7 m²/s, I = 10 s, n = 0.5.
pub const SUITE_CROSS: CrossModel = CrossModel {
    nu0: 2.0e-6,
    nu_inf: 2.0e-7,
    i: 10.0,
    n: 0.5,
};

/// [`SUITE_CROSS`] at ρ0 = 1000 kg/m³, without a thermal model.
pub fn suite_cross_material() -> FluidMaterial {
    FluidMaterial {
        rest_density: 1000.0,
        rheology: SUITE_CROSS,
        thermal: None,
    }
}

/// Updates until the fluid has simulated at least `seconds` in total
/// ([`bevy_viscous_sph::testing::run_until`]); panics if it stops advancing.
pub fn run_until(app: &mut App, seconds: f64) {
    if let Err(e) = bevy_viscous_sph::testing::run_until(app, seconds) {
        panic!("the fluid does not advance: {e}");
    }
}

/// Updates until the plugin has spawned the scene's particles (FixedUpdate does not run in
/// the very first frame); returns the particle count.
pub fn start(app: &mut App) -> usize {
    for _ in 0..10 {
        app.update();
        let n = app.world().resource::<FluidParticles>().len();
        if n > 0 {
            return n;
        }
    }
    panic!("no particle was spawned");
}

pub fn diagnostics(app: &App) -> SphDiagnostics {
    app.world().resource::<SphDiagnostics>().clone()
}

pub fn particles(app: &App) -> FluidParticles {
    app.world().resource::<FluidParticles>().clone()
}

/// Asserts that nothing went non-finite and nothing escaped.
pub fn assert_clean(app: &App) {
    let d = diagnostics(app);
    assert_eq!(d.nan_count, 0, "non-finite values appeared");
    assert_eq!(d.escaped, 0, "particles escaped");
    assert!(d.error.is_none(), "error: {:?}", d.error);
    let p = particles(app);
    assert!(p.positions().iter().all(|x| x.is_finite()));
    assert!(p.velocities().iter().all(|v| v.is_finite()));
    assert!(p.densities().iter().all(|r| r.is_finite()));
}

/// [`PlaneChannel`](bevy_viscous_sph::testing::PlaneChannel) of `material`, `across`
/// particles over the width `l` (m), driven by `force` (m/s²), in the no-rapier harness.
pub fn channel_app(material: FluidMaterial, l: f32, across: u32, force: f32) -> App {
    channel_app_with(material, l, across, force, |_| {})
}

/// [`channel_app`] with the config adjusted by `tweak` (by default the viscosity is explicit,
/// so the start-up transient is resolved; the tests of the implicit solve change that).
pub fn channel_app_with(
    material: FluidMaterial,
    l: f32,
    across: u32,
    force: f32,
    tweak: impl FnOnce(&mut SphConfig),
) -> App {
    let channel = bevy_viscous_sph::testing::PlaneChannel {
        material,
        width: l,
        across,
        force,
        top_speed: 0.0,
    };
    let mut config = channel.config();
    tweak(&mut config);
    let mut app = build_app(config);
    channel.spawn(&mut app);
    app
}

/// Mean x-velocity of the particles in the layer nearest height `y`, and that layer's mean y.
pub fn layer_velocity(p: &FluidParticles, y: f32, dx: f32) -> (f32, f32) {
    let (mut s, mut sy, mut n) = (0.0f64, 0.0f64, 0);
    for (x, v) in p.positions().iter().zip(p.velocities()) {
        if (x.y - y).abs() < 0.5 * dx {
            s += v.x as f64;
            sy += x.y as f64;
            n += 1;
        }
    }
    assert!(n > 0, "no particle near y = {y}");
    ((s / n as f64) as f32, (sy / n as f64) as f32)
}

/// A small dam break: a 0.6 × 0.6 × 0.3 m tank (Δ = 0.05 m, walls with Coulomb `friction`)
/// with a 0.3 × 0.4 × 0.3 m block of `material` in its corner.
pub fn small_dam_break(material: FluidMaterial, friction: f32) -> App {
    let tank = Vec3::new(0.6, 0.6, 0.3);
    let config = SphConfig {
        spacing: 0.05,
        domain: Domain::new(Vec3::ZERO, tank),
        ..default()
    };
    let mut app = build_app(config);
    app.world_mut()
        .spawn(StaticBoundary::tank(Vec3::ZERO, tank).with_friction(friction));
    app.world_mut().spawn(FluidBlock::new(
        Vec3::ZERO,
        Vec3::new(0.3, 0.4, 0.3),
        material,
    ));
    app
}
