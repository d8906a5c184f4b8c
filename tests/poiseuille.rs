//! Plane Poiseuille flow against the Morris et al. (1997) series (Newtonian) and against a
//! 1D steady reference for shear-thinning Cross fluids.

mod common;

use bevy_viscous_sph::prelude::*;
use bevy_viscous_sph::reference;
use common::*;

const L: f32 = 1.0e-3;
const NU: f32 = 1.0e-6;
const F: f32 = 2.0e-4;
const ACROSS: u32 = 20;

/// Morris et al. (1997) start-up series for plane Poiseuille flow, walls at 0 and L.
fn morris_poiseuille(y: f64, t: f64) -> f64 {
    reference::poiseuille_start_up(y, t, F as f64, L as f64, NU as f64)
}

/// Centre and quarter-channel velocity within 2 % of u_max at t = 0.225 s and at steady state
/// (t = 1.5 s, where the slowest mode has decayed to e^{-π²νt/L²} ≈ 4e-7), 20 particles across.
#[test]
fn newtonian_poiseuille_matches_morris_series() {
    let mut app = channel_app(FluidMaterial::newtonian(1000.0, NU), L, ACROSS, F);
    let dx = L / ACROSS as f32;
    let u_max = F * L * L / (8.0 * NU);
    let n0 = start(&mut app);
    for &t in &[0.225f64, 1.5] {
        run_until(&mut app, t);
        let time = diagnostics(&app).simulated_seconds;
        let p = particles(&app);
        for y in [0.5 * L - 0.5 * dx, 0.25 * L - 0.5 * dx] {
            let (u, ym) = layer_velocity(&p, y, dx);
            let reference = morris_poiseuille(ym as f64, time) as f32;
            let err = (u - reference).abs() / u_max;
            println!(
                "t = {time:.3} s, y = {ym:.2e}: u = {u:.4e}, series = {reference:.4e}, error = {:.2} % of u_max",
                err * 100.0
            );
            assert!(err < 0.02, "t = {time}: y = {ym}: {u} vs {reference}");
        }
    }
    assert_eq!(particles(&app).len(), n0, "particle count changed");
    assert_clean(&app);
}

/// Steady 1D reference for a generalised Newtonian fluid in the channel
/// ([`reference::shear_thinning_poiseuille`]).
fn cross_reference(model: CrossModel, y_from_wall: f64) -> f64 {
    reference::shear_thinning_poiseuille(model, F as f64, L as f64, y_from_wall)
}

fn check_shear_thinning(model: CrossModel, seconds: f64, tolerance: f32) {
    let mut app = channel_app(
        FluidMaterial {
            rest_density: 1000.0,
            rheology: model,
            thermal: None,
        },
        L,
        ACROSS,
        F,
    );
    let dx = L / ACROSS as f32;
    run_until(&mut app, seconds);
    let p = particles(&app);
    let u_ref_max = cross_reference(model, 0.5 * L as f64) as f32;
    for y in [0.5 * L - 0.5 * dx, 0.25 * L - 0.5 * dx, 0.1 * L] {
        let (u, ym) = layer_velocity(&p, y, dx);
        let reference = cross_reference(model, ym as f64) as f32;
        let err = (u - reference).abs() / u_ref_max;
        println!(
            "y = {ym:.2e}: u = {u:.4e}, reference = {reference:.4e}, error = {:.2} %",
            err * 100.0
        );
        assert!(err < tolerance, "y = {ym}: {u} vs {reference}");
    }
    assert!(
        diagnostics(&app).passes.strain_rate > 0,
        "the strain-rate pass must run"
    );
    assert_clean(&app);
}

/// Cross model with ν∞ = 0 (I·γ̇ ≈ 18 at the wall): close to the power law ν ∝ γ̇^{-1/2}.
/// Steady velocities within 2 % of the reference maximum at t = 3 s.
#[test]
fn power_law_poiseuille_matches_reference() {
    let model = CrossModel {
        nu0: 3.0e-6,
        nu_inf: 0.0,
        i: 100.0,
        n: 0.5,
    };
    check_shear_thinning(model, 3.0, 0.02);
}

/// Full Cross model (ν0 = 2e-6, ν∞ = 2e-7, I = 10 s, n = 0.5): steady profile within 2 %
/// of the reference maximum at t = 1.5 s.
#[test]
fn cross_poiseuille_matches_reference() {
    let model = SUITE_CROSS;
    check_shear_thinning(model, 1.5, 0.02);
}

/// A slow shear flow stays quiet with the relaxed density solve (`pressure_relaxation` ½):
/// the Cross channel of [`cross_poiseuille_matches_reference`] at 40 particles across,
/// implicit viscosity at the default largest step (5 ms), t = 3.5 s, with either pressure
/// start. The largest layer error
/// stays within 2.5 % of the reference maximum and the cross-stream velocity's RMS within 6e-3
/// of it (measured: the warm start 1.80 % and 2.7e-3, the cold start 1.80 % and 2.2e-3).
/// With the whole Jacobi update in every iteration (`pressure_relaxation` 1, the default) the warm start
/// read 4.07 % and 3.1e-2, and +17.7 % by t = 7 s: the update amplifies particle-scale
/// density-error modes, the sliding layers feed them, and the noise raises the measured shear
/// rate and lowers ν (`docs/quiet_rest.md`, eighth and ninth sessions). The error left is
/// Morris's Laplacian ([`a_sheared_cross_channel_converges_with_the_corrected_laplacian`]).
#[test]
fn the_relaxed_solve_keeps_a_sheared_cross_channel_quiet() {
    let model = SUITE_CROSS;
    let across = 40;
    let material = suite_cross_material();
    for start in [PressureStart::HalfWhereCompressed, PressureStart::Cold] {
        let mut app = channel_app_with(material, L, across, F, |c| {
            c.viscosity_solver = ViscositySolver::Implicit;
            c.max_dt = SphConfig::default().max_dt;
            c.pressure_start = start;
            c.pressure_relaxation = 0.5;
        });
        run_until(&mut app, 3.5);
        let (worst, cross) = channel_errors(&app, model, across);
        println!(
            "{start:?}: largest layer error {:.2} % of u_max, cross-stream RMS {cross:.2e} of u_max",
            worst * 100.0
        );
        assert!(worst < 0.025, "{start:?}: largest layer error {worst}");
        assert!(
            cross < 6.0e-3,
            "{start:?}: cross-stream RMS {cross} of u_max"
        );
        assert_clean(&app);
    }
}

/// The Cross channel's largest layer error and cross-stream velocity RMS, both relative to the
/// reference's u_max, at `across` particles across.
fn channel_errors(app: &bevy::prelude::App, model: CrossModel, across: u32) -> (f64, f64) {
    let p = particles(app);
    let dx = L / across as f32;
    let u_ref_max = cross_reference(model, 0.5 * L as f64);
    let mut worst = 0.0f64;
    for k in 0..across {
        let (u, ym) = layer_velocity(&p, (k as f32 + 0.5) * dx, dx);
        let err = (u as f64 - cross_reference(model, ym as f64)).abs() / u_ref_max;
        worst = worst.max(err);
    }
    let cross = p
        .velocities()
        .iter()
        .map(|v| (v.y as f64).powi(2) + (v.z as f64).powi(2))
        .sum::<f64>()
        / p.len() as f64;
    (worst, cross.sqrt() / u_ref_max)
}

/// Issue 16 item 6: a sheared Cross channel converges with the resolution and stays steady
/// over 10 s with the tensor-corrected Laplacian, a cold pressure start and the relaxed
/// density solve (`pressure_relaxation` ½). The channel and fluid of
/// [`the_relaxed_solve_keeps_a_sheared_cross_channel_quiet`], implicit viscosity at the
/// default largest step, at 20 and 40 particles across. At t = 10 s the largest layer error is
/// within 1.2 % of the reference maximum at 20 across (measured 0.70 %) and smaller at 40
/// (0.41 %); it moves by less than 0.5 % of u_max between t = 5 and 10 s (measured 0.30 and
/// 0.18 %), and the cross-stream RMS stays within 4e-3 of u_max (1.4e-3, 7.3e-4). With
/// Morris's Laplacian the 30-across channel creeps to 2.9 %, with the unrelaxed update it
/// grows cross-stream noise (3.5e-2 at 10 s), `docs/quiet_rest.md`, ninth session.
#[test]
fn a_sheared_cross_channel_converges_with_the_corrected_laplacian() {
    let model = SUITE_CROSS;
    let material = suite_cross_material();
    let mut at_end = Vec::new();
    for across in [20, 40] {
        let mut app = channel_app_with(material, L, across, F, |c| {
            c.viscosity_solver = ViscositySolver::Implicit;
            c.max_dt = SphConfig::default().max_dt;
            c.pressure_start = PressureStart::Cold;
            c.pressure_relaxation = 0.5;
            c.viscous_laplacian = ViscousLaplacian::TensorCorrected;
        });
        run_until(&mut app, 5.0);
        let (half, _) = channel_errors(&app, model, across);
        run_until(&mut app, 10.0);
        let (worst, cross) = channel_errors(&app, model, across);
        println!(
            "{across} across: largest layer error {:.2} % of u_max at 5 s, {:.2} % at 10 s, cross-stream RMS {cross:.2e}",
            half * 100.0,
            worst * 100.0
        );
        assert!(
            worst < 0.012,
            "{across} across: largest layer error {worst}"
        );
        assert!(
            (worst - half).abs() < 0.005,
            "{across} across: the error moved from {half} to {worst} between 5 and 10 s"
        );
        assert!(cross < 4.0e-3, "{across} across: cross-stream RMS {cross}");
        assert_clean(&app);
        at_end.push(worst);
    }
    assert!(
        at_end[1] < at_end[0],
        "the error does not fall with the resolution: {at_end:?} at 20 and 40 across"
    );
}
