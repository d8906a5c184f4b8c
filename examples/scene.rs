//! Runs a scene file: `cargo run --release --example scene -- FILE.ron [--headless]
//! [--seconds S] [--spacing M] [--report PATH] [--screenshot PATH] [--export DIR]`.
//!
//! Without `--seconds` the scene's own `duration` is run; `--spacing` overrides the file's
//! resolution. `--export DIR` writes a particle frame every 1/20 s of simulated time as legacy
//! VTK polydata through the library's `FluidExport` (`DIR/frame_00000.vtk`, …; positions with
//! velocity, density, viscosity, pressure and temperature per point), which ParaView opens
//! directly and Blender through its VTK importers.

mod common;

use std::path::Path;

use bevy::prelude::*;
use bevy_viscous_sph::prelude::*;
use common::Flags;

/// Simulated seconds between exported frames.
const EXPORT_INTERVAL: f64 = 1.0 / 20.0;

fn main() {
    let mut flags = Flags::parse_with_extras(1.0).unwrap_or_else(|e| fail(&e));
    let [file] = flags.positional.as_slice() else {
        fail("usage: scene FILE.ron [flags]; one scene file expected")
    };
    let (scene, dir) = SceneFile::load(file).unwrap_or_else(|e| fail(&e.to_string()));
    if !flags.seconds_given {
        flags.seconds = scene.duration;
    }
    let config = scene.config(flags.spacing);
    let name = if scene.name.is_empty() {
        Path::new(file)
            .file_stem()
            .map_or("scene".into(), |s| s.to_string_lossy().into_owned())
    } else {
        scene.name.clone()
    };
    let mut app = if flags.headless {
        common::headless_app(config.clone())
    } else {
        {
            let d = &config.domain;
            common::window::windowed_app(
                config.clone(),
                &flags,
                &name,
                0.5 * (d.min + d.max),
                0.9 * d.size().length(),
            )
        }
    };
    if let Err(e) = scene.apply(&mut app, &dir, flags.spacing) {
        fail(&format!("{file}: {e}"));
    }
    if let Some(out) = &flags.export {
        if let Err(e) = std::fs::create_dir_all(out) {
            fail(&format!("cannot create {}: {e}", out.display()));
        }
        app.insert_resource(FluidExport::vtk(out.clone(), EXPORT_INTERVAL));
    }
    if flags.headless {
        common::run_headless(app, &name, &flags);
    } else {
        app.run();
    }
}

fn fail(msg: &str) -> ! {
    eprintln!("{msg}");
    std::process::exit(2)
}
