//! Runs a scene file: `cargo run --release --example scene -- FILE.ron [--headless]
//! [--seconds S] [--spacing M] [--report PATH] [--screenshot PATH] [--export DIR]`.
//!
//! Without `--seconds` the scene's own `duration` is run; `--spacing` overrides the file's
//! resolution. `--export DIR` writes a particle frame every 1/20 s of simulated time as legacy
//! VTK polydata (`DIR/frame_00000.vtk`, …; positions with velocity, density, viscosity and
//! pressure per point), which ParaView opens directly and Blender through its VTK importers.

mod common;

use std::path::{Path, PathBuf};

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
        app.insert_resource(Export {
            dir: out.clone(),
            next: 0.0,
            frame: 0,
        })
        .add_systems(PostUpdate, export_frames);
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

#[derive(Resource)]
struct Export {
    dir: PathBuf,
    next: f64,
    frame: u32,
}

fn export_frames(
    mut export: ResMut<Export>,
    diag: Res<SphDiagnostics>,
    particles: Res<FluidParticles>,
) {
    let t = diag.simulated_seconds;
    if particles.is_empty() || t + 1e-9 < export.next {
        return;
    }
    let path = export.dir.join(format!("frame_{:05}.vtk", export.frame));
    if let Err(e) = write_vtk(&path, &particles, t) {
        eprintln!("export: {e}");
    }
    export.frame += 1;
    export.next += EXPORT_INTERVAL;
}

/// Writes the particles as legacy VTK polydata (binary, big-endian as the format requires).
fn write_vtk(path: &Path, p: &FluidParticles, t: f64) -> Result<(), String> {
    use vtkio::model::*;
    let n = p.len();
    let flat = |v: &[Vec3]| v.iter().flat_map(|x| x.to_array()).collect::<Vec<f32>>();
    let scalars = |name: &str, v: &[f32]| {
        Attribute::DataArray(DataArray {
            name: name.into(),
            elem: ElementType::Scalars {
                num_comp: 1,
                lookup_table: None,
            },
            data: IOBuffer::new(v.to_vec()),
        })
    };
    let piece = PolyDataPiece {
        points: IOBuffer::new(flat(&p.position)),
        verts: Some(VertexNumbers::Legacy {
            num_cells: n as u32,
            vertices: (0..n as u32).flat_map(|i| [1, i]).collect(),
        }),
        lines: None,
        polys: None,
        strips: None,
        data: Attributes {
            point: vec![
                Attribute::DataArray(DataArray {
                    name: "velocity".into(),
                    elem: ElementType::Vectors,
                    data: IOBuffer::new(flat(&p.velocity)),
                }),
                scalars("density", &p.density),
                scalars("viscosity", &p.viscosity),
                scalars("pressure", &p.pressure),
            ],
            cell: Vec::new(),
        },
    };
    Vtk {
        version: Version::new_legacy(4, 2),
        title: format!("bevy_viscous_sph particles at t = {t:.4} s"),
        byte_order: ByteOrder::BigEndian,
        data: DataSet::inline(piece),
        file_path: None,
    }
    .export_be(path)
    .map_err(|e| format!("{}: {e:?}", path.display()))
}
