//! The validation cases: each reference case run at several resolutions, measuring its error
//! against a known answer and the wall time it took; shared by the `validate` example (which
//! writes the table, the plots and the JSON) and the `validation` test (a reduced run).

#![allow(dead_code)]

pub mod report;

use std::time::Instant;

use bevy::prelude::*;
use bevy_rapier3d::prelude::*;
use bevy_viscous_sph::prelude::*;
use bevy_viscous_sph::reference;

/// Frame of the validation apps (s).
pub const FRAME: f64 = bevy_viscous_sph::testing::FRAME;

/// One run of a case at one resolution.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Point {
    /// Resolution in the case's own terms (e.g. "20 across", "Δ = 0.05 m").
    pub resolution: String,
    pub spacing: f32,
    pub particles: usize,
    pub steps: u64,
    pub simulated_seconds: f64,
    pub wall_seconds: f64,
    /// The case's error measure (fraction).
    pub error: f64,
    /// Mean density error of the run (fraction).
    pub density_error: f64,
}

/// A case: what is compared, and its runs from coarse to fine.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Case {
    pub name: String,
    pub error_measure: String,
    pub points: Vec<Point>,
}

/// Full runs (the table in docs/measurements.md) or reduced ones (CI): coarser and shorter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    Full,
    Quick,
}

fn app_with(config: SphConfig) -> App {
    bevy_viscous_sph::testing::headless_app_with_rapier(config)
}

/// An app with a lattice tank `0..tank` holding a block `0..block` of `material`.
fn tank_app(dx: f32, tank: Vec3, block: Vec3, material: FluidMaterial) -> App {
    let mut app = app_with(SphConfig {
        spacing: dx,
        domain: Domain::new(Vec3::ZERO, tank),
        ..default()
    });
    app.world_mut()
        .spawn(StaticBoundary::tank(Vec3::ZERO, tank));
    app.world_mut()
        .spawn(FluidBlock::new(Vec3::ZERO, block, material));
    app
}

fn sim_time(app: &App) -> f64 {
    app.world().resource::<SphDiagnostics>().simulated_seconds
}

/// Updates until `seconds` are simulated ([`bevy_viscous_sph::testing::run_until`]); a run
/// that stops early is marked failed by [`finish`], which reads the solver's error.
fn run_until(app: &mut App, seconds: f64) {
    let _ = bevy_viscous_sph::testing::run_until(app, seconds);
}

fn finish(app: &App, resolution: String, error: f64, start: Instant) -> Point {
    let w = app.world();
    let d = w.resource::<SphDiagnostics>();
    let failed = d.error.is_some() || d.nan_count > 0 || d.escaped > 0;
    Point {
        resolution,
        spacing: w.resource::<SphConfig>().spacing,
        particles: w.resource::<FluidParticles>().len(),
        steps: d.steps,
        simulated_seconds: d.simulated_seconds,
        wall_seconds: start.elapsed().as_secs_f64(),
        // A run that broke down has no meaningful error.
        error: if failed { f64::INFINITY } else { error },
        density_error: d.avg_density_error(),
    }
}

/// Runs every case.
pub fn run_all(mode: Mode, log: impl Fn(&str)) -> Vec<Case> {
    run_cases(mode, None, log)
}

/// Builds and runs one case, logging progress lines.
type CaseBuilder = fn(Mode, &dyn Fn(&str)) -> Case;

/// Runs the cases whose key (`hydrostatic`, `poiseuille`, `couette`, `power_law`, `cross`,
/// `cross_implicit`, `dam_break`, `floating`) is `only`, or all.
pub fn run_cases(mode: Mode, only: Option<&str>, log: impl Fn(&str)) -> Vec<Case> {
    let cases: [(&str, CaseBuilder); 8] = [
        ("hydrostatic", hydrostatic),
        ("poiseuille", poiseuille_newtonian),
        ("couette", couette),
        ("power_law", power_law_poiseuille),
        ("cross", cross_poiseuille),
        ("cross_implicit", cross_poiseuille_implicit),
        ("dam_break", dam_break),
        ("floating", floating_box),
    ];
    cases
        .iter()
        .filter(|(name, _)| only.is_none_or(|o| o == *name))
        .map(|(name, f)| {
            log(&format!("case {name}"));
            f(mode, &log)
        })
        .collect()
}

/// Hydrostatic column 1 m deep in a 1 × 1.5 × 1 m tank (ν = 0.05 m²/s): relative error
/// of the least-squares interior pressure slope against ρ0·g, averaged over the last 0.5 s.
pub fn hydrostatic(mode: Mode, log: &dyn Fn(&str)) -> Case {
    let spacings: &[f32] = match mode {
        Mode::Full => &[0.1, 0.0625, 0.05, 0.04],
        Mode::Quick => &[0.1, 1.0 / 12.0, 0.0625],
    };
    let settle = match mode {
        Mode::Full => 3.0,
        Mode::Quick => 1.5,
    };
    let (tank, depth) = (Vec3::new(1.0, 1.5, 1.0), 1.0f32);
    let points = spacings
        .iter()
        .map(|&dx| {
            let start = Instant::now();
            let block = Vec3::new(tank.x, depth, tank.z);
            let mut app = tank_app(dx, tank, block, FluidMaterial::newtonian(1000.0, 0.05));
            run_until(&mut app, settle);
            let h = 2.0 * dx;
            let mut slopes = Vec::new();
            while sim_time(&app) < settle + 0.5 - 1e-9 {
                app.update();
                let p = app.world().resource::<FluidParticles>();
                slopes.push(pressure_slope(p, h, tank, depth));
            }
            let slope = slopes.iter().sum::<f64>() / slopes.len().max(1) as f64;
            let err = (slope / -reference::hydrostatic_slope(1000.0, 9.81) - 1.0).abs();
            log(&format!("  Δ = {dx} m: slope error {:.3} %", err * 100.0));
            finish(&app, format!("Δ = {dx} m"), err, start)
        })
        .collect();
    Case {
        name: "Hydrostatic column".into(),
        error_measure: "pressure slope vs ρ0·g".into(),
        points,
    }
}

/// Least-squares slope dp/dy over the particles at least `h` from the walls and the surface.
fn pressure_slope(p: &FluidParticles, h: f32, tank: Vec3, depth: f32) -> f64 {
    let min = Vec3::splat(h);
    bevy_viscous_sph::testing::pressure_slope(p, min, Vec3::new(tank.x - h, depth - h, tank.z - h))
        .0
}

/// Channel L = 1 mm ([`PlaneChannel`](bevy_viscous_sph::testing::PlaneChannel)), `across`
/// particles between the plates, body force `force` along x; the top plate's surface slides
/// at `top_speed`.
fn channel(
    material: FluidMaterial,
    across: u32,
    force: f32,
    top_speed: f32,
    viscosity_solver: ViscositySolver,
) -> App {
    let channel = bevy_viscous_sph::testing::PlaneChannel {
        material,
        width: CHANNEL,
        across,
        force,
        top_speed,
    };
    let mut app = app_with(SphConfig {
        viscosity_solver,
        ..channel.config()
    });
    channel.spawn(&mut app);
    app
}

const CHANNEL: f32 = 1.0e-3;
const NU: f32 = 1.0e-6;
const FORCE: f32 = 2.0e-4;

/// Largest |u − reference|/scale over the particle layers (mean x-velocity of each layer).
fn profile_error(
    p: &FluidParticles,
    across: u32,
    scale: f64,
    reference: impl Fn(f64) -> f64,
) -> f64 {
    let dx = CHANNEL / across as f32;
    let mut sum = vec![(0.0f64, 0.0f64, 0u32); across as usize];
    for (x, v) in p.positions().iter().zip(p.velocities()) {
        let k = ((x.y / dx) as i64).clamp(0, across as i64 - 1) as usize;
        sum[k].0 += v.x as f64;
        sum[k].1 += x.y as f64;
        sum[k].2 += 1;
    }
    sum.iter()
        .filter(|s| s.2 > 0)
        .map(|&(u, y, n)| ((u / n as f64) - reference(y / n as f64)).abs() / scale)
        .fold(0.0, f64::max)
}

/// Particles across the channel. The steady shear-thinning runs stop at 20 (30 across would
/// take about 20 minutes of the suite on this machine: steps grow as the square).
fn channel_sizes(mode: Mode, steady: bool) -> &'static [u32] {
    match (mode, steady) {
        (Mode::Full, false) => &[10, 15, 20, 30],
        (Mode::Full, true) => &[10, 15, 20],
        (Mode::Quick, _) => &[6, 8, 10],
    }
}

/// Newtonian plane Poiseuille start-up against the Morris series at t = 0.225 s: largest layer
/// error over u_max.
pub fn poiseuille_newtonian(mode: Mode, log: &dyn Fn(&str)) -> Case {
    let t_end = 0.225;
    let u_max = (FORCE * CHANNEL * CHANNEL / (8.0 * NU)) as f64;
    let points = channel_sizes(mode, false)
        .iter()
        .map(|&n| {
            let start = Instant::now();
            let mut app = channel(
                FluidMaterial::newtonian(1000.0, NU),
                n,
                FORCE,
                0.0,
                ViscositySolver::Explicit,
            );
            run_until(&mut app, t_end);
            let t = sim_time(&app);
            let p = app.world().resource::<FluidParticles>();
            let err = profile_error(p, n, u_max, |y| {
                reference::poiseuille_start_up(y, t, FORCE as f64, CHANNEL as f64, NU as f64)
            });
            log(&format!("  {n} across: {:.3} %", err * 100.0));
            finish(&app, format!("{n} across"), err, start)
        })
        .collect();
    Case {
        name: "Poiseuille start-up (Newtonian)".into(),
        error_measure: "max layer |u − Morris series| / u_max at t = 0.225 s".into(),
        points,
    }
}

/// Couette start-up (top plate sliding at V0 = 1.25e-5 m/s) against the Morris series at
/// t = 0.1 s: largest layer error over V0.
pub fn couette(mode: Mode, log: &dyn Fn(&str)) -> Case {
    let (t_end, v0) = (0.1, 1.25e-5f32);
    let points = channel_sizes(mode, false)
        .iter()
        .map(|&n| {
            let start = Instant::now();
            let mut app = channel(
                FluidMaterial::newtonian(1000.0, NU),
                n,
                0.0,
                v0,
                ViscositySolver::Explicit,
            );
            run_until(&mut app, t_end);
            let t = sim_time(&app);
            let p = app.world().resource::<FluidParticles>();
            let err = profile_error(p, n, v0 as f64, |y| {
                reference::couette_start_up(y, t, v0 as f64, CHANNEL as f64, NU as f64)
            });
            log(&format!("  {n} across: {:.3} %", err * 100.0));
            finish(&app, format!("{n} across"), err, start)
        })
        .collect();
    Case {
        name: "Couette start-up".into(),
        error_measure: "max layer |u − Morris series| / V0 at t = 0.1 s".into(),
        points,
    }
}

fn shear_thinning(
    name: &str,
    model: CrossModel,
    t_full: f64,
    solver: ViscositySolver,
    mode: Mode,
    log: &dyn Fn(&str),
) -> Case {
    let t_end = match mode {
        Mode::Full => t_full,
        Mode::Quick => 0.5 * t_full,
    };
    let u_ref_max = reference::shear_thinning_poiseuille(
        model,
        FORCE as f64,
        CHANNEL as f64,
        0.5 * CHANNEL as f64,
    );
    let material = FluidMaterial {
        rest_density: 1000.0,
        rheology: model,
        thermal: None,
    };
    let points = channel_sizes(mode, true)
        .iter()
        .map(|&n| {
            let start = Instant::now();
            let mut app = channel(material, n, FORCE, 0.0, solver);
            run_until(&mut app, t_end);
            let p = app.world().resource::<FluidParticles>();
            let err = profile_error(p, n, u_ref_max, |y| {
                reference::shear_thinning_poiseuille(model, FORCE as f64, CHANNEL as f64, y)
            });
            log(&format!("  {n} across: {:.3} %", err * 100.0));
            finish(&app, format!("{n} across"), err, start)
        })
        .collect();
    Case {
        name: name.into(),
        error_measure: format!("max layer |u − 1D steady reference| / u_max at t = {t_end} s"),
        points,
    }
}

/// Power-law-like Cross fluid (ν0 = 3e-6, ν∞ = 0, I = 100 s, n = 0.5), steady Poiseuille.
pub fn power_law_poiseuille(mode: Mode, log: &dyn Fn(&str)) -> Case {
    let model = CrossModel {
        nu0: 3.0e-6,
        nu_inf: 0.0,
        i: 100.0,
        n: 0.5,
    };
    shear_thinning(
        "Poiseuille, power law (Cross ν∞ = 0)",
        model,
        3.0,
        ViscositySolver::Explicit,
        mode,
        log,
    )
}

/// Cross fluid (ν0 = 2e-6, ν∞ = 2e-7, I = 10 s, n = 0.5), steady Poiseuille.
pub fn cross_poiseuille(mode: Mode, log: &dyn Fn(&str)) -> Case {
    let model = CrossModel {
        nu0: 2.0e-6,
        nu_inf: 2.0e-7,
        i: 10.0,
        n: 0.5,
    };
    shear_thinning(
        "Poiseuille, Cross model",
        model,
        1.5,
        ViscositySolver::Explicit,
        mode,
        log,
    )
}

/// The Cross case again with implicit viscosity at the frame step (1/40 s, 31–125× the
/// explicit limit): the same steady state for a fraction of the run time.
pub fn cross_poiseuille_implicit(mode: Mode, log: &dyn Fn(&str)) -> Case {
    let model = CrossModel {
        nu0: 2.0e-6,
        nu_inf: 2.0e-7,
        i: 10.0,
        n: 0.5,
    };
    shear_thinning(
        "Poiseuille, Cross model, implicit viscosity",
        model,
        1.5,
        ViscositySolver::Implicit,
        mode,
        log,
    )
}

/// Martin & Moyce dam break (a = 1.2 m, column a × 2a, tank 10a long so that the front runs
/// freely over the whole data range, which reaches Z = 9; the `dam_break` example's 5a tank
/// stops it at Z = 5): RMS of (Z − Z_ref)/Z_ref over
/// the data points up to T_end, Z the front (furthest particle + Δ/2) over a, T = t√(2g/a).
pub fn dam_break(mode: Mode, log: &dyn Fn(&str)) -> Case {
    let a = 1.2f32;
    let (spacings, t_dimless_end): (&[f32], f64) = match mode {
        Mode::Full => (&[0.1, 0.075, 0.06, 0.05], 6.306),
        Mode::Quick => (&[0.15, 0.12, 0.1], 3.345),
    };
    let scale = (2.0 * 9.81 / a as f64).sqrt();
    let points = spacings
        .iter()
        .map(|&dx| {
            let start = Instant::now();
            let tank = Vec3::new(10.0 * a, 2.0 * a, a);
            let column = Vec3::new(a, 2.0 * a, a);
            let mut app = tank_app(dx, tank, column, FluidMaterial::water());
            let mut track = Vec::new();
            while sim_time(&app) * scale < t_dimless_end + 0.05 {
                app.update();
                let d = app.world().resource::<SphDiagnostics>();
                if d.error.is_some() {
                    break;
                }
                let p = app.world().resource::<FluidParticles>();
                let front = p.positions().iter().map(|x| x.x).fold(0.0f32, f32::max) + 0.5 * dx;
                track.push((d.simulated_seconds * scale, front as f64 / a as f64));
            }
            let z_at = |t: f64| {
                track
                    .windows(2)
                    .find(|w| w[0].0 <= t && t <= w[1].0)
                    .map(|w| w[0].1 + (w[1].1 - w[0].1) * (t - w[0].0) / (w[1].0 - w[0].0))
            };
            let errs: Vec<f64> = reference::MARTIN_MOYCE
                .iter()
                .filter(|(t, _)| *t <= t_dimless_end)
                .filter_map(|&(t, z)| z_at(t).map(|zs| (zs - z) / z))
                .collect();
            let rms = (errs.iter().map(|e| e * e).sum::<f64>() / errs.len().max(1) as f64).sqrt();
            let signed: Vec<String> = errs.iter().map(|e| format!("{:+.1}", e * 100.0)).collect();
            log(&format!(
                "  Δ = {dx} m: RMS front error {:.2} % (per data point, %: {})",
                rms * 100.0,
                signed.join(" ")
            ));
            finish(&app, format!("Δ = {dx} m"), rms, start)
        })
        .collect();
    Case {
        name: "Dam break front (Martin & Moyce 1952)".into(),
        error_measure: format!("RMS of (Z − Z_ref)/Z_ref for T ≤ {t_dimless_end}"),
        points,
    }
}

/// A box of 0.5 ρ0 (0.48 × 0.24 × 0.48 m) floating in a 0.96 m tank of a viscous liquid
/// (ν = 0.01 m²/s) after 4 s: relative error of its draft (from the liquid volume) against
/// Archimedes.
pub fn floating_box(mode: Mode, log: &dyn Fn(&str)) -> Case {
    let spacings: &[f32] = match mode {
        Mode::Full => &[0.08, 0.06, 0.048, 0.04, 0.03],
        Mode::Quick => &[0.12, 0.08, 0.06],
    };
    let size = Vec3::new(0.96, 0.9, 0.96);
    let (depth, half, density) = (0.42f32, Vec3::new(0.24, 0.12, 0.24), 500.0f32);
    let points = spacings
        .iter()
        .map(|&dx| {
            let start = Instant::now();
            let liquid = Vec3::new(size.x, depth, size.z);
            let mut app = tank_app(dx, size, liquid, FluidMaterial::newtonian(1000.0, 0.01));
            let w = app.world_mut();
            w.spawn((
                RigidBody::Fixed,
                Collider::cuboid(2.0, 0.1, 2.0),
                Transform::from_xyz(0.5 * size.x, -0.1, 0.5 * size.z),
            ));
            let body = w
                .spawn((
                    RigidBody::Dynamic,
                    Collider::cuboid(half.x, half.y, half.z),
                    ColliderMassProperties::Density(density),
                    SphBoundary::default(),
                    Sleeping::disabled(),
                    Transform::from_xyz(0.48, depth - 0.12 + 0.01 + half.y, 0.48),
                ))
                .id();
            run_until(&mut app, 4.0);
            let w = app.world();
            let bottom = w.get::<Transform>(body).unwrap().translation.y - half.y;
            let p = w.resource::<FluidParticles>();
            let (a_tank, a_box) = (size.x * size.z, 4.0 * half.x * half.z);
            let volume = p.len() as f32 * dx * dx * dx;
            let draft = (volume / a_tank - bottom) / (1.0 - a_box / a_tank);
            let expected = reference::archimedes_draft(density as f64, 1000.0, 2.0 * half.y as f64);
            let err = (draft as f64 - expected).abs() / expected;
            log(&format!(
                "  Δ = {dx} m: draft {draft:.4} m, error {:.2} %",
                err * 100.0
            ));
            finish(&app, format!("Δ = {dx} m"), err, start)
        })
        .collect();
    Case {
        name: "Floating box draft (Archimedes)".into(),
        error_measure: "|draft − Archimedes| / Archimedes after 4 s".into(),
        points,
    }
}
