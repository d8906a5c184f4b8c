//! Shared by every example: the common flags, the JSON report, the headless runner and (with
//! the `render` feature) a window with particles, an orbit camera and screenshots.
#![allow(dead_code)]

use std::path::PathBuf;
use std::time::{Duration, Instant};

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_rapier3d::prelude::{NoUserData, RapierPhysicsPlugin, TimestepMode, Velocity};
use bevy_viscous_sph::prelude::*;
use bevy_viscous_sph::probes::ProbeSeries;

/// Example-specific results for the report's `extra` field, kept up to date by the example.
#[derive(Resource, Clone, Debug, Default)]
pub struct ReportExtras(pub serde_json::Value);

/// `--headless`, `--seconds S`, `--spacing M`, `--report PATH`, `--screenshot PATH`, and for
/// the examples that take them, `--export DIR` and positional arguments (a scene file).
#[derive(Clone, Debug, Resource)]
pub struct Flags {
    pub headless: bool,
    /// `--seconds`, or the example's default.
    pub seconds: f64,
    /// Whether `--seconds` was given.
    pub seconds_given: bool,
    pub spacing: Option<f32>,
    pub report: Option<PathBuf>,
    pub screenshot: Option<PathBuf>,
    pub export: Option<PathBuf>,
    /// `--window WxH`: the window's size in logical pixels (default 1280×720, or 800×450 on
    /// a software renderer, see `window::fit_to_renderer`).
    pub window: Option<(u32, u32)>,
    pub positional: Vec<String>,
}

/// `--help` of every example.
const HELP: &str = "flags (every example; `scene` also takes FILE and --export DIR):
  --headless          no window, no GPU; a progress line on the terminal
  --seconds S         simulated seconds, then exit
  --spacing M         particle spacing (m)
  --report PATH       write a JSON report
  --screenshot PATH   windowed: save a PNG at the end, then exit
  --window WxH        windowed: the window's size
  --export DIR        scene only: VTK particle frames every 1/20 s
  -h, --help          this text";

impl Flags {
    /// Parses the command line (with lexopt); `default_seconds` applies without `--seconds`. Positional
    /// arguments and `--export` are refused (see [`Self::parse_with_extras`]).
    pub fn parse(default_seconds: f64) -> Result<Self, String> {
        let f = Self::parse_with_extras(default_seconds)?;
        if let Some(p) = f.positional.first() {
            return Err(format!("unexpected argument {p}"));
        }
        if f.export.is_some() {
            return Err("this example does not take --export".into());
        }
        Ok(f)
    }

    /// Like [`Self::parse`], also accepting positional arguments and `--export DIR`.
    pub fn parse_with_extras(default_seconds: f64) -> Result<Self, String> {
        let mut f = Flags {
            headless: false,
            seconds: default_seconds,
            seconds_given: false,
            spacing: None,
            report: None,
            screenshot: None,
            export: None,
            window: None,
            positional: Vec::new(),
        };
        use lexopt::prelude::*;
        let mut parser = lexopt::Parser::from_env();
        let err = |e: lexopt::Error| e.to_string();
        while let Some(arg) = parser.next().map_err(err)? {
            match arg {
                Long("headless") => f.headless = true,
                Long("seconds") => {
                    f.seconds = parser
                        .value()
                        .map_err(err)?
                        .parse()
                        .map_err(|e| format!("--seconds: {e}"))?;
                    f.seconds_given = true;
                }
                Long("spacing") => {
                    f.spacing = Some(
                        parser
                            .value()
                            .map_err(err)?
                            .parse()
                            .map_err(|e| format!("--spacing: {e}"))?,
                    )
                }
                Long("report") => f.report = Some(parser.value().map_err(err)?.into()),
                Long("screenshot") => f.screenshot = Some(parser.value().map_err(err)?.into()),
                Long("export") => f.export = Some(parser.value().map_err(err)?.into()),
                Long("window") => {
                    let v: String = parser.value().map_err(err)?.string().map_err(err)?;
                    let size = v
                        .split_once('x')
                        .and_then(|(w, h)| Some((w.parse().ok()?, h.parse().ok()?)))
                        .filter(|&(w, h): &(u32, u32)| w > 0 && h > 0);
                    f.window = Some(size.ok_or(format!("--window: WxH expected, got {v}"))?);
                }
                Short('h') | Long("help") => {
                    println!("{HELP}");
                    std::process::exit(0);
                }
                Value(v) => f.positional.push(v.string().map_err(err)?),
                _ => return Err(arg.unexpected().to_string()),
            }
        }
        if !(f.seconds.is_finite() && f.seconds > 0.0) {
            return Err(format!("--seconds must be > 0, got {}", f.seconds));
        }
        if let Some(s) = f.spacing {
            if !(s.is_finite() && s > 0.0) {
                return Err(format!("--spacing must be > 0, got {s}"));
            }
        }
        // winit panics without a display: say so once and run headless instead.
        if !f.headless
            && std::env::var_os("DISPLAY").is_none()
            && std::env::var_os("WAYLAND_DISPLAY").is_none()
        {
            eprintln!("no display (neither DISPLAY nor WAYLAND_DISPLAY is set): running headless");
            f.headless = true;
        }
        Ok(f)
    }
}

/// The common JSON report.
#[derive(serde::Serialize, Debug)]
pub struct Report {
    pub example: String,
    pub particles: usize,
    pub boundary_samples: usize,
    pub spacing: f32,
    pub steps: u64,
    pub simulated_seconds: f64,
    pub wall_seconds: f64,
    pub avg_density_error: f64,
    pub max_density_error: f32,
    pub avg_pressure_iterations: f64,
    pub avg_divergence_iterations: f64,
    /// Steps whose viscosity was implicit, their mean and largest CG iterations.
    pub implicit_viscosity_steps: u64,
    pub avg_viscosity_iterations: f64,
    pub peak_viscosity_iterations: u32,
    /// Implicit viscosity solves started from the last solve's viscous change.
    pub warm_viscosity_solves: u64,
    /// Implicit viscosity solves with the coarse correction (stiff fluids).
    pub coarse_viscosity_solves: u64,
    /// Wall milliseconds per step of each pass (neighbour search, density, divergence
    /// solve, viscosity, pressure solve, friction, integration, heat).
    pub pass_ms_per_step: [f64; 8],
    /// Mean time step (s).
    pub mean_dt: f64,
    pub max_speed: f32,
    pub nan_count: u64,
    pub escaped_particles: u64,
    pub error: Option<String>,
    /// Boundary bodies with a `Name` (examples with rigid bodies).
    pub bodies: Vec<BodyReport>,
    /// Probe time series (scenes with probes).
    pub probes: Vec<ProbeSeries>,
    /// What the example itself measures ([`ReportExtras`]; null if nothing).
    pub extra: serde_json::Value,
    /// Windowed runs: frames drawn up to the report and their mean rate (frames per wall
    /// second) after the first 30 (the renderer compiles its pipelines over those); null
    /// headless.
    pub frames: Option<u64>,
    pub frames_per_second: Option<f64>,
}

/// One rigid body in the report: pose, velocity and the fluid's load on it (SI units).
#[derive(serde::Serialize, Debug, Clone)]
pub struct BodyReport {
    pub name: String,
    pub position: [f32; 3],
    /// Quaternion (x, y, z, w).
    pub rotation: [f32; 4],
    pub linear_velocity: [f32; 3],
    pub angular_velocity: [f32; 3],
    pub fluid_force: [f32; 3],
    pub fluid_torque: [f32; 3],
}

/// The bodies that go into the report.
pub type BodyQuery<'w, 's> = Query<
    'w,
    's,
    (
        &'static Name,
        &'static Transform,
        Option<&'static Velocity>,
        &'static FluidForces,
    ),
    With<SphBoundary>,
>;

pub fn body_reports<'a>(
    bodies: impl Iterator<
        Item = (
            &'a Name,
            &'a Transform,
            Option<&'a Velocity>,
            &'a FluidForces,
        ),
    >,
) -> Vec<BodyReport> {
    bodies
        .map(|(name, t, v, f)| BodyReport {
            name: name.to_string(),
            position: t.translation.to_array(),
            rotation: t.rotation.to_array(),
            linear_velocity: v.map_or([0.0; 3], |v| v.linear.to_array()),
            angular_velocity: v.map_or([0.0; 3], |v| v.angular.to_array()),
            fluid_force: f.force.to_array(),
            fluid_torque: f.torque.to_array(),
        })
        .collect()
}

/// Rapier in the fixed schedule at the examples' fixed step, so that the fluid's load is
/// handed over exactly (see the coupling scheme in `bevy_viscous_sph::coupling`).
pub fn add_rapier(app: &mut App) {
    app.insert_resource(TimestepMode::Fixed {
        dt: FRAME as f32,
        substeps: 1,
    })
    .add_plugins(RapierPhysicsPlugin::<NoUserData>::default().in_fixed_schedule());
}

impl Report {
    /// The report of a run from the plugin's resources and the wall time (s).
    pub fn new(
        example: &str,
        particles: &FluidParticles,
        samples: &BoundarySamples,
        config: &SphConfig,
        d: &SphDiagnostics,
        wall: f64,
    ) -> Self {
        Report {
            example: example.into(),
            particles: particles.len(),
            boundary_samples: samples.len(),
            spacing: config.spacing,
            steps: d.steps,
            simulated_seconds: d.simulated_seconds,
            wall_seconds: wall,
            avg_density_error: d.avg_density_error(),
            max_density_error: d.max_density_error,
            avg_pressure_iterations: d.avg_pressure_iterations(),
            avg_divergence_iterations: d.avg_divergence_iterations(),
            implicit_viscosity_steps: d.passes.implicit_viscosity,
            avg_viscosity_iterations: d.avg_viscosity_iterations(),
            peak_viscosity_iterations: d.peak_viscosity_iterations,
            warm_viscosity_solves: d.warm_viscosity_solves,
            coarse_viscosity_solves: d.coarse_viscosity_solves,
            pass_ms_per_step: {
                let s = &d.seconds;
                [
                    s.neighbour_search,
                    s.density,
                    s.divergence_solve,
                    s.viscosity,
                    s.pressure_solve,
                    s.friction,
                    s.integration,
                    s.heat,
                ]
                .map(|t| t * 1000.0 / d.steps.max(1) as f64)
            },
            mean_dt: d.mean_dt(),
            max_speed: d.max_speed,
            nan_count: d.nan_count,
            escaped_particles: d.escaped,
            error: d.error.as_ref().map(|e| e.to_string()),
            bodies: Vec::new(),
            probes: Vec::new(),
            extra: serde_json::Value::Null,
            frames: None,
            frames_per_second: None,
        }
    }
}

pub fn report(app: &mut App, example: &str, wall: f64) -> Report {
    let mut q = app
        .world_mut()
        .query_filtered::<(&Name, &Transform, Option<&Velocity>, &FluidForces), With<SphBoundary>>(
        );
    let bodies = body_reports(q.iter(app.world()));
    let w = app.world();
    let mut r = Report::new(
        example,
        w.resource::<FluidParticles>(),
        w.resource::<BoundarySamples>(),
        w.resource::<SphConfig>(),
        w.resource::<SphDiagnostics>(),
        wall,
    );
    r.bodies = bodies;
    r.probes = w
        .get_resource::<ProbeRecorder>()
        .map(|p| p.series.clone())
        .unwrap_or_default();
    r.extra = w
        .get_resource::<ReportExtras>()
        .map(|e| e.0.clone())
        .unwrap_or_default();
    r
}

/// Loads the example's scene file (`assets/scenes/{example}.ron`, or the positional argument)
/// and builds the headless or windowed app for it with the common flags; the scene's own
/// duration applies without `--seconds`. Exits with a message on bad flags or a bad scene.
pub fn scene_example(
    example: &str,
    camera: impl FnOnce(&SceneFile) -> (Vec3, f32),
) -> (App, Flags, SceneFile) {
    let fail = |m: &str| -> ! {
        eprintln!("{m}");
        std::process::exit(2)
    };
    let mut flags = Flags::parse_with_extras(1.0).unwrap_or_else(|e| fail(&e));
    if flags.export.is_some() {
        fail("this example does not take --export (the scene example does)");
    }
    let file = match flags.positional.as_slice() {
        [] => format!("{}/assets/scenes/{example}.ron", env!("CARGO_MANIFEST_DIR")),
        [f] => f.clone(),
        _ => fail("at most one scene file expected"),
    };
    let (scene, dir) = SceneFile::load(&file).unwrap_or_else(|e| fail(&e.to_string()));
    if !flags.seconds_given {
        flags.seconds = scene.duration;
    }
    let config = scene.config(flags.spacing);
    let mut app = if flags.headless {
        headless_app(config)
    } else {
        {
            let (focus, radius) = camera(&scene);
            window::windowed_app(config, &flags, example, focus, radius)
        }
    };
    if let Err(e) = scene.apply(&mut app, &dir, flags.spacing) {
        fail(&format!("{file}: {e}"));
    }
    app.insert_resource(flags.clone());
    (app, flags, scene)
}

/// Runs an app from [`scene_example`]: headless to the end with the report, or the window.
pub fn run_example(app: App, example: &str, flags: &Flags) {
    if flags.headless {
        run_headless(app, example, flags);
    } else {
        let mut app = app;
        app.run();
    }
}

pub fn write_report(path: &Option<PathBuf>, r: &Report) {
    if let Some(p) = path {
        let json = serde_json::to_string_pretty(r).expect("report serialises");
        if let Err(e) = std::fs::write(p, json) {
            eprintln!("cannot write report {}: {e}", p.display());
        } else {
            println!("report written to {}", p.display());
        }
    }
}

/// Fixed step of the examples (s).
pub const FRAME: f64 = 1.0 / 60.0;

/// A headless app (MinimalPlugins) stepping the fluid by exact fixed frames.
pub fn headless_app(config: SphConfig) -> App {
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, TransformPlugin))
        .insert_resource(config)
        .insert_resource(Time::<Fixed>::from_duration(Duration::from_secs_f64(FRAME)))
        .insert_resource(TimeUpdateStrategy::FixedTimesteps(1));
    add_rapier(&mut app);
    app.add_plugins(SphPlugin::default());
    app
}

/// Runs a headless app until `flags.seconds` are simulated, printing progress with an ETA,
/// then writes the report. Exits non-zero if the solver reported an error.
pub fn run_headless(mut app: App, example: &str, flags: &Flags) {
    let start = Instant::now();
    let mut next_print = 0.0;
    loop {
        app.update();
        let d = app.world().resource::<SphDiagnostics>();
        let t = d.simulated_seconds;
        if let Some(e) = &d.error {
            eprintln!("error: {e}");
            break;
        }
        let wall = start.elapsed().as_secs_f64();
        if t >= next_print || t >= flags.seconds {
            let eta = if t > 0.0 {
                wall / t * (flags.seconds - t).max(0.0)
            } else {
                0.0
            };
            println!(
                "t = {t:7.3} / {:.3} s  steps {:6}  dt {:.2e} s  density error {:.3} %  iterations {}  max speed {:.2} m/s  wall {wall:.1} s  ETA {eta:.1} s",
                flags.seconds,
                d.steps,
                d.last.dt,
                d.last.avg_density_error * 100.0,
                d.last.pressure_iterations,
                d.last.max_speed
            );
            next_print = t + (flags.seconds / 20.0).max(FRAME);
        }
        if t >= flags.seconds - 1e-9 {
            break;
        }
    }
    let r = report(&mut app, example, start.elapsed().as_secs_f64());
    write_report(&flags.report, &r);
    if r.error.is_some() {
        std::process::exit(2);
    }
}

pub mod window {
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
        colliders: Query<
            (
                Entity,
                &bevy_rapier3d::prelude::Collider,
                Option<&bevy_rapier3d::prelude::RigidBody>,
            ),
            (With<SphBoundary>, Without<BodyDrawn>),
        >,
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
        render: Res<FluidRender>,
        surface: Res<SurfaceTask>,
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
                .viscosity
                .iter()
                .filter(|v| **v > 0.0)
                .fold((f32::MAX, 0.0f32), |(a, b), &v| (a.min(v), b.max(v)));
            let (tlo, thi) = particles
                .temperature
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

    /// At the end of `--seconds`: writes the report and pauses the simulation; then, once the
    /// view is drawn (at least [`SETTLE_FRAMES`] frames rendered, so that the renderer's
    /// pipelines have compiled, and the fluid surface built if it is shown), takes the
    /// screenshot and exits when it is on disk.
    fn finish(
        mut commands: Commands,
        flags: Res<Flags>,
        mut state: ResMut<RunState>,
        diag: Res<SphDiagnostics>,
        particles: Res<FluidParticles>,
        samples: Res<BoundarySamples>,
        config: Res<SphConfig>,
        bodies: BodyQuery,
        extras: Option<Res<ReportExtras>>,
        render: Res<FluidRender>,
        surface: Res<SurfaceTask>,
        mut time: ResMut<Time<Virtual>>,
        mut exit: MessageWriter<AppExit>,
    ) {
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
            r.frames_per_second = state.settled.map(|t| {
                (state.frames - SETTLE_FRAMES) as f64 / t.elapsed().as_secs_f64().max(1e-9)
            });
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
}
