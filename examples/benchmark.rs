//! Benchmark: the dam break at about 27k and 64k particles, headless, printing µs per
//! particle-step, mean pressure iterations and density error.
//!
//! `cargo run --release --example benchmark -- [--seconds S]` (default 0.3 s of simulated time
//! per size). Run it on a quiet machine.

mod common;

#[path = "dam_break.rs"]
#[allow(dead_code)]
mod dam_break;

use std::time::Instant;

use bevy_viscous_sph::prelude::*;

fn main() {
    let flags = common::Flags::parse(0.3).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    println!(
        "| particles | spacing (m) | steps | µs per particle-step | avg pressure iterations | avg divergence iterations | avg density error |"
    );
    println!("|---|---|---|---|---|---|---|");
    for spacing in [0.05f32, 0.0375] {
        let (config, boundary, column) = dam_break::dam_break_scene(spacing);
        let mut app = common::headless_app(config);
        app.world_mut().spawn(boundary);
        app.world_mut().spawn(column);
        // Spawn, then time only the stepping.
        while app.world().resource::<FluidParticles>().is_empty() {
            app.update();
        }
        let start = Instant::now();
        let steps0 = app.world().resource::<SphDiagnostics>().steps;
        let mut particle_steps = 0u64;
        while app.world().resource::<SphDiagnostics>().simulated_seconds < flags.seconds {
            let before = app.world().resource::<SphDiagnostics>().steps;
            app.update();
            let d = app.world().resource::<SphDiagnostics>();
            particle_steps +=
                (d.steps - before) * app.world().resource::<FluidParticles>().len() as u64;
        }
        let wall = start.elapsed().as_secs_f64();
        let d = app.world().resource::<SphDiagnostics>();
        println!(
            "| {} | {spacing} | {} | {:.2} | {:.2} | {:.2} | {:.3} % |",
            app.world().resource::<FluidParticles>().len(),
            d.steps - steps0,
            wall * 1e6 / particle_steps.max(1) as f64,
            d.avg_pressure_iterations(),
            d.avg_divergence_iterations(),
            d.avg_density_error() * 100.0
        );
    }
}
