//! Plugin behaviour: passes a scene does not need are skipped, frame spikes are clamped, bad
//! input gives errors, never panics or NaN.

mod common;

use std::time::Duration;

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_viscous_sph::prelude::*;
use common::*;

fn small_scene(material: FluidMaterial, friction: f32) -> App {
    small_dam_break(material, friction)
}

/// An inviscid scene without bodies or friction runs neither the strain-rate, the friction nor
/// the coupling pass; a viscous fluid runs the strain-rate pass (for ν and the stress's
/// (∇v)ᵀ part); a wall with μ > 0 the friction pass.
#[test]
fn passes_a_scene_does_not_need_are_skipped() {
    let mut app = small_scene(FluidMaterial::newtonian(1000.0, 0.0), 0.0);
    run_until(&mut app, 0.2);
    let d = diagnostics(&app);
    assert!(d.steps > 0);
    assert_eq!(d.passes.strain_rate, 0);
    assert_eq!(d.passes.friction, 0);
    assert_eq!(d.passes.coupling, 0);
    assert_eq!(d.passes.density, d.steps);
    assert_eq!(d.passes.pressure_solve, d.steps);
    assert_eq!(d.passes.boundary, d.steps);
    assert_clean(&app);

    let mut app = small_scene(FluidMaterial::water(), 0.0);
    run_until(&mut app, 0.2);
    let d = diagnostics(&app);
    assert_eq!(d.passes.strain_rate, d.steps);
    assert_eq!(d.passes.friction, 0);
    assert_clean(&app);

    let mut app = small_scene(FluidMaterial::cross(1000.0, 1.0, 0.1, 1.0, 0.5), 0.5);
    run_until(&mut app, 0.2);
    let d = diagnostics(&app);
    assert_eq!(d.passes.strain_rate, d.steps);
    assert_eq!(d.passes.friction, d.steps);
    assert_clean(&app);
}

/// A 1 s frame spike advances the fluid by at most `max_frame_time`, in stable substeps; a
/// zero-length frame does nothing.
#[test]
fn frame_spike_is_clamped() {
    let mut app = small_scene(FluidMaterial::water(), 0.0);
    app.world_mut().resource_mut::<SphConfig>().max_frame_time = 0.05;
    let mut app = {
        // Drive the fluid from Update with a manual 1 s frame.
        let mut a = bevy_viscous_sph::testing::headless_app_in_update(
            app.world().resource::<SphConfig>().clone(),
            0.0,
        );
        a.world_mut()
            .spawn(StaticBoundary::tank(Vec3::ZERO, Vec3::new(0.6, 0.6, 0.3)));
        a.world_mut().spawn(FluidBlock::new(
            Vec3::ZERO,
            Vec3::new(0.3, 0.4, 0.3),
            FluidMaterial::water(),
        ));
        a
    };
    app.update();
    app.update();
    assert_eq!(
        diagnostics(&app).steps,
        0,
        "a zero-length frame must not step"
    );
    // Time<Virtual> caps a frame at 0.25 s; the plugin clamps further to max_frame_time.
    app.insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs(1)));
    app.update();
    let d = diagnostics(&app);
    assert!(
        d.simulated_seconds <= 0.05 + 1e-6,
        "simulated {}",
        d.simulated_seconds
    );
    assert!(
        d.simulated_seconds > 0.04,
        "simulated {}",
        d.simulated_seconds
    );
    assert!(
        d.steps >= 1 && d.last.dt <= 5.0e-3 + 1e-7,
        "dt {}",
        d.last.dt
    );
    assert!(d.dropped_seconds > 0.1);
    assert_clean(&app);
}

/// With a frame budget of wall time already spent by the first substep, each frame runs one
/// substep and drops the rest of its time; without one, frames are covered in full.
#[test]
fn frame_budget_limits_the_substeps_per_frame() {
    let run = |budget: Option<f32>| {
        let mut app = small_scene(FluidMaterial::water(), 0.0);
        app.world_mut().resource_mut::<SphConfig>().frame_budget = budget;
        start(&mut app);
        let before = diagnostics(&app);
        for _ in 0..5 {
            app.update();
        }
        let d = diagnostics(&app);
        assert_clean(&app);
        (
            d.steps - before.steps,
            d.simulated_seconds - before.simulated_seconds,
            d.dropped_seconds,
        )
    };
    let (steps, simulated, dropped) = run(Some(1e-9));
    assert_eq!(steps, 5, "one substep per frame");
    assert!(
        dropped > 0.0 && simulated < 5.0 * FRAME - 1e-4,
        "simulated {simulated}, dropped {dropped}"
    );
    let (steps, simulated, dropped) = run(None);
    assert!(steps > 5, "{steps} substeps");
    assert!(
        (simulated - 5.0 * FRAME).abs() < 1e-4 && dropped == 0.0,
        "simulated {simulated}, dropped {dropped}"
    );
}

/// Every invalid parameter is reported by `validate` with its field name.
#[test]
fn invalid_parameters_return_errors_naming_the_field() {
    let field = |e: SphError| match e {
        SphError::InvalidParameter { field, .. } => field.to_string(),
        other => other.to_string(),
    };
    let bad_materials = [
        (FluidMaterial::newtonian(1000.0, -1.0), "material.nu0"),
        (FluidMaterial::newtonian(1000.0, f32::NAN), "material.nu0"),
        (
            FluidMaterial::cross(1000.0, 1.0, 0.1, 1.0, 0.0),
            "material.n",
        ),
        (
            FluidMaterial::cross(1000.0, 1.0, 0.1, 1.0, -2.0),
            "material.n",
        ),
        (
            FluidMaterial::cross(1000.0, 1.0, 2.0, 1.0, 0.5),
            "material.nu_inf",
        ),
        (
            FluidMaterial::cross(1000.0, 1.0, 0.1, -1.0, 0.5),
            "material.i",
        ),
        (FluidMaterial::newtonian(0.0, 1e-6), "material.rest_density"),
    ];
    for (m, name) in bad_materials {
        assert_eq!(field(m.validate().unwrap_err()), name);
    }
    for (config, name) in [
        (
            SphConfig {
                spacing: 0.0,
                ..default()
            },
            "spacing",
        ),
        (
            SphConfig {
                spacing: -0.1,
                ..default()
            },
            "spacing",
        ),
        (
            SphConfig {
                spacing: f32::NAN,
                ..default()
            },
            "spacing",
        ),
        (
            SphConfig {
                cfl: 0.0,
                ..default()
            },
            "cfl",
        ),
        (
            SphConfig {
                max_dt: -1.0,
                ..default()
            },
            "max_dt",
        ),
        (
            SphConfig {
                density_tolerance: 0.0,
                ..default()
            },
            "density_tolerance",
        ),
        (
            SphConfig {
                max_error_factor: 0.5,
                ..default()
            },
            "max_error_factor",
        ),
        (
            SphConfig {
                viscous_dt_factor: f32::NAN,
                ..default()
            },
            "viscous_dt_factor",
        ),
        (
            SphConfig {
                max_substeps: 0,
                ..default()
            },
            "max_substeps",
        ),
        (
            SphConfig {
                frame_budget: Some(-0.01),
                ..default()
            },
            "frame_budget",
        ),
        (
            SphConfig {
                threads: Some(0),
                ..default()
            },
            "threads",
        ),
        (
            SphConfig {
                domain: Domain::new(Vec3::ZERO, Vec3::new(1.0, 0.1, 1.0)),
                ..default()
            },
            "domain",
        ),
    ] {
        assert_eq!(field(config.validate().unwrap_err()), name);
    }
    // Blocks: outside the domain, empty, non-finite.
    let config = SphConfig {
        domain: Domain::new(Vec3::ZERO, Vec3::ONE),
        ..default()
    };
    let mut p = FluidParticles::default();
    let outside = FluidBlock::new(Vec3::splat(0.5), Vec3::splat(1.5), FluidMaterial::water());
    assert!(field(outside.spawn_into(&mut p, &config).unwrap_err()).contains("outside the domain"));
    let empty = FluidBlock::new(Vec3::ZERO, Vec3::splat(0.01), FluidMaterial::water());
    assert!(field(empty.spawn_into(&mut p, &config).unwrap_err()).contains("no particle"));
    let nan = FluidBlock::new(Vec3::ZERO, Vec3::splat(f32::NAN), FluidMaterial::water());
    assert!(nan.spawn_into(&mut p, &config).is_err());
    let bad = FluidBlock::new(
        Vec3::ZERO,
        Vec3::splat(0.5),
        FluidMaterial::newtonian(1000.0, -1.0),
    );
    assert_eq!(
        field(bad.spawn_into(&mut p, &config).unwrap_err()),
        "material.nu0"
    );
    assert!(p.is_empty(), "no particle is added by a rejected block");
}

/// In an app, an invalid config or block is reported in the diagnostics and the log; the app
/// keeps running, nothing is stepped, nothing panics.
#[test]
fn invalid_input_in_an_app_is_reported_not_panicking() {
    let mut app = small_scene(FluidMaterial::water(), 0.0);
    app.world_mut().resource_mut::<SphConfig>().spacing = -1.0;
    for _ in 0..3 {
        app.update();
    }
    let d = diagnostics(&app);
    assert_eq!(d.steps, 0);
    assert!(matches!(
        d.error,
        Some(SphError::InvalidParameter {
            field: "spacing",
            ..
        })
    ));
    assert!(
        !app.world()
            .resource::<bevy_viscous_sph::ConfigCheck>()
            .is_ok()
    );
    // Fixed at run time: validated again (once), and the fluid starts.
    app.world_mut().resource_mut::<SphConfig>().spacing = 0.05;
    for _ in 0..3 {
        app.update();
    }
    assert!(
        app.world()
            .resource::<bevy_viscous_sph::ConfigCheck>()
            .is_ok()
    );
    assert!(diagnostics(&app).steps > 0, "the fixed scene steps");

    let mut app = small_scene(FluidMaterial::newtonian(1000.0, f32::NAN), 0.0);
    for _ in 0..3 {
        app.update();
    }
    let d = diagnostics(&app);
    assert!(matches!(
        d.error,
        Some(SphError::InvalidParameter {
            field: "material.nu0",
            ..
        })
    ));
    assert!(particles(&app).is_empty());
    let errs: Vec<_> = app
        .world_mut()
        .query::<&FluidBlockError>()
        .iter(app.world())
        .collect();
    assert_eq!(errs.len(), 1);
    assert_eq!(d.steps, 0, "an empty scene does not step");
}

/// Which rayon pool the substeps ran in: (threads in it, whether on one of its workers).
#[derive(Resource, Default)]
struct SeenPool(Vec<(usize, bool)>);

/// The substeps run on a worker of the configured pool: `threads: Some(1)` a one-thread
/// pool of the plugin's own, `None` the global pool; both give the same fluid bit for bit
/// (the passes split work into fixed chunks and fold their sums in chunk order).
#[test]
fn substeps_run_on_a_worker_of_the_configured_pool() {
    let run = |threads: Option<usize>| {
        let mut app = small_scene(FluidMaterial::cross(1000.0, 1.0, 0.1, 1.0, 0.5), 0.5);
        app.world_mut().resource_mut::<SphConfig>().threads = threads;
        app.init_resource::<SeenPool>().add_systems(
            SphSubstep,
            (|mut seen: ResMut<SeenPool>| {
                seen.0.push((
                    rayon::current_num_threads(),
                    rayon::current_thread_index().is_some(),
                ))
            })
            .in_set(SphSystems::Viscosity),
        );
        run_until(&mut app, 0.2);
        assert_clean(&app);
        let seen = std::mem::take(&mut app.world_mut().resource_mut::<SeenPool>().0);
        assert_eq!(seen.len() as u64, diagnostics(&app).steps);
        (seen, particles(&app))
    };
    let (own, a) = run(Some(1));
    assert!(own.iter().all(|&s| s == (1, true)), "{own:?}");
    let (global, b) = run(None);
    let global_threads = rayon::ThreadPoolBuilder::new()
        .build()
        .unwrap()
        .current_num_threads();
    assert!(
        global.iter().all(|&s| s == (global_threads, true)),
        "{global:?} (global pool: {global_threads} threads)"
    );
    assert_eq!(a.len(), b.len());
    let differing = (0..a.len())
        .filter(|&i| {
            a.positions()[i].to_array().map(f32::to_bits)
                != b.positions()[i].to_array().map(f32::to_bits)
                || a.velocities()[i].to_array().map(f32::to_bits)
                    != b.velocities()[i].to_array().map(f32::to_bits)
        })
        .count();
    println!(
        "one thread against {global_threads}: {differing} of {} particles differ",
        a.len()
    );
    assert_eq!(differing, 0);
}

/// A static boundary despawned at run time takes its samples with it; one whose
/// `StaticBoundary` component is removed does too, and the fluid steps on with no error.
#[test]
fn despawned_static_boundaries_lose_their_samples() {
    let mut app = small_scene(FluidMaterial::water(), 0.0);
    start(&mut app);
    let count = |app: &App| {
        let s = app.world().resource::<BoundarySamples>();
        (s.len(), s.bodies().len())
    };
    let (n0, b0) = count(&app);
    let post = |app: &mut App, x: f32| {
        app.world_mut()
            .spawn(StaticBoundary::cuboid(
                Vec3::new(x, 0.45, 0.1),
                Vec3::new(x + 0.1, 0.55, 0.2),
            ))
            .id()
    };
    let (a, b) = (post(&mut app, 0.1), post(&mut app, 0.4));
    let t = diagnostics(&app).simulated_seconds;
    run_until(&mut app, t + 0.05);
    let (n1, b1) = count(&app);
    assert_eq!(b1, b0 + 2, "two posts sampled");
    assert!(n1 > n0, "the posts have samples: {n0} -> {n1}");
    app.world_mut().entity_mut(a).despawn();
    app.world_mut().entity_mut(b).remove::<StaticBoundary>();
    let t = diagnostics(&app).simulated_seconds;
    run_until(&mut app, t + 0.05);
    let (n2, b2) = count(&app);
    println!("static boundary samples {n0} -> {n1} (two posts) -> {n2} (both gone)");
    assert_eq!((n2, b2), (n0, b0), "the posts' samples are gone");
    assert_clean(&app);
}

/// What the plugin's messages said, collected in `Last`.
#[derive(Resource, Default)]
struct Heard {
    spawned: Vec<FluidSpawned>,
    errors: Vec<FluidError>,
    escaped: u64,
}

fn listen(
    mut heard: ResMut<Heard>,
    mut spawned: MessageReader<FluidSpawned>,
    mut errors: MessageReader<FluidError>,
    mut escaped: MessageReader<FluidEscaped>,
) {
    heard.spawned.extend(spawned.read().copied());
    heard.errors.extend(errors.read().cloned());
    heard.escaped += escaped.read().map(|m| m.count).sum::<u64>();
}

/// Spawns, escapes and errors arrive as Bevy messages as well as in the diagnostics: a block
/// reports its particle count, particles thrown out of an open domain are counted frame by
/// frame (the sum equals `SphDiagnostics::escaped`), and an invalid config is sent once.
#[test]
fn spawns_escapes_and_errors_are_messages() {
    let config = SphConfig {
        spacing: 0.05,
        domain: Domain::new(Vec3::ZERO, Vec3::ONE),
        ..default()
    };
    let mut app = build_app(config);
    app.init_resource::<Heard>().add_systems(Last, listen);
    let block = app
        .world_mut()
        .spawn(
            FluidBlock::new(
                Vec3::new(0.3, 0.7, 0.3),
                Vec3::new(0.5, 0.9, 0.5),
                FluidMaterial::water(),
            )
            .with_velocity(Vec3::new(0.0, 6.0, 0.0)),
        )
        .id();
    let n = start(&mut app);
    run_until(&mut app, 0.2);
    let d = diagnostics(&app);
    let heard = app.world().resource::<Heard>();
    assert_eq!(heard.spawned, vec![FluidSpawned { block, count: n }]);
    assert!(d.escaped > 0, "the block was thrown out of the domain");
    assert_eq!(heard.escaped, d.escaped, "escape messages add up");
    assert!(heard.errors.is_empty());
    app.world_mut().resource_mut::<SphConfig>().spacing = -1.0;
    for _ in 0..3 {
        app.update();
    }
    let heard = app.world().resource::<Heard>();
    assert_eq!(heard.errors.len(), 1, "one message per new error");
    assert!(
        heard.errors[0].0.to_string().contains("spacing"),
        "{:?}",
        heard.errors
    );
}

/// Bevy reflection: the plugin registers its public components and resources, so an
/// inspector (or the remote protocol) reads and edits them by field name: here a
/// `StaticBoundary`'s friction through `ReflectComponent`, and the resources `SphConfig` and
/// `SphDiagnostics` through `ReflectResource`.
#[test]
fn components_and_resources_are_reflected() {
    use bevy::reflect::{GetPath, TypeRegistry};
    let mut app = small_scene(FluidMaterial::water(), 0.3);
    start(&mut app);
    app.update();
    let registry = app.world().resource::<AppTypeRegistry>().clone();
    let registry: &TypeRegistry = &registry.read();
    for name in [
        "SphConfig",
        "SphDiagnostics",
        "FluidBlock",
        "FluidEmitter",
        "StaticBoundary",
        "SphBoundary",
        "FluidForces",
        "KinematicMotion",
        "FluidMaterial",
        "CrossModel",
        "Domain",
        "FluidSink",
        "SinkCount",
    ] {
        assert!(
            registry.get_with_short_type_path(name).is_some(),
            "{name} is not registered"
        );
    }
    let tank = app
        .world_mut()
        .query_filtered::<Entity, With<StaticBoundary>>()
        .single(app.world())
        .unwrap();
    let reflect = registry
        .get(std::any::TypeId::of::<StaticBoundary>())
        .and_then(|r| r.data::<ReflectComponent>())
        .expect("StaticBoundary reflects as a component");
    // A field read by name through reflection.
    fn field<T: Reflect + Copy>(value: &dyn Reflect, path: &str) -> T {
        *value
            .reflect_path(path)
            .unwrap()
            .try_downcast_ref::<T>()
            .unwrap()
    }
    let value = reflect.reflect(app.world().entity(tank)).unwrap();
    assert_eq!(field::<f32>(value.as_reflect(), "friction"), 0.3);
    for id in [
        std::any::TypeId::of::<SphConfig>(),
        std::any::TypeId::of::<SphDiagnostics>(),
    ] {
        assert!(
            registry
                .get(id)
                .is_some_and(|r| r.data::<ReflectResource>().is_some()),
            "a resource is not registered as one"
        );
    }
    assert_eq!(
        field::<f32>(app.world().resource::<SphConfig>(), "spacing"),
        0.05
    );
    let steps: u64 = field(app.world().resource::<SphDiagnostics>(), "steps");
    assert!(steps > 0, "no step counted");
}

/// Placed by `Transform`: a fluid block moved and turned by its entity's `Transform`, an
/// emitter's layers moved by its, a static cuboid moved by its (and a rotated one refused
/// with an error); the same blocks without a `Transform` stay in the world frame.
#[test]
fn blocks_emitters_and_static_boundaries_follow_their_transform() {
    let config = SphConfig {
        spacing: 0.05,
        gravity: Vec3::ZERO,
        domain: Domain::new(Vec3::ZERO, Vec3::splat(2.0)),
        ..default()
    };
    let mut app = build_app(config);
    let cube =
        |x: f32| FluidBlock::new(Vec3::splat(x), Vec3::splat(x + 0.2), FluidMaterial::water());
    let plain = app.world_mut().spawn(cube(0.1)).id();
    let moved = app
        .world_mut()
        .spawn((cube(0.1), Transform::from_xyz(1.0, 0.0, 0.0)))
        .id();
    // Turned by 90° about y around its own origin at (0.5, 1.5, 1.5): local +x points to −z.
    let turned = app
        .world_mut()
        .spawn((
            cube(0.0).with_velocity(Vec3::new(0.5, 0.0, 0.0)),
            Transform::from_xyz(0.5, 1.5, 1.5)
                .with_rotation(Quat::from_rotation_y(90f32.to_radians())),
        ))
        .id();
    app.world_mut().spawn((
        FluidEmitter {
            min: Vec3::ZERO,
            max: Vec3::new(0.1, 0.05, 0.1),
            velocity: Vec3::new(0.0, 0.5, 0.0),
            material: FluidMaterial::water(),
            start: 0.0,
            stop: 0.01,
        },
        Transform::from_xyz(1.5, 1.5, 0.2),
    ));
    app.world_mut().spawn((
        StaticBoundary::cuboid(Vec3::ZERO, Vec3::splat(0.2)),
        Transform::from_xyz(1.0, 1.0, 1.0),
    ));
    start(&mut app);
    app.update();
    app.update();
    let p = particles(&app);
    let count = |e: Entity| {
        app.world()
            .get::<bevy_viscous_sph::fluid::FluidBlockSpawned>(e)
            .unwrap()
            .count
    };
    assert_eq!(count(plain), 64);
    assert_eq!(count(moved), 64);
    let inside = |lo: Vec3, hi: Vec3| {
        p.positions()
            .iter()
            .filter(|x| x.cmpge(lo).all() && x.cmple(hi).all())
            .count()
    };
    assert_eq!(
        inside(Vec3::splat(0.1), Vec3::splat(0.3)),
        64,
        "the plain block moved"
    );
    assert_eq!(
        inside(Vec3::new(1.1, 0.1, 0.1), Vec3::new(1.3, 0.3, 0.3)),
        64,
        "the translated block is not at x + 1"
    );
    // The turned block spans x 0.5..0.7, y 1.5..1.7, z 1.3..1.5, moving along −z at 0.5 m/s
    // (a few frames: the box allows 0.1 m of it).
    let turned_box = (Vec3::new(0.5, 1.5, 1.2), Vec3::new(0.7, 1.7, 1.5));
    assert_eq!(
        inside(turned_box.0, turned_box.1),
        count(turned),
        "the turned block is misplaced"
    );
    let v = p
        .positions()
        .iter()
        .zip(p.velocities())
        .find(|(x, _)| x.cmpge(turned_box.0).all() && x.cmple(turned_box.1).all())
        .unwrap()
        .1;
    assert!(
        (*v - Vec3::new(0.0, 0.0, -0.5)).length() < 1e-3,
        "turned velocity {v}"
    );
    assert!(
        inside(Vec3::new(1.5, 1.5, 0.2), Vec3::new(1.6, 1.6, 0.3)) > 0,
        "no emitted layer at the emitter's Transform"
    );
    let b = app.world().resource::<BoundarySamples>();
    let (lo, hi) = b
        .positions()
        .iter()
        .fold((Vec3::MAX, Vec3::MIN), |(l, h), &x| (l.min(x), h.max(x)));
    assert!(
        lo.cmpgt(Vec3::splat(1.0)).all() && hi.cmplt(Vec3::splat(1.2)).all(),
        "the cuboid's samples span {lo}..{hi}, not 1.0..1.2"
    );
    // A rotated static boundary is refused with an error.
    app.world_mut().spawn((
        StaticBoundary::cuboid(Vec3::ZERO, Vec3::splat(0.2)),
        Transform::from_rotation(Quat::from_rotation_z(0.3)),
    ));
    app.update();
    let error = diagnostics(&app)
        .error
        .expect("a rotated static boundary is an error");
    assert!(error.to_string().contains("rotate"), "{error}");
}

/// A `FluidSink` (a drain: the box 0.2 × 0.2 × 0.3 m at the far end of the floor, reaching
/// into it, placed by its `Transform`) removes the water that runs into it and counts it: after 1.5 s it holds a
/// share of the dam-break block, what it counted plus what is left is the whole block
/// (particles and mass), no particle centre is left inside its box, and nothing counts as
/// escaped. A sink turned by 90° about y around its centre covers the same box (its extent is
/// square in x and z here only by its rotation) and removes the same particles.
#[test]
fn a_sink_removes_and_counts_the_fluid_that_enters_it() {
    let run = |rotated: bool| {
        let mut app = small_scene(FluidMaterial::water(), 0.0);
        let (min, max, placement) = if rotated {
            (
                Vec3::new(-0.15, -0.15, -0.1),
                Vec3::new(0.15, 0.05, 0.1),
                Transform::from_xyz(0.5, 0.05, 0.15)
                    .with_rotation(Quat::from_rotation_y(std::f32::consts::FRAC_PI_2)),
            )
        } else {
            (
                Vec3::new(-0.1, -0.15, -0.15),
                Vec3::new(0.1, 0.05, 0.15),
                Transform::from_xyz(0.5, 0.05, 0.15),
            )
        };
        let sink = app
            .world_mut()
            .spawn((FluidSink::new(min, max), placement))
            .id();
        let n0 = start(&mut app);
        let config = app.world().resource::<SphConfig>().clone();
        let m0 = particles(&app).total_mass(&config);
        run_until(&mut app, 1.5);
        assert_clean(&app);
        let count = *app.world().get::<SinkCount>(sink).unwrap();
        let p = particles(&app);
        let inside = p
            .positions()
            .iter()
            .filter(|x| (x.x - 0.5).abs() < 0.1 && x.y < 0.1 && (x.z - 0.15).abs() <= 0.15)
            .count();
        (n0, m0, count, p.len(), p.total_mass(&config), inside)
    };
    let (n0, m0, count, n, m, inside) = run(false);
    println!(
        "sink: {} of {n0} particles ({:.3} of {m0:.3} kg) removed in 1.5 s, {n} left, {inside} inside the box",
        count.particles, count.mass
    );
    assert!(
        count.particles > n0 as u64 / 20,
        "the sink took only {} particles",
        count.particles
    );
    assert_eq!(count.particles + n as u64, n0 as u64);
    assert!(
        ((count.mass + m) - m0).abs() < 1e-6 * m0,
        "mass {} + {m} vs {m0}",
        count.mass
    );
    assert_eq!(inside, 0);
    assert!(
        count.momentum.x > 0.0,
        "the water ran in along +x: {}",
        count.momentum
    );
    let (_, _, turned, _, _, _) = run(true);
    assert_eq!(turned.particles, count.particles);
}

/// `SphRenderPlugin` in an app without Bevy's renderer (a headless server that kept the
/// feature on): it says why in the log and draws nothing, and the fluid steps as without it.
#[test]
fn the_render_plugin_without_a_renderer_leaves_the_fluid_alone() {
    let mut app = small_scene(FluidMaterial::water(), 0.0);
    app.add_plugins(bevy_viscous_sph::render::SphRenderPlugin);
    run_until(&mut app, 0.1);
    assert!(diagnostics(&app).steps > 0);
    assert!(
        app.world()
            .get_resource::<bevy_viscous_sph::render::FluidRender>()
            .is_none(),
        "nothing to draw with: no render settings"
    );
    assert_clean(&app);
}
