//! A debris flow through a town (paper experiment 6, `assets/scenes/debris_flow.ron`): 57k
//! particles of a highly viscous Cross fluid released on a slope run into a walled street with
//! static buildings and three dynamic vehicles (5.4 t boxes) that are pushed, turned and carried. Drawn as a
//! surface coloured by speed (`V` shows the particles).
//!
//! `cargo run --release --example debris_flow [-- --headless --seconds S --spacing M
//! --report PATH --screenshot PATH]`. The report's `extra` lists each car's displacement,
//! rotation and peak fluid force.

mod common;

use std::collections::BTreeMap;

use bevy::prelude::*;
use bevy_viscous_sph::prelude::*;
use common::ReportExtras;

fn main() {
    let (mut app, flags, _) =
        common::scene_example("debris_flow", |_| (Vec3::new(18.0, 2.0, 8.0), 30.0));
    if !flags.headless {
        common::window::with_surface(&mut app, bevy_viscous_sph::render::ColourBy::Material);
        app.init_resource::<common::window::HudExtra>()
            .add_systems(PostStartup, look_down_the_street);
    }
    app.init_resource::<ReportExtras>()
        .init_resource::<Cars>()
        .add_systems(PostUpdate, track_cars);
    common::run_example(app, "debris_flow", &flags);
}

/// A car counts as moved when carried more than this far (m) or turned more than this (°).
const MOVED_M: f32 = 0.2;
const TURNED_DEG: f32 = 5.0;

/// Per car (bodies named `car_*`): start pose, peak fluid force (N).
#[derive(Resource, Default)]
struct Cars(BTreeMap<String, (Transform, f32)>);

fn track_cars(
    bodies: Query<(&Name, &Transform, &FluidForces)>,
    mut cars: ResMut<Cars>,
    mut extras: ResMut<ReportExtras>,
    hud: Option<ResMut<common::window::HudExtra>>,
) {
    let mut out = Vec::new();
    let mut moved = 0;
    for (name, t, f) in &bodies {
        if !name.as_str().starts_with("car") {
            continue;
        }
        let entry = cars.0.entry(name.to_string()).or_insert((*t, 0.0));
        entry.1 = entry.1.max(f.force.length());
        let (start, peak) = *entry;
        let displacement = t.translation - start.translation;
        let turned = start.rotation.angle_between(t.rotation).to_degrees();
        if displacement.length() > MOVED_M || turned > TURNED_DEG {
            moved += 1;
        }
        out.push(serde_json::json!({
            "name": name.as_str(),
            "start": start.translation.to_array(),
            "position": t.translation.to_array(),
            "displacement_m": displacement.length(),
            "rotation_deg": turned,
            "peak_fluid_force_N": peak,
            "fluid_force_N": f.force.to_array(),
        }));
    }
    if let Some(mut h) = hud {
        h.0 = format!(
            "vehicles moved (> 0.2 m or > 5 deg): {moved} of {}",
            out.len()
        );
    }
    extras.0 = serde_json::json!({ "vehicles": out, "vehicles_moved": moved });
}

/// The camera looks down the street from above the slope, over the side walls.
fn look_down_the_street(mut q: Query<&mut common::window::Orbit>) {
    for mut o in &mut q {
        o.yaw = -1.9;
        o.pitch = 0.75;
    }
}
