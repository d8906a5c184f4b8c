//! Implicit viscosity (conjugate gradients, backward Euler): agreement with the explicit path
//! where both are stable, and correct steady states at steps far beyond the explicit limit.

mod common;

use bevy::prelude::{App, Vec3, default};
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
    let model = SUITE_CROSS;
    let material = suite_cross_material();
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

/// A stiff half (ν = 500 m²/s, dt·ν/Δ² ≈ 4 000) slumping onto a thin half (ν = 0.5 m²/s)
/// in a tank, Δ = 2.5 cm, 16³ particles: coefficients a thousand times apart, as in the
/// butter melting from below, are what Jacobi alone is slow on (58 iterations per step
/// here). With the coarse correction every solve uses it and takes under 60 % of the
/// Jacobi-only iterations (31.5), and after 0.2 s the block is where the Jacobi-only run
/// put it (measured 0.3 % of Δ apart; asserted: centroid and top within 1 % of Δ, mean
/// speed within 2 %).
#[test]
fn coarse_correction_cuts_the_iterations_of_a_stiff_solve() {
    let dx = 0.025;
    let run = |coarse: bool| {
        let tank = Vec3::new(0.8, 0.8, 0.8);
        let config = SphConfig {
            spacing: dx,
            domain: Domain::new(Vec3::ZERO, tank),
            viscosity_solver: ViscositySolver::Implicit,
            viscosity_coarse_correction: coarse,
            ..default()
        };
        let mut app = build_app(config);
        app.world_mut()
            .spawn(StaticBoundary::tank(Vec3::ZERO, tank));
        // A thin lower half under a stiff upper half (like butter melting from below).
        app.world_mut().spawn(FluidBlock::new(
            Vec3::new(0.2, 0.0, 0.2),
            Vec3::new(0.6, 0.2, 0.6),
            FluidMaterial::newtonian(1000.0, 0.5),
        ));
        app.world_mut().spawn(FluidBlock::new(
            Vec3::new(0.2, 0.2, 0.2),
            Vec3::new(0.6, 0.4, 0.6),
            FluidMaterial::newtonian(1000.0, 500.0),
        ));
        start(&mut app);
        run_until(&mut app, 0.2);
        assert_clean(&app);
        (particles(&app), diagnostics(&app))
    };
    let (with, dc) = run(true);
    let (without, dj) = run(false);
    // The runs sort their particles by position, so compare what does not depend on order:
    // centroid, top and mean speed.
    let summary = |p: &FluidParticles| {
        let n = p.len() as f32;
        let centroid = p.positions().iter().copied().sum::<Vec3>() / n;
        let top = p.positions().iter().map(|x| x.y).fold(f32::MIN, f32::max);
        let speed = p.velocities().iter().map(|v| v.length()).sum::<f32>() / n;
        (centroid, top, speed)
    };
    let ((ca, ta, sa), (cb, tb, sb)) = (summary(&with), summary(&without));
    println!(
        "{} particles, steps {} / {}, mean CG iterations {:.1} with the coarse correction, {:.1} without; centroid {ca:?} / {cb:?}, top {ta:.5} / {tb:.5} m, mean speed {sa:.4e} / {sb:.4e} m/s",
        with.len(),
        dc.steps,
        dj.steps,
        dc.avg_viscosity_iterations(),
        dj.avg_viscosity_iterations(),
    );
    assert_eq!(dc.coarse_viscosity_solves, dc.steps);
    assert_eq!(dj.coarse_viscosity_solves, 0);
    assert!(
        dc.avg_viscosity_iterations() < 0.6 * dj.avg_viscosity_iterations(),
        "{} vs {}",
        dc.avg_viscosity_iterations(),
        dj.avg_viscosity_iterations()
    );
    assert!((ca - cb).length() < 1e-2 * dx, "centroid {ca} vs {cb}");
    assert!((ta - tb).abs() < 1e-2 * dx, "top {ta} vs {tb}");
    assert!(
        sa > 0.0 && (sa - sb).abs() < 0.02 * sb,
        "mean speed {sa} vs {sb}"
    );
}
