//! The fluid drawn as a liquid surface: splashsurf_lib reconstructs a triangle mesh from the
//! particles (marching cubes on an SPH density map) on a background task; the newest finished
//! mesh replaces the shown one, so the frame rate does not wait for the reconstruction.
//!
//! Smoothing, both optional ([`SurfaceSettings`]): the particle centres are smoothed before the
//! reconstruction (Yu & Turk 2013, eq. 6: x̄ᵢ = (1 − λ)xᵢ + λ Σⱼ wᵢⱼxⱼ / Σⱼ wᵢⱼ with
//! w = 1 − (r/R)³ inside R), and the mesh after it by Laplacian passes followed by one offset
//! along the normals that gives back the volume the mesh enclosed before them. On a block of
//! disordered particles (±0.2Δ) the defaults take the top face's ripples from 3.8 to 1.0 mm
//! RMS at Δ = 0.1 m and move it by 0.8 mm (the test below); edges and corners round off over
//! about a spacing. Yu & Turk's anisotropic kernels are not implemented (splashsurf_lib 0.14
//! has none): the density map stays isotropic.

use bevy::prelude::*;

use crate::error::SphError;
use splashsurf_lib::nalgebra::Vector3;
use splashsurf_lib::sph_interpolation::SphInterpolator;
use splashsurf_lib::{Aabb3d, Parameters, reconstruct_surface};

/// How the surface is reconstructed and smoothed. Lengths are in particle spacings Δ.
#[derive(Clone, Copy, Debug, PartialEq, Reflect)]
pub struct SurfaceSettings {
    /// Marching-cubes cell size (Δ). Default 0.62 (one particle radius, r = Δ(3/4π)^⅓).
    pub cell: f32,
    /// Kernel support of the density map (Δ). Default 2.48 (four particle radii).
    pub support: f32,
    /// Iso-surface level as a fraction of the rest density. Default 0.6.
    pub iso: f32,
    /// Weight λ of the neighbour mean in the particle-centre smoothing (0: none). Default 0.25.
    pub centre_smoothing: f32,
    /// Radius of the centre smoothing (Δ). Default 2.
    pub centre_radius: f32,
    /// Laplacian passes over the mesh, followed by the offset that restores its volume
    /// (0: none). Default 8.
    pub mesh_smoothing: u32,
    /// Wall time per reconstruction may take at most this share of one core on average
    /// (the next starts no sooner than `duration / share` after the last). Default 0.125.
    pub cpu_share: f32,
}

impl Default for SurfaceSettings {
    fn default() -> Self {
        Self {
            cell: PARTICLE_RADIUS,
            support: 4.0 * PARTICLE_RADIUS,
            iso: 0.6,
            centre_smoothing: 0.25,
            centre_radius: 2.0,
            mesh_smoothing: 8,
            cpu_share: 0.125,
        }
    }
}

impl SurfaceSettings {
    /// Checks every field: `cell` in [0.2, 4] Δ (a finer grid costs cells as 1/cell³),
    /// `support` in [cell, 8] Δ, `iso` in (0, 2), `centre_smoothing` in [0, 1],
    /// `centre_radius` in [0, 4] Δ, `mesh_smoothing` at most 100, `cpu_share` in (0, 1].
    pub fn validate(&self) -> Result<(), SphError> {
        let within = |field, v: f32, lo: f32, hi: f32, req| {
            if v.is_finite() && v >= lo && v <= hi {
                Ok(())
            } else {
                Err(SphError::param(field, v as f64, req))
            }
        };
        within(
            "surface.cell",
            self.cell,
            0.2,
            4.0,
            "must be in [0.2, 4] spacings",
        )?;
        within(
            "surface.support",
            self.support,
            self.cell,
            8.0,
            "must be in [cell, 8] spacings",
        )?;
        within("surface.iso", self.iso, 1e-3, 2.0, "must be in (0, 2)")?;
        within(
            "surface.centre_smoothing",
            self.centre_smoothing,
            0.0,
            1.0,
            "must be in [0, 1]",
        )?;
        within(
            "surface.centre_radius",
            self.centre_radius,
            0.0,
            4.0,
            "must be in [0, 4] spacings",
        )?;
        within(
            "surface.mesh_smoothing",
            self.mesh_smoothing as f32,
            0.0,
            100.0,
            "must be at most 100",
        )?;
        within(
            "surface.cpu_share",
            self.cpu_share,
            1e-3,
            1.0,
            "must be in (0, 1]",
        )
    }
}

/// Radius of a sphere of volume Δ³, in Δ.
const PARTICLE_RADIUS: f32 = 0.620_350_5;

/// A reconstructed surface: positions (m), unit normals and colours (linear RGB, alpha the
/// gloss) per vertex, triangles as index triples.
#[derive(Clone, Debug, Default)]
pub struct SurfaceMesh {
    /// Vertex positions (m).
    pub positions: Vec<[f32; 3]>,
    /// Unit vertex normals, pointing out of the fluid.
    pub normals: Vec<[f32; 3]>,
    /// Vertex colours (linear RGB, alpha the gloss), interpolated from the particles'.
    pub colours: Vec<[f32; 4]>,
    /// Triangles, three vertex indices each.
    pub indices: Vec<u32>,
    /// Wall time of the reconstruction (ms).
    pub ms: f32,
}

/// Reconstructs the surface of particles at `positions` (m, spacing `spacing`, rest density
/// `rest_density`) with per-particle `colours`, smoothed as `settings` say. `None` when there
/// is no surface (fewer than four particles, settings that fail [`SurfaceSettings::validate`],
/// or splashsurf found none). Single-threaded: it
/// runs beside the fluid's step, whose parallel loops would otherwise take its jobs.
pub fn reconstruct(
    positions: &[Vec3],
    colours: &[[f32; 4]],
    spacing: f32,
    rest_density: f32,
    settings: &SurfaceSettings,
) -> Option<SurfaceMesh> {
    let t0 = std::time::Instant::now();
    if positions.len() < 4
        || colours.len() != positions.len()
        || settings.validate().is_err()
        || !(spacing.is_finite() && spacing > 0.0)
    {
        return None;
    }
    let mut points: Vec<Vector3<f32>> = positions
        .iter()
        .map(|p| Vector3::new(p.x, p.y, p.z))
        .collect();
    if settings.centre_smoothing > 0.0 {
        smooth_centres(
            &mut points,
            settings.centre_radius * spacing,
            settings.centre_smoothing,
        );
    }
    let radius = PARTICLE_RADIUS * spacing;
    let support = settings.support * spacing;
    let mut params = Parameters::new(radius, support, settings.cell * spacing);
    params.rest_density = rest_density;
    params.iso_surface_threshold = settings.iso;
    params.global_neighborhood_list = false;
    params.enable_multi_threading = false;
    let surface = reconstruct_surface::<i64, f32>(&points, &params).ok()?;
    let mut mesh = surface.mesh;
    if mesh.triangles.is_empty() {
        return None;
    }
    if settings.mesh_smoothing > 0 {
        let tris: Vec<[usize; 3]> = mesh.triangles.clone();
        smooth_mesh(&mut mesh.vertices, &tris, settings.mesh_smoothing);
    }
    let normals = mesh.vertex_normals();
    let mass = rest_density * spacing * spacing * spacing;
    let interpolated = match surface.particle_densities {
        Some(densities) if densities.len() == points.len() => {
            let interp = SphInterpolator::new(&points, &densities, mass, support);
            let rgba: Vec<Vector3<f32>> = colours
                .iter()
                .map(|c| Vector3::new(c[0], c[1], c[2]))
                .collect();
            let gloss: Vec<f32> = colours.iter().map(|c| c[3]).collect();
            let rgb = interp.interpolate_vector_quantity(&rgba, &mesh.vertices, true);
            let a = interp.interpolate_scalar_quantity(&gloss, &mesh.vertices, true);
            Some(
                rgb.iter()
                    .zip(&a)
                    .map(|(c, &a)| {
                        [
                            c.x.clamp(0.0, 1.0),
                            c.y.clamp(0.0, 1.0),
                            c.z.clamp(0.0, 1.0),
                            a.clamp(0.0, 1.0),
                        ]
                    })
                    .collect(),
            )
        }
        _ => None,
    };
    let colours = interpolated.unwrap_or_else(|| vec![mean_colour(colours); mesh.vertices.len()]);
    Some(SurfaceMesh {
        positions: mesh.vertices.iter().map(|v| [v.x, v.y, v.z]).collect(),
        normals: normals.iter().map(|n| [n.x, n.y, n.z]).collect(),
        colours,
        indices: mesh
            .triangles
            .iter()
            .flat_map(|t| [t[0] as u32, t[1] as u32, t[2] as u32])
            .collect(),
        ms: t0.elapsed().as_secs_f32() * 1000.0,
    })
}

fn mean_colour(colours: &[[f32; 4]]) -> [f32; 4] {
    let mut m = [0.0f64; 4];
    for c in colours {
        for k in 0..4 {
            m[k] += c[k] as f64;
        }
    }
    let n = colours.len().max(1) as f64;
    m.map(|v| (v / n) as f32)
}

/// Yu & Turk (2013) eq. 6: each centre moves a share `lambda` of the way to the weighted mean
/// of its neighbours within `radius` (w = 1 − (r/R)³). A particle with a full neighbourhood
/// hardly moves; one on a rough surface moves towards it, which flattens particle-scale bumps.
fn smooth_centres(points: &mut [Vector3<f32>], radius: f32, lambda: f32) {
    let aabb = Aabb3d::from_points(points);
    let mut aabb = aabb;
    aabb.grow_uniformly(radius);
    let mut lists = Vec::new();
    splashsurf_lib::neighborhood_search::neighborhood_search_spatial_hashing::<i64, f32>(
        &aabb, points, radius, &mut lists,
    );
    let inv_r = 1.0 / radius;
    let smoothed: Vec<Vector3<f32>> = points
        .iter()
        .zip(&lists)
        .map(|(p, nbs)| {
            let mut sum = Vector3::zeros();
            let mut wsum = 0.0f32;
            for &j in nbs {
                let d = (points[j] - p).norm() * inv_r;
                if d < 1.0 {
                    let w = 1.0 - d * d * d;
                    sum += points[j] * w;
                    wsum += w;
                }
            }
            // The particle itself, at weight 1.
            sum += *p;
            wsum += 1.0;
            p * (1.0 - lambda) + (sum / wsum) * lambda
        })
        .collect();
    points.copy_from_slice(&smoothed);
}

/// Laplacian smoothing of the mesh, `passes` umbrella steps of weight ½ (each vertex halfway
/// to the mean of its edge neighbours), followed by a uniform offset along the vertex normals
/// that gives the mesh back the volume it enclosed before (plain Laplacian smoothing shrinks
/// a surface, most where it is curved; the offset restores the mean, so a flat face stays
/// where it was).
fn smooth_mesh(vertices: &mut [Vector3<f32>], triangles: &[[usize; 3]], passes: u32) {
    let n = vertices.len();
    let before = enclosed_volume(vertices, triangles);
    // Vertex–vertex adjacency in CSR form (edges of the triangles, both directions).
    let mut edges: Vec<(u32, u32)> = Vec::with_capacity(triangles.len() * 6);
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k] as u32, t[(k + 1) % 3] as u32);
            edges.push((a, b));
            edges.push((b, a));
        }
    }
    edges.sort_unstable();
    edges.dedup();
    let mut start = vec![0u32; n + 1];
    for &(a, _) in &edges {
        start[a as usize + 1] += 1;
    }
    for i in 0..n {
        start[i + 1] += start[i];
    }
    let mut next = vertices.to_vec();
    for _ in 0..passes {
        for i in 0..n {
            let (s, e) = (start[i] as usize, start[i + 1] as usize);
            if s == e {
                next[i] = vertices[i];
                continue;
            }
            let mut mean = Vector3::zeros();
            for &(_, j) in &edges[s..e] {
                mean += vertices[j as usize];
            }
            mean /= (e - s) as f32;
            next[i] = (vertices[i] + mean) * 0.5;
        }
        vertices.copy_from_slice(&next);
    }
    // Area-weighted vertex normals and the surface's area.
    let mut normals = vec![Vector3::<f32>::zeros(); n];
    let mut area = 0.0f64;
    for t in triangles {
        let [a, b, c] = t.map(|k| vertices[k]);
        let cross = (b - a).cross(&(c - a));
        area += 0.5 * cross.norm() as f64;
        for &k in t {
            normals[k] += cross;
        }
    }
    let after = enclosed_volume(vertices, triangles);
    if area > 0.0 && before.is_finite() && after.is_finite() {
        let offset = ((before - after) / area) as f32;
        for (v, nv) in vertices.iter_mut().zip(&normals) {
            let len = nv.norm();
            if len > 0.0 {
                *v += nv * (offset / len);
            }
        }
    }
}

/// Signed volume enclosed by a triangle mesh (divergence theorem; positive for a closed mesh
/// wound counter-clockwise seen from outside).
fn enclosed_volume(vertices: &[Vector3<f32>], triangles: &[[usize; 3]]) -> f64 {
    triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|k| vertices[k].cast::<f64>());
            a.dot(&b.cross(&c)) / 6.0
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A block of 12 × 6 × 12 particles at Δ = 0.1 m, each moved by up to ±0.2Δ (a fixed
    /// pseudo-random pattern, as a fluid's particles are after some motion), reconstructed with
    /// and without smoothing. Measured on its top face (vertices whose normal points up): the
    /// RMS of their heights about their mean, and that mean against the unsmoothed one.
    fn top_face(settings: &SurfaceSettings) -> (f32, f32) {
        let dx = 0.1f32;
        let mut seed = 12345u32;
        let mut jitter = || {
            seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
            (seed >> 8) as f32 / (1u32 << 24) as f32 - 0.5
        };
        let mut positions = Vec::new();
        for x in 0..12 {
            for y in 0..6 {
                for z in 0..12 {
                    let p = Vec3::new(x as f32, y as f32, z as f32) * dx
                        + Vec3::new(jitter(), jitter(), jitter()) * 0.4 * dx;
                    positions.push(p);
                }
            }
        }
        let colours = vec![[1.0, 0.5, 0.2, 0.8]; positions.len()];
        let mesh = reconstruct(&positions, &colours, dx, 1000.0, settings).expect("a surface");
        assert_eq!(mesh.positions.len(), mesh.normals.len());
        assert_eq!(mesh.positions.len(), mesh.colours.len());
        assert!(
            mesh.indices
                .iter()
                .all(|&i| (i as usize) < mesh.positions.len())
        );
        // The colour is the particles' (all equal) wherever it is interpolated.
        for c in &mesh.colours {
            assert!(
                (c[0] - 1.0).abs() < 0.02 && (c[3] - 0.8).abs() < 0.02,
                "{c:?}"
            );
        }
        // Top face away from its edges.
        let heights: Vec<f32> = mesh
            .positions
            .iter()
            .zip(&mesh.normals)
            .filter(|(p, n)| n[1] > 0.5 && (0.3..0.8).contains(&p[0]) && (0.3..0.8).contains(&p[2]))
            .map(|(p, _)| p[1])
            .collect();
        assert!(heights.len() > 20, "{} top vertices", heights.len());
        let mean = heights.iter().sum::<f32>() / heights.len() as f32;
        let rms =
            (heights.iter().map(|h| (h - mean).powi(2)).sum::<f32>() / heights.len() as f32).sqrt();
        (rms, mean)
    }

    /// A cell of a thousandth of a spacing (10⁹ times the cells) is refused by name, not tried.
    #[test]
    fn settings_out_of_range_are_refused() {
        let bad = SurfaceSettings {
            cell: 1e-3,
            ..default()
        };
        let e = bad.validate().unwrap_err().to_string();
        assert!(e.contains("surface.cell"), "{e}");
        let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
        assert!(reconstruct(&p, &[[1.0; 4]; 4], 1.0, 1000.0, &bad).is_none());
        let nan = SurfaceSettings {
            centre_smoothing: f32::NAN,
            ..default()
        };
        assert!(
            nan.validate()
                .unwrap_err()
                .to_string()
                .contains("centre_smoothing")
        );
        assert!(SurfaceSettings::default().validate().is_ok());
    }

    /// The smoothing takes the particle-scale ripples of a disordered top face down to under
    /// half their height (measured: see the assert message) and moves the face by less than
    /// 0.1Δ (no shrinking).
    #[test]
    fn smoothing_flattens_particle_scale_ripples_without_shrinking() {
        let rough = SurfaceSettings {
            centre_smoothing: 0.0,
            mesh_smoothing: 0,
            ..default()
        };
        let (rms_rough, mean_rough) = top_face(&rough);
        let (rms, mean) = top_face(&SurfaceSettings::default());
        println!(
            "top face: ripple RMS {:.2} mm unsmoothed, {:.2} mm smoothed; mean height {:.1} → {:.1} mm",
            rms_rough * 1e3,
            rms * 1e3,
            mean_rough * 1e3,
            mean * 1e3
        );
        assert!(
            rms_rough > 2e-3,
            "the rough face has ripples ({rms_rough} m)"
        );
        assert!(rms < 0.5 * rms_rough, "{rms} against {rms_rough} m");
        assert!(
            (mean - mean_rough).abs() < 0.01,
            "{mean} against {mean_rough} m"
        );
    }
}
