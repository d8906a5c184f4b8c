//! The stability suite (`examples/stability_suite`): every stiff and extreme case meets every
//! criterion (no non-finite value, no escape, nothing inside a solid, speed below 10·√(2gH),
//! no energy gain without a source beyond 5 %, mean density error ≤ 1.5 θ, no solve on its
//! iteration cap, and the case's own check). Also: a non-finite value written between steps
//! is removed before it can spread, and the new parameters are validated.

#[path = "../examples/stability_suite/mod.rs"]
mod stability_suite;

use bevy::prelude::*;
use bevy_viscous_sph::prelude::*;

#[test]
fn every_stability_case_passes() {
    let outcomes = stability_suite::run_all(&[], |o| {
        println!(
            "{:16} {:5.1} s {:?} {}",
            o.key, o.wall_seconds, o.failures, o.check
        )
    });
    println!("{}", stability_suite::table(&outcomes));
    assert_eq!(outcomes.len(), stability_suite::case_list().len());
    let failed: Vec<_> = outcomes
        .iter()
        .filter(|o| !o.passed())
        .map(|o| format!("{}: {}", o.key, o.failures.join("; ")))
        .collect();
    assert!(failed.is_empty(), "failed cases: {failed:#?}");
}

/// A NaN velocity written into one particle between frames is removed at the next step's
/// start (counted in `nan_count`) and reaches no neighbour; a particle moved outside the
/// domain between frames escapes (counted in `escaped`).
#[test]
fn a_non_finite_value_does_not_spread() {
    let mut s = stability_suite::build("nu_1e-2");
    s.app.update();
    s.app.update();
    let n = s.app.world().resource::<FluidParticles>().len();
    assert!(n > 100);
    s.app
        .world_mut()
        .resource_mut::<FluidParticles>()
        .velocities_mut()[n / 2] = Vec3::NAN;
    for _ in 0..10 {
        s.app.update();
    }
    let w = s.app.world();
    let p = w.resource::<FluidParticles>();
    let d = w.resource::<SphDiagnostics>();
    assert_eq!(p.len(), n - 1, "exactly the broken particle is removed");
    assert_eq!(d.nan_count, 1);
    assert!(p.velocities().iter().all(|v| v.is_finite()));
    assert!(p.positions().iter().all(|x| x.is_finite()));
    assert!(p.pressures().iter().all(|x| x.is_finite()));
    // A particle moved by hand outside the domain escapes at the next step.
    let (escaped, outside) = (d.escaped, w.resource::<SphConfig>().domain.max + 1.0);
    s.app
        .world_mut()
        .resource_mut::<FluidParticles>()
        .positions_mut()[0] = outside;
    s.app.update();
    let w = s.app.world();
    assert_eq!(w.resource::<FluidParticles>().len(), n - 2);
    assert_eq!(w.resource::<SphDiagnostics>().escaped, escaped + 1);
}

#[test]
fn stiff_case_parameters_are_validated() {
    let cases: [(&str, SphConfig); 3] = [
        (
            "viscosity_tolerance",
            SphConfig {
                viscosity_tolerance: f32::NAN,
                ..default()
            },
        ),
        (
            "max_viscosity_iterations",
            SphConfig {
                max_viscosity_iterations: 0,
                ..default()
            },
        ),
        (
            "max_density_correction",
            SphConfig {
                max_density_correction: -0.1,
                ..default()
            },
        ),
    ];
    for (field, config) in cases {
        let e = config.validate().expect_err(field);
        assert!(e.to_string().contains(field), "{field}: {e}");
    }
}
