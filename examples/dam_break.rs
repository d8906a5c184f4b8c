//! Dam break after Martin & Moyce (1952): a water column of width a and height 2a at one end
//! of a closed tank 5a long (ν = 1e-6 m²/s, I = 0). a = 1.2 m; at the default spacing of
//! 0.05 m the column holds 24 × 48 × 24 = 27 648 particles.
//!
//! `cargo run --release --example dam_break -- [--headless] [--seconds S] [--spacing M]
//! [--report PATH] [--screenshot PATH]`

mod common;

use bevy::prelude::*;
use common::Flags;
use common::dam_break::{A, dam_break_scene};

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
