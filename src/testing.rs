//! Headless harness for tests, benchmarks and tools: an app that steps in exact fixed frames
//! without a window, with or without rapier, and a runner that steps it to a simulated time.
//! The crate's own tests, validation and stability suites use it.

use std::time::Duration;

use bevy::app::App;
use bevy::prelude::{Fixed, MinimalPlugins, Time, TransformPlugin};
use bevy::time::TimeUpdateStrategy;
use bevy_rapier3d::prelude::{NoUserData, RapierPhysicsPlugin, TimestepMode};

use crate::config::SphConfig;
use crate::diagnostics::SphDiagnostics;
use crate::error::SphError;
use crate::plugin::SphPlugin;

/// Length of one fixed frame of the harness (s); the fluid substeps inside it as its time
/// step needs.
pub const FRAME: f64 = 1.0 / 40.0;

/// `MinimalPlugins`, `TransformPlugin`, `config`, and [`SphPlugin`] in `FixedUpdate`, with one
/// fixed frame of [`FRAME`] per `app.update()`.
pub fn headless_app(config: SphConfig) -> App {
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, TransformPlugin))
        .insert_resource(config)
        .insert_resource(Time::<Fixed>::from_duration(Duration::from_secs_f64(FRAME)))
        .insert_resource(TimeUpdateStrategy::FixedTimesteps(1))
        .add_plugins(SphPlugin::default());
    app
}

/// [`headless_app`] with rapier stepping in `FixedUpdate` at the same frame (one substep).
pub fn headless_app_with_rapier(config: SphConfig) -> App {
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, TransformPlugin))
        .insert_resource(config)
        .insert_resource(Time::<Fixed>::from_duration(Duration::from_secs_f64(FRAME)))
        .insert_resource(TimeUpdateStrategy::FixedTimesteps(1))
        .insert_resource(TimestepMode::Fixed {
            dt: FRAME as f32,
            substeps: 1,
        })
        .add_plugins(RapierPhysicsPlugin::<NoUserData>::default().in_fixed_schedule())
        .add_plugins(SphPlugin::default());
    app
}

/// Updates `app` until the fluid has simulated at least `seconds` in total. Stops with the
/// solver's error if it reports one and the fluid stops advancing, or with
/// [`SphError::Scene`] if the clock has not moved for 1000 updates.
pub fn run_until(app: &mut App, seconds: f64) -> Result<(), SphError> {
    let (mut last, mut still) = (f64::NEG_INFINITY, 0u32);
    loop {
        let d = app.world().resource::<SphDiagnostics>();
        let t = d.simulated_seconds;
        if t >= seconds - 1e-9 {
            return Ok(());
        }
        if t > last {
            (last, still) = (t, 0);
        } else {
            still += 1;
            if still >= 1000 {
                return Err(d.error.clone().unwrap_or_else(|| {
                    SphError::Scene(format!("the fluid does not advance past {t} s"))
                }));
            }
        }
        app.update();
    }
}
