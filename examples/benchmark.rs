//! Benchmark: the dam break at about 27k and 64k fluid particles, headless, printing µs per
//! particle-step, mean pressure iterations and density error, beside salva3d 0.11 (its DFSPH
//! at its default tolerances) on the same column, tank samples and frame time, in the same run.
//!
//! A second table gives the cost of the rapier coupling: the same dam break with four dynamic
//! boxes in the path of the wave.
//!
//! `cargo run --release --example benchmark -- [--seconds S] [--spacing M]` (default 0.5 s
//! simulated per solver and size; `--spacing` runs one size). `BENCH_SKIP_SALVA=1` and
//! `BENCH_SKIP_BODIES=1` leave those runs out; `BENCH_TOLERANCE=0.0005` sets our density
//! tolerance θ (default 0.001; 0.0005 is SPlisHSPlasH's). Run it on a quiet machine; ratios
//! are only meaningful within one run.
//!
//! `BENCH_SCALING=1` instead prints the scaling table: the same dam break from 8k to 1M fluid
//! particles (Δ = 0.075 … 0.015 m), each in a process of its own, timing `BENCH_STEPS` steps
//! (default 10) after 3 unmeasured ones, with each process's peak resident memory (Linux's
//! `VmHWM`) per particle.
//!
//! The first line names the neighbour search's distance test (AVX-512, AVX2 or SSE on
//! x86-64); `BEVY_VISCOUS_SPH_ROW_TEST=avx2` or `sse` measures, on one machine, the paths of
//! CPUs without AVX-512.

mod common;

use common::dam_break;

use std::time::Instant;

use bevy::prelude::{App, Transform};
use bevy_viscous_sph::prelude::*;
use salva3d::LiquidWorld;
use salva3d::kernel::CubicSplineKernel;
use salva3d::object::{Boundary, Fluid, interaction_groups::InteractionGroups};
use salva3d::solver::DFSPHSolver;

struct Row {
    particles: usize,
    us_per_particle_step: f64,
    steps: u64,
    iterations: f64,
    density_error: f64,
}

/// Four dynamic boxes (half the density of water) on the tank floor in the path of the wave,
/// and rapier's floor: the scene of the coupling-cost row.
fn spawn_bodies(app: &mut App) {
    use bevy_rapier3d::prelude::*;
    let a = dam_break::A;
    app.world_mut().spawn((
        RigidBody::Fixed,
        Collider::cuboid(5.0 * a, 0.1, a),
        Transform::from_xyz(2.5 * a, -0.1, 0.5 * a),
    ));
    for k in 0..4 {
        app.world_mut().spawn((
            RigidBody::Dynamic,
            Collider::cuboid(0.15, 0.15, 0.15),
            ColliderMassProperties::Density(500.0),
            SphBoundary::default(),
            Transform::from_xyz((1.8 + 0.8 * k as f32) * a, 0.16, 0.5 * a),
        ));
    }
}

fn run_ours(spacing: f32, seconds: f64, bodies: bool) -> Row {
    let (mut config, boundary, column) = dam_break::dam_break_scene(spacing);
    if let Some(t) = std::env::var("BENCH_TOLERANCE")
        .ok()
        .and_then(|t| t.parse::<f32>().ok())
    {
        config.density_tolerance = t;
    }
    // BENCH_PRESSURE_START=cold|force-balance measures another start of the density solve.
    match std::env::var("BENCH_PRESSURE_START").as_deref() {
        Ok("cold") => config.pressure_start = PressureStart::Cold,
        Ok("force-balance") => config.pressure_start = PressureStart::ForceBalance,
        _ => {}
    }
    let mut app = common::headless_app(config);
    app.world_mut().spawn(boundary);
    app.world_mut().spawn(column);
    if bodies {
        spawn_bodies(&mut app);
    }
    while app.world().resource::<FluidParticles>().is_empty() {
        app.update();
    }
    let start = Instant::now();
    let mut particle_steps = 0u64;
    while app.world().resource::<SphDiagnostics>().simulated_seconds < seconds {
        let before = app.world().resource::<SphDiagnostics>().steps;
        app.update();
        let d = app.world().resource::<SphDiagnostics>();
        particle_steps +=
            (d.steps - before) * app.world().resource::<FluidParticles>().len() as u64;
    }
    let wall = start.elapsed().as_secs_f64();
    let d = app.world().resource::<SphDiagnostics>();
    let t = d.seconds;
    let per = |x: f64| x * 1e6 / particle_steps.max(1) as f64;
    eprintln!(
        "  avg divergence iterations {:.2}",
        d.avg_divergence_iterations()
    );
    eprintln!(
        "  per pass (µs per particle-step): neighbours {:.3}, density {:.3}, divergence {:.3}, viscosity {:.3}, pressure {:.3}, integration {:.3}{}",
        per(t.neighbour_search),
        per(t.density),
        per(t.divergence_solve),
        per(t.viscosity),
        per(t.pressure_solve),
        per(t.integration),
        if bodies {
            " (with 4 dynamic boxes)"
        } else {
            ""
        }
    );
    Row {
        particles: app.world().resource::<FluidParticles>().len(),
        us_per_particle_step: wall * 1e6 / particle_steps.max(1) as f64,
        steps: d.steps,
        iterations: d.avg_pressure_iterations(),
        density_error: d.avg_density_error(),
    }
}

/// salva3d on the same column and tank samples, stepped with `dt` (our mean time step) so both
/// take the same steps; salva's own CFL may split a step further.
fn run_salva(spacing: f32, seconds: f64, dt: f32) -> Row {
    let (config, boundary, column) = dam_break::dam_break_scene(spacing);
    let to_na = |p: bevy::math::Vec3| salva3d::math::Vector::new(p.x, p.y, p.z);
    let fluid: Vec<_> = column.lattice(spacing).map(to_na).collect();
    let walls: Vec<_> = boundary
        .sample(&config)
        .expect("tank samples")
        .into_iter()
        .map(|s| to_na(s.0))
        .collect();
    let n = fluid.len();
    let radius = spacing / 2.0;
    let mut world = LiquidWorld::new(
        DFSPHSolver::<CubicSplineKernel, CubicSplineKernel>::new(),
        radius,
        2.0,
        1.0,
    );
    world.add_fluid(Fluid::new(fluid, radius, 1000.0, InteractionGroups::all()));
    world.add_boundary(Boundary::new(walls, InteractionGroups::all()));
    let gravity = salva3d::math::Vector::new(0.0, -9.81, 0.0);
    let frame = dt;
    let mut t = 0.0f64;
    let mut steps = 0u64;
    let start = Instant::now();
    while t < seconds {
        world.step(frame, &gravity);
        // The counters are reset at every `step`: add up its substeps.
        steps += world.counters.nsubsteps as u64;
        t += frame as f64;
    }
    let wall = start.elapsed().as_secs_f64();
    Row {
        particles: n,
        us_per_particle_step: wall * 1e6 / (steps.max(1) * n as u64) as f64,
        steps,
        iterations: f64::NAN,
        density_error: f64::NAN,
    }
}

/// Peak resident memory of this process (KiB), from Linux's `/proc/self/status`.
fn peak_memory_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// One row of the scaling table, in this process: the dam break at `spacing`, `steps` steps
/// timed after 3 unmeasured ones. Prints `ROW particles samples µs/particle-step iterations
/// density-error peak-KiB` for the parent.
fn scaling_row(spacing: f32, steps: u64) {
    let (config, boundary, column) = dam_break::dam_break_scene(spacing);
    let mut app = common::headless_app(config);
    app.world_mut().spawn(boundary);
    app.world_mut().spawn(column);
    while app.world().resource::<FluidParticles>().is_empty() {
        app.update();
    }
    let step_count = |app: &App| app.world().resource::<SphDiagnostics>().steps;
    while step_count(&app) < 3 {
        app.update();
    }
    let (s0, iterations0, seconds0) = {
        let d = app.world().resource::<SphDiagnostics>();
        (
            d.steps,
            d.avg_pressure_iterations() * d.steps as f64,
            d.seconds,
        )
    };
    let n = app.world().resource::<FluidParticles>().len() as u64;
    let start = Instant::now();
    while step_count(&app) < s0 + steps {
        app.update();
    }
    let wall = start.elapsed().as_secs_f64();
    let d = app.world().resource::<SphDiagnostics>();
    let taken = d.steps - s0;
    let iterations = (d.avg_pressure_iterations() * d.steps as f64 - iterations0) / taken as f64;
    let per_particle_step = |seconds: f64| seconds * 1e6 / (taken * n) as f64;
    println!(
        "ROW {n} {} {:.4} {iterations:.2} {:.5} {} {:.4} {:.4}",
        app.world().resource::<BoundarySamples>().len(),
        per_particle_step(wall),
        d.avg_density_error(),
        peak_memory_kib().map_or("n/a".into(), |k| k.to_string()),
        per_particle_step(d.seconds.neighbour_search - seconds0.neighbour_search),
        per_particle_step(d.seconds.pressure_solve - seconds0.pressure_solve) / iterations.max(1.0),
    );
}

/// The scaling table: every size in a child process (so that each peak memory is its own).
fn scaling_table() {
    let steps: u64 = std::env::var("BENCH_STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10);
    let exe = std::env::current_exe().expect("the benchmark's own path");
    println!(
        "| fluid particles | boundary samples | µs per particle-step | pressure iterations | density error | neighbour search (µs per particle-step) | density solve (µs per particle-iteration) | peak memory (MiB) | per particle (KiB) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for spacing in [0.075f32, 0.05, 0.0375, 0.025, 0.015] {
        let out = std::process::Command::new(&exe)
            .env("BENCH_SCALING_ONE", spacing.to_string())
            .env("BENCH_STEPS", steps.to_string())
            .output()
            .expect("run one size");
        let text = String::from_utf8_lossy(&out.stdout);
        let Some(row) = text.lines().find_map(|l| l.strip_prefix("ROW ")) else {
            println!("| Δ = {spacing} m: failed ({}) |", out.status);
            continue;
        };
        let f: Vec<&str> = row.split_whitespace().collect();
        let n: f64 = f[0].parse().unwrap_or(f64::NAN);
        let kib: f64 = f[5].parse().unwrap_or(f64::NAN);
        let error: f64 = f[4].parse().unwrap_or(f64::NAN);
        println!(
            "| {} | {} | {} | {} | {:.3} % | {} | {} | {:.0} | {:.2} |",
            f[0],
            f[1],
            f[2],
            f[3],
            error * 100.0,
            f[6],
            f[7],
            kib / 1024.0,
            kib / n
        );
    }
}

fn print_ours(ours: &Row) {
    println!(
        "| {} | bevy_viscous_sph | {} | {:.2} | {:.2} | {:.3} % | |",
        ours.particles,
        ours.steps,
        ours.us_per_particle_step,
        ours.iterations,
        ours.density_error * 100.0
    );
}

fn main() {
    if let Some(spacing) = std::env::var("BENCH_SCALING_ONE")
        .ok()
        .and_then(|s| s.parse::<f32>().ok())
    {
        let steps = std::env::var("BENCH_STEPS")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(10);
        return scaling_row(spacing, steps);
    }
    if std::env::var_os("BENCH_SCALING").is_some() {
        return scaling_table();
    }
    let flags = common::Flags::parse(0.5).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    println!(
        "neighbour distance test: {} (BEVY_VISCOUS_SPH_ROW_TEST=sse or avx2 caps it)",
        bevy_viscous_sph::diagnostics::neighbour_row_test()
    );
    println!(
        "| particles | solver | steps | µs per particle-step | avg pressure iterations | avg density error | salva3d / ours |"
    );
    println!("|---|---|---|---|---|---|---|");
    // `--spacing M` runs one resolution; BENCH_SKIP_SALVA=1 leaves salva3d out (for quick
    // iteration on our own figures).
    let skip_salva = std::env::var_os("BENCH_SKIP_SALVA").is_some();
    let spacings = flags.spacing.map_or(vec![0.05f32, 0.0375], |s| vec![s]);
    let mut coupling = Vec::new();
    for spacing in spacings {
        let ours = run_ours(spacing, flags.seconds, false);
        if std::env::var_os("BENCH_SKIP_BODIES").is_none() {
            let with = run_ours(spacing, flags.seconds, true);
            coupling.push((
                ours.particles,
                ours.us_per_particle_step,
                with.us_per_particle_step,
            ));
        }
        let dt = (flags.seconds / ours.steps.max(1) as f64) as f32;
        if skip_salva {
            print_ours(&ours);
            continue;
        }
        let salva = run_salva(spacing, flags.seconds, dt);
        print_ours(&ours);
        println!(
            "| {} | salva3d 0.11 | {} | {:.2} | {} | {} | {:.2} |",
            salva.particles,
            salva.steps,
            salva.us_per_particle_step,
            if salva.iterations.is_nan() {
                "n/a".into()
            } else {
                format!("{:.2}", salva.iterations)
            },
            if salva.density_error.is_nan() {
                "n/a".into()
            } else {
                format!("{:.3}", salva.density_error)
            },
            salva.us_per_particle_step / ours.us_per_particle_step
        );
    }
    if !coupling.is_empty() {
        println!();
        println!(
            "| particles | µs per particle-step, no bodies | with 4 dynamic boxes | coupling cost |"
        );
        println!("|---|---|---|---|");
        for (n, without, with) in coupling {
            println!(
                "| {n} | {without:.2} | {with:.2} | {:+.0} % |",
                (with / without - 1.0) * 100.0
            );
        }
    }
}
