//! Particle export: [`FluidExport`] writes the fluid's particles every `interval` of simulated
//! time as legacy VTK polydata (binary, which ParaView opens directly and Blender through its
//! VTK importers) or binary PLY (a point cloud for Blender, MeshLab, Houdini).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use bevy::prelude::*;

use crate::diagnostics::SphDiagnostics;
use crate::fluid::FluidParticles;

/// File format of [`FluidExport`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Reflect)]
pub enum ExportFormat {
    /// Legacy VTK polydata, binary (big-endian as the format requires): `frame_00000.vtk`, …
    #[default]
    Vtk,
    /// PLY, binary little-endian, one vertex per particle: `frame_00000.ply`, …
    Ply,
}

/// Per-particle values written besides the position (all on by default).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Reflect)]
pub struct ExportAttributes {
    /// Velocity (m/s, three components).
    pub velocity: bool,
    /// Density (kg/m³).
    pub density: bool,
    /// Kinematic viscosity ν (m²/s).
    pub viscosity: bool,
    /// Pressure (Pa).
    pub pressure: bool,
    /// Temperature (K).
    pub temperature: bool,
}

impl Default for ExportAttributes {
    fn default() -> Self {
        Self {
            velocity: true,
            density: true,
            viscosity: true,
            pressure: true,
            temperature: true,
        }
    }
}

/// Insert this resource to export the particles: a file `frame_NNNNN.vtk` or `.ply` in `dir`
/// (created if missing) at the first frame with particles and then at the first frame at
/// least `interval` s of simulated time after the last one. Written by the plugin after each frame's substeps. A write
/// that fails is logged, kept in `last_error` and retried at the next interval.
#[derive(Resource, Clone, Debug, Reflect)]
#[reflect(Resource)]
pub struct FluidExport {
    /// Directory of the frames.
    pub dir: PathBuf,
    /// Simulated time between frames (s); 0 writes every frame.
    pub interval: f64,
    /// File format.
    pub format: ExportFormat,
    /// Which values are written besides the position.
    pub attributes: ExportAttributes,
    /// Frames written so far (the next file's number).
    pub frames: u32,
    /// Simulated time of the next frame (s).
    pub next: f64,
    /// The last write error, if the last write failed.
    pub last_error: Option<String>,
}

impl FluidExport {
    /// VTK frames into `dir` every `interval` s, every attribute.
    pub fn vtk(dir: impl Into<PathBuf>, interval: f64) -> Self {
        Self {
            dir: dir.into(),
            interval,
            format: ExportFormat::Vtk,
            attributes: ExportAttributes::default(),
            frames: 0,
            next: 0.0,
            last_error: None,
        }
    }

    /// PLY frames into `dir` every `interval` s, every attribute.
    pub fn ply(dir: impl Into<PathBuf>, interval: f64) -> Self {
        Self {
            format: ExportFormat::Ply,
            ..Self::vtk(dir, interval)
        }
    }

    /// The path of frame `frame`.
    pub fn frame_path(&self, frame: u32) -> PathBuf {
        let ext = match self.format {
            ExportFormat::Vtk => "vtk",
            ExportFormat::Ply => "ply",
        };
        self.dir.join(format!("frame_{frame:05}.{ext}"))
    }
}

/// The attributes chosen, as (name, components, values) with values flattened.
fn chosen<'a>(p: &'a FluidParticles, a: &ExportAttributes) -> Vec<(&'static str, Column<'a>)> {
    let mut out = Vec::new();
    if a.velocity {
        out.push(("velocity", Column::Vector(&p.velocity)));
    }
    for (on, name, values) in [
        (a.density, "density", &p.density),
        (a.viscosity, "viscosity", &p.viscosity),
        (a.pressure, "pressure", &p.pressure),
        (a.temperature, "temperature", &p.temperature),
    ] {
        if on {
            out.push((name, Column::Scalar(values)));
        }
    }
    out
}

/// One exported per-particle value.
enum Column<'a> {
    Scalar(&'a [f32]),
    Vector(&'a [Vec3]),
}

/// Writes `p` as legacy VTK polydata (binary, big-endian) with the chosen attributes.
pub fn write_vtk(
    path: &Path,
    p: &FluidParticles,
    attributes: &ExportAttributes,
    time: f64,
) -> std::io::Result<()> {
    let mut w = BufWriter::new(File::create(path)?);
    let n = p.len();
    write!(
        w,
        "# vtk DataFile Version 4.2\nbevy_viscous_sph particles at t = {time:.4} s\nBINARY\nDATASET POLYDATA\nPOINTS {n} float\n"
    )?;
    for x in &p.position {
        for c in x.to_array() {
            w.write_all(&c.to_be_bytes())?;
        }
    }
    write!(w, "\nVERTICES {n} {}\n", 2 * n)?;
    for i in 0..n as u32 {
        w.write_all(&1u32.to_be_bytes())?;
        w.write_all(&i.to_be_bytes())?;
    }
    let columns = chosen(p, attributes);
    if !columns.is_empty() {
        write!(w, "\nPOINT_DATA {n}\n")?;
    }
    for (name, column) in columns {
        match column {
            Column::Vector(v) => {
                writeln!(w, "VECTORS {name} float")?;
                for x in v {
                    for c in x.to_array() {
                        w.write_all(&c.to_be_bytes())?;
                    }
                }
            }
            Column::Scalar(v) => {
                write!(w, "SCALARS {name} float 1\nLOOKUP_TABLE default\n")?;
                for c in v {
                    w.write_all(&c.to_be_bytes())?;
                }
            }
        }
        writeln!(w)?;
    }
    w.flush()
}

/// Writes `p` as binary little-endian PLY, one vertex per particle (x, y, z, then the chosen
/// attributes; the velocity as vx, vy, vz).
pub fn write_ply(
    path: &Path,
    p: &FluidParticles,
    attributes: &ExportAttributes,
) -> std::io::Result<()> {
    let mut w = BufWriter::new(File::create(path)?);
    let columns = chosen(p, attributes);
    write!(
        w,
        "ply\nformat binary_little_endian 1.0\ncomment bevy_viscous_sph particles\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\n",
        p.len()
    )?;
    for (name, column) in &columns {
        match column {
            Column::Vector(_) => {
                for c in ["x", "y", "z"] {
                    writeln!(w, "property float v{c}")?;
                }
            }
            Column::Scalar(_) => writeln!(w, "property float {name}")?,
        }
    }
    writeln!(w, "end_header")?;
    for i in 0..p.len() {
        for c in p.position[i].to_array() {
            w.write_all(&c.to_le_bytes())?;
        }
        for (_, column) in &columns {
            match column {
                Column::Vector(v) => {
                    for c in v[i].to_array() {
                        w.write_all(&c.to_le_bytes())?;
                    }
                }
                Column::Scalar(v) => w.write_all(&v[i].to_le_bytes())?,
            }
        }
    }
    w.flush()
}

/// Writes a frame when [`FluidExport`] is due (runs only while the resource exists).
pub(crate) fn export_frames(
    mut export: ResMut<FluidExport>,
    diag: Res<SphDiagnostics>,
    particles: Res<FluidParticles>,
) {
    let t = diag.simulated_seconds;
    if particles.is_empty() || t + 1e-9 < export.next {
        return;
    }
    let path = export.frame_path(export.frames);
    let result = std::fs::create_dir_all(&export.dir).and_then(|_| match export.format {
        ExportFormat::Vtk => write_vtk(&path, &particles, &export.attributes, t),
        ExportFormat::Ply => write_ply(&path, &particles, &export.attributes),
    });
    match result {
        Ok(()) => {
            export.frames += 1;
            export.next = t + export.interval.max(0.0);
            export.last_error = None;
        }
        Err(e) => {
            let msg = format!("{}: {e}", path.display());
            if export.last_error.as_deref() != Some(msg.as_str()) {
                warn!("bevy_viscous_sph: export failed: {msg}");
            }
            export.last_error = Some(msg);
            export.next = t + export.interval.max(0.0);
        }
    }
}
