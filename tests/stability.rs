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
    let cases: [(&str, SphConfig); 5] = [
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
        (
            "pressure_relaxation",
            SphConfig {
                pressure_relaxation: 0.0,
                ..default()
            },
        ),
        (
            "pressure_relaxation",
            SphConfig {
                pressure_relaxation: 1.5,
                ..default()
            },
        ),
    ];
    for (field, config) in cases {
        let e = config.validate().expect_err(field);
        assert!(e.to_string().contains(field), "{field}: {e}");
    }
}

/// A blob of 1000 water particles started 10 % closer than its spacing (ρ ≈ 1.37 ρ0 inside),
/// without gravity: the density solve removes at most `max_density_correction` (5 %) of a
/// particle's existing compression per step, so its error counts at most that much of it and
/// reads near 0, while the uncapped error reports the whole. After the first frame (5 steps of
/// 5 ms) the largest uncapped error is what is left of the compression, about 0.37 − 5 × 0.05;
/// the mean over those steps is 0.1. For the same blob at its spacing (no particle more than
/// 5 % compressed), resting on the floor of a tank under gravity for 40 steps, the two
/// figures are identical.
#[test]
fn the_uncapped_density_error_reports_the_whole_compression() {
    for squeeze in [0.9f32, 1.0] {
        let dx = 0.1;
        let squeezed = squeeze < 1.0;
        let tank = Vec3::new(1.0, 1.5, 1.0);
        let config = SphConfig {
            spacing: dx,
            gravity: if squeezed {
                Vec3::ZERO
            } else {
                -9.81 * Vec3::Y
            },
            domain: Domain::new(Vec3::ZERO, if squeezed { Vec3::splat(3.0) } else { tank }),
            ..default()
        };
        let corner = Vec3::splat(if squeezed { 1.0 } else { 0.5 * dx });
        let mut app = bevy_viscous_sph::testing::headless_app(config);
        if !squeezed {
            app.world_mut()
                .spawn(StaticBoundary::tank(Vec3::ZERO, tank));
        }
        {
            let mut p = app.world_mut().resource_mut::<FluidParticles>();
            let m = p.add_material(FluidMaterial::water()).unwrap();
            for i in 0..10 {
                for j in 0..10 {
                    for k in 0..10 {
                        let at = Vec3::new(i as f32, j as f32, k as f32) * (squeeze * dx);
                        p.push(corner + at, Vec3::ZERO, m).unwrap();
                    }
                }
            }
        }
        while app.world().resource::<SphDiagnostics>().steps < if squeezed { 1 } else { 40 } {
            app.update();
        }
        let d = app.world().resource::<SphDiagnostics>().clone();
        let last = d.last;
        println!(
            "squeeze {squeeze}, {} steps: last step's error {:.4} (max {:.4}), uncapped {:.4} \
             (max {:.4}); mean over the steps {:.4}, uncapped {:.4}",
            d.steps,
            last.avg_density_error,
            last.max_density_error,
            last.avg_density_error_uncapped,
            last.max_density_error_uncapped,
            d.avg_density_error(),
            d.avg_density_error_uncapped()
        );
        assert_eq!(d.nan_count + d.escaped, 0);
        if squeezed {
            assert_eq!(d.steps, 5);
            let left = (1.0 / 0.729 - 1.0) - 5.0 * 0.05;
            assert!(
                (last.max_density_error_uncapped - left).abs() < 0.02,
                "{last:?} against {left}"
            );
            assert!(last.max_density_error < 0.01, "{last:?}");
            assert!(d.avg_density_error_uncapped() > 0.05, "{d:?}");
            assert!(d.avg_density_error_uncapped() > 20.0 * d.avg_density_error());
        } else {
            assert!(d.avg_density_error() > 1.0e-5 && d.max_density_error_uncapped < 0.05);
            assert_eq!(d.sum_avg_density_error_uncapped, d.sum_avg_density_error);
            assert_eq!(d.max_density_error_uncapped, d.max_density_error);
        }
    }
}
