//! `FluidExport`: particle frames as VTK (read back with vtkio) and PLY (header and binary
//! body read back here), at the chosen interval and with the chosen attributes.

mod common;

use bevy::prelude::*;
use bevy_viscous_sph::prelude::*;
use common::*;

fn scene(export: FluidExport) -> App {
    let mut app = small_dam_break(FluidMaterial::water(), 0.0);
    app.insert_resource(export);
    app
}

fn out_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("bevy_viscous_sph_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// VTK every 0.1 s for 0.5 s (the first at the first frame with particles, then each at least
/// 0.1 s after the last: five here, at 1/40 s frames), each a polydata with one
/// vertex per particle, positions equal to the particles' at the last frame (1e-6 m), and the
/// velocity, density, viscosity, pressure and temperature arrays, as vtkio reads them.
#[test]
fn vtk_frames_hold_the_particles_and_their_values() {
    use vtkio::model::*;
    let dir = out_dir("vtk");
    let mut app = scene(FluidExport::vtk(&dir, 0.1));
    start(&mut app);
    run_until(&mut app, 0.5);
    assert_clean(&app);
    let export = app.world().resource::<FluidExport>().clone();
    assert!(export.last_error.is_none(), "{:?}", export.last_error);
    let files = std::fs::read_dir(&dir).unwrap().count();
    println!("VTK: {} frames in {}", export.frames, dir.display());
    assert_eq!(files as u32, export.frames);
    assert!((5..=7).contains(&export.frames), "{} frames", export.frames);
    let last = export.frame_path(export.frames - 1);
    let vtk = Vtk::import(&last).unwrap();
    let DataSet::PolyData { pieces, .. } = vtk.data else {
        panic!("not polydata");
    };
    let Piece::Inline(piece) = &pieces[0] else {
        panic!("not inline");
    };
    let p = particles(&app);
    let points: Vec<f32> = piece.points.clone().into_vec().unwrap();
    assert_eq!(points.len(), 3 * p.len());
    for (k, x) in p.positions().iter().enumerate() {
        let q = Vec3::new(points[3 * k], points[3 * k + 1], points[3 * k + 2]);
        assert!(q.distance(*x) < 1e-6, "point {k}: {q} vs {x}");
    }
    assert_eq!(piece.num_verts(), p.len());
    let names: Vec<String> = piece
        .data
        .point
        .iter()
        .map(|a| match a {
            Attribute::DataArray(d) => d.name.clone(),
            Attribute::Field { name, .. } => name.clone(),
        })
        .collect();
    assert_eq!(
        names,
        [
            "velocity",
            "density",
            "viscosity",
            "pressure",
            "temperature"
        ]
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// PLY every frame with only the density: the header names x, y, z and density, and the body
/// is exactly 16 bytes per particle whose first vertex is the first particle.
#[test]
fn ply_frames_hold_the_chosen_attributes() {
    let dir = out_dir("ply");
    let mut export = FluidExport::ply(&dir, 0.0);
    export.attributes = ExportAttributes {
        velocity: false,
        density: true,
        viscosity: false,
        pressure: false,
        temperature: false,
    };
    let mut app = scene(export);
    start(&mut app);
    app.update();
    let export = app.world().resource::<FluidExport>().clone();
    assert!(export.frames >= 2, "{} frames", export.frames);
    let bytes = std::fs::read(export.frame_path(export.frames - 1)).unwrap();
    let end = b"end_header\n";
    let at = bytes
        .windows(end.len())
        .position(|w| w == end)
        .expect("a PLY header")
        + end.len();
    let header = std::str::from_utf8(&bytes[..at]).unwrap();
    let p = particles(&app);
    assert!(header.contains(&format!("element vertex {}", p.len())));
    let props: Vec<&str> = header
        .lines()
        .filter_map(|l| l.strip_prefix("property float "))
        .collect();
    assert_eq!(props, ["x", "y", "z", "density"]);
    let body = &bytes[at..];
    assert_eq!(body.len(), 16 * p.len());
    let f = |k: usize| f32::from_le_bytes(body[4 * k..4 * k + 4].try_into().unwrap());
    assert_eq!(Vec3::new(f(0), f(1), f(2)), p.positions()[0]);
    assert_eq!(f(3), p.densities()[0]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A directory that cannot be created is an error kept in `last_error`, not a panic, and the
/// fluid goes on.
#[test]
fn a_failed_export_is_reported_and_the_fluid_goes_on() {
    let file = out_dir("not_a_dir");
    std::fs::write(&file, b"a file").unwrap();
    let mut app = scene(FluidExport::vtk(file.join("frames"), 0.05));
    start(&mut app);
    run_until(&mut app, 0.2);
    assert_clean(&app);
    let export = app.world().resource::<FluidExport>().clone();
    assert_eq!(export.frames, 0);
    assert!(export.last_error.is_some());
    assert!(diagnostics(&app).simulated_seconds >= 0.2 - 1e-9);
    let _ = std::fs::remove_file(&file);
}
