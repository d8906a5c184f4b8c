//! The stability suite: stiff and extreme cases, each run headless with the same pass
//! criteria; shared by the `stability` example (which prints the table) and the `stability`
//! test (which runs every case and fails on any failed criterion).
//!
//! Criteria of every case (see [`Outcome::failures`]):
//! - no non-finite value (`nan_count` = 0) and no solver error;
//! - no particle escaping the domain, none inside a solid (more than Δ/2 past a wall's
//!   surface or inside a body's shape by more than Δ/2);
//! - maximum speed below 10·√(2gH), H the case's height scale;
//! - without an energy source, mechanical energy (kinetic + potential, fluid and bodies) never
//!   above its start by more than 5 % of (KE₀ + M·g·H);
//! - mean density error (over steps) at most 1.5 θ;
//! - every solve below its iteration cap (density, divergence, implicit viscosity);
//! - and the case's own check, if it has one.

#![allow(dead_code)]

use std::time::{Duration, Instant};

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_rapier3d::prelude::*;
use bevy_viscous_sph::prelude::*;

/// Frame of the suite's apps (s).
pub const FRAME: f64 = bevy_viscous_sph::testing::FRAME;
const G: f32 = 9.81;
/// Allowed energy gain, as a fraction of KE₀ + M·g·H.
pub const ENERGY_TOLERANCE: f64 = 0.05;
/// Allowed mean density error, as a multiple of θ.
pub const DENSITY_FACTOR: f64 = 1.5;
/// Allowed loss of angular velocity of the spinning blob.
pub const SPIN_TOLERANCE: f64 = 0.01;

/// Whether a case's energy may grow.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Energy {
    /// No source: energy must not grow.
    Closed,
    /// A driven body or similar feeds energy in: not checked.
    Source,
}

/// A solid whose inside no fluid particle may reach.
#[derive(Clone, Copy, Debug)]
pub enum Solid {
    /// A tank: particles stay inside the box.
    Tank { min: Vec3, max: Vec3 },
    /// A ball body.
    Ball { entity: Entity, radius: f32 },
    /// A box body (oriented by its `Transform`).
    Cuboid { entity: Entity, half: Vec3 },
}

/// A case's own check, run at the end.
#[derive(Clone, Copy, Debug)]
pub enum Check {
    None,
    /// Rigid spin about y through the blob's centre at `omega` rad/s.
    Spin {
        omega: f32,
    },
    /// No particle more than `max` (fraction) above the rest density at the end.
    Compression {
        max: f32,
    },
    /// The frame-spike sequence: at least `dropped` s dropped, the zero frame changed nothing.
    Spike {
        dropped: f64,
    },
    /// No particle: the clock runs, nothing steps.
    Empty,
    /// One particle that fell to the floor (above −Δ/2, below its start).
    Single,
}

/// One case ready to run.
pub struct Setup {
    pub app: App,
    pub seconds: f64,
    /// Height scale H (m) of the speed bound and the energy scale.
    pub height: f32,
    pub energy: Energy,
    pub solids: Vec<Solid>,
    pub bodies: Vec<Entity>,
    pub check: Check,
    /// Frame durations for an app driven by `TimeUpdateStrategy::ManualDuration` (the plugin
    /// in `Update`); `None` runs fixed frames of [`FRAME`].
    pub frames: Option<Vec<f64>>,
}

impl Setup {
    /// A case with no energy source, H = 1 m, no dynamic body, no own check, fixed frames.
    pub fn new(app: App, seconds: f64, solids: Vec<Solid>) -> Self {
        Self {
            app,
            seconds,
            height: 1.0,
            energy: Energy::Closed,
            solids,
            bodies: vec![],
            check: Check::None,
            frames: None,
        }
    }
}

/// Result of one case.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Outcome {
    pub key: String,
    pub description: String,
    pub particles: usize,
    pub steps: u64,
    pub mean_dt: f64,
    /// Steps solved with implicit viscosity.
    pub implicit_steps: u64,
    pub max_speed: f32,
    pub speed_bound: f32,
    /// Largest energy gain over the start, fraction of KE₀ + M·g·H (negative: lost).
    pub energy_gain: f64,
    pub energy_checked: bool,
    pub avg_density_error: f64,
    pub peak_pressure_iterations: u32,
    pub peak_divergence_iterations: u32,
    pub peak_viscosity_iterations: u32,
    pub inside_solids: usize,
    pub nan_count: u64,
    pub escaped: u64,
    /// The case's own figure.
    pub check: String,
    pub wall_seconds: f64,
    pub failures: Vec<String>,
}

impl Outcome {
    pub fn passed(&self) -> bool {
        self.failures.is_empty()
    }
}

fn base_config(spacing: f32, size: Vec3) -> SphConfig {
    SphConfig {
        spacing,
        domain: Domain::new(Vec3::ZERO, size),
        ..default()
    }
}

/// An app with the fluid plugin and rapier in `FixedUpdate`, fixed frames of [`FRAME`]
/// ([`bevy_viscous_sph::testing::headless_app_with_rapier`]).
pub fn fixed_app(config: SphConfig) -> App {
    bevy_viscous_sph::testing::headless_app_with_rapier(config)
}

/// Tank `0..size` (lattice walls and rapier contact walls) with a fluid block.
fn tank_with_block(
    config: SphConfig,
    size: Vec3,
    block: (Vec3, Vec3),
    material: FluidMaterial,
    velocity: Vec3,
) -> (App, Vec<Solid>) {
    let mut app = fixed_app(config);
    let w = app.world_mut();
    w.spawn(StaticBoundary::tank(Vec3::ZERO, size));
    // Rapier walls for bodies (the fluid sees the lattice).
    let t = 0.5;
    for a in 0..3 {
        for side in [0.0f32, 1.0] {
            let mut half = 0.5 * size + Vec3::splat(t);
            half[a] = 0.5 * t;
            let mut c = 0.5 * size;
            c[a] = side * size[a] + (2.0 * side - 1.0) * 0.5 * t;
            w.spawn((
                RigidBody::Fixed,
                Collider::cuboid(half.x, half.y, half.z),
                Transform::from_translation(c),
            ));
        }
    }
    w.spawn(FluidBlock {
        velocity,
        ..FluidBlock::new(block.0, block.1, material)
    });
    (
        app,
        vec![Solid::Tank {
            min: Vec3::ZERO,
            max: size,
        }],
    )
}

/// The standard column: a 0.4 × 0.6 × 0.4 m block in the corner of a 1 m tank, Δ = 0.05 m,
/// released for `seconds` (a small dam break).
fn column(material: FluidMaterial, tweak: impl FnOnce(&mut SphConfig), seconds: f64) -> Setup {
    let size = Vec3::ONE;
    let mut config = base_config(0.05, size);
    tweak(&mut config);
    let (app, solids) = tank_with_block(
        config,
        size,
        (Vec3::ZERO, Vec3::new(0.4, 0.6, 0.4)),
        material,
        Vec3::ZERO,
    );
    Setup::new(app, seconds, solids)
}

/// One case of the suite: its key, what it is, and how its app is built.
pub struct Case {
    /// Short name (the `--only` filter, the table's first column).
    pub key: &'static str,
    /// What the case is.
    pub description: &'static str,
    /// Builds the case's app.
    pub build: fn() -> Setup,
}

fn water() -> FluidMaterial {
    FluidMaterial::water()
}

fn cross(nu0: f32, nu_inf: f32, i: f32, n: f32) -> FluidMaterial {
    FluidMaterial::cross(1000.0, nu0, nu_inf, i, n)
}

/// Every case, in table order: the one list of keys, descriptions and builders.
pub const CASES: &[Case] = &[
    Case {
        key: "nu_1e-6",
        description: "column, Newtonian ν = 1e-6 m²/s (water)",
        build: || column(water(), |_| {}, 1.0),
    },
    Case {
        key: "nu_1e-2",
        description: "column, Newtonian ν = 1e-2 m²/s",
        build: || column(FluidMaterial::newtonian(1000.0, 1e-2), |_| {}, 1.0),
    },
    Case {
        key: "nu_1",
        description: "column, Newtonian ν = 1 m²/s",
        build: || column(FluidMaterial::newtonian(1000.0, 1.0), |_| {}, 1.0),
    },
    Case {
        key: "nu_1e3",
        description: "column, Newtonian ν = 1e3 m²/s",
        build: || column(FluidMaterial::newtonian(1000.0, 1e3), |_| {}, 1.0),
    },
    Case {
        key: "n_0.2",
        description: "column, Cross ν0 = 1, ν∞ = 1e-3, I = 1 s, n = 0.2",
        build: || column(cross(1.0, 1e-3, 1.0, 0.2), |_| {}, 1.0),
    },
    Case {
        key: "n_1.5",
        description: "column, Cross ν0 = 1, ν∞ = 1e-3, I = 1 s, n = 1.5",
        build: || column(cross(1.0, 1e-3, 1.0, 1.5), |_| {}, 1.0),
    },
    Case {
        key: "I_0",
        description: "column, Cross ν0 = 1, ν∞ = 1e-3, I = 0 (Newtonian ν0)",
        build: || column(cross(1.0, 1e-3, 0.0, 1.0), |_| {}, 1.0),
    },
    Case {
        key: "I_1e3",
        description: "column, Cross ν0 = 1, ν∞ = 1e-3, I = 1e3 s, n = 1",
        build: || column(cross(1.0, 1e-3, 1e3, 1.0), |_| {}, 1.0),
    },
    Case {
        key: "nu_inf_eq_nu0",
        description: "column, Cross ν∞ = ν0 = 0.5, I = 1 s, n = 1",
        build: || column(cross(0.5, 0.5, 1.0, 1.0), |_| {}, 1.0),
    },
    Case {
        key: "nu_inf_0",
        description: "column, Cross ν0 = 1, ν∞ = 0, I = 1 s, n = 0.5",
        build: || column(cross(1.0, 0.0, 1.0, 0.5), |_| {}, 1.0),
    },
    // max_dt raised to the frame, so that the CFL condition is what limits the step.
    Case {
        key: "cfl_0.4",
        description: "column, water, CFL λ = 0.4",
        build: || column(water(), |c| (c.cfl, c.max_dt) = (0.4, FRAME as f32), 1.0),
    },
    Case {
        key: "cfl_1",
        description: "column, water, CFL λ = 1",
        build: || column(water(), |c| (c.cfl, c.max_dt) = (1.0, FRAME as f32), 1.0),
    },
    Case {
        key: "cfl_2",
        description: "column, water, CFL λ = 2",
        build: || column(water(), |c| (c.cfl, c.max_dt) = (2.0, FRAME as f32), 1.0),
    },
    Case {
        key: "wall_impact_20",
        description: "0.3 m block of water hits a wall at 20 m/s",
        build: || {
            let size = Vec3::new(2.0, 1.0, 1.0);
            let (app, solids) = tank_with_block(
                base_config(0.05, size),
                size,
                (Vec3::new(0.6, 0.0, 0.35), Vec3::new(0.9, 0.3, 0.65)),
                water(),
                Vec3::new(20.0, 0.0, 0.0),
            );
            Setup::new(app, 0.5, solids)
        },
    },
    Case {
        key: "body_drop_10",
        description: "ball (ρ = 800) enters a water pool at 10 m/s",
        build: || {
            let size = Vec3::ONE;
            let (mut app, mut solids) = tank_with_block(
                base_config(0.05, size),
                size,
                (Vec3::ZERO, Vec3::new(1.0, 0.5, 1.0)),
                water(),
                Vec3::ZERO,
            );
            let radius = 0.12;
            let ball = app
                .world_mut()
                .spawn((
                    RigidBody::Dynamic,
                    Collider::ball(radius),
                    ColliderMassProperties::Density(800.0),
                    Velocity::linear(Vec3::new(0.0, -10.0, 0.0)),
                    SphBoundary::default(),
                    Sleeping::disabled(),
                    Transform::from_xyz(0.5, 0.75, 0.5),
                ))
                .id();
            solids.push(Solid::Ball {
                entity: ball,
                radius,
            });
            Setup {
                bodies: vec![ball],
                ..Setup::new(app, 1.0, solids)
            }
        },
    },
    Case {
        key: "spin",
        description: "blob (ν = 1 m²/s) spinning rigidly at 0.5 rad/s, no gravity",
        build: || {
            let size = Vec3::splat(2.0);
            let mut config = base_config(0.05, size);
            config.gravity = Vec3::ZERO;
            let mut app = fixed_app(config);
            // Slow enough (ω²R = 0.06 m/s²) that the blob, which no surface tension holds
            // together, spreads by less than 1 % of its inertia in the second.
            let (c, r, omega) = (Vec3::splat(1.0), 0.25f32, 0.5f32);
            let material = FluidMaterial::newtonian(1000.0, 1.0);
            // A lattice ball: the cube's particles outside the sphere are dropped by
            // spawning one-particle blocks (exact lattice positions, rigid velocity).
            let dx = 0.05f32;
            let n = (r / dx).ceil() as i32;
            for i in -n..=n {
                for j in -n..=n {
                    for k in -n..=n {
                        let p = c + Vec3::new(i as f32, j as f32, k as f32) * dx;
                        if (p - c).length() <= r {
                            let v = Vec3::Y.cross(p - c) * omega;
                            app.world_mut().spawn(FluidBlock {
                                velocity: v,
                                ..FluidBlock::new(
                                    p - Vec3::splat(0.5 * dx),
                                    p + Vec3::splat(0.5 * dx),
                                    material,
                                )
                            });
                        }
                    }
                }
            }
            Setup {
                height: r,
                check: Check::Spin { omega },
                ..Setup::new(app, 1.0, vec![])
            }
        },
    },
    Case {
        key: "overlap",
        description: "two blocks overlapping by half their width",
        // The second block shifted by half its width plus a quarter spacing (off the first
        // lattice).
        build: || two_blocks(Vec3::new(0.2125, 0.0125, 0.0125)),
    },
    Case {
        key: "coincident",
        description: "the same block spawned twice in a corner (coincident particles)",
        build: || two_blocks(Vec3::ZERO),
    },
    Case {
        key: "single",
        description: "a single particle",
        build: || {
            let size = Vec3::ONE;
            let (app, solids) = tank_with_block(
                base_config(0.05, size),
                size,
                (Vec3::new(0.5, 0.5, 0.5), Vec3::new(0.55, 0.55, 0.55)),
                water(),
                Vec3::ZERO,
            );
            Setup {
                check: Check::Single,
                ..Setup::new(app, 1.0, solids)
            }
        },
    },
    Case {
        key: "empty",
        description: "no particle",
        build: || {
            let size = Vec3::ONE;
            let mut app = fixed_app(base_config(0.05, size));
            app.world_mut()
                .spawn(StaticBoundary::tank(Vec3::ZERO, size));
            Setup {
                check: Check::Empty,
                ..Setup::new(app, 0.5, vec![])
            }
        },
    },
    Case {
        key: "frame_spike",
        description: "1 s frame spike and a zero-length frame",
        build: || {
            let size = Vec3::ONE;
            let mut app = bevy_viscous_sph::testing::headless_app_in_update(
                base_config(0.05, size),
                1.0 / 60.0,
            );
            // Let Bevy pass the whole spike on (its own clamp is 0.25 s).
            app.world_mut()
                .resource_mut::<Time<Virtual>>()
                .set_max_delta(Duration::from_secs(5));
            app.world_mut()
                .spawn(StaticBoundary::tank(Vec3::ZERO, size));
            app.world_mut().spawn(FluidBlock::new(
                Vec3::ZERO,
                Vec3::new(0.4, 0.6, 0.4),
                water(),
            ));
            let mut frames = vec![1.0 / 60.0; 10];
            frames.push(1.0);
            frames.push(0.0);
            frames.extend(std::iter::repeat_n(1.0 / 60.0, 30));
            Setup {
                check: Check::Spike { dropped: 0.89 },
                frames: Some(frames),
                ..Setup::new(
                    app,
                    0.0,
                    vec![Solid::Tank {
                        min: Vec3::ZERO,
                        max: size,
                    }],
                )
            }
        },
    },
    Case {
        key: "spoon",
        description: "thin kinematic blade at 1.5 m/s through honey (exp. 4)",
        build: || {
            let size = Vec3::new(0.8, 0.5, 0.8);
            let honey = cross(2.0, 0.2, 1.0, 0.5);
            let (mut app, mut solids) = tank_with_block(
                base_config(0.04, size),
                size,
                (Vec3::ZERO, Vec3::new(0.8, 0.24, 0.8)),
                honey,
                Vec3::ZERO,
            );
            // A blade Δ/2 thick, 0.3 m tall, 0.16 m wide, on a 0.2 m radius at 7.5 rad/s
            // (1.5 m/s), dipping 0.2 m into the honey.
            let half = Vec3::new(0.01, 0.15, 0.08);
            let centre = Vec3::new(0.4, 0.0, 0.4);
            let spoon = app
                .world_mut()
                .spawn((
                    RigidBody::KinematicVelocityBased,
                    Velocity::default(),
                    Collider::cuboid(half.x, half.y, half.z),
                    SphBoundary::default(),
                    FluidForces::default(),
                    KinematicMotion::new(Motion::Rotate {
                        center: centre,
                        axis: Vec3::Y,
                        speed: 7.5,
                        spin_up: 0.0,
                    }),
                    Transform::from_xyz(0.6, 0.19, 0.4),
                ))
                .id();
            solids.push(Solid::Cuboid {
                entity: spoon,
                half,
            });
            Setup {
                height: 0.5,
                energy: Energy::Source,
                ..Setup::new(app, 1.0, solids)
            }
        },
    },
];

/// Keys and descriptions of every case, in table order.
pub fn case_list() -> Vec<(&'static str, &'static str)> {
    CASES.iter().map(|c| (c.key, c.description)).collect()
}

/// Builds the case `key`.
pub fn build(key: &str) -> Setup {
    let case = CASES
        .iter()
        .find(|c| c.key == key)
        .unwrap_or_else(|| panic!("unknown stability case {key}"));
    (case.build)()
}

/// Two 0.4 m blocks of water in the tank's corner, the second one shifted by `offset`
/// (zero: the same block spawned twice, coincident particles).
fn two_blocks(offset: Vec3) -> Setup {
    let size = Vec3::ONE;
    let lo = Vec3::ZERO;
    let hi = lo + Vec3::splat(0.4);
    let (mut app, solids) =
        tank_with_block(base_config(0.05, size), size, (lo, hi), water(), Vec3::ZERO);
    app.world_mut()
        .spawn(FluidBlock::new(lo + offset, hi + offset, water()));
    Setup {
        energy: Energy::Source,
        check: Check::Compression { max: 0.1 },
        ..Setup::new(app, 1.0, solids)
    }
}

/// Mechanical energy (J): fluid ½m|v|² − m g·x, plus the bodies' kinetic and potential
/// energy.
fn energy(app: &mut App, bodies: &[Entity]) -> f64 {
    let config = app.world().resource::<SphConfig>().clone();
    let g = config.gravity;
    let p = app.world().resource::<FluidParticles>();
    let m = p.particle_mass(&config) as f64;
    let mut e = 0.0f64;
    for (x, v) in p.positions().iter().zip(p.velocities()) {
        e += m * (0.5 * v.length_squared() as f64 - g.dot(*x) as f64);
    }
    for &b in bodies {
        let w = app.world();
        let (Some(t), Some(v), Some(mp)) = (
            w.get::<Transform>(b),
            w.get::<Velocity>(b),
            w.get::<ReadMassProperties>(b),
        ) else {
            continue;
        };
        let mass = mp.get().mass as f64;
        let inertia = mp.get().principal_inertia;
        let w_local = (t.rotation * mp.get().principal_inertia_local_frame).inverse() * v.angular;
        e += mass * (0.5 * v.linear.length_squared() as f64 - g.dot(t.translation) as f64)
            + 0.5 * (inertia * w_local * w_local).element_sum() as f64;
    }
    e
}

/// Particles inside the solids (see [`Solid`]).
fn inside(app: &App, solids: &[Solid]) -> usize {
    let w = app.world();
    let dx = w.resource::<SphConfig>().spacing;
    let p = w.resource::<FluidParticles>();
    let mut count = 0;
    for s in solids {
        count += match *s {
            Solid::Tank { min, max } => p
                .positions()
                .iter()
                .filter(|x| {
                    x.cmplt(min - Vec3::splat(0.5 * dx)).any()
                        || x.cmpgt(max + Vec3::splat(0.5 * dx)).any()
                })
                .count(),
            Solid::Ball { entity, radius } => {
                let c = w
                    .get::<Transform>(entity)
                    .map_or(Vec3::NAN, |t| t.translation);
                p.positions()
                    .iter()
                    .filter(|x| x.distance(c) < radius - 0.5 * dx)
                    .count()
            }
            Solid::Cuboid { entity, half } => {
                let Some(t) = w.get::<Transform>(entity) else {
                    continue;
                };
                let inv = t.rotation.inverse();
                // Δ/2 of margin on each axis, none across a blade thinner than Δ (a particle
                // centre within its thickness has gone into it).
                let margin = Vec3::select(
                    half.cmplt(Vec3::splat(0.5 * dx)),
                    Vec3::ZERO,
                    Vec3::splat(0.5 * dx),
                );
                let core = half - margin;
                p.positions()
                    .iter()
                    .filter(|x| (inv * (**x - t.translation)).abs().cmplt(core).all())
                    .count()
            }
        };
    }
    count
}

/// Runs one case and judges it.
pub fn run(key: &str, description: &str) -> Outcome {
    let start = Instant::now();
    let mut s = build(key);
    let mut failures = Vec::new();
    // First frames: FixedUpdate does not run in the very first update.
    let manual = s.frames.is_some();
    if !manual {
        s.app.update();
    }
    let mut e0: Option<f64> = None;
    let mut scale = 0.0f64;
    let mut gain = f64::NEG_INFINITY;
    let mut inside_max = 0usize;
    let mut zero_frame_changed = false;
    let mut spin0 = None;
    let mut track = |app: &mut App, e0: &mut Option<f64>, scale: &mut f64, gain: &mut f64| {
        let n = app.world().resource::<FluidParticles>().len();
        if n == 0 {
            return;
        }
        let e = energy(app, &s.bodies);
        match e0 {
            None => {
                let config = app.world().resource::<SphConfig>().clone();
                let p = app.world().resource::<FluidParticles>();
                let mass = p.total_mass(&config);
                let ke: f64 = p
                    .velocities()
                    .iter()
                    .map(|v| 0.5 * p.particle_mass(&config) as f64 * v.length_squared() as f64)
                    .sum();
                *scale = (ke + mass * G as f64 * s.height as f64).max(1e-12);
                *e0 = Some(e);
                spin0 = Some(spin_about_y(p));
            }
            Some(e0) => *gain = gain.max((e - *e0) / *scale),
        }
        inside_max = inside_max.max(inside(app, &s.solids));
    };
    match &s.frames {
        Some(frames) => {
            for &f in frames {
                let before = app_state(&s.app);
                s.app
                    .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(
                        f,
                    )));
                s.app.update();
                if f == 0.0 && app_state(&s.app) != before {
                    zero_frame_changed = true;
                }
                track(&mut s.app, &mut e0, &mut scale, &mut gain);
            }
        }
        None => {
            track(&mut s.app, &mut e0, &mut scale, &mut gain);
            let mut guard = 0u64;
            while sim_time(&s.app) < s.seconds - 1e-9 {
                s.app.update();
                track(&mut s.app, &mut e0, &mut scale, &mut gain);
                guard += 1;
                if guard > 1_000_000 || s.app.world().resource::<SphDiagnostics>().error.is_some() {
                    break;
                }
            }
        }
    }
    let w = s.app.world();
    let d = w.resource::<SphDiagnostics>().clone();
    let config = w.resource::<SphConfig>().clone();
    let p = w.resource::<FluidParticles>().clone();
    if let Some(e) = &d.error {
        failures.push(format!("solver error: {e}"));
    }
    if d.nan_count > 0 {
        failures.push(format!("{} non-finite values", d.nan_count));
    }
    if d.escaped > 0 {
        failures.push(format!("{} particles escaped", d.escaped));
    }
    if inside_max > 0 {
        failures.push(format!("{inside_max} particles inside a solid"));
    }
    let speed_bound = 10.0 * (2.0 * G * s.height).sqrt();
    if d.max_speed.partial_cmp(&speed_bound) != Some(std::cmp::Ordering::Less) {
        failures.push(format!(
            "max speed {:.2} m/s ≥ 10·√(2gH) = {speed_bound:.2}",
            d.max_speed
        ));
    }
    let energy_checked = s.energy == Energy::Closed && e0.is_some();
    if energy_checked && gain > ENERGY_TOLERANCE {
        failures.push(format!("energy grew by {:.1} % of KE₀ + MgH", gain * 100.0));
    }
    let theta = config.density_tolerance as f64;
    if d.avg_density_error() > DENSITY_FACTOR * theta {
        failures.push(format!(
            "mean density error {:.3} % > {:.3} %",
            d.avg_density_error() * 100.0,
            DENSITY_FACTOR * theta * 100.0
        ));
    }
    if d.peak_pressure_iterations >= config.max_pressure_iterations {
        failures.push("density solve reached its iteration cap".into());
    }
    if d.peak_divergence_iterations >= config.max_divergence_iterations {
        failures.push("divergence solve reached its iteration cap".into());
    }
    if d.unconverged_viscosity_solves > 0 {
        failures.push(format!(
            "{} implicit viscosity solves reached their cap",
            d.unconverged_viscosity_solves
        ));
    }
    let check = match s.check {
        Check::None => format!(
            "closest pair {:.2} Δ",
            closest_pair(p.positions()) / config.spacing
        ),
        Check::Spin { omega } => {
            let (l, i) = spin_about_y(&p);
            let (l0, i0) = spin0.unwrap_or((f64::NAN, f64::NAN));
            let ratio = (l / i) / omega as f64;
            let kept = l / l0;
            for (what, r) in [("angular velocity L/I", ratio), ("angular momentum", kept)] {
                let off = (1.0 - r).abs();
                if off.is_nan() || off > SPIN_TOLERANCE {
                    failures.push(format!(
                        "{what} at {:.2} % of its start (tolerance {:.0} %)",
                        r * 100.0,
                        SPIN_TOLERANCE * 100.0
                    ));
                }
            }
            format!("ω/ω0 = {ratio:.4}, L/L0 = {kept:.4}, I/I0 = {:.4}", i / i0)
        }
        Check::Compression { max } => {
            let rho0 = p.rest_density();
            let worst = p
                .densities()
                .iter()
                .map(|r| r / rho0 - 1.0)
                .fold(0.0f32, f32::max);
            if worst > max {
                failures.push(format!(
                    "largest compression at the end {:.1} % > {:.0} %",
                    worst * 100.0,
                    max * 100.0
                ));
            }
            format!("largest compression {:.2} %", worst * 100.0)
        }
        Check::Spike { dropped } => {
            if d.dropped_seconds < dropped {
                failures.push(format!(
                    "only {:.3} s dropped of the spike",
                    d.dropped_seconds
                ));
            }
            if zero_frame_changed {
                failures.push("the zero-length frame changed the fluid".into());
            }
            if d.steps == 0 {
                failures.push("no step ran".into());
            }
            format!("dropped {:.3} s", d.dropped_seconds)
        }
        Check::Empty => {
            if d.steps != 0 || !p.is_empty() {
                failures.push("steps ran without particles".into());
            }
            if d.simulated_seconds < s.seconds - 1e-6 {
                failures.push("the clock did not run".into());
            }
            format!("clock {:.2} s", d.simulated_seconds)
        }
        Check::Single => {
            let y = p.positions().first().map_or(f32::NAN, |x| x.y);
            // Alone, the particle has less than the rest density until the wall's Ψ makes
            // it up: it sinks a little into the wall's support (not past Δ/2) and bounces.
            if p.len() != 1 || !(-0.5 * config.spacing..0.5).contains(&y) {
                failures.push(format!(
                    "{} particles, height {y:.3} m (expected one on the floor, −Δ/2 ≤ y < 0.5 m)",
                    p.len()
                ));
            }
            format!("rests at y = {y:.3} m")
        }
    };
    Outcome {
        key: key.into(),
        description: description.into(),
        particles: p.len(),
        steps: d.steps,
        mean_dt: d.mean_dt(),
        implicit_steps: d.passes.implicit_viscosity,
        max_speed: d.max_speed,
        speed_bound,
        energy_gain: if gain.is_finite() { gain } else { 0.0 },
        energy_checked,
        avg_density_error: d.avg_density_error(),
        peak_pressure_iterations: d.peak_pressure_iterations,
        peak_divergence_iterations: d.peak_divergence_iterations,
        peak_viscosity_iterations: d.peak_viscosity_iterations,
        inside_solids: inside_max,
        nan_count: d.nan_count,
        escaped: d.escaped,
        check,
        wall_seconds: start.elapsed().as_secs_f64(),
        failures,
    }
}

fn sim_time(app: &App) -> f64 {
    app.world().resource::<SphDiagnostics>().simulated_seconds
}

fn app_state(app: &App) -> (u64, Vec<Vec3>) {
    let w = app.world();
    (
        w.resource::<SphDiagnostics>().steps,
        w.resource::<FluidParticles>().positions().to_vec(),
    )
}

/// Angular momentum about the y axis through the centre of mass, and the moment of inertia
/// about it (per unit mass).
fn spin_about_y(p: &FluidParticles) -> (f64, f64) {
    let n = p.len().max(1) as f64;
    let c = p.positions().iter().fold(Vec3::ZERO, |a, x| a + *x) / n as f32;
    let mean_v = p.velocities().iter().fold(Vec3::ZERO, |a, v| a + *v) / n as f32;
    let (mut l, mut i) = (0.0f64, 0.0f64);
    for (x, v) in p.positions().iter().zip(p.velocities()) {
        let r = *x - c;
        let v = *v - mean_v;
        l += (r.z * v.x - r.x * v.z) as f64;
        i += (r.x * r.x + r.z * r.z) as f64;
    }
    (l, i.max(1e-30))
}

fn closest_pair(x: &[Vec3]) -> f32 {
    let mut best = f32::INFINITY;
    let mut order: Vec<usize> = (0..x.len()).collect();
    order.sort_by(|&a, &b| x[a].x.total_cmp(&x[b].x));
    for a in 0..order.len() {
        for b in a + 1..order.len() {
            let (p, q) = (x[order[a]], x[order[b]]);
            if q.x - p.x >= best {
                break;
            }
            best = best.min(p.distance(q));
        }
    }
    best
}

/// Runs every case (or those whose key is in `only`), calling `log` after each.
pub fn run_all(only: &[String], log: impl Fn(&Outcome)) -> Vec<Outcome> {
    case_list()
        .into_iter()
        .filter(|(k, _)| only.is_empty() || only.iter().any(|o| o == k))
        .map(|(k, desc)| {
            let o = run(k, desc);
            log(&o);
            o
        })
        .collect()
}

/// The markdown table of outcomes.
pub fn table(outcomes: &[Outcome]) -> String {
    let mut s = String::from(
        "| case | particles | steps | mean dt (s) | implicit steps | max speed / bound (m/s) | energy gain | mean density error | peak iterations (density / divergence / CG) | inside solids | NaN | escaped | check | wall (s) | result |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for o in outcomes {
        s += &format!(
            "| {} | {} | {} | {:.2e} | {} | {:.2} / {:.0} | {} | {:.3} % | {} / {} / {} | {} | {} | {} | {} | {:.1} | {} |\n",
            o.description.replace('|', "\\|"),
            o.particles,
            o.steps,
            o.mean_dt,
            o.implicit_steps,
            o.max_speed,
            o.speed_bound,
            if o.energy_checked {
                format!("{:+.2} %", o.energy_gain * 100.0)
            } else {
                "source".into()
            },
            o.avg_density_error * 100.0,
            o.peak_pressure_iterations,
            o.peak_divergence_iterations,
            o.peak_viscosity_iterations,
            o.inside_solids,
            o.nan_count,
            o.escaped,
            o.check.replace('|', "\\|"),
            o.wall_seconds,
            if o.passed() {
                "pass".to_string()
            } else {
                format!("**FAIL**: {}", o.failures.join("; ").replace('|', "\\|"))
            }
        );
    }
    s
}
