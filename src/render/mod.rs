//! Drawing the fluid (feature `render`): [`SphRenderPlugin`] shows the particles of
//! [`FluidParticles`] with no user code, as particles in one mesh (one draw) or as a
//! reconstructed surface, coloured by their material's look or by a quantity, with optional
//! debug gizmos.
//!
//! ```no_run
//! use bevy::prelude::*;
//! use bevy_viscous_sph::prelude::*;
//! use bevy_viscous_sph::render::{ColourBy, FluidRender, RenderStyle, SphRenderPlugin};
//!
//! App::new()
//!     .add_plugins((DefaultPlugins, SphPlugin::default(), SphRenderPlugin))
//!     .insert_resource(FluidRender {
//!         style: RenderStyle::Surface,
//!         colour: ColourBy::Material,
//!         ..default()
//!     });
//! ```
//!
//! The plugin draws; it adds no camera, light or window (the app's `DefaultPlugins` and its
//! own camera do). What is drawn is chosen in the [`FluidRender`] resource, the gizmos in
//! [`SphGizmos`]. Particles are octahedra of radius [`FluidRender::particle_radius`] with
//! radial normals, all in one mesh rebuilt each frame (one draw call, no entity per
//! particle). The surface is splashsurf_lib's marching cubes on a background task
//! ([`surface`]), smoothed. Both use [`FluidShading`], a cheap lit material whose highlight is
//! the look's gloss. splashsurf_lib logs every reconstruction at info level; a `LogPlugin`
//! filter with `splashsurf_lib=warn` quiets it.

mod gizmos;
mod matte;
mod particles;
pub mod surface;

use bevy::asset::RenderAssetUsages;
use bevy::camera::visibility::NoFrustumCulling;
use bevy::mesh::{Indices, PrimitiveTopology};
use bevy::prelude::*;
use bevy::tasks::{AsyncComputeTaskPool, Task, block_on};

use crate::config::SphConfig;
use crate::diagnostics::SphDiagnostics;
use crate::fluid::{FluidMaterial, FluidParticles};

pub use gizmos::{DebugShape, SphGizmos, SphLoadGizmos, debug_shapes};
pub use matte::{FluidShading, FluidShadingPlugin};
pub use particles::{particle_colours, write_particle_mesh};
pub use surface::{SurfaceMesh, SurfaceSettings};

/// What is drawn of the fluid.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Reflect)]
pub enum RenderStyle {
    /// Every particle as a small octahedron (one mesh, one draw).
    #[default]
    Particles,
    /// The reconstructed surface (splashsurf_lib, on a background task).
    Surface,
    /// Nothing.
    Hidden,
}

/// What the fluid's colour shows. The quantities map their range from deep blue through
/// green-yellow to red ([`colour_map`]); [`ColourBy::Material`] uses each material's look.
#[derive(Clone, Copy, Debug, PartialEq, Reflect)]
pub enum ColourBy {
    /// Each particle's material look ([`MaterialLook::of`], or [`FluidRender::looks`]).
    Material,
    /// Speed (m/s) from 0 to `max`, or to the largest speed now (at least 0.5 m/s) if `None`.
    Speed {
        /// Top of the range (m/s).
        max: Option<f32>,
    },
    /// log10 of the kinematic viscosity ν (m²/s) from `low` to `high` (log10 values).
    Viscosity {
        /// log10 ν at the bottom of the range.
        low: f32,
        /// log10 ν at the top.
        high: f32,
    },
    /// Temperature (K) from `cold` to `hot`.
    Temperature {
        /// Bottom of the range (K).
        cold: f32,
        /// Top of the range (K).
        hot: f32,
    },
    /// Density ρ/ρ0 from `low` to `high` (e.g. 0.95 to 1.05).
    Density {
        /// Bottom of the range (ρ/ρ0).
        low: f32,
        /// Top of the range (ρ/ρ0).
        high: f32,
    },
}

/// How a material looks: its colour and how glossy it is.
#[derive(Clone, Copy, Debug, PartialEq, Reflect)]
pub struct MaterialLook {
    /// Colour (sRGB components in [0, 1]).
    pub colour: [f32; 3],
    /// Highlight strength in [0, 1]: 0 matte, 1 the glossiest.
    pub gloss: f32,
}

impl MaterialLook {
    /// Water: clear blue, glossy.
    pub const WATER: Self = Self {
        colour: [0.25, 0.55, 0.95],
        gloss: 0.9,
    };
    /// Honey: golden amber, glossy.
    pub const HONEY: Self = Self {
        colour: [0.93, 0.66, 0.16],
        gloss: 1.0,
    };
    /// Butter: pale yellow, a soft sheen.
    pub const BUTTER: Self = Self {
        colour: [0.98, 0.90, 0.55],
        gloss: 0.35,
    };
    /// Mud or debris: brown, matte.
    pub const MUD: Self = Self {
        colour: [0.42, 0.30, 0.19],
        gloss: 0.1,
    };
    /// Any other viscous fluid: a warm grey-tan, a little gloss.
    pub const VISCOUS: Self = Self {
        colour: [0.72, 0.62, 0.50],
        gloss: 0.5,
    };

    /// The look of a material: the presets' own ([`FluidMaterial::water`], `honey`, `butter`,
    /// `mud`: the same parameters, e.g. from a scene file, give the same look); otherwise
    /// water's for a thin fluid (ν0 < 1e-3 m²/s, or ≤ 1e-2 m²/s for a Newtonian one without
    /// a thermal model), mud's for a dense viscous one
    /// (ρ0 ≥ 1600 kg/m³), honey's for a shear-thinning one of honey's density or lighter with
    /// no thermal model, butter's for one with a thermal model, [`Self::VISCOUS`] else.
    pub fn of(m: &FluidMaterial) -> Self {
        if *m == FluidMaterial::honey() {
            Self::HONEY
        } else if *m == FluidMaterial::butter() {
            Self::BUTTER
        } else if *m == FluidMaterial::mud() {
            Self::MUD
        } else if *m == FluidMaterial::water()
            || m.rheology.nu0 < 1e-3
            || (!m.rheology.is_shear_dependent() && m.thermal.is_none() && m.rheology.nu0 <= 1e-2)
        {
            Self::WATER
        } else if m.rest_density >= 1600.0 {
            Self::MUD
        } else if m.thermal.is_some() {
            Self::BUTTER
        } else if m.rheology.is_shear_dependent() {
            Self::HONEY
        } else {
            Self::VISCOUS
        }
    }

    /// The colour in linear RGB, with the gloss as alpha (what the shader reads).
    pub fn linear_rgba(&self) -> [f32; 4] {
        let c = Color::srgb(self.colour[0], self.colour[1], self.colour[2]).to_linear();
        [c.red, c.green, c.blue, self.gloss.clamp(0.0, 1.0)]
    }
}

/// What [`SphRenderPlugin`] draws and how. Insert it (before or after the plugin) to choose;
/// changes take effect in the next frame.
#[derive(Resource, Clone, Debug, PartialEq, Reflect)]
#[reflect(Resource)]
pub struct FluidRender {
    /// Particles, surface or nothing. Default particles.
    pub style: RenderStyle,
    /// What the colour shows. Default [`ColourBy::Material`].
    pub colour: ColourBy,
    /// Radius of a drawn particle as a fraction of the spacing Δ, in (0, 10) (outside it: 0.5).
    /// Default 0.5.
    pub particle_radius: f32,
    /// Surface reconstruction and smoothing.
    pub surface: SurfaceSettings,
    /// Looks by material index (into [`FluidParticles::materials`]) that replace
    /// [`MaterialLook::of`].
    pub looks: Vec<(u16, MaterialLook)>,
}

impl Default for FluidRender {
    fn default() -> Self {
        Self {
            style: RenderStyle::Particles,
            colour: ColourBy::Material,
            particle_radius: 0.5,
            surface: SurfaceSettings::default(),
            looks: Vec::new(),
        }
    }
}

impl FluidRender {
    /// The look of material `index` of `materials`: an entry of [`Self::looks`], else
    /// [`MaterialLook::of`].
    pub fn look(&self, materials: &[FluidMaterial], index: u16) -> MaterialLook {
        self.looks
            .iter()
            .find(|(k, _)| *k == index)
            .map(|(_, l)| *l)
            .or_else(|| materials.get(index as usize).map(MaterialLook::of))
            .unwrap_or(MaterialLook::VISCOUS)
    }
}

/// The colour map of the quantities: `t` in [0, 1] from deep blue through green-yellow to red
/// (linear RGB, alpha 0.6: a medium gloss).
pub fn colour_map(t: f32) -> [f32; 4] {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    [
        0.08 + 0.92 * t,
        0.25 + 0.55 * t * (1.5 - t),
        0.85 - 0.75 * t,
        0.6,
    ]
}

/// Draws the fluid (feature `render`): see the [module docs](self). Add it after
/// `DefaultPlugins` (it needs Bevy's renderer and asset server) and beside [`crate::SphPlugin`].
pub struct SphRenderPlugin;

/// The systems of [`SphRenderPlugin`] (in `PostUpdate`, before transform propagation).
#[derive(SystemSet, Clone, Debug, PartialEq, Eq, Hash)]
pub struct SphRenderSystems;

impl Plugin for SphRenderPlugin {
    fn build(&self, app: &mut App) {
        app.add_plugins(FluidShadingPlugin);
        if !app.is_plugin_added::<MaterialPlugin<FluidShading>>() {
            // FluidShadingPlugin said why (no renderer).
            return;
        }
        app.register_type::<FluidRender>()
            .register_type::<SphGizmos>()
            .init_resource::<FluidRender>()
            .init_resource::<SphGizmos>()
            .init_resource::<SurfaceTask>()
            .insert_gizmo_config(
                SphLoadGizmos,
                GizmoConfig {
                    depth_bias: -1.0,
                    ..default()
                },
            )
            .add_systems(Startup, spawn_fluid_meshes)
            .add_systems(
                PostUpdate,
                (
                    update_particle_mesh,
                    update_surface,
                    gizmos::draw_gizmos.run_if(|g: Res<SphGizmos>| g.any()),
                )
                    .in_set(SphRenderSystems)
                    .before(TransformSystems::Propagate),
            );
    }
}

/// Marker of the entity that draws the particles.
#[derive(Component, Debug)]
pub struct FluidParticlesMesh;

/// Marker of the entity that draws the reconstructed surface.
#[derive(Component, Debug)]
pub struct FluidSurfaceMesh;

/// The surface being reconstructed, and figures of the last one.
#[derive(Resource, Default)]
pub struct SurfaceTask {
    task: Option<Task<Option<SurfaceMesh>>>,
    /// Wall time of the last reconstruction (ms).
    pub last_ms: f32,
    /// Triangles of the surface shown.
    pub triangles: usize,
    started_at: Option<f64>,
    started_wall: Option<std::time::Instant>,
}

/// A mesh of one degenerate triangle (nothing drawn): the renderer's mesh allocator does not
/// take empty meshes ("use-after-free: attempted to copy element data for an unallocated
/// key"), and a fluid mesh is only shown once it has content.
fn empty_mesh() -> Mesh {
    Mesh::new(
        PrimitiveTopology::TriangleList,
        RenderAssetUsages::default(),
    )
    .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, vec![[0.0f32; 3]; 3])
    .with_inserted_attribute(Mesh::ATTRIBUTE_NORMAL, vec![[0.0f32, 1.0, 0.0]; 3])
    .with_inserted_attribute(Mesh::ATTRIBUTE_COLOR, vec![[1.0f32; 4]; 3])
    .with_inserted_indices(Indices::U32(vec![0, 1, 2]))
}

fn spawn_fluid_meshes(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut shading: ResMut<Assets<FluidShading>>,
) {
    let material = shading.add(FluidShading::new(Color::WHITE).glossy(0.6, 30.0));
    for surface in [false, true] {
        let mut e = commands.spawn((
            Name::new(if surface {
                "fluid surface"
            } else {
                "fluid particles"
            }),
            Mesh3d(meshes.add(empty_mesh())),
            MeshMaterial3d(material.clone()),
            Transform::default(),
            Visibility::Hidden,
            // Its bounds change every frame with the fluid.
            NoFrustumCulling,
        ));
        if surface {
            e.insert(FluidSurfaceMesh);
        } else {
            e.insert(FluidParticlesMesh);
        }
    }
}

/// Inherited (drawn) when `shown`, else hidden.
fn shown_if(shown: bool) -> Visibility {
    if shown {
        Visibility::Inherited
    } else {
        Visibility::Hidden
    }
}

fn update_particle_mesh(
    render: Res<FluidRender>,
    particles: Res<FluidParticles>,
    config: Res<SphConfig>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut view: Query<(&Mesh3d, &mut Visibility), With<FluidParticlesMesh>>,
    mut colours: Local<Vec<[f32; 4]>>,
) {
    let Ok((handle, mut visibility)) = view.single_mut() else {
        return;
    };
    let shown = render.style == RenderStyle::Particles && !particles.is_empty();
    visibility.set_if_neq(shown_if(shown));
    if !shown {
        return;
    }
    particle_colours(&particles, &render, &mut colours);
    let Some(mut mesh) = meshes.get_mut(&handle.0) else {
        return;
    };
    // A radius that is not a positive number draws the default.
    let r = render.particle_radius;
    let r = if r.is_finite() && r > 0.0 && r < 10.0 {
        r
    } else {
        0.5
    };
    write_particle_mesh(&particles.position, &colours, r * config.spacing, &mut mesh);
}

fn update_surface(
    render: Res<FluidRender>,
    particles: Res<FluidParticles>,
    config: Res<SphConfig>,
    diag: Res<SphDiagnostics>,
    mut task: ResMut<SurfaceTask>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut view: Query<(&Mesh3d, &mut Visibility), With<FluidSurfaceMesh>>,
) {
    let Ok((handle, mut visibility)) = view.single_mut() else {
        return;
    };
    let enabled = render.style == RenderStyle::Surface;
    visibility.set_if_neq(shown_if(enabled && task.triangles > 0));
    if let Some(t) = &task.task {
        if !t.is_finished() {
            return;
        }
        let t = task.task.take().expect("checked above");
        match block_on(t) {
            Some(m) => {
                task.last_ms = m.ms;
                task.triangles = m.indices.len() / 3;
                if let Some(mut mesh) = meshes.get_mut(&handle.0) {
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
            None => task.triangles = 0,
        }
    }
    if !enabled || particles.len() < 4 {
        return;
    }
    if let Err(e) = render.surface.validate() {
        if render.is_changed() {
            error!("bevy_viscous_sph: no surface: {e}");
        }
        return;
    }
    // A new surface only once the fluid has moved on by a frame of simulated time (re-meshing
    // the same particles would only take CPU from the fluid), and at most the settings' share
    // of a core: the next one starts no sooner than last duration / share after it.
    let t = diag.simulated_seconds;
    if task.triangles > 0 && task.started_at.is_some_and(|s| (t - s).abs() < 1.0 / 30.0) {
        return;
    }
    let share = render.surface.cpu_share.clamp(0.01, 1.0);
    if task
        .started_wall
        .is_some_and(|w| w.elapsed().as_secs_f32() * 1000.0 * share < task.last_ms)
    {
        return;
    }
    task.started_wall = Some(std::time::Instant::now());
    task.started_at = Some(t);
    // The task owns its copies (the fluid steps on while it runs).
    let mut colours = Vec::new();
    particle_colours(&particles, &render, &mut colours);
    let positions = particles.position.clone();
    let (dx, rho0, settings) = (config.spacing, particles.rest_density(), render.surface);
    task.task = Some(
        AsyncComputeTaskPool::get()
            .spawn(async move { surface::reconstruct(&positions, &colours, dx, rho0, &settings) }),
    );
}
