//! Butter melting on a hot plate (paper experiment 5, `assets/scenes/butter.ron`): 5.2k
//! particles of a Cross fluid with a [`ThermalModel`]; heat conducted up from the plate
//! softens the solid-like block, which keeps its shape, then slumps and spreads. Drawn as a
//! surface coloured by temperature (blue 278 K to red 335 K; `V` shows the particles).
//!
//! `cargo run --release --example butter [-- --headless --seconds S --spacing M --report PATH
//! --screenshot PATH]`. The report's `extra` holds the block's height, spread and melted
//! fraction over time.

mod common;

use bevy::prelude::*;
use bevy_viscous_sph::prelude::*;
use common::ReportExtras;

/// Top of the plate (m), centre of the block, and the melting point (K), as in the scene file.
const PLATE_TOP: f32 = 5.0;
const CENTRE: Vec2 = Vec2::new(16.0, 16.0);
const MELTING_POINT: f32 = 305.0;

fn main() {
    let (mut app, flags, _) =
        common::scene_example("butter", |_| (Vec3::new(CENTRE.x, 6.0, CENTRE.y), 9.0));
    if !flags.headless {
        // Butter's own look (pale yellow); `C` shows the temperature among other colours.
        common::window::with_surface(&mut app, bevy_viscous_sph::render::ColourBy::Material);
        app.init_resource::<common::window::HudExtra>();
        // Interactive: the fluid takes at most 12 ms of a frame (at least one substep) and
        // runs slower than real time when that is not enough (no dynamic body to keep in step).
        // One thread leaves the other core to the renderer (lavapipe here, 800×450: 29.0-29.9
        // frames per second against 28.2-28.7 on both cores).
        let mut config = app.world_mut().resource_mut::<SphConfig>();
        config.frame_budget = Some(0.012);
        config.threads = Some(1);
    }
    app.init_resource::<ReportExtras>()
        .init_resource::<History>()
        .add_systems(PostUpdate, measure);
    common::run_example(app, "butter", &flags);
}

/// Height above the plate, spread from the centre (m) and melted fraction, every 0.1 s.
#[derive(Resource, Default)]
struct History {
    next: f64,
    rows: Vec<[f64; 6]>,
}

fn measure(
    particles: Res<FluidParticles>,
    diag: Res<SphDiagnostics>,
    mut history: ResMut<History>,
    mut extras: ResMut<ReportExtras>,
    hud: Option<ResMut<common::window::HudExtra>>,
) {
    let t = diag.simulated_seconds;
    if particles.is_empty() || t + 1e-9 < history.next {
        return;
    }
    history.next = t + 0.1;
    let p = &*particles;
    let height = p
        .positions()
        .iter()
        .map(|x| x.y - PLATE_TOP)
        .fold(0.0f32, f32::max);
    let spread = p
        .positions()
        .iter()
        .map(|x| (Vec2::new(x.x, x.z) - CENTRE).abs().max_element())
        .fold(0.0f32, f32::max);
    let melted = p
        .temperatures()
        .iter()
        .filter(|&&t| t >= MELTING_POINT)
        .count() as f64
        / p.len() as f64;
    let (lo, hi) = p
        .temperatures()
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), &t| (a.min(t), b.max(t)));
    history.rows.push([
        t,
        height as f64,
        spread as f64,
        melted,
        lo as f64,
        hi as f64,
    ]);
    let first = history.rows[0];
    extras.0 = serde_json::json!({
        "columns": ["time_s", "height_m", "half_width_m", "melted_fraction", "min_temperature_K", "max_temperature_K"],
        "rows": history.rows,
        "initial_height_m": first[1],
        "final_height_m": height,
        "initial_half_width_m": first[2],
        "final_half_width_m": spread,
        "melted_fraction": melted,
    });
    if let Some(mut h) = hud {
        h.0 = format!(
            "height {height:.2} m   half width {spread:.2} m   melted {:.0} %   {lo:.0}-{hi:.0} K",
            melted * 100.0
        );
    }
}
