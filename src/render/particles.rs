//! The particles as one mesh: an octahedron per particle (6 vertices with radial normals,
//! 8 triangles), vertex-coloured, written in place into the mesh's own buffers.

use bevy::mesh::{Indices, VertexAttributeValues};
use bevy::prelude::*;
use rayon::prelude::*;

use super::{ColourBy, FluidRender, colour_map};
use crate::fluid::FluidParticles;

/// Vertex directions of the unit octahedron.
const DIRECTIONS: [[f32; 3]; 6] = [
    [1.0, 0.0, 0.0],
    [-1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, -1.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.0, 0.0, -1.0],
];

/// Its 8 faces, wound counter-clockwise seen from outside.
const FACES: [[u32; 3]; 8] = [
    [0, 2, 4],
    [0, 5, 2],
    [0, 4, 3],
    [0, 3, 5],
    [1, 4, 2],
    [1, 2, 5],
    [1, 3, 4],
    [1, 5, 3],
];

/// Each particle's colour (linear RGB, alpha the gloss) for `render.colour`, into `out`
/// (resized to the particle count; no allocation once it has the capacity).
pub fn particle_colours(particles: &FluidParticles, render: &FluidRender, out: &mut Vec<[f32; 4]>) {
    let n = particles.len();
    out.resize(n, [0.0; 4]);
    match render.colour {
        ColourBy::Material => {
            let looks: Vec<[f32; 4]> = (0..particles.materials.len().max(1))
                .map(|k| render.look(&particles.materials, k as u16).linear_rgba())
                .collect();
            out.par_iter_mut()
                .zip(particles.material.par_iter())
                .for_each(|(c, &m)| *c = looks.get(m as usize).copied().unwrap_or(looks[0]));
        }
        ColourBy::Speed { max } => {
            let top = max.unwrap_or_else(|| {
                particles
                    .velocity
                    .iter()
                    .map(|v| v.length())
                    .filter(|s| s.is_finite())
                    .fold(0.5f32, f32::max)
            });
            let inv = 1.0 / top.max(1e-6);
            out.par_iter_mut()
                .zip(particles.velocity.par_iter())
                .for_each(|(c, v)| *c = colour_map(v.length() * inv));
        }
        ColourBy::Viscosity { low, high } => {
            let inv = 1.0 / (high - low).abs().max(1e-6);
            out.par_iter_mut()
                .zip(particles.viscosity.par_iter())
                .for_each(|(c, &nu)| *c = colour_map((nu.max(1e-12).log10() - low) * inv));
        }
        ColourBy::Temperature { cold, hot } => {
            let inv = 1.0 / (hot - cold).abs().max(1e-6);
            out.par_iter_mut()
                .zip(particles.temperature.par_iter())
                .for_each(|(c, &t)| *c = colour_map((t - cold) * inv));
        }
        ColourBy::Density { low, high } => {
            let inv = 1.0 / (high - low).abs().max(1e-6);
            let rho0: Vec<f32> = particles.materials.iter().map(|m| m.rest_density).collect();
            out.par_iter_mut()
                .zip(
                    particles
                        .density
                        .par_iter()
                        .zip(particles.material.par_iter()),
                )
                .for_each(|(c, (&rho, &m))| {
                    let r0 = rho0.get(m as usize).copied().unwrap_or(1000.0);
                    *c = colour_map((rho / r0 - low) * inv)
                });
        }
    }
}

/// Writes an octahedron of `radius` (m) per position into `mesh` (positions, normals,
/// colours, indices; the mesh's buffers are reused, so a steady particle count allocates
/// nothing). `colours` has one entry per position.
pub fn write_particle_mesh(positions: &[Vec3], colours: &[[f32; 4]], radius: f32, mesh: &mut Mesh) {
    let n = positions.len().min(colours.len());
    let nv = 6 * n;
    if let Some(VertexAttributeValues::Float32x3(p)) = mesh.attribute_mut(Mesh::ATTRIBUTE_POSITION)
    {
        p.resize(nv, [0.0; 3]);
        p.par_chunks_mut(6)
            .zip(positions.par_iter())
            .for_each(|(v, x)| {
                for (k, d) in DIRECTIONS.iter().enumerate() {
                    v[k] = [
                        x.x + radius * d[0],
                        x.y + radius * d[1],
                        x.z + radius * d[2],
                    ];
                }
            });
    }
    if let Some(VertexAttributeValues::Float32x3(normals)) =
        mesh.attribute_mut(Mesh::ATTRIBUTE_NORMAL)
        && normals.len() != nv
    {
        normals.clear();
        normals.extend((0..n).flat_map(|_| DIRECTIONS));
    }
    if let Some(VertexAttributeValues::Float32x4(c)) = mesh.attribute_mut(Mesh::ATTRIBUTE_COLOR) {
        c.resize(nv, [0.0; 4]);
        c.par_chunks_mut(6)
            .zip(colours[..n].par_iter())
            .for_each(|(v, col)| v.fill(*col));
    }
    if let Some(Indices::U32(idx)) = mesh.indices_mut() {
        if idx.len() % 24 != 0 {
            // Not written by this function (e.g. the placeholder triangle).
            idx.clear();
        }
        let have = idx.len() / 24;
        if have > n {
            idx.truncate(24 * n);
        } else {
            idx.extend((have..n).flat_map(|i| {
                let base = 6 * i as u32;
                FACES.into_iter().flatten().map(move |k| base + k)
            }));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fluid::FluidMaterial;
    use crate::render::MaterialLook;

    fn two_fluids() -> FluidParticles {
        let mut p = FluidParticles::default();
        let honey = p.add_material(FluidMaterial::honey()).unwrap();
        // A thin fluid of honey's density (a scene's fluids share one density).
        let water = p
            .add_material(FluidMaterial::newtonian(1420.0, 1e-6))
            .unwrap();
        p.push(Vec3::ZERO, Vec3::new(2.0, 0.0, 0.0), honey).unwrap();
        p.push(Vec3::new(1.0, 0.0, 0.0), Vec3::ZERO, water).unwrap();
        p
    }

    /// The presets bring their own looks, also when spelt out as in the scene files; other
    /// fluids get the look of the preset they resemble.
    #[test]
    fn each_preset_has_its_look() {
        assert_eq!(
            MaterialLook::of(&FluidMaterial::water()),
            MaterialLook::WATER
        );
        assert_eq!(
            MaterialLook::of(&FluidMaterial::honey()),
            MaterialLook::HONEY
        );
        assert_eq!(
            MaterialLook::of(&FluidMaterial::butter()),
            MaterialLook::BUTTER
        );
        assert_eq!(MaterialLook::of(&FluidMaterial::mud()), MaterialLook::MUD);
        // honey.ron's `Cross(density: 1420.0, nu0: 2.0, nu_inf: 0.2, i: 1.0, n: 0.5)`.
        let scene_honey = FluidMaterial::cross(1420.0, 2.0, 0.2, 1.0, 0.5);
        assert_eq!(MaterialLook::of(&scene_honey), MaterialLook::HONEY);
        // The floating example's slightly viscous water, a dense slurry, a light syrup.
        let thick_water = FluidMaterial::newtonian(1000.0, 1e-3);
        assert_eq!(MaterialLook::of(&thick_water), MaterialLook::WATER);
        let slurry = FluidMaterial::cross(2000.0, 5.0, 0.5, 1.0, 0.5);
        assert_eq!(MaterialLook::of(&slurry), MaterialLook::MUD);
        let syrup = FluidMaterial::newtonian(1300.0, 1.0);
        assert_eq!(MaterialLook::of(&syrup), MaterialLook::VISCOUS);
    }

    #[test]
    fn colours_follow_the_material_look_and_the_colour_map() {
        let p = two_fluids();
        let mut render = FluidRender::default();
        let mut out = Vec::new();
        particle_colours(&p, &render, &mut out);
        assert_eq!(
            out,
            vec![
                MaterialLook::HONEY.linear_rgba(),
                MaterialLook::WATER.linear_rgba()
            ]
        );
        render.looks.push((1, MaterialLook::MUD));
        particle_colours(&p, &render, &mut out);
        assert_eq!(out[1], MaterialLook::MUD.linear_rgba());
        render.colour = ColourBy::Speed { max: Some(4.0) };
        particle_colours(&p, &render, &mut out);
        assert_eq!(out, vec![colour_map(0.5), colour_map(0.0)]);
        // The largest speed now (2 m/s) is the top of the range.
        render.colour = ColourBy::Speed { max: None };
        particle_colours(&p, &render, &mut out);
        assert_eq!(out[0], colour_map(1.0));
    }

    #[test]
    fn one_octahedron_per_particle_in_one_mesh() {
        let p = two_fluids();
        let mut mesh = super::super::empty_mesh();
        let colours = [[1.0, 0.0, 0.0, 1.0], [0.0, 1.0, 0.0, 0.5]];
        write_particle_mesh(&p.position, &colours, 0.1, &mut mesh);
        assert_eq!(mesh.count_vertices(), 12);
        let Some(Indices::U32(idx)) = mesh.indices() else {
            panic!("u32 indices")
        };
        assert_eq!(idx.len(), 48);
        let Some(VertexAttributeValues::Float32x3(pos)) = mesh.attribute(Mesh::ATTRIBUTE_POSITION)
        else {
            panic!("positions")
        };
        // Every face is wound outwards: its normal points away from its particle's centre.
        for (t, tri) in idx.chunks(3).enumerate() {
            let [a, b, c] = [tri[0], tri[1], tri[2]].map(|k| Vec3::from(pos[k as usize]));
            let centre = p.position[t / 8];
            let n = (b - a).cross(c - a);
            assert!(
                n.dot((a + b + c) / 3.0 - centre) > 0.0,
                "face {t} wound inwards"
            );
        }
        assert_eq!(Vec3::from(pos[6]), Vec3::new(1.1, 0.0, 0.0));
        // Fewer particles: the mesh shrinks, its buffers stay.
        write_particle_mesh(&p.position[..1], &colours[..1], 0.1, &mut mesh);
        assert_eq!(mesh.count_vertices(), 6);
        let Some(Indices::U32(idx)) = mesh.indices() else {
            panic!("u32 indices")
        };
        assert_eq!(idx.len(), 24);
    }
}
