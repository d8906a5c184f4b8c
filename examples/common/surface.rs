//! The fluid drawn as a liquid surface: splashsurf_lib reconstructs a triangle mesh from the
//! particles (marching cubes on an SPH density map) on a background task, coloured per vertex
//! by the quantity of [`ColourBy`] interpolated from the particles; the newest finished mesh
//! replaces the shown one, so the frame rate does not wait for the reconstruction.

use bevy::asset::RenderAssetUsages;
use bevy::mesh::{Indices, PrimitiveTopology};
use bevy::prelude::*;
use bevy::tasks::{AsyncComputeTaskPool, Task, block_on};
use bevy_viscous_sph::prelude::*;
use splashsurf_lib::nalgebra::Vector3;
use splashsurf_lib::sph_interpolation::SphInterpolator;
use splashsurf_lib::{Parameters, reconstruct_surface};

/// What the fluid's colour shows, with the range mapped from blue to yellow-red.
#[derive(Resource, Clone, Copy, Debug)]
pub enum ColourBy {
    /// Speed (m/s), 0 to the largest speed now.
    Speed,
    /// Temperature (K) from `cold` to `hot`.
    Temperature { cold: f32, hot: f32 },
    /// log10 of the kinematic viscosity (m²/s), `low` to `high` (log10 values).
    Viscosity { low: f32, high: f32 },
}

impl ColourBy {
    /// Per-particle value in [0, 1].
    pub fn values(&self, p: &FluidParticles) -> Vec<f32> {
        match *self {
            ColourBy::Speed => {
                let vmax = p.velocity.iter().map(|v| v.length()).fold(0.5f32, f32::max);
                p.velocity.iter().map(|v| v.length() / vmax).collect()
            }
            ColourBy::Temperature { cold, hot } => p
                .temperature
                .iter()
                .map(|t| ((t - cold) / (hot - cold)).clamp(0.0, 1.0))
                .collect(),
            ColourBy::Viscosity { low, high } => p
                .viscosity
                .iter()
                .map(|nu| ((nu.max(1e-12).log10() - low) / (high - low)).clamp(0.0, 1.0))
                .collect(),
        }
    }

    /// The colour of a value in [0, 1] (linear RGB).
    pub fn colour(t: f32) -> [f32; 4] {
        let t = t.clamp(0.0, 1.0);
        [
            0.08 + 0.92 * t,
            0.25 + 0.55 * t * (1.5 - t),
            0.85 - 0.75 * t,
            1.0,
        ]
    }
}

/// The reconstructed surface and the task building the next one.
#[derive(Resource)]
pub struct SurfaceView {
    /// Draw the surface (else the particles).
    pub enabled: bool,
    mesh: Handle<Mesh>,
    task: Option<Task<Option<SurfaceMesh>>>,
    /// Wall time of the last reconstruction (ms) and its triangle count.
    pub last_ms: f32,
    pub triangles: usize,
    /// Simulated time (s) of the particles of the last reconstruction started, and when
    /// (wall clock) it started.
    started_at: f64,
    started_wall: Option<std::time::Instant>,
}

struct SurfaceMesh {
    positions: Vec<[f32; 3]>,
    normals: Vec<[f32; 3]>,
    colours: Vec<[f32; 4]>,
    indices: Vec<u32>,
    ms: f32,
}

#[derive(Component)]
pub struct SurfaceEntity;

/// Spawns the surface entity (material tinted by its vertex colours).
pub fn setup_surface(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut mats: ResMut<Assets<super::matte::Matte>>,
) {
    let mesh = meshes.add(Mesh::new(
        PrimitiveTopology::TriangleList,
        RenderAssetUsages::default(),
    ));
    commands.spawn((
        SurfaceEntity,
        Mesh3d(mesh.clone()),
        MeshMaterial3d(mats.add(super::matte::Matte::new(Color::WHITE).glossy(0.35, 40.0))),
        Transform::default(),
    ));
    commands.insert_resource(SurfaceView {
        enabled: true,
        mesh,
        task: None,
        last_ms: 0.0,
        triangles: 0,
        started_at: f64::NEG_INFINITY,
        started_wall: None,
    });
}

/// Takes a finished reconstruction into the mesh, then starts the next one from the particles
/// as they are now.
pub fn update_surface(
    mut view: ResMut<SurfaceView>,
    particles: Res<FluidParticles>,
    config: Res<SphConfig>,
    colour: Res<ColourBy>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut shown: Query<&mut Visibility, With<SurfaceEntity>>,
    diag: Res<SphDiagnostics>,
) {
    for mut v in &mut shown {
        *v = if view.enabled {
            Visibility::Inherited
        } else {
            Visibility::Hidden
        };
    }
    if let Some(task) = &view.task {
        if !task.is_finished() {
            return;
        }
        let task = view.task.take().expect("checked above");
        if let Some(m) = block_on(task) {
            view.last_ms = m.ms;
            view.triangles = m.indices.len() / 3;
            if let Some(mut mesh) = meshes.get_mut(&view.mesh) {
                *mesh = Mesh::new(
                    PrimitiveTopology::TriangleList,
                    RenderAssetUsages::default(),
                )
                .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, m.positions)
                .with_inserted_attribute(Mesh::ATTRIBUTE_NORMAL, m.normals)
                .with_inserted_attribute(Mesh::ATTRIBUTE_COLOR, m.colours)
                .with_inserted_indices(Indices::U32(m.indices));
            }
        }
    }
    if !view.enabled || particles.len() < 4 {
        return;
    }
    // A new surface only once the fluid has moved on by a frame of simulated time (when the
    // fluid runs slower than real time, re-meshing the same particles only takes CPU from it).
    let t = diag.simulated_seconds;
    if view.triangles > 0 && (t - view.started_at).abs() < 1.0 / 30.0 {
        return;
    }
    // And at most an eighth of one core on average: the next one starts no sooner than eight
    // times the last one's duration after it. Re-meshing every 1/30 s simulated took butter's
    // window from 20.2-20.6 to 19.5-19.9 frames per second; at a quarter of a core (4×) it
    // drew 25.1-26.0 at 800×450, at an eighth with the coarser cells below 28.4-29.0.
    if view
        .started_wall
        .is_some_and(|w| w.elapsed().as_secs_f32() * 1000.0 < 8.0 * view.last_ms)
    {
        return;
    }
    view.started_wall = Some(std::time::Instant::now());
    view.started_at = t;
    let positions: Vec<Vector3<f32>> = particles
        .position
        .iter()
        .map(|p| Vector3::new(p.x, p.y, p.z))
        .collect();
    let values = colour.values(&particles);
    let dx = config.spacing;
    let rho0 = particles.rest_density();
    view.task = Some(
        AsyncComputeTaskPool::get()
            .spawn(async move { reconstruct(&positions, &values, dx, rho0) }),
    );
}

/// One reconstruction: particle radius from the particle volume Δ³, kernel support 4 radii,
/// marching-cubes cells of one radius (0.75 radii looked the same and took twice as long:
/// butter 115 ms against 56), iso-surface at 0.6 of the rest density.
fn reconstruct(
    positions: &[Vector3<f32>],
    values: &[f32],
    dx: f32,
    rho0: f32,
) -> Option<SurfaceMesh> {
    let t0 = std::time::Instant::now();
    let radius = dx * (3.0 / (4.0 * std::f32::consts::PI)).cbrt();
    let mut params = Parameters::new(radius, 4.0 * radius, radius);
    params.rest_density = rho0;
    params.global_neighborhood_list = false;
    // One thread: with rayon's pool shared, the reconstruction's jobs ran inside the fluid
    // step's parallel loops (the windowed butter drew 1.8 frames per second).
    params.enable_multi_threading = false;
    let surface = reconstruct_surface::<i64, f32>(positions, &params).ok()?;
    let mesh = &surface.mesh;
    if mesh.triangles.is_empty() {
        return None;
    }
    let normals = mesh.vertex_normals();
    let mass = rho0 * dx * dx * dx;
    let densities = surface
        .particle_densities
        .clone()
        .unwrap_or_else(|| vec![rho0; positions.len()]);
    let colours = if densities.len() == positions.len() {
        let interp = SphInterpolator::new(positions, &densities, mass, 4.0 * radius);
        interp
            .interpolate_scalar_quantity(values, &mesh.vertices, true)
            .into_iter()
            .map(ColourBy::colour)
            .collect()
    } else {
        vec![ColourBy::colour(0.0); mesh.vertices.len()]
    };
    Some(SurfaceMesh {
        positions: mesh.vertices.iter().map(|v| [v.x, v.y, v.z]).collect(),
        normals: normals.iter().map(|n| [-n.x, -n.y, -n.z]).collect(),
        colours,
        indices: mesh
            .triangles
            .iter()
            .flat_map(|t| [t[0] as u32, t[1] as u32, t[2] as u32])
            .collect(),
        ms: t0.elapsed().as_secs_f32() * 1000.0,
    })
}
