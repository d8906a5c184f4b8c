//! Heat conduction (`bevy_viscous_sph::non_pressure::heat`) and the temperature-dependent viscosity of
//! [`ThermalModel`]: a slab between two heated plates against the series solution, heat
//! conserved in an insulated tank, ν = f(T)·ν_Cross, and bad thermal parameters refused.

mod common;

use bevy::prelude::*;
use bevy_viscous_sph::prelude::*;
use common::*;

/// Diffusivity of the test slab (m²/s).
const A: f32 = 0.01;

fn thermal(diffusivity: f32) -> ThermalModel {
    ThermalModel {
        diffusivity,
        melting_point: 300.0,
        hardening: 0.2,
        max_factor: 1000.0,
    }
}

/// A resting slab of `across` particles between plates normal to y at 0 and `l`, periodic in
/// x and z, no gravity; plates held at `plate` (K) or insulated, fluid from `initial(y)`.
fn slab_app(l: f32, across: u32, plate: Option<f32>, initial: impl Fn(f32) -> f32) -> App {
    let dx = l / across as f32;
    let len = 6.0 * dx;
    let domain = Domain::new(Vec3::ZERO, Vec3::new(len, l, len)).with_periodic(true, false, true);
    let config = SphConfig {
        spacing: dx,
        gravity: Vec3::ZERO,
        domain,
        ..default()
    };
    let mut app = build_app(config);
    let mut tank = StaticBoundary::tank(Vec3::ZERO, Vec3::new(len, l, len));
    tank.temperature = plate;
    app.world_mut().spawn(tank);
    // One block per layer so that each layer starts at its own temperature.
    let material = FluidMaterial::newtonian(1000.0, 1.0e-3).with_thermal(thermal(A));
    for k in 0..across {
        let (y0, y1) = (k as f32 * dx, (k + 1) as f32 * dx);
        app.world_mut().spawn(
            FluidBlock::new(Vec3::new(0.0, y0, 0.0), Vec3::new(len, y1, len), material)
                .with_temperature(initial(0.5 * (y0 + y1))),
        );
    }
    app
}

/// Mean temperature of the layer of particles nearest height `y`.
fn layer_temperature(p: &FluidParticles, y: f32, dx: f32) -> f32 {
    let (mut s, mut n) = (0.0f64, 0);
    for (x, t) in p.positions().iter().zip(p.temperatures()) {
        if (x.y - y).abs() < 0.5 * dx {
            s += *t as f64;
            n += 1;
        }
    }
    assert!(n > 0, "no particle near y = {y}");
    (s / n as f64) as f32
}

/// Both faces of a slab of thickness L held at T_w from T0:
/// T = T_w + (T0 − T_w)·Σ 4/((2n+1)π)·sin((2n+1)πy/L)·exp(−(2n+1)²π²at/L²).
fn slab_series(y: f32, t: f32, l: f32, t0: f32, tw: f32) -> f32 {
    let pi = std::f64::consts::PI;
    let mut s = 0.0f64;
    for n in 0..200 {
        let k = (2 * n + 1) as f64;
        s += 4.0 / (k * pi)
            * (k * pi * y as f64 / l as f64).sin()
            * (-(k * k) * pi * pi * A as f64 * t as f64 / (l as f64 * l as f64)).exp();
    }
    tw + (t0 - tw) * s as f32
}

/// A slab at 280 K between plates at 340 K, 20 particles across, L = 1 m, a = 0.01 m²/s:
/// every layer within 1 % of the temperature difference of the series at t = 2 s and 6 s
/// (measured 0.31 % and 0.30 %; the centre has then warmed by about 25 % and 72 %).
#[test]
fn slab_between_hot_plates_follows_the_series_solution() {
    let (l, across, t0, tw) = (1.0f32, 20u32, 280.0f32, 340.0f32);
    let dx = l / across as f32;
    let mut app = slab_app(l, across, Some(tw), |_| t0);
    start(&mut app);
    for t in [2.0f32, 6.0] {
        run_until(&mut app, t as f64);
        assert_clean(&app);
        let p = particles(&app);
        let mut worst = 0.0f32;
        for k in 0..across {
            let y = (k as f32 + 0.5) * dx;
            let got = layer_temperature(&p, y, dx);
            let want = slab_series(y, t, l, t0, tw);
            let err = (got - want).abs() / (tw - t0);
            worst = worst.max(err);
            assert!(
                err < 0.01,
                "t = {t} s, y = {y:.3} m: {got:.2} K, series {want:.2} K ({:.2} % of ΔT)",
                err * 100.0
            );
        }
        println!("t = {t} s: worst layer {:.2} % of ΔT", worst * 100.0);
    }
    let d = diagnostics(&app);
    assert!(d.passes.heat > 0 && d.passes.heat == d.steps);
}

/// Insulated plates: the heat Σ mT of a slab hot at the top (350 K) and cold at the bottom
/// (290 K) is kept to 1e-5 of itself, and every layer follows the cosine series
/// T = 320 − Σ 120 sin(nπ/2)/(nπ)·cos(nπy/L)·exp(−n²π²at/L²) within 1 % of the
/// difference at t = 8 s (measured 0.19 %; the top-bottom difference has then fallen to 58 %).
#[test]
fn insulated_slab_keeps_its_heat() {
    let (l, across) = (1.0f32, 20u32);
    let dx = l / across as f32;
    let mut app = slab_app(l, across, None, |y| if y > 0.5 { 350.0 } else { 290.0 });
    start(&mut app);
    let heat = |app: &App| {
        particles(app)
            .temperatures()
            .iter()
            .map(|&t| t as f64)
            .sum::<f64>()
    };
    let h0 = heat(&app);
    run_until(&mut app, 8.0);
    assert_clean(&app);
    let h1 = heat(&app);
    assert!(
        ((h1 - h0) / h0).abs() < 1e-5,
        "heat changed by {:.2e} of itself",
        (h1 - h0) / h0
    );
    let p = particles(&app);
    let series = |y: f32, t: f32| {
        let pi = std::f64::consts::PI;
        let mut s = 320.0f64;
        for n in 1..400 {
            let k = n as f64 * pi;
            s -= 120.0 * (0.5 * k).sin() / k
                * (k * y as f64 / l as f64).cos()
                * (-k * k * A as f64 * t as f64 / (l as f64 * l as f64)).exp();
        }
        s as f32
    };
    let mut worst = 0.0f32;
    for k in 0..across {
        let y = (k as f32 + 0.5) * dx;
        let (got, want) = (layer_temperature(&p, y, dx), series(y, 8.0));
        worst = worst.max((got - want).abs() / 60.0);
        assert!(
            (got - want).abs() < 0.01 * 60.0,
            "y = {y:.3} m: {got:.2} K, series {want:.2} K"
        );
    }
    println!(
        "insulated slab at t = 8 s: worst layer {:.2} % of ΔT",
        worst * 100.0
    );
}

/// ν = f(T)·ν_Cross: a Newtonian thermal fluid at rest has ν0·exp(b(T_m − T)) below its
/// melting point, capped at f_max, and ν0 above it; the strain-rate pass runs for it though
/// I = 0, and a fluid without a thermal model runs no heat pass.
#[test]
fn viscosity_follows_temperature() {
    let nu0 = 0.5f32;
    let th = thermal(0.0);
    for (temperature, factor) in [
        (310.0f32, 1.0f32),
        (290.0, (0.2f32 * 10.0).exp()),
        (100.0, 1000.0),
    ] {
        let mut app = slab_app(1.0, 10, None, |_| temperature);
        {
            let material = FluidMaterial::newtonian(1000.0, nu0).with_thermal(th);
            // Replace the slab's material by one of viscosity nu0.
            let w = app.world_mut();
            let mut q = w.query::<&mut FluidBlock>();
            for mut b in q.iter_mut(w) {
                b.material = material;
            }
        }
        start(&mut app);
        run_until(&mut app, 0.1);
        let p = particles(&app);
        let want = nu0 * factor;
        for &nu in p.viscosities() {
            assert!(
                (nu - want).abs() <= 1e-4 * want,
                "T = {temperature} K: ν = {nu}, want {want}"
            );
        }
        let d = diagnostics(&app);
        assert!(d.passes.strain_rate > 0);
        assert!(d.passes.viscosity > 0);
    }
    let mut app = build_app(SphConfig::default());
    app.world_mut().spawn(FluidBlock::new(
        Vec3::splat(0.2),
        Vec3::splat(0.5),
        FluidMaterial::water(),
    ));
    start(&mut app);
    run_until(&mut app, 0.05);
    assert_eq!(diagnostics(&app).passes.heat, 0);
}

/// Bad thermal parameters and temperatures are refused with the field's name.
#[test]
fn bad_thermal_input_is_refused() {
    let base = FluidMaterial::newtonian(1000.0, 0.1);
    let cases = [
        (
            ThermalModel {
                diffusivity: -1.0,
                ..thermal(0.1)
            },
            "diffusivity",
        ),
        (
            ThermalModel {
                diffusivity: f32::NAN,
                ..thermal(0.1)
            },
            "diffusivity",
        ),
        (
            ThermalModel {
                melting_point: 0.0,
                ..thermal(0.1)
            },
            "melting_point",
        ),
        (
            ThermalModel {
                hardening: -0.1,
                ..thermal(0.1)
            },
            "hardening",
        ),
        (
            ThermalModel {
                max_factor: 0.5,
                ..thermal(0.1)
            },
            "max_factor",
        ),
        (
            ThermalModel {
                max_factor: f32::INFINITY,
                ..thermal(0.1)
            },
            "max_factor",
        ),
    ];
    for (t, field) in cases {
        let err = base.with_thermal(t).validate().unwrap_err().to_string();
        assert!(err.contains(field), "{t:?}: {err}");
    }
    let mut p = FluidParticles::default();
    let config = SphConfig::default();
    let block = FluidBlock::new(Vec3::splat(0.2), Vec3::splat(0.4), base).with_temperature(-5.0);
    let err = block.spawn_into(&mut p, &config).unwrap_err().to_string();
    assert!(err.contains("temperature"), "{err}");
    let bad = SphBoundary {
        temperature: Some(f32::NAN),
        ..default()
    };
    assert!(
        bad.validate()
            .unwrap_err()
            .to_string()
            .contains("temperature")
    );
    let bad = StaticBoundary::cuboid(Vec3::ZERO, Vec3::ONE).with_temperature(-1.0);
    assert!(
        bad.sample(&config)
            .unwrap_err()
            .to_string()
            .contains("temperature")
    );
}
