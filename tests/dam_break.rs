//! A coarse dam break (Martin & Moyce geometry, a = 1.2 m, spacing 0.1 m): violent free-surface
//! flow keeps every particle finite and inside the tank, conserves the particle count and mass,
//! keeps the mean density error at the solver tolerance, and moves the surge front forward.

mod common;

use bevy::prelude::*;
use bevy_viscous_sph::prelude::*;
use common::*;

const A: f32 = 1.2;

#[test]
fn dam_break_stays_finite_and_conserves_mass() {
    let tank = Vec3::new(5.0 * A, 2.0 * A, A);
    let config = SphConfig {
        spacing: 0.1,
        domain: Domain::new(Vec3::ZERO, tank),
        ..default()
    };
    let mut app = build_app(config.clone());
    app.world_mut()
        .spawn(StaticBoundary::tank(Vec3::ZERO, tank));
    app.world_mut().spawn(FluidBlock::new(
        Vec3::ZERO,
        Vec3::new(A, 2.0 * A, A),
        FluidMaterial::water(),
    ));
    let n0 = start(&mut app);
    assert_eq!(n0, 12 * 24 * 12);
    let m0 = particles(&app).total_mass(&config);
    run_until(&mut app, 1.0);
    let p = particles(&app);
    let d = diagnostics(&app);
    let front = p.positions().iter().map(|x| x.x).fold(0.0f32, f32::max);
    println!(
        "front {front:.2} m, avg density error {:.3} %, max speed {:.2} m/s, steps {}",
        d.avg_density_error() * 100.0,
        d.max_speed,
        d.steps
    );
    assert_eq!(p.len(), n0);
    assert_eq!(p.total_mass(&config), m0);
    assert!(d.avg_density_error() <= 1.0e-3);
    // Martin & Moyce: at T = t·√(2g/a) ≈ 4.0 the front is near Z = x/a ≈ 4.9; it must at
    // least have left the column and not passed the far wall.
    assert!(
        front > 2.0 * A && front <= 5.0 * A + 0.2,
        "front at {front} m"
    );
    // The fastest a free fall from 2a can give is √(2g·2a) ≈ 6.9 m/s; splashes at the far wall
    // may double it, nothing physical exceeds four times.
    assert!(
        d.max_speed < 4.0 * (2.0 * 9.81 * 2.0 * A).sqrt(),
        "max speed {}",
        d.max_speed
    );
    assert_clean(&app);
}
