//! A liquid left at rest in a closed tank, measured as a user sees it: particle speeds, the
//! pressure the particles report against ρ0·g·depth, and the free surface's height. A
//! measurement tool for the quiet-rest work (see `docs/quiet_rest.md`), headless, no window.
//!
//! `cargo run --release --example rest_probe -- [--spacing M] [--dt S] [--seconds S]
//! [--width M] [--honey] [--trace] [--tolerance F] [--max-error-factor F] [--periodic] [--layers]
//! [--walls] [--wendland] [--depth M] [--settle S]
//! [--start-tolerance F] [--max-iterations N] [--relaxation W] [--cold] [--force-balance]
//! [--origin M] [--viscosity explicit|implicit|auto] [--bowl] [--nu V]`
//!
//! - `--spacing` particle spacing Δ (default 0.1 m); the liquid is 1 m deep in a tank
//!   `--width` (default 1 m) wide and 1.5 m high, lattice walls, every solver setting default
//!   except the step;
//! - `--dt S`: every step is S long (`min_dt = max_dt = S`); without it `max_dt` is 1 s, so
//!   the CFL condition (λ = 0.4) and the frame (1/40 s) bound the step;
//! - `--honey`: a Cross fluid (ρ0 = 1420, ν0 = 2, ν∞ = 0.2 m²/s, I = 1 s, n = 0.5) instead of
//!   water (ν = 1e-6 m²/s);
//! - `--nu V`: a Newtonian fluid of ρ0 = 1000 kg/m³ and ν = V m²/s instead of water (ignored
//!   with `--honey`);
//! - `--trace`: a line every frame for the first 0.25 s, then every 0.2 s of simulated time;
//!   with `--layers` each line is followed by the mean and largest speed in rings of Δ by
//!   the distance to the nearest side wall (the last ring holds everything farther in), then
//!   every Δ-thick layer's mean, largest and horizontal speed, its particle count, their
//!   mean height and the mean reported pressure less ρ0·g·(depth − y) of those at least 2Δ
//!   from a side wall;
//! - `--tolerance F`: θ of both solvers (default 0.1 %), `--max-error-factor F` the largest
//!   per-particle error over θ at convergence (default 100);
//! - `--periodic`: periodic along x and z, so the tank is a floor (and a ceiling) only;
//! - `--walls`: `SphConfig::wall_constraints` on (the tank's samples as density constraints);
//! - `--wendland`: the Wendland C2 kernel (`SphConfig::kernel`) instead of the cubic B-spline;
//! - `--depth M`: the liquid's depth (default 1 m; 1.5 fills the tank to its lid, so there is
//!   no free surface);
//! - `--settle S`: the block settles for S seconds (`FluidBlock::settled`: its velocities
//!   are damped, halved every 25 ms), and the figures "after 0.5 s" are taken from S + 0.5 s
//!   on;
//! - `--start-tolerance F`: θ of both solvers for the first 0.25 s (then `--tolerance`'s);
//! - `--max-iterations N`: both solvers' iteration cap (default 100);
//! - `--relaxation W`: `SphConfig::pressure_relaxation` (default the config's, 1), `--cold`:
//!   `PressureStart::Cold`, `--force-balance`: `PressureStart::ForceBalance`;
//! - `--origin M`: the tank (and the domain) start at x = z = M instead of 0 (a liquid far
//!   from the world's origin, where f32 positions are coarser);
//! - `--viscosity`: `SphConfig::viscosity_solver` (default `Auto`);
//! - `--bowl`: the honey example's scene (`assets/scenes/honey.ron`: honey filling the
//!   triangle-mesh bowl, Δ = 0.18 m unless `--spacing` is given) without its spoon, in place
//!   of the tank, with this probe's solver settings; the pressure slabs are at 1 and 2.5 m
//!   below the start's surface within 1 m of the bowl's axis, the load is the bowl's, and
//!   `--settle` settles the scene's block.
//!
//! Prints, for the time after the first 0.5 s: the largest particle speed, the largest median
//! speed of a frame, the free surface's and the centre of mass's largest drift, and the mean
//! pressure of the interior particles within 0.75Δ of y = 0.3 and 0.7 m over the last second
//! against the same particles' ρ0·g·(depth − y).

use bevy::prelude::*;
use bevy_viscous_sph::prelude::*;
use bevy_viscous_sph::testing::{FRAME, headless_app, liquid_in_tank_at};

/// Height of the tank (m).
const TANK_HEIGHT: f32 = 1.5;
/// Radius of the honey example's bowl (m; `assets/meshes/bowl.obj`, a hemisphere).
const BOWL_RADIUS: f32 = 5.2;
/// How long `--start-tolerance` holds (s).
const START_SECONDS: f64 = 0.25;

struct Options {
    spacing: f32,
    spacing_given: bool,
    nu: Option<f32>,
    fixed_dt: Option<f32>,
    seconds: f64,
    width: f32,
    honey: bool,
    trace: bool,
    tolerance: f32,
    max_error_factor: f32,
    periodic: bool,
    layers: bool,
    walls: bool,
    wendland: bool,
    origin: f32,
    depth: f32,
    settle: f64,
    start_tolerance: Option<f32>,
    max_iterations: u32,
    relaxation: f32,
    cold: bool,
    force_balance: bool,
    viscosity: ViscositySolver,
    bowl: bool,
}

fn options() -> Options {
    let mut o = Options {
        spacing: 0.1,
        spacing_given: false,
        nu: None,
        fixed_dt: None,
        seconds: 5.0,
        width: 1.0,
        honey: false,
        trace: false,
        tolerance: SphConfig::default().density_tolerance,
        max_error_factor: SphConfig::default().max_error_factor,
        periodic: false,
        origin: 0.0,
        layers: false,
        walls: false,
        wendland: false,
        depth: 1.0,
        settle: 0.0,
        start_tolerance: None,
        max_iterations: SphConfig::default().max_pressure_iterations,
        relaxation: SphConfig::default().pressure_relaxation,
        cold: false,
        force_balance: false,
        viscosity: ViscositySolver::Auto,
        bowl: false,
    };
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut i = 0;
    let value = |i: usize| -> f64 {
        args.get(i + 1)
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| {
                eprintln!("{} needs a number", args[i]);
                std::process::exit(2)
            })
    };
    while i < args.len() {
        match args[i].as_str() {
            "--spacing" => {
                o.spacing = value(i) as f32;
                o.spacing_given = true;
            }
            "--dt" => o.fixed_dt = Some(value(i) as f32),
            "--nu" => o.nu = Some(value(i) as f32),
            "--seconds" => o.seconds = value(i),
            "--width" => o.width = value(i) as f32,
            "--origin" => o.origin = value(i) as f32,
            "--settle" => o.settle = value(i),
            "--max-iterations" => o.max_iterations = value(i) as u32,
            "--relaxation" => o.relaxation = value(i) as f32,
            "--start-tolerance" => o.start_tolerance = Some(value(i) as f32),
            "--depth" => o.depth = value(i).min(TANK_HEIGHT as f64) as f32,
            "--tolerance" => o.tolerance = value(i) as f32,
            "--viscosity" => {
                o.viscosity = match args.get(i + 1).map(String::as_str) {
                    Some("explicit") => ViscositySolver::Explicit,
                    Some("implicit") => ViscositySolver::Implicit,
                    Some("auto") => ViscositySolver::Auto,
                    _ => {
                        eprintln!("--viscosity needs explicit, implicit or auto");
                        std::process::exit(2)
                    }
                }
            }
            "--max-error-factor" => o.max_error_factor = value(i) as f32,
            flag @ ("--honey" | "--trace" | "--periodic" | "--layers" | "--walls"
            | "--wendland" | "--cold" | "--force-balance" | "--bowl") => {
                let slot = match flag {
                    "--honey" => &mut o.honey,
                    "--trace" => &mut o.trace,
                    "--periodic" => &mut o.periodic,
                    "--walls" => &mut o.walls,
                    "--wendland" => &mut o.wendland,
                    "--cold" => &mut o.cold,
                    "--force-balance" => &mut o.force_balance,
                    "--bowl" => &mut o.bowl,
                    _ => &mut o.layers,
                };
                *slot = true;
                i += 1;
                continue;
            }
            "--help" | "-h" => {
                println!(
                    "rest_probe [--spacing M] [--dt S] [--seconds S] [--width M] [--honey] [--trace] [--tolerance F] [--max-error-factor F] [--periodic] [--layers] [--walls] [--wendland] [--depth M] [--settle S] [--start-tolerance F] [--max-iterations N] [--relaxation W] [--cold] [--force-balance] [--origin M] [--viscosity explicit|implicit|auto] [--bowl] [--nu V]"
                );
                std::process::exit(0);
            }
            other => {
                eprintln!("unknown argument {other} (see --help)");
                std::process::exit(2);
            }
        }
        i += 2;
    }
    o
}

/// Mean y of the particles in the top layer, plus Δ/2: the free surface.
fn surface_height(p: &FluidParticles, dx: f32) -> f32 {
    let top = p.positions().iter().map(|x| x.y).fold(f32::MIN, f32::max);
    let (mut s, mut n) = (0.0f64, 0);
    for x in p.positions().iter().filter(|x| x.y > top - 0.5 * dx) {
        s += x.y as f64;
        n += 1;
    }
    (s / n as f64) as f32 + 0.5 * dx
}

/// Where the probe reads: the tank's or the bowl's slabs and surface.
#[derive(Clone, Copy)]
struct Slabs {
    /// Horizontal extent (x, z) of the slabs (m).
    side: (f32, f32),
    /// Heights of the two slabs (m).
    heights: (f32, f32),
    /// The surface the pressure is measured from (m).
    surface: f32,
}

impl Slabs {
    fn pressure(&self, p: &FluidParticles, y: f32, dx: f32) -> (f64, f64) {
        let slab = (
            Vec3::new(self.side.0, y - 0.75 * dx, self.side.0),
            Vec3::new(self.side.1, y + 0.75 * dx, self.side.1),
        );
        let (reported, expected, _) =
            bevy_viscous_sph::testing::slab_pressure(p, slab, self.surface, 9.81);
        (reported, expected)
    }
}

/// The honey example's scene without its spoon, with `config`'s solver settings: the app and
/// the bowl's entity.
fn honey_bowl(config: SphConfig, spacing: Option<f32>, settle: f64) -> (App, Entity) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes");
    let (mut scene, _) = SceneFile::load(dir.join("honey.ron")).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(1)
    });
    scene.bodies.retain(|b| b.name != "spoon");
    for f in &mut scene.fluids {
        if let bevy_viscous_sph::scene::SceneFluid::Block { settle: s, .. } = f {
            *s = Some(settle as f32);
        }
    }
    let mut app = headless_app(config.clone());
    scene.apply(&mut app, &dir, spacing).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(1)
    });
    let file = app.world().resource::<SphConfig>().clone();
    app.insert_resource(SphConfig {
        spacing: file.spacing,
        domain: file.domain,
        ..config
    });
    let bowl = app
        .world_mut()
        .query::<(Entity, &Name)>()
        .iter(app.world())
        .find(|(_, n)| n.as_str() == "bowl")
        .map(|(e, _)| e)
        .expect("the honey scene has a bowl");
    (app, bowl)
}

fn main() {
    let o = options();
    let tank = Vec3::new(o.width, TANK_HEIGHT, o.width);
    let shift = Vec3::new(o.origin, 0.0, o.origin);
    let material = if o.honey {
        FluidMaterial::cross(1420.0, 2.0, 0.2, 1.0, 0.5)
    } else if let Some(nu) = o.nu {
        FluidMaterial::newtonian(1000.0, nu)
    } else {
        FluidMaterial::water()
    };
    let config = SphConfig {
        spacing: o.spacing,
        domain: Domain::new(shift, shift + tank).with_periodic(o.periodic, false, o.periodic),
        max_dt: o.fixed_dt.unwrap_or(1.0),
        min_dt: o.fixed_dt.unwrap_or(1.0e-7),
        max_substeps: 100_000,
        density_tolerance: o.tolerance,
        divergence_tolerance: o.tolerance,
        max_error_factor: o.max_error_factor,
        wall_constraints: o.walls,
        max_pressure_iterations: o.max_iterations,
        max_divergence_iterations: o.max_iterations,
        pressure_relaxation: o.relaxation,
        pressure_start: if o.cold {
            PressureStart::Cold
        } else if o.force_balance {
            PressureStart::ForceBalance
        } else {
            PressureStart::HalfWhereCompressed
        },
        viscosity_solver: o.viscosity,
        kernel: if o.wendland {
            KernelShape::WendlandC2
        } else {
            KernelShape::CubicSpline
        },
        ..default()
    };
    let (mut app, tank_entity) = if o.bowl {
        honey_bowl(config, o.spacing_given.then_some(o.spacing), o.settle)
    } else {
        let mut app = headless_app(config);
        let tank_entity =
            liquid_in_tank_at(&mut app, shift, tank, o.depth, (material, o.settle as f32));
        (app, tank_entity)
    };
    let dx = app.world().resource::<SphConfig>().spacing;
    let mut slabs = Slabs {
        side: if o.periodic {
            (-1e9, 1e9)
        } else {
            (o.origin + 2.0 * dx, o.origin + o.width - 2.0 * dx)
        },
        heights: (0.3, 0.7),
        surface: o.depth,
    };
    let mut depth = o.depth;
    let (mut max_speed, mut max_median, mut drift) = (0.0f32, 0.0f32, 0.0f32);
    let (mut centre0, mut centre_drift) = (None, 0.0f64);
    let mut surface0 = None;
    let (mut low, mut high, mut frames) = ((0.0, 0.0), (0.0, 0.0), 0);
    let mut load = 0.0f64;
    let mut speeds = Vec::new();
    let started = std::time::Instant::now();
    loop {
        app.update();
        let d = app.world().resource::<SphDiagnostics>().clone();
        if let Some(e) = &d.error {
            eprintln!("solver error: {e}");
            std::process::exit(1);
        }
        let t = d.simulated_seconds;
        if let Some(start) = o.start_tolerance {
            let mut c = app.world_mut().resource_mut::<SphConfig>();
            let theta = if t < START_SECONDS {
                start
            } else {
                o.tolerance
            };
            if c.density_tolerance != theta {
                c.density_tolerance = theta;
                c.divergence_tolerance = theta;
            }
        }
        let p = app.world().resource::<FluidParticles>();
        if p.is_empty() {
            continue;
        }
        if o.bowl && slabs.heights == (0.3, 0.7) && t >= o.settle - 1e-9 {
            // The bowl: measured from the surface of the first frame after the settling, near
            // the axis.
            let surface = surface_height(p, dx);
            let bottom = p.positions().iter().map(|x| x.y).fold(f32::MAX, f32::min) - 0.5 * dx;
            depth = surface - bottom;
            slabs = Slabs {
                side: (5.0, 7.0),
                heights: (surface - 2.5, surface - 1.0),
                surface,
            };
        }
        speeds.clear();
        speeds.extend(p.velocities().iter().map(|v| v.length()));
        let max = speeds.iter().copied().fold(0.0, f32::max);
        speeds.sort_by(f32::total_cmp);
        let median = speeds[speeds.len() / 2];
        let surface = surface_height(p, dx);
        if o.trace && (t < 0.26 || ((t / FRAME).round() as u64).is_multiple_of(8)) {
            println!(
                "t {t:.2} s: max {:.1} mm/s, median {:.2} mm/s, surface {surface:.4} m, p({:.2} m) {:.0} Pa, p({:.2} m) {:.0} Pa, {} density iterations, dt {:.2e} s",
                max * 1e3,
                median * 1e3,
                slabs.heights.0,
                slabs.pressure(p, slabs.heights.0, dx).0,
                slabs.heights.1,
                slabs.pressure(p, slabs.heights.1, dx).0,
                d.last.pressure_iterations,
                d.last.dt
            );
            if o.bowl {
                // Where the fastest particle is: its height, its distance from the bowl's
                // axis and its depth inside the bowl's sphere (BOWL_RADIUS about the bowl's
                // position).
                let centre = app
                    .world()
                    .get::<Transform>(tank_entity)
                    .map_or(Vec3::ZERO, |t| t.translation);
                let (x, v) = p
                    .positions()
                    .iter()
                    .zip(p.velocities())
                    .max_by(|a, b| a.1.length().total_cmp(&b.1.length()))
                    .expect("particles");
                let axis = Vec2::new(x.x - centre.x, x.z - centre.z).length();
                let inside = BOWL_RADIUS - (*x - centre).length();
                println!(
                    "   fastest at y {:.3} m, {axis:.3} m from the axis, {inside:.3} m inside the sheet, v ({:.3}, {:.3}, {:.3}) m/s",
                    x.y, v.x, v.y, v.z
                );
            }
            if o.layers && !o.bowl {
                let layers = (o.depth / dx).ceil() as usize + 2;
                let mut sum = vec![(0.0f64, 0.0f32, 0.0f64, 0u32, 0.0f64); layers];
                // Per layer, the interior particles' (at least 2Δ from a side wall) reported
                // pressure less ρ0·g·(depth − y), summed, and their count.
                let mut excess = vec![(0.0f64, 0u32); layers];
                let rho_g = p.rest_density() as f64 * 9.81;
                for ((x, v), &pr) in p.positions().iter().zip(p.velocities()).zip(p.pressures()) {
                    let l = ((x.y / dx).max(0.0) as usize).min(layers - 1);
                    sum[l].0 += v.length() as f64;
                    sum[l].1 = sum[l].1.max(v.length());
                    sum[l].2 += (v.x * v.x + v.z * v.z).sqrt() as f64;
                    sum[l].3 += 1;
                    sum[l].4 += x.y as f64;
                    let xs = *x - shift;
                    let side = xs.x.min(o.width - xs.x).min(xs.z).min(o.width - xs.z);
                    if o.periodic || side > 2.0 * dx {
                        excess[l].0 += pr as f64 - rho_g * (o.depth - x.y) as f64;
                        excess[l].1 += 1;
                    }
                }
                let mut ring = [(0.0f64, 0.0f32, 0u32); 4];
                for (x, v) in p.positions().iter().zip(p.velocities()) {
                    let x = *x - shift;
                    let d = x.x.min(o.width - x.x).min(x.z).min(o.width - x.z);
                    let r = ((d / dx) as usize).min(3);
                    ring[r].0 += v.length() as f64;
                    ring[r].1 = ring[r].1.max(v.length());
                    ring[r].2 += 1;
                }
                for (r, (s, m, n)) in ring.iter().enumerate().filter(|(_, s)| s.2 > 0) {
                    println!(
                        "   ring {r} (Δ from a side wall): mean {:.2} max {:.2} mm/s, {n} particles",
                        s / *n as f64 * 1e3,
                        m * 1e3
                    );
                }
                for (l, (s, m, h, n, y)) in sum.iter().enumerate().filter(|(_, s)| s.3 > 0) {
                    println!(
                        "   layer {l}: mean {:.2} max {:.2} horizontal {:.2} mm/s, {n} particles at a mean y of {:.4} m, pressure {:+.1} Pa against ρ0·g·(depth − y) inside",
                        s / *n as f64 * 1e3,
                        m * 1e3,
                        h / *n as f64 * 1e3,
                        y / *n as f64,
                        excess[l].0 / excess[l].1.max(1) as f64
                    );
                }
            }
        }
        if t >= o.settle + 0.5 - 1e-9 {
            let s0 = *surface0.get_or_insert(surface);
            drift = drift.max((surface - s0).abs());
            let centre = p.positions().iter().map(|x| x.y as f64).sum::<f64>() / p.len() as f64;
            let c0 = *centre0.get_or_insert(centre);
            centre_drift = centre_drift.max((centre - c0).abs());
            max_speed = max_speed.max(max);
            max_median = max_median.max(median);
        }
        if t >= o.seconds - 1.0 - 1e-9 {
            let (l, h) = (
                slabs.pressure(p, slabs.heights.0, dx),
                slabs.pressure(p, slabs.heights.1, dx),
            );
            low = (low.0 + l.0, low.1 + l.1);
            load += app
                .world()
                .get::<FluidForces>(tank_entity)
                .map_or(0.0, |f| f.force.y as f64);
            high = (high.0 + h.0, high.1 + h.1);
            frames += 1;
        }
        if t >= o.seconds - 1e-9 {
            break;
        }
    }
    let d = app.world().resource::<SphDiagnostics>();
    let p = app.world().resource::<FluidParticles>();
    let f = frames as f64;
    let (low, high) = ((low.0 / f, low.1 / f), (high.0 / f, high.1 / f));
    let volume = app.world().resource::<SphConfig>().particle_volume() as f64;
    let weight = p.len() as f64 * volume * p.rest_density() as f64 * 9.81;
    let load = -load / f;
    println!(
        "{} particles, Δ = {dx} m, {} steps in {:.1} s wall, {:.2} density iterations per step",
        p.len(),
        d.steps,
        started.elapsed().as_secs_f64(),
        d.avg_pressure_iterations()
    );
    println!(
        "after 0.5 s: max speed {:.1} mm/s, largest median speed {:.2} mm/s, surface drift {:.2} mm ({:.3} % of the depth), centre of mass drift {:.2} mm",
        max_speed * 1e3,
        max_median * 1e3,
        drift * 1e3,
        drift / depth * 100.0,
        centre_drift * 1e3
    );
    println!(
        "last second: p({:.2} m) = {:.0} Pa ({:+.2} % of ρ0·g·depth), p({:.2} m) = {:.0} Pa ({:+.2} %), tank load {load:.1} N ({:+.2} % of the weight); escaped {}, non-finite {}",
        slabs.heights.0,
        low.0,
        (low.0 / low.1 - 1.0) * 100.0,
        slabs.heights.1,
        high.0,
        (high.0 / high.1 - 1.0) * 100.0,
        (load / weight - 1.0) * 100.0,
        d.escaped,
        d.nan_count
    );
}
