//! Honey stirred by a spoon (paper experiment 4, `assets/scenes/honey.ron`): 32.7k particles of
//! a Cross fluid in a triangle-mesh bowl, a kinematic spoon circling the bowl's axis. The
//! honey is drawn along and piles up behind the spoon without spatter; the fluid's load on
//! the spoon is shown (HUD) and reported. `Up` / `Down` speed up / slow the spoon (×1.25),
//! `V` shows the particles.
//!
//! `cargo run --release --example honey [-- --headless --seconds S --spacing M --report PATH
//! --screenshot PATH]`. The report's `extra` holds the spoon's load over time and its peak.

mod common;

use bevy::prelude::*;
use bevy_viscous_sph::prelude::*;
use common::ReportExtras;

fn main() {
    let (mut app, flags, _) = common::scene_example("honey", |_| (Vec3::new(6.0, 3.5, 6.0), 14.0));
    if !flags.headless {
        common::window::with_surface(&mut app, bevy_viscous_sph::render::ColourBy::Material);
        app.init_resource::<common::window::HudExtra>()
            .add_systems(Update, spoon_keys);
    }
    app.init_resource::<ReportExtras>()
        .init_resource::<SpoonLog>()
        .add_systems(PostUpdate, log_spoon);
    common::run_example(app, "honey", &flags);
}

/// Centre, axis and angular speed of a `Rotate` motion (the spoon's).
fn rotation(km: &KinematicMotion) -> Option<(Vec3, Vec3, f32)> {
    match km.motion {
        Motion::Rotate {
            center,
            axis,
            speed,
            ..
        } => Some((center, axis, speed)),
        Motion::Path { .. } => None,
    }
}

/// The spoon's load every 0.1 s: (time s, |force| N, torque about the bowl's axis N·m).
#[derive(Resource, Default)]
struct SpoonLog {
    next: f64,
    rows: Vec<[f64; 4]>,
    peak_force: f32,
    peak_torque: f32,
}

fn log_spoon(
    diag: Res<SphDiagnostics>,
    spoon: Query<(&Name, &FluidForces, &Transform, &KinematicMotion)>,
    mut log: ResMut<SpoonLog>,
    mut extras: ResMut<ReportExtras>,
    hud: Option<ResMut<common::window::HudExtra>>,
) {
    let t = diag.simulated_seconds;
    let Some((_, f, tr, km)) = spoon.iter().find(|(n, ..)| n.as_str() == "spoon") else {
        return;
    };
    let Some((center, axis, speed)) = rotation(km) else {
        return;
    };
    // Torque of the fluid's force about the bowl's axis (what the stirring hand feels).
    let arm = tr.translation - center;
    let about_axis = (arm.cross(f.force) + f.torque).dot(axis.normalize());
    log.peak_force = log.peak_force.max(f.force.length());
    log.peak_torque = log.peak_torque.max(about_axis.abs());
    if let Some(mut h) = hud {
        h.0 = format!(
            "spoon {speed:.2} rad/s (Up / Down)   fluid force {:.0} N   torque about the axis {:.0} N m",
            f.force.length(),
            about_axis
        );
    }
    if t + 1e-9 < log.next {
        return;
    }
    log.next = t + 0.1;
    log.rows
        .push([t, f.force.length() as f64, about_axis as f64, speed as f64]);
    extras.0 = serde_json::json!({
        "columns": ["time_s", "spoon_force_N", "spoon_torque_about_axis_Nm", "spoon_speed_rad_s"],
        "rows": log.rows,
        "peak_spoon_force_N": log.peak_force,
        "peak_spoon_torque_Nm": log.peak_torque,
    });
}

/// `Up` / `Down`: the spoon's angular speed ×1.25 / ÷1.25. The motion's origin is moved so
/// that the spoon goes on from where it is (the pose is speed × time from the origin).
fn spoon_keys(
    keys: Res<ButtonInput<KeyCode>>,
    diag: Res<SphDiagnostics>,
    mut spoon: Query<(&Transform, &mut KinematicMotion)>,
) {
    let factor = if keys.just_pressed(KeyCode::ArrowUp) {
        1.25
    } else if keys.just_pressed(KeyCode::ArrowDown) {
        0.8
    } else {
        return;
    };
    let t = diag.simulated_seconds as f32;
    for (tr, mut km) in &mut spoon {
        let Some((center, axis, speed)) = rotation(&km) else {
            continue;
        };
        let new_speed = (speed * factor).clamp(0.05, 5.0);
        let back = Quat::from_axis_angle(axis.normalize(), -new_speed * t);
        km.origin = Some(Transform {
            translation: center + back * (tr.translation - center),
            rotation: back * tr.rotation,
            scale: tr.scale,
        });
        // After a key the new speed holds at once (no second spin-up).
        km.motion = Motion::Rotate {
            center,
            axis,
            speed: new_speed,
            spin_up: 0.0,
        };
    }
}
