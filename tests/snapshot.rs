//! Save and restore (issue 18, item 5): a run resumed from a [`FluidSnapshot`] in a fresh app
//! goes on bit for bit as the run that was never interrupted, and bad snapshots are refused
//! with an error naming what is wrong.

mod common;

use bevy::prelude::*;
use bevy_viscous_sph::prelude::*;
use bevy_viscous_sph::snapshot::SNAPSHOT_FORMAT;
use common::*;

/// Positions and velocities as bits, for an exact comparison.
fn bits(p: &FluidParticles) -> Vec<[u32; 6]> {
    p.positions()
        .iter()
        .zip(p.velocities())
        .map(|(x, v)| {
            [
                x.x.to_bits(),
                x.y.to_bits(),
                x.z.to_bits(),
                v.x.to_bits(),
                v.y.to_bits(),
                v.z.to_bits(),
            ]
        })
        .collect()
}

/// The small dam break without its fluid block: the scene a game spawns again before it
/// restores a checkpoint.
fn empty_tank(material: FluidMaterial) -> App {
    let mut app = small_dam_break(material, 0.0);
    let blocks: Vec<Entity> = app
        .world_mut()
        .query_filtered::<Entity, With<FluidBlock>>()
        .iter(app.world())
        .collect();
    for e in blocks {
        app.world_mut().despawn(e);
    }
    app
}

/// Runs the dam break of `material` for 0.4 s, checkpoints it through RON text, goes on for
/// `frames` frames, and does the same from the checkpoint in a new app; returns both runs'
/// particles and the number of steps the resumed part took.
fn resume(material: FluidMaterial, frames: usize) -> (FluidParticles, FluidParticles, u64, u64) {
    resume_with(material, frames, |_| {})
}

/// [`resume`] with `configure` applied to the `SphConfig` of both apps.
fn resume_with(
    material: FluidMaterial,
    frames: usize,
    configure: impl Fn(&mut SphConfig),
) -> (FluidParticles, FluidParticles, u64, u64) {
    let mut a = small_dam_break(material, 0.0);
    configure(&mut a.world_mut().resource_mut::<SphConfig>());
    start(&mut a);
    run_until(&mut a, 0.4);
    let text = FluidSnapshot::capture(a.world())
        .expect("capture")
        .to_ron()
        .expect("to RON");
    let steps_before = diagnostics(&a).steps;
    for _ in 0..frames {
        a.update();
    }
    let steps = diagnostics(&a).steps - steps_before;

    let snapshot = FluidSnapshot::from_ron(&text).expect("read back");
    let mut b = empty_tank(material);
    configure(&mut b.world_mut().resource_mut::<SphConfig>());
    b.update();
    snapshot.restore(b.world_mut()).expect("restore");
    assert_eq!(diagnostics(&b).steps, steps_before);
    for _ in 0..frames {
        b.update();
    }
    assert_clean(&a);
    assert_clean(&b);
    // Implicit viscosity iterations of the resumed part (b's own run totals: the restore
    // sets only the clock and the step count).
    let implicit = diagnostics(&b).sum_viscosity_iterations;
    (particles(&a), particles(&b), steps, implicit)
}

fn assert_identical(name: &str, a: &FluidParticles, b: &FluidParticles, steps: u64) {
    assert_eq!(a.len(), b.len(), "{name}: particle counts");
    let (ba, bb) = (bits(a), bits(b));
    let differing = ba.iter().zip(&bb).filter(|(x, y)| x != y).count();
    let largest = a
        .positions()
        .iter()
        .zip(b.positions())
        .map(|(x, y)| x.distance(*y))
        .fold(0.0f32, f32::max);
    println!(
        "{name}: {} particles, {steps} steps after the checkpoint, {differing} differ (largest position difference {largest:e} m)",
        a.len()
    );
    assert!(
        steps >= 10,
        "{name}: only {steps} steps after the checkpoint"
    );
    assert_eq!(differing, 0, "{name}: the resumed run is not the same");
}

/// Water (explicit viscosity, both DFSPH warm starts): 12 frames (0.3 s) after the
/// checkpoint, every position and velocity equals the uninterrupted run's bit for bit.
#[test]
fn a_water_run_resumes_bit_identically() {
    let (a, b, steps, _) = resume(FluidMaterial::water(), 12);
    assert_identical("water", &a, &b, steps);
}

/// Water with the lattice walls as density constraints: their stiffnesses (the density
/// solve's warm start) are in the snapshot too, so the resumed run is the same bit for bit.
#[test]
fn a_run_with_wall_constraints_resumes_bit_identically() {
    let (a, b, steps, _) = resume_with(FluidMaterial::water(), 12, |c| c.wall_constraints = true);
    assert_identical("wall constraints", &a, &b, steps);
}

/// With `PressureStart::ForceBalance` and the wall constraints: the carried force balance of
/// the particles and of the wall samples is in the snapshot, and a resumed run does not
/// settle it again, so it is the same bit for bit.
#[test]
fn a_force_balance_run_resumes_bit_identically() {
    let (a, b, steps, _) = resume_with(FluidMaterial::water(), 12, |c| {
        c.wall_constraints = true;
        c.pressure_start = PressureStart::ForceBalance;
    });
    assert_identical("force balance", &a, &b, steps);
}

/// A shear-thinning fluid stiff enough for the implicit viscosity solve (its warm start is
/// the last viscous change, kept in the snapshot): the same, bit for bit.
#[test]
fn a_viscous_run_resumes_bit_identically() {
    let material = FluidMaterial::cross(1000.0, 2.0, 0.2, 1.0, 0.5);
    let (a, b, steps, implicit) = resume(material, 12);
    println!("{implicit} implicit viscosity iterations after the checkpoint");
    assert!(implicit > 0, "the implicit viscosity solve did not run");
    assert_identical("Cross fluid", &a, &b, steps);
}

/// A snapshot saved to a file loads back equal; broken ones are refused with the field named,
/// and a failed restore leaves the world's fluid as it was.
#[test]
fn bad_snapshots_are_refused_by_name() {
    let mut app = small_dam_break(FluidMaterial::water(), 0.0);
    start(&mut app);
    run_until(&mut app, 0.1);
    let snapshot = FluidSnapshot::capture(app.world()).unwrap();
    assert_eq!(snapshot.len(), particles(&app).len());

    let dir = std::env::temp_dir().join(format!("sph_snapshot_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("fluid.ron");
    snapshot.save(&path).unwrap();
    assert_eq!(FluidSnapshot::load(&path).unwrap(), snapshot);

    let text = snapshot.to_ron().unwrap();
    let expect = |text: &str, what: &str| {
        let e = FluidSnapshot::from_ron(text).expect_err(what);
        println!("{what}: {e}");
        e
    };
    // One velocity more than positions.
    let extra = text.replacen("velocity:[", "velocity:[(9.0,9.0,9.0),", 1);
    assert_eq!(
        expect(&extra, "an extra velocity"),
        SnapshotError::Length {
            field: "velocity",
            found: snapshot.len() + 1,
            expected: snapshot.len(),
        }
    );
    let truncated = &text[..text.len() / 2];
    assert!(matches!(
        expect(truncated, "a truncated file"),
        SnapshotError::Parse(_)
    ));
    let future = text.replacen(
        &format!("format:{SNAPSHOT_FORMAT}"),
        &format!("format:{}", SNAPSHOT_FORMAT + 1),
        1,
    );
    assert!(matches!(
        expect(&future, "another layout version"),
        SnapshotError::Format { .. }
    ));
    // The first position's x replaced by NaN.
    let at = text.find("position:[(").unwrap() + "position:[(".len();
    let comma = at + text[at..].find(',').unwrap();
    let nan = format!("{}NaN{}", &text[..at], &text[comma..]);
    assert_eq!(
        expect(&nan, "a NaN position"),
        SnapshotError::NonFinite {
            field: "position",
            index: 0,
        }
    );
    let unknown_material = text.replacen("material:[0", "material:[7", 1);
    assert!(matches!(
        expect(&unknown_material, "an unknown material"),
        SnapshotError::Material { material: 7, .. }
    ));
    assert!(matches!(
        FluidSnapshot::load(dir.join("missing.ron")),
        Err(SnapshotError::Io(_))
    ));

    // Another spacing: refused, and the fluid is untouched.
    let mut other = small_dam_break(FluidMaterial::water(), 0.0);
    other.world_mut().resource_mut::<SphConfig>().spacing = 0.04;
    start(&mut other);
    let before = bits(&particles(&other));
    let e = snapshot
        .restore(other.world_mut())
        .expect_err("another spacing");
    println!("another spacing: {e}");
    assert!(matches!(
        e,
        SnapshotError::Config {
            field: "spacing",
            ..
        }
    ));
    assert_eq!(bits(&particles(&other)), before);
    // A world without the plugin.
    let mut bare = World::new();
    assert!(matches!(
        snapshot.restore(&mut bare),
        Err(SnapshotError::MissingResource(_))
    ));
    std::fs::remove_dir_all(&dir).ok();
}

/// What the resume tests rest on: two runs of the same scene are identical bit for bit
/// (the parallel passes reduce in a fixed order).
#[test]
fn two_runs_of_one_scene_are_identical() {
    let run = || {
        let mut a = small_dam_break(FluidMaterial::water(), 0.0);
        start(&mut a);
        run_until(&mut a, 0.7);
        particles(&a)
    };
    let (a, b) = (run(), run());
    assert_identical("two runs", &a, &b, 100);
}
