//! Dam break after Martin & Moyce (1952): a water column of width a and height 2a at one end
//! of a closed tank 5a long (ν = 1e-6 m²/s, I = 0). a = 1.2 m; at the default spacing of
//! 0.05 m the column holds 24 × 48 × 24 = 27 648 particles.
//!
//! `cargo run --release --example dam_break -- [--headless] [--seconds S] [--spacing M]
//! [--report PATH] [--screenshot PATH]`

mod common;

use bevy::prelude::*;
use bevy_viscous_sph::prelude::*;
use common::Flags;

/// Column width a (m).
pub const A: f32 = 1.2;

/// Config, tank and column of the dam break at `spacing` (m).
pub fn dam_break_scene(spacing: f32) -> (SphConfig, StaticBoundary, FluidBlock) {
    let tank = Vec3::new(5.0 * A, 2.0 * A, A);
    let config = SphConfig {
        spacing,
        domain: Domain::new(Vec3::ZERO, tank),
        ..default()
    };
    let boundary = StaticBoundary::tank(Vec3::ZERO, tank);
    let column = FluidBlock::new(Vec3::ZERO, Vec3::new(A, 2.0 * A, A), FluidMaterial::water());
    (config, boundary, column)
}

fn main() {
    let flags = match Flags::parse(3.0) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    let (config, boundary, column) = dam_break_scene(flags.spacing.unwrap_or(0.05));
    let mut app = if flags.headless {
        common::headless_app(config)
    } else {
        {
            common::window::windowed_app(
                config,
                &flags,
                "dam_break",
                Vec3::new(2.5 * A, 0.5 * A, 0.5 * A),
                4.5 * A,
            )
        }
    };
    app.world_mut().spawn(boundary);
    app.world_mut().spawn(column);
    if flags.headless {
        common::run_headless(app, "dam_break", &flags);
    } else {
        app.run();
    }
}
