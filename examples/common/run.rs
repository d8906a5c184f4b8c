//! Building and running an example: its scene, the headless runner with its progress line.

use super::*;

/// Loads the example's scene file (`assets/scenes/{example}.ron`, or the positional argument)
/// and builds the headless or windowed app for it with the common flags; the scene's own
/// duration applies without `--seconds`. Exits with a message on bad flags or a bad scene.
pub fn scene_example(
    example: &str,
    camera: impl FnOnce(&SceneFile) -> (Vec3, f32),
) -> (App, Flags, SceneFile) {
    let fail = |m: &str| -> ! {
        eprintln!("{m}");
        std::process::exit(2)
    };
    let mut flags = Flags::parse_with_extras(1.0).unwrap_or_else(|e| fail(&e));
    if flags.export.is_some() {
        fail("this example does not take --export (the scene example does)");
    }
    let file = match flags.positional.as_slice() {
        [] => format!("{}/assets/scenes/{example}.ron", env!("CARGO_MANIFEST_DIR")),
        [f] => f.clone(),
        _ => fail("at most one scene file expected"),
    };
    let (scene, dir) = SceneFile::load(&file).unwrap_or_else(|e| fail(&e.to_string()));
    if !flags.seconds_given {
        flags.seconds = scene.duration;
    }
    let config = scene.config(flags.spacing);
    let mut app = if flags.headless {
        headless_app(config)
    } else {
        {
            let (focus, radius) = camera(&scene);
            window::windowed_app(config, &flags, example, focus, radius)
        }
    };
    if let Err(e) = scene.apply(&mut app, &dir, flags.spacing) {
        fail(&format!("{file}: {e}"));
    }
    app.insert_resource(flags.clone());
    (app, flags, scene)
}

/// Runs an app from [`scene_example`]: headless to the end with the report, or the window.
pub fn run_example(app: App, example: &str, flags: &Flags) {
    if flags.headless {
        run_headless(app, example, flags);
    } else {
        let mut app = app;
        app.run();
    }
}

/// Fixed step of the examples (s).
pub const FRAME: f64 = 1.0 / 60.0;

/// A headless app (MinimalPlugins) stepping the fluid and rapier by exact fixed frames.
pub fn headless_app(config: SphConfig) -> App {
    bevy_viscous_sph::testing::headless_app_with_rapier_at(config, FRAME)
}

/// Runs a headless app until `flags.seconds` are simulated, printing progress with an ETA,
/// then writes the report. Exits non-zero if the solver reported an error.
pub fn run_headless(mut app: App, example: &str, flags: &Flags) {
    let start = Instant::now();
    let mut next_print = 0.0;
    loop {
        app.update();
        let d = app.world().resource::<SphDiagnostics>();
        let t = d.simulated_seconds;
        if let Some(e) = &d.error {
            eprintln!("error: {e}");
            break;
        }
        let wall = start.elapsed().as_secs_f64();
        if t >= next_print || t >= flags.seconds {
            let eta = if t > 0.0 {
                wall / t * (flags.seconds - t).max(0.0)
            } else {
                0.0
            };
            println!(
                "t = {t:7.3} / {:.3} s  steps {:6}  dt {:.2e} s  density error {:.3} %  iterations {}  max speed {:.2} m/s  wall {wall:.1} s  ETA {eta:.1} s",
                flags.seconds,
                d.steps,
                d.last.dt,
                d.last.avg_density_error * 100.0,
                d.last.pressure_iterations,
                d.last.max_speed
            );
            next_print = t + (flags.seconds / 20.0).max(FRAME);
        }
        if t >= flags.seconds - 1e-9 {
            break;
        }
    }
    let r = report(&mut app, example, start.elapsed().as_secs_f64());
    write_report(&flags.report, &r);
    if r.error.is_some() {
        std::process::exit(2);
    }
}
