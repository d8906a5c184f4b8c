//! Boundary samples of bevy_rapier3d colliders: [`SphBoundary`] marks a collider as a fluid
//! boundary; its surface is sampled once, in the collider's local frame, with Poisson-disk
//! sampling at the fluid spacing (the paper's §4.1.1 and ref. 22).
//!
//! Shapes with a closed form of their surface (ball, capsule) get their samples projected
//! onto it with exact normals; every other shape goes through parry's triangulation
//! (`to_trimesh`): cuboid, cylinder, cone, convex hull, triangle mesh, height field, and the
//! parts of a compound. Round shapes are sampled on their inner shape pushed out by the border
//! radius along the normal. Half-spaces, segments, polylines, voxels and custom shapes cannot
//! be sampled and give an error naming the shape.

use bevy::math::{Quat, Vec3};
use bevy::prelude::Component;
use bevy::prelude::ReflectComponent;
use bevy::reflect::Reflect;
use bevy_rapier3d::parry::shape::{Shape, TypedShape};

use super::poisson::{SurfaceMesh, poisson_disk_samples};

/// Marks an entity with a bevy_rapier3d `Collider` as a boundary of the fluid. The collider is
/// sampled when this component is added and again whenever the collider changes (a new shape
/// or a new scale); its samples follow the entity's `Transform` every substep.
///
/// A `RigidBody::Dynamic` receives the fluid's force and torque; a kinematic body moves the
/// fluid; a fixed body (or a collider without a rigid body) acts on the fluid only. Each
/// reports the fluid's load on it in [`crate::coupling::FluidForces`]. Required components
/// (inserted with their defaults where missing): `FluidForces`, and rapier's `ExternalForce`
/// (the fluid's share of it is replaced every frame, a game's own share is kept), `Velocity`
/// and `ReadMassProperties`, which the coupling reads.
#[derive(Component, Clone, Copy, Debug, PartialEq, Reflect)]
#[reflect(Component)]
#[require(
    crate::coupling::FluidForces,
    bevy_rapier3d::prelude::ExternalForce,
    bevy_rapier3d::prelude::Velocity,
    bevy_rapier3d::prelude::ReadMassProperties
)]
pub struct SphBoundary {
    /// Coulomb friction coefficient μ ≥ 0 of eq. 22 (0: no friction for this body).
    pub friction: f32,
    /// Artificial-viscosity coefficient δ ≥ 0 of the boundary friction of eq. 18 (Akinci et
    /// al. 2012), on top of the fluid's own viscosity at the wall; 0 (default) leaves it out.
    pub artificial_viscosity: f32,
    /// Adhesion a ∈ [0, 1]: the fraction of the attraction of negative pressure that this
    /// body keeps (the paper's remark on eq. 17). 0 (default) drops it, as eq. 12 does at the
    /// free surface; 1 lets under-dense liquid beside the body pull itself onto it.
    pub adhesion: f32,
    /// Sample spacing relative to the default: samples are at least
    /// `spacing_factor`·0.48·Δ apart (Poisson-disk radius; the default 1 gives
    /// ≈ 3 samples per Δ², with gaps of up to ≈ 0.57Δ between them: a single-layer shell holds
    /// deep fluid, e.g. 3 m of honey in a bowl). Above 1 samples a body more coarsely, which
    /// is cheaper and enough where the fluid is shallow; gaps of about Δ let deep fluid through.
    pub spacing_factor: f32,
    /// Depth of the sample layer below the collider surface, as a fraction of Δ. Fluid keeps
    /// about a spacing from boundary samples, so samples on the surface itself would make the
    /// body displace a layer of about Δ/2 too much (it would float too high); with the default
    /// ½ the fluid meets the collider at its surface, as at the lattice walls of a
    /// [`crate::StaticBoundary`]. Capped at half the body's smallest half-extent.
    pub inset: f32,
    /// Fixed surface temperature (K) for heat conduction into fluids with a
    /// [`crate::ThermalModel`] (a hot plate); `None` (default): insulated.
    pub temperature: Option<f32>,
}

impl Default for SphBoundary {
    fn default() -> Self {
        Self {
            friction: 0.0,
            artificial_viscosity: 0.0,
            adhesion: 0.0,
            spacing_factor: 1.0,
            inset: 0.5,
            temperature: None,
        }
    }
}

impl SphBoundary {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), crate::SphError> {
        let checks: [(&'static str, f32, bool, &'static str); 5] = [
            (
                "SphBoundary::friction",
                self.friction,
                self.friction >= 0.0,
                "must be >= 0",
            ),
            (
                "SphBoundary::artificial_viscosity",
                self.artificial_viscosity,
                self.artificial_viscosity >= 0.0,
                "must be >= 0",
            ),
            (
                "SphBoundary::adhesion",
                self.adhesion,
                (0.0..=1.0).contains(&self.adhesion),
                "must be in [0, 1]",
            ),
            (
                "SphBoundary::spacing_factor",
                self.spacing_factor,
                self.spacing_factor > 0.0,
                "must be > 0",
            ),
            (
                "SphBoundary::inset",
                self.inset,
                self.inset >= 0.0,
                "must be >= 0",
            ),
        ];
        for (field, value, ok, requirement) in checks {
            if !(ok && value.is_finite()) {
                return Err(crate::SphError::param(field, value as f64, requirement));
            }
        }
        if let Some(t) = self.temperature {
            crate::error::positive("SphBoundary::temperature", t)?;
        }
        Ok(())
    }

    /// A boundary with Coulomb friction μ.
    pub fn with_friction(friction: f32) -> Self {
        Self {
            friction,
            ..Default::default()
        }
    }
}

/// Poisson-disk radius of collider samples as a fraction of the fluid spacing Δ (at
/// [`SphBoundary::spacing_factor`] 1). At 0.8 (≈ 1.1 samples per Δ², gaps up to ≈ 0.95Δ) 3 m of
/// honey in a sampled bowl pushed 17 particles through the shell in 5 s; at 0.48 none.
pub const POISSON_RADIUS: f32 = 0.48;

/// Most samples one sampled collider may take (about 2 GB of samples and neighbour entries).
/// A larger surface is refused before it is sampled, with an error naming this limit; lattice
/// walls have their own limit, [`crate::boundary::sampling::MAX_LATTICE_CELLS`].
pub const MAX_BOUNDARY_SAMPLES: usize = 20_000_000;

/// Why a collider could not be sampled.
#[derive(Clone, Debug, PartialEq)]
pub enum SampleError {
    /// The shape has no closed surface to sample (a half-space, a polyline) or no area; the
    /// plugin skips such a collider with a warning.
    Unsupported(String),
    /// The surface would take more than [`MAX_BOUNDARY_SAMPLES`] samples; the plugin reports
    /// it as an error.
    TooLarge(String),
}

impl std::fmt::Display for SampleError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SampleError::Unsupported(m) | SampleError::TooLarge(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for SampleError {}

impl From<String> for SampleError {
    fn from(m: String) -> Self {
        SampleError::Unsupported(m)
    }
}

impl From<&str> for SampleError {
    fn from(m: &str) -> Self {
        SampleError::Unsupported(m.to_string())
    }
}

/// Candidates drawn per expected sample: enough for a maximal sampling.
const CANDIDATES: f32 = 25.0;

/// Surface samples (local position, outward unit normal) of `shape` at Poisson radius `radius`
/// (m). Errors name what could not be sampled.
pub fn sample_shape(shape: &dyn Shape, radius: f32) -> Result<Vec<(Vec3, Vec3)>, SampleError> {
    if !(radius.is_finite() && radius > 0.0) {
        return Err(format!("sample radius must be > 0, got {radius}").into());
    }
    // Facets of curved shapes no longer than half a radius, so that the chord error is below
    // 1 % of the spacing for radii above a few spacings.
    let subdiv =
        |r: f32| ((std::f32::consts::TAU * r / (0.5 * radius)).ceil() as u32).clamp(8, 512);
    let samples = match shape.as_typed_shape() {
        TypedShape::Ball(b) => {
            let n = subdiv(b.radius);
            let s = mesh_samples(b.to_trimesh(n, n / 2 + 1), radius)?;
            s.into_iter()
                .map(|(p, _)| {
                    let n = p.normalize_or(Vec3::Y);
                    (n * b.radius, n)
                })
                .collect()
        }
        TypedShape::Capsule(c) => {
            let n = subdiv(c.radius);
            let s = mesh_samples(c.to_trimesh(n, n / 2 + 1), radius)?;
            let (a, b) = (c.segment.a, c.segment.b);
            s.into_iter()
                .map(|(p, fallback)| {
                    let ab = b - a;
                    let t = if ab.length_squared() > 0.0 {
                        ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    let q = a + ab * t;
                    let n = (p - q).try_normalize().unwrap_or(fallback);
                    (q + n * c.radius, n)
                })
                .collect()
        }
        TypedShape::Cuboid(c) => mesh_samples(c.to_trimesh(), radius)?,
        TypedShape::Cylinder(c) => mesh_samples(c.to_trimesh(subdiv(c.radius)), radius)?,
        TypedShape::Cone(c) => mesh_samples(c.to_trimesh(subdiv(c.radius)), radius)?,
        TypedShape::ConvexPolyhedron(c) => mesh_samples(c.to_trimesh(), radius)?,
        TypedShape::TriMesh(t) => {
            mesh_samples((t.vertices().to_vec(), t.indices().to_vec()), radius)?
        }
        TypedShape::HeightField(h) => mesh_samples(h.to_trimesh(), radius)?,
        TypedShape::Compound(c) => {
            let mut all = Vec::new();
            for (pose, part) in c.shapes() {
                let rot: Quat = pose.rotation;
                for (p, n) in sample_shape(part.as_ref(), radius)? {
                    all.push((pose.transform_point(p), rot * n));
                }
            }
            all
        }
        TypedShape::RoundCuboid(r) => rounded(&r.inner_shape, r.border_radius, radius)?,
        TypedShape::RoundCylinder(r) => rounded(&r.inner_shape, r.border_radius, radius)?,
        TypedShape::RoundCone(r) => rounded(&r.inner_shape, r.border_radius, radius)?,
        TypedShape::RoundConvexPolyhedron(r) => rounded(&r.inner_shape, r.border_radius, radius)?,
        other => {
            return Err(format!("{:?} has no closed surface to sample", shape_name(&other)).into());
        }
    };
    if samples.is_empty() {
        return Err("the shape's surface has no area".into());
    }
    if samples
        .iter()
        .any(|(p, n)| !p.is_finite() || !n.is_finite())
    {
        return Err("sampling produced non-finite points".into());
    }
    Ok(samples)
}

fn shape_name(s: &TypedShape<'_>) -> &'static str {
    match s {
        TypedShape::HalfSpace(_) => "a half-space",
        TypedShape::Segment(_) => "a segment",
        TypedShape::Triangle(_) => "a single triangle",
        TypedShape::Polyline(_) => "a polyline",
        TypedShape::Voxels(_) => "a voxel shape",
        TypedShape::RoundTriangle(_) => "a round triangle",
        TypedShape::Custom(_) => "a custom shape",
        _ => "this shape",
    }
}

/// The inner shape's samples pushed out by the border radius along their normals.
fn rounded(inner: &dyn Shape, border: f32, radius: f32) -> Result<Vec<(Vec3, Vec3)>, SampleError> {
    Ok(sample_shape(inner, radius)?
        .into_iter()
        .map(|(p, n)| (p + n * border, n))
        .collect())
}

/// Poisson-disk samples of a triangulation, with the winding fixed so that normals point out
/// of a closed mesh (one of negative signed volume is flipped). An open mesh (a bowl, a
/// sheet) has no inside: its winding is kept, and its normals must point to the fluid's side.
/// Flipping an open mesh by its signed volume (as the first version did) turned the bowl of
/// the honey example inside out: samples inset towards the fluid, wall terms on the far side.
fn mesh_samples(
    (vertices, triangles): (Vec<Vec3>, Vec<[u32; 3]>),
    radius: f32,
) -> Result<Vec<(Vec3, Vec3)>, SampleError> {
    let mut mesh = SurfaceMesh {
        vertices,
        triangles,
    };
    if is_closed(&mesh.triangles) && mesh.signed_volume() < 0.0 {
        for t in &mut mesh.triangles {
            t.swap(1, 2);
        }
    }
    let area = mesh.area();
    if area.is_nan() || area <= 0.0 {
        return Err("the shape's surface has no area".into());
    }
    // Refused before anything is allocated: random packing takes about 0.7 samples per r².
    let expected = 0.7 * area as f64 / (radius as f64 * radius as f64);
    if expected.is_nan() || expected > MAX_BOUNDARY_SAMPLES as f64 {
        return Err(SampleError::TooLarge(format!(
            "its surface ({area:.3e} m²) would take about {expected:.1e} samples at a sample radius of {radius} m, more than the limit of {MAX_BOUNDARY_SAMPLES:.0e} (MAX_BOUNDARY_SAMPLES): shrink the shape or coarsen the spacing"
        )));
    }
    Ok(poisson_disk_samples(&mesh, radius, CANDIDATES))
}

/// Whether every edge of `triangles` is shared by exactly two of them (a closed surface).
fn is_closed(triangles: &[[u32; 3]]) -> bool {
    let mut edges = std::collections::HashMap::<(u32, u32), u32>::new();
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *edges.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    !edges.is_empty() && edges.values().all(|&c| c == 2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use bevy_rapier3d::prelude::Collider;

    /// An open hemisphere (a bowl, rim at y = 0) wound with its normals into the bowl keeps
    /// them: every sample's normal points to the centre. The same triangles closed by a lid
    /// and wound inward are flipped to point out.
    #[test]
    fn open_meshes_keep_their_winding() {
        let (rings, segments, r) = (12u32, 24u32, 1.0f32);
        let mut vertices = Vec::new();
        for i in 0..rings {
            let th = std::f32::consts::FRAC_PI_2 * i as f32 / rings as f32;
            for j in 0..segments {
                let ph = std::f32::consts::TAU * j as f32 / segments as f32;
                vertices.push(Vec3::new(
                    r * th.cos() * ph.cos(),
                    -r * th.sin(),
                    r * th.cos() * ph.sin(),
                ));
            }
        }
        let pole = vertices.len() as u32;
        vertices.push(Vec3::new(0.0, -r, 0.0));
        let at = |i: u32, j: u32| i * segments + j % segments;
        let mut triangles = Vec::new();
        for i in 0..rings - 1 {
            for j in 0..segments {
                triangles.push([at(i, j), at(i, j + 1), at(i + 1, j)]);
                triangles.push([at(i + 1, j), at(i, j + 1), at(i + 1, j + 1)]);
            }
        }
        for j in 0..segments {
            triangles.push([at(rings - 1, j), at(rings - 1, j + 1), pole]);
        }
        // Which way this winding points: the first triangle's normal against its centre.
        let [a, b, c] = triangles[0].map(|k| vertices[k as usize]);
        let inward = (b - a).cross(c - a).dot(-(a + b + c)) > 0.0;
        if !inward {
            for t in &mut triangles {
                t.swap(1, 2);
            }
        }
        assert!(!is_closed(&triangles));
        let bowl = mesh_samples((vertices.clone(), triangles.clone()), 0.05).unwrap();
        assert!(bowl.len() > 100);
        assert!(
            bowl.iter().all(|(p, n)| n.dot(-*p) > 0.9 * p.length()),
            "an open bowl's normals must keep pointing into it"
        );
        // Close it with a lid at y = 0 (a fan around a centre vertex), wound the same way
        // (normals into the closed volume): now it is flipped.
        let centre = vertices.len() as u32;
        vertices.push(Vec3::ZERO);
        for j in 0..segments {
            triangles.push([at(0, j + 1), at(0, j), centre]);
        }
        let [a, b, c] = triangles.last().unwrap().map(|k| vertices[k as usize]);
        if (b - a).cross(c - a).y > 0.0 {
            let lid = triangles.len() - segments as usize;
            for t in &mut triangles[lid..] {
                t.swap(1, 2);
            }
        }
        assert!(is_closed(&triangles));
        let closed = mesh_samples((vertices, triangles), 0.05).unwrap();
        let curved: Vec<_> = closed.iter().filter(|(p, _)| p.y < -0.05).collect();
        assert!(
            curved.iter().all(|(p, n)| n.dot(*p) > 0.9 * p.length()),
            "a closed mesh's normals must point out"
        );
    }

    fn check(collider: &Collider, inside: impl Fn(Vec3) -> f32, area: f32) {
        let r = 0.05;
        let s = sample_shape(collider.raw.as_ref(), r).unwrap();
        let mut wrong = 0;
        for &(p, n) in &s {
            assert!(
                inside(p).abs() < 0.01,
                "sample {p} off the surface by {}",
                inside(p)
            );
            // The normal points out: a step along it leaves the solid (a step inward can
            // cross an acute edge, so a few samples right at edges may fail).
            if !(inside(p + n * 0.005) > 0.0 && inside(p - n * 0.005) < 0.0) {
                wrong += 1;
            }
        }
        assert!(
            wrong * 50 <= s.len(),
            "{wrong} of {} normals do not point out",
            s.len()
        );
        let density = s.len() as f32 * r * r / area;
        assert!((0.55..0.8).contains(&density), "density {density} per r²");
    }

    /// Every shape kind: samples on the surface, outward normals, Poisson density.
    #[test]
    fn shapes_are_sampled_on_their_surface() {
        check(
            &Collider::ball(0.5),
            |p| p.length() - 0.5,
            4.0 * std::f32::consts::PI * 0.25,
        );
        let box_sdf = |p: Vec3| {
            let q = p.abs() - Vec3::new(0.4, 0.3, 0.2);
            q.max(Vec3::ZERO).length() + q.max_element().min(0.0)
        };
        check(
            &Collider::cuboid(0.4, 0.3, 0.2),
            box_sdf,
            8.0 * (0.12 + 0.08 + 0.06),
        );
        let capsule = |p: Vec3| {
            let y = p.y.clamp(-0.3, 0.3);
            (p - Vec3::new(0.0, y, 0.0)).length() - 0.2
        };
        let pi = std::f32::consts::PI;
        check(
            &Collider::capsule_y(0.3, 0.2),
            capsule,
            2.0 * pi * 0.2 * 0.6 + 4.0 * pi * 0.04,
        );
        let cylinder = |p: Vec3| {
            let d = Vec3::new(
                Vec3::new(p.x, 0.0, p.z).length() - 0.3,
                p.y.abs() - 0.25,
                0.0,
            );
            d.max(Vec3::ZERO).length() + d.x.max(d.y).min(0.0)
        };
        check(
            &Collider::cylinder(0.25, 0.3),
            cylinder,
            2.0 * pi * 0.3 * 0.5 + 2.0 * pi * 0.09,
        );
        let compound = Collider::compound(vec![
            (
                Vec3::new(-1.0, 0.0, 0.0),
                Quat::IDENTITY,
                Collider::cuboid(0.4, 0.3, 0.2),
            ),
            (
                Vec3::new(1.0, 0.0, 0.0),
                Quat::IDENTITY,
                Collider::cuboid(0.4, 0.3, 0.2),
            ),
        ]);
        let two = |p: Vec3| box_sdf(p - Vec3::X).min(box_sdf(p + Vec3::X));
        check(&compound, two, 16.0 * (0.12 + 0.08 + 0.06));
        let hull = Collider::convex_hull(&[
            Vec3::new(-0.4, -0.3, -0.2),
            Vec3::new(0.4, -0.3, -0.2),
            Vec3::new(-0.4, 0.3, -0.2),
            Vec3::new(0.4, 0.3, -0.2),
            Vec3::new(-0.4, -0.3, 0.2),
            Vec3::new(0.4, -0.3, 0.2),
            Vec3::new(-0.4, 0.3, 0.2),
            Vec3::new(0.4, 0.3, 0.2),
        ])
        .unwrap();
        check(&hull, box_sdf, 8.0 * (0.12 + 0.08 + 0.06));
        // A triangle mesh (the box's triangulation), sampled as given.
        let (v, i) =
            bevy_rapier3d::parry::shape::Cuboid::new(Vec3::new(0.4, 0.3, 0.2)).to_trimesh();
        let mesh = Collider::trimesh(v, i).unwrap();
        check(&mesh, box_sdf, 8.0 * (0.12 + 0.08 + 0.06));
        // Cone along y: apex at +h, base of radius R at −h.
        let (h, rr) = (0.3f32, 0.25f32);
        let cone = |p: Vec3| {
            // Distance to the cone's side and base, signed (negative inside).
            let q = Vec3::new(Vec3::new(p.x, 0.0, p.z).length(), p.y, 0.0);
            let side_n = Vec3::new(2.0 * h, rr, 0.0).normalize();
            let side = (q - Vec3::new(0.0, h, 0.0)).dot(side_n);
            let base = -h - q.y;
            side.max(base)
        };
        let slant = (rr * rr + 4.0 * h * h).sqrt();
        check(&Collider::cone(h, rr), cone, pi * rr * slant + pi * rr * rr);
    }

    #[test]
    fn a_half_space_is_an_error() {
        let e = sample_shape(Collider::halfspace(Vec3::Y).unwrap().raw.as_ref(), 0.05);
        let e = e.unwrap_err();
        assert!(matches!(e, SampleError::Unsupported(_)));
        assert!(e.to_string().contains("half-space"));
    }
}
