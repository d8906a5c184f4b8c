//! Windowed viewer: the fluid drawn by the crate's `SphRenderPlugin`, an orbit camera
//! (drag with the left mouse button, scroll to zoom), keys `V` (surface / particles), `C`
//! (colour: material look, speed, viscosity, temperature, density) and `G` (gizmos), an
//! optional screenshot, then exit.

use super::*;
use bevy::input::mouse::{AccumulatedMouseMotion, AccumulatedMouseScroll};
use bevy::render::view::screenshot::{Screenshot, save_to_disk};
use bevy_viscous_sph::render::{
    ColourBy, FluidRender, FluidShading, RenderStyle, SphGizmos, SphRenderPlugin, SurfaceTask,
};

#[derive(Component)]
pub struct Orbit {
    pub focus: Vec3,
    pub radius: f32,
    pub yaw: f32,
    pub pitch: f32,
}

#[derive(Resource)]
struct RunState {
    start: Instant,
    example: String,
    shot_frame: Option<u32>,
    frames_after: u32,
    /// Frames drawn since start, and whether the report has been written.
    frames: u32,
    /// When frame [`SETTLE_FRAMES`] was drawn.
    settled: Option<Instant>,
    reported: bool,
}

/// Frames drawn before a screenshot (the renderer compiles its pipelines over the first
/// frames; under lavapipe the first ones show nothing).
const SETTLE_FRAMES: u32 = 30;

/// The window's size without `--window` (logical pixels).
const DEFAULT_WINDOW: (u32, u32) = (1280, 720);
/// ... and on a software renderer.
const SOFTWARE_WINDOW: (u32, u32) = (800, 450);

/// Without `--window`, a software renderer (a CPU adapter, e.g. lavapipe) gets a smaller
/// window: its frame cost grows with the pixel count (butter, simulation paused, under
/// lavapipe here: 45 frames per second at 640×360, 32 at 960×540, 24 at 1280×720).
fn fit_to_renderer(
    flags: Res<Flags>,
    adapter: Option<Res<bevy::render::renderer::RenderAdapterInfo>>,
    mut windows: Query<&mut Window, With<bevy::window::PrimaryWindow>>,
) {
    // wgpu's DeviceType is not re-exported by Bevy; its Debug name is the variant's.
    let software = adapter.is_some_and(|a| format!("{:?}", a.device_type) == "Cpu");
    if flags.window.is_some() || !software {
        return;
    }
    for mut w in &mut windows {
        let (x, y) = SOFTWARE_WINDOW;
        w.resolution.set(x as f32, y as f32);
        info!("software renderer: window {x}x{y} (--window WxH to choose)");
    }
}

/// A windowed app showing the fluid; exits after `flags.seconds` of simulated time
/// (writing the report, and the screenshot if asked).
pub fn windowed_app(
    config: SphConfig,
    flags: &Flags,
    example: &str,
    focus: Vec3,
    radius: f32,
) -> App {
    let floor = 0.5 * (config.domain.min + config.domain.max);
    let floor_y = config.domain.min.y - config.spacing;
    let floor_size = config.domain.size();
    let mut app = App::new();
    app.add_plugins(
        DefaultPlugins
            .set(WindowPlugin {
                primary_window: Some(Window {
                    title: format!("bevy_viscous_sph: {example}"),
                    resolution: flags.window.unwrap_or(DEFAULT_WINDOW).into(),
                    ..default()
                }),
                ..default()
            })
            // splashsurf_lib logs every reconstruction at info level.
            .set(bevy::log::LogPlugin {
                filter: format!("{},splashsurf_lib=warn", bevy::log::DEFAULT_FILTER),
                ..default()
            }),
    )
    .insert_resource(config)
    .insert_resource(Time::<Fixed>::from_duration(Duration::from_secs_f64(FRAME)))
    // At most one fixed step (fluid and rapier) per drawn frame: a frame slower than
    // FRAME makes the simulation run slower than real time instead of piling up more
    // fixed steps into the next frame (at the default 0.25 s cap a slow scene spiralled
    // down to 15 fixed steps per frame).
    .insert_resource(Time::<Virtual>::from_max_delta(Duration::from_secs_f64(
        FRAME,
    )))
    .insert_resource(flags.clone())
    .insert_resource(RunState {
        start: Instant::now(),
        example: example.into(),
        shot_frame: None,
        frames_after: 0,
        frames: 0,
        settled: None,
        reported: false,
    });
    add_rapier(&mut app);
    app.add_plugins((SphPlugin::default(), SphRenderPlugin))
        .insert_resource(SphGizmos {
            domain: flags.gizmos,
            boundary_samples: flags.gizmos,
            body_loads: flags.gizmos,
            ..default()
        })
        .add_systems(
            Startup,
            move |mut commands: Commands,
                  mut meshes: ResMut<Assets<Mesh>>,
                  mut mats: ResMut<Assets<FluidShading>>| {
                commands.spawn((
                    Camera3d::default(),
                    Msaa::Off,
                    Transform::default(),
                    Orbit {
                        focus,
                        radius,
                        yaw: -0.6,
                        pitch: 0.45,
                    },
                ));
                commands.spawn((
                    DirectionalLight {
                        illuminance: 9000.0,
                        shadow_maps_enabled: false,
                        ..default()
                    },
                    Transform::from_xyz(3.0, 8.0, 5.0).looking_at(Vec3::ZERO, Vec3::Y),
                ));
                commands.insert_resource(GlobalAmbientLight {
                    brightness: 400.0,
                    ..default()
                });
                // Floor under the domain.
                commands.spawn((
                    Mesh3d(meshes.add(Plane3d::default().mesh().size(1.0, 1.0))),
                    MeshMaterial3d(mats.add(FluidShading::new(Color::srgb(0.25, 0.26, 0.28)))),
                    Transform::from_translation(Vec3::new(floor.x, floor_y, floor.z))
                        .with_scale(Vec3::new(floor_size.x, 1.0, floor_size.z)),
                ));
            },
        )
        .add_systems(Startup, (spawn_hud, fit_to_renderer))
        .add_systems(
            Update,
            (orbit_camera, finish, update_hud, view_keys, draw_bodies),
        );
    app
}

/// Draws the fluid as a reconstructed surface coloured by `colour` (`V` toggles between
/// the surface and the particles).
pub fn with_surface(app: &mut App, colour: ColourBy) {
    app.insert_resource(FluidRender {
        style: RenderStyle::Surface,
        colour,
        ..default()
    });
}

/// Boundary colliders without a mesh yet, with their rigid-body type.
type NewColliders<'w, 's> = Query<
    'w,
    's,
    (
        Entity,
        &'static bevy_rapier3d::prelude::Collider,
        Option<&'static bevy_rapier3d::prelude::RigidBody>,
    ),
    (With<SphBoundary>, Without<BodyDrawn>),
>;

/// Marker: this boundary body has its mesh.
#[derive(Component)]
struct BodyDrawn;

/// Gives every solid a mesh: lattice boxes ([`StaticBoundary`] cuboids; tanks are left
/// open) and the rapier colliders of [`SphBoundary`] bodies (boxes, balls, capsules,
/// cylinders, triangle meshes), static ones stone-grey, moving ones brick-red.
fn draw_bodies(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut mats: ResMut<Assets<FluidShading>>,
    statics: Query<(Entity, &StaticBoundary), Without<BodyDrawn>>,
    colliders: NewColliders,
    config: Res<SphConfig>,
) {
    use bevy::asset::RenderAssetUsages;
    use bevy::mesh::{Indices, PrimitiveTopology};
    use bevy_rapier3d::prelude::RigidBody;
    let stone = |mats: &mut Assets<FluidShading>, moving: bool| {
        mats.add(FluidShading::new(if moving {
            Color::srgb(0.62, 0.22, 0.16)
        } else {
            Color::srgb(0.55, 0.55, 0.58)
        }))
    };
    for (e, b) in &statics {
        commands.entity(e).insert(BodyDrawn);
        if let BoundaryShape::Cuboid { min, max } = b.shape {
            commands.spawn((
                Mesh3d(meshes.add(Cuboid::from_size(max - min))),
                MeshMaterial3d(stone(&mut mats, false)),
                Transform::from_translation(0.5 * (min + max)),
            ));
        }
    }
    let v3 = |v: bevy_rapier3d::parry::math::Vector| Vec3::new(v.x, v.y, v.z);
    for (e, c, rb) in &colliders {
        let moving = !matches!(rb, None | Some(RigidBody::Fixed));
        let shape = &*c.raw;
        let mesh = if let Some(b) = shape.as_cuboid() {
            Some(Mesh::from(Cuboid::from_size(2.0 * v3(b.half_extents))))
        } else if let Some(b) = shape.as_ball() {
            Some(Mesh::from(Sphere::new(b.radius)))
        } else if let Some(cap) = shape.as_capsule() {
            let len = (v3(cap.segment.b) - v3(cap.segment.a)).length();
            Some(Mesh::from(Capsule3d::new(cap.radius, len)))
        } else if let Some(cy) = shape.as_cylinder() {
            Some(Mesh::from(Cylinder::new(cy.radius, 2.0 * cy.half_height)))
        } else {
            shape.as_trimesh().map(|t| {
                // The mesh and a copy one spacing behind it (against the winding's
                // normals, away from the fluid's side): a zero-thickness shell such as
                // the honey bowl would show the fluid's reconstructed surface, which ends
                // about half a spacing past the particles, poking through it.
                let verts: Vec<Vec3> = t.vertices().iter().map(|&v| v3(v)).collect();
                let tris = t.indices();
                let mut normals = vec![Vec3::ZERO; verts.len()];
                for tri in tris {
                    let [a, b, c] = tri.map(|k| verts[k as usize]);
                    let n = (b - a).cross(c - a);
                    for &k in tri {
                        normals[k as usize] += n;
                    }
                }
                let back = verts
                    .iter()
                    .zip(&normals)
                    .map(|(&v, n)| v - n.normalize_or_zero() * config.spacing);
                let pos: Vec<[f32; 3]> = verts
                    .iter()
                    .copied()
                    .chain(back)
                    .map(|v| v.to_array())
                    .collect();
                let offset = verts.len() as u32;
                let idx: Vec<u32> = tris
                    .iter()
                    .flatten()
                    .copied()
                    .chain(tris.iter().flatten().map(|&k| k + offset))
                    .collect();
                Mesh::new(
                    PrimitiveTopology::TriangleList,
                    RenderAssetUsages::default(),
                )
                .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, pos)
                .with_inserted_indices(Indices::U32(idx))
                .with_computed_smooth_normals()
            })
        };
        let mut ec = commands.entity(e);
        ec.insert(BodyDrawn);
        if let Some(m) = mesh {
            ec.insert((
                Mesh3d(meshes.add(m)),
                MeshMaterial3d(stone(&mut mats, moving)),
            ));
        }
    }
}

/// A line of the example's own (e.g. the spoon's load) under the HUD.
#[derive(Resource, Default)]
pub struct HudExtra(pub String);

#[derive(Component)]
struct Hud;

fn spawn_hud(mut commands: Commands) {
    commands.spawn((
        Hud,
        Text::new(""),
        // Scaled with the window, so that the lines fit an 800×450 one.
        TextFont {
            font_size: bevy::text::FontSize::Vw(1.45),
            ..default()
        },
        Node {
            position_type: PositionType::Absolute,
            top: Val::Px(10.0),
            left: Val::Px(12.0),
            ..default()
        },
    ));
}

/// Simulated time, particles, wall ms per fluid step over the last second, density error.
fn update_hud(
    diag: Res<SphDiagnostics>,
    particles: Res<FluidParticles>,
    (render, surface): (Res<FluidRender>, Res<SurfaceTask>),
    extra: Option<Res<HudExtra>>,
    mut last: Local<(f64, u64, f32, Option<Instant>)>,
    mut shown: Local<Option<Instant>>,
    mut text: Query<&mut Text, With<Hud>>,
) {
    // Ten times a second: a changed text is laid out and its glyphs drawn anew.
    let now = Instant::now();
    if shown.is_some_and(|t| now.duration_since(t).as_secs_f32() < 0.1) {
        return;
    }
    *shown = Some(now);
    let s = diag.seconds;
    let busy = s.neighbour_search
        + s.density
        + s.divergence_solve
        + s.viscosity
        + s.pressure_solve
        + s.friction
        + s.integration
        + s.heat;
    let due = last
        .3
        .is_none_or(|t| now.duration_since(t).as_secs_f32() >= 1.0);
    if due {
        let steps = diag.steps.saturating_sub(last.1);
        if steps > 0 {
            last.2 = ((busy - last.0) / steps as f64 * 1000.0) as f32;
        }
        *last = (busy, diag.steps, last.2, Some(now));
    }
    let mut line = format!(
        "t = {:.2} s   {} particles   {:.1} ms per step   density error {:.3} %",
        diag.simulated_seconds,
        particles.len(),
        last.2,
        diag.last.avg_density_error * 100.0
    );
    if render.style == RenderStyle::Surface {
        line += &format!("   surface {:.0} ms", surface.last_ms);
    }
    if let Some(e) = extra.filter(|e| !e.0.is_empty()) {
        line += "\n";
        line += &e.0;
    }
    for mut t in &mut text {
        if t.0 != line {
            t.0 = line.clone();
        }
    }
}

/// `V`: surface or particles; `C`: the next colour (material look, speed, viscosity,
/// temperature, density); `G`: the gizmos (domain, boundary samples, loads) on or off.
fn view_keys(
    keys: Res<ButtonInput<KeyCode>>,
    mut render: ResMut<FluidRender>,
    mut gizmos: ResMut<SphGizmos>,
    particles: Res<FluidParticles>,
) {
    if keys.just_pressed(KeyCode::KeyV) {
        render.style = match render.style {
            RenderStyle::Surface => RenderStyle::Particles,
            _ => RenderStyle::Surface,
        };
    }
    if keys.just_pressed(KeyCode::KeyC) {
        let (lo, hi) = particles
            .viscosities()
            .iter()
            .filter(|v| **v > 0.0)
            .fold((f32::MAX, 0.0f32), |(a, b), &v| (a.min(v), b.max(v)));
        let (tlo, thi) = particles
            .temperatures()
            .iter()
            .fold((f32::MAX, f32::MIN), |(a, b), &t| (a.min(t), b.max(t)));
        render.colour = match render.colour {
            ColourBy::Material => ColourBy::Speed { max: None },
            ColourBy::Speed { .. } => ColourBy::Viscosity {
                low: lo.max(1e-12).log10(),
                high: hi.max(lo * 10.0).max(1e-12).log10(),
            },
            ColourBy::Viscosity { .. } => ColourBy::Temperature {
                cold: tlo.min(thi - 1.0),
                hot: thi.max(tlo + 1.0),
            },
            ColourBy::Temperature { .. } => ColourBy::Density {
                low: 0.95,
                high: 1.05,
            },
            ColourBy::Density { .. } => ColourBy::Material,
        };
        info!("colour: {:?}", render.colour);
    }
    if keys.just_pressed(KeyCode::KeyG) {
        let on = !gizmos.any();
        gizmos.domain = on;
        gizmos.boundary_samples = on;
        gizmos.body_loads = on;
    }
}

fn orbit_camera(
    buttons: Res<ButtonInput<MouseButton>>,
    motion: Res<AccumulatedMouseMotion>,
    scroll: Res<AccumulatedMouseScroll>,
    mut q: Query<(&mut Orbit, &mut Transform)>,
) {
    for (mut o, mut t) in &mut q {
        if buttons.pressed(MouseButton::Left) {
            o.yaw -= motion.delta.x * 0.005;
            o.pitch = (o.pitch + motion.delta.y * 0.005).clamp(-1.4, 1.4);
        }
        o.radius = (o.radius * (1.0 - scroll.delta.y * 0.1)).max(0.2);
        let dir = Vec3::new(
            o.pitch.cos() * o.yaw.sin(),
            o.pitch.sin(),
            o.pitch.cos() * o.yaw.cos(),
        );
        *t = Transform::from_translation(o.focus + dir * o.radius).looking_at(o.focus, Vec3::Y);
    }
}

/// What the report is made of.
#[derive(bevy::ecs::system::SystemParam)]
struct RunView<'w, 's> {
    diag: Res<'w, SphDiagnostics>,
    particles: Res<'w, FluidParticles>,
    samples: Res<'w, BoundarySamples>,
    config: Res<'w, SphConfig>,
    bodies: BodyQuery<'w, 's>,
    extras: Option<Res<'w, ReportExtras>>,
}

/// At the end of `--seconds`: writes the report and pauses the simulation; then, once the
/// view is drawn (at least [`SETTLE_FRAMES`] frames rendered, so that the renderer's
/// pipelines have compiled, and the fluid surface built if it is shown), takes the
/// screenshot and exits when it is on disk.
fn finish(
    mut commands: Commands,
    (flags, mut state): (Res<Flags>, ResMut<RunState>),
    run: RunView,
    (render, surface): (Res<FluidRender>, Res<SurfaceTask>),
    mut time: ResMut<Time<Virtual>>,
    mut exit: MessageWriter<AppExit>,
) {
    let RunView {
        diag,
        particles,
        samples,
        config,
        bodies,
        extras,
    } = run;
    state.frames += 1;
    if state.frames == SETTLE_FRAMES {
        state.settled = Some(Instant::now());
    }
    if diag.simulated_seconds < flags.seconds - 1e-9 && diag.error.is_none() {
        return;
    }
    if !state.reported {
        state.reported = true;
        time.pause();
        let mut r = Report::new(
            &state.example,
            &particles,
            &samples,
            &config,
            &diag,
            state.start.elapsed().as_secs_f64(),
        );
        r.bodies = body_reports(bodies.iter());
        r.extra = extras.map(|e| e.0.clone()).unwrap_or_default();
        r.frames = Some(state.frames as u64);
        r.frames_per_second = state
            .settled
            .map(|t| (state.frames - SETTLE_FRAMES) as f64 / t.elapsed().as_secs_f64().max(1e-9));
        write_report(&flags.report, &r);
    }
    let drawn = state.frames >= SETTLE_FRAMES
        && (render.style != RenderStyle::Surface || surface.triangles > 0);
    if state.shot_frame.is_none() {
        if !drawn && state.frames_after < 1200 {
            state.frames_after += 1;
            return;
        }
        if let Some(path) = &flags.screenshot {
            commands
                .spawn(Screenshot::primary_window())
                .observe(save_to_disk(path.clone()));
        }
        state.shot_frame = Some(state.frames);
        state.frames_after = 0;
        return;
    }
    // Give the screenshot a few frames to reach the disk.
    state.frames_after += 1;
    let done = match &flags.screenshot {
        Some(p) => p.exists() && state.frames_after > 3,
        None => true,
    };
    if done || state.frames_after > 600 {
        exit.write(AppExit::Success);
    }
}
