//! Implicit viscosity (conjugate gradients, backward Euler): agreement with the explicit path
//! where both are stable, and correct steady states at steps far beyond the explicit limit.

mod common;

use bevy::prelude::App;
use bevy_viscous_sph::prelude::*;
use bevy_viscous_sph::reference;
use common::*;

const L: f32 = 1.0e-3;
const NU: f32 = 1.0e-6;
const F: f32 = 2.0e-4;
const ACROSS: u32 = 10;

fn layers(app: &App) -> Vec<(f32, f32)> {
    let dx = L / ACROSS as f32;
    let p = particles(app);
    (0..ACROSS / 2)
        .map(|k| layer_velocity(&p, (k as f32 + 0.5) * dx, dx))
        .collect()
}

/// Same channel, same time step (the explicit limit C·h²/ν, C = 0.02): explicit and implicit
/// layer velocities at t = 0.225 s (mid start-up) agree within 0.5 % of u_max, and the
/// implicit run is within 2 % of the Morris series.
#[test]
fn implicit_matches_explicit_on_poiseuille() {
    let u_max = F * L * L / (8.0 * NU);
    let run = |solver: ViscositySolver| {
        let mut app = channel_app_with(FluidMaterial::newtonian(1000.0, NU), L, ACROSS, F, |c| {
            c.viscosity_solver = solver;
            let h = c.support_radius();
            c.max_dt = c.viscous_dt_factor * h * h / NU;
        });
        start(&mut app);
        run_until(&mut app, 0.225);
        assert_clean(&app);
        let d = diagnostics(&app);
        (layers(&app), d)
    };
    let (explicit, de) = run(ViscositySolver::Explicit);
    let (implicit, di) = run(ViscositySolver::Implicit);
    assert_eq!(de.passes.implicit_viscosity, 0);
    assert_eq!(di.passes.implicit_viscosity, di.steps);
    let t = di.simulated_seconds;
    for ((ue, y), (ui, _)) in explicit.iter().zip(&implicit) {
        let series =
            reference::poiseuille_start_up(*y as f64, t, F as f64, L as f64, NU as f64) as f32;
        let diff = (ue - ui).abs() / u_max;
        let err = (ui - series).abs() / u_max;
        println!(
            "y = {y:.2e}: explicit {ue:.4e}, implicit {ui:.4e} ({:.3} % apart), series {series:.4e} ({:.2} %)",
            diff * 100.0,
            err * 100.0
        );
        assert!(diff < 0.005, "y = {y}: explicit {ue} vs implicit {ui}");
        assert!(err < 0.02, "y = {y}: implicit {ui} vs series {series}");
    }
    println!(
        "steps {} / {}, mean CG iterations {:.1}",
        de.steps,
        di.steps,
        di.avg_viscosity_iterations()
    );
}

/// Auto with the test app's 1/40 s frames: every step is implicit at 31× the explicit
/// limit; at t = 1.5 s (steady) the profile is within 0.1 % of u_max of the explicit run's
/// steady profile (the same discrete steady state) and within 2.5 % of F/(2ν)·y(L − y) (10
/// across carries 1.2–1.95 % of discretisation error, explicit or implicit; 20 across is the
/// core test's 2 %).
#[test]
fn implicit_poiseuille_at_large_steps_reaches_steady_state() {
    let u_max = F * L * L / (8.0 * NU);
    let run = |solver| {
        let mut app = channel_app_with(FluidMaterial::newtonian(1000.0, NU), L, ACROSS, F, |c| {
            c.viscosity_solver = solver
        });
        start(&mut app);
        run_until(&mut app, 1.5);
        assert_clean(&app);
        (layers(&app), diagnostics(&app))
    };
    let (implicit, d) = run(ViscositySolver::Auto);
    let (explicit, de) = run(ViscositySolver::Explicit);
    let h = 2.0 * L / ACROSS as f32;
    let explicit_limit = 0.02 * h * h / NU;
    let mean_dt = d.simulated_seconds as f32 / d.steps as f32;
    println!(
        "steps {} (explicit {}), mean dt {mean_dt:.2e} s = {:.0}× the explicit limit, mean CG iterations {:.1}",
        d.steps,
        de.steps,
        mean_dt / explicit_limit,
        d.avg_viscosity_iterations()
    );
    assert_eq!(d.passes.implicit_viscosity, d.steps);
    assert!(mean_dt > 20.0 * explicit_limit);
    for ((u, y), (ue, _)) in implicit.into_iter().zip(explicit) {
        let steady = F / (2.0 * NU) * y * (L - y);
        let err = (u - steady).abs() / u_max;
        let diff = (u - ue).abs() / u_max;
        println!(
            "y = {y:.2e}: u = {u:.4e}, steady {steady:.4e} ({:.2} %), explicit {ue:.4e} ({:.3} % apart)",
            err * 100.0,
            diff * 100.0
        );
        assert!(err < 0.025, "y = {y}: {u} vs {steady}");
        assert!(diff < 0.001, "y = {y}: implicit {u} vs explicit {ue}");
    }
}

/// Cross model (the core test's parameters) solved implicitly at the frame step: the steady
/// profile within 2 % of the 1D reference maximum at t = 1.5 s.
#[test]
fn implicit_cross_poiseuille_matches_reference() {
    let model = CrossModel {
        nu0: 2.0e-6,
        nu_inf: 2.0e-7,
        i: 10.0,
        n: 0.5,
    };
    let material = FluidMaterial {
        rest_density: 1000.0,
        rheology: model,
        thermal: None,
    };
    let mut app = channel_app_with(material, L, ACROSS, F, |c| {
        c.viscosity_solver = ViscositySolver::Implicit
    });
    start(&mut app);
    run_until(&mut app, 1.5);
    assert_clean(&app);
    let d = diagnostics(&app);
    let u_ref_max =
        reference::shear_thinning_poiseuille(model, F as f64, L as f64, 0.5 * L as f64) as f32;
    println!(
        "steps {}, mean CG iterations {:.1}, warm starts {}",
        d.steps,
        d.avg_viscosity_iterations(),
        d.warm_viscosity_solves
    );
    // Every solve after the first starts from the last one's viscous change, and the
    // steady flow then needs few iterations (6.7–7 per step from the Jacobi start).
    assert!(
        d.warm_viscosity_solves + 1 >= d.steps,
        "{} warm of {}",
        d.warm_viscosity_solves,
        d.steps
    );
    assert!(d.avg_viscosity_iterations() < 5.0);
    for (u, y) in layers(&app) {
        let r = reference::shear_thinning_poiseuille(model, F as f64, L as f64, y as f64) as f32;
        let err = (u - r).abs() / u_ref_max;
        println!(
            "y = {y:.2e}: u = {u:.4e}, reference {r:.4e}, {:.2} %",
            err * 100.0
        );
        assert!(err < 0.02, "y = {y}: {u} vs {r}");
    }
}
