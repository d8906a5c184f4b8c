//! Scene files as Bevy assets (issue 18, item 4): the honey scene loads through the
//! `AssetServer` (its bowl mesh with it), a `SphScene` applies it, a changed asset is applied
//! again from the start with the old entities gone, and a bad change keeps the running scene.

mod common;

use std::time::Duration;

use bevy::asset::{AssetPlugin, AssetServer, Assets, Handle};
use bevy::prelude::*;
use bevy_viscous_sph::prelude::*;
use bevy_viscous_sph::scene::SceneFluid;
use bevy_viscous_sph::scene::asset::{SceneAsset, SceneSpawned, SphScene};
use common::build_app_with_rapier;

/// Coarse spacing for the test (the file's is 0.18 m).
const SPACING: f32 = 0.36;

/// The tests' app with an `AssetPlugin` added after the fluid plugin, finished as `App::run`
/// would: the plugin's `finish` registers the scene assets.
fn app() -> App {
    let mut app = build_app_with_rapier(SphConfig::default());
    app.add_plugins(AssetPlugin::default());
    app.finish();
    app.cleanup();
    app
}

fn bowls(app: &mut App) -> Vec<Entity> {
    let mut q = app.world_mut().query::<(Entity, &Name)>();
    q.iter(app.world())
        .filter(|(_, n)| n.as_str() == "bowl")
        .map(|(e, _)| e)
        .collect()
}

/// Updates until the scene entity has been applied `times` times.
fn until_applied(app: &mut App, scene: Entity, times: u32) {
    for _ in 0..2000 {
        app.update();
        if app
            .world()
            .get::<SceneSpawned>(scene)
            .is_some_and(|s| s.applied >= times)
        {
            return;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    panic!(
        "the scene was not applied {times} times: {:?}",
        app.world().resource::<SphDiagnostics>().error
    );
}

#[test]
fn a_scene_asset_applies_and_reapplies_when_it_changes() {
    let mut app = app();
    let handle: Handle<SceneAsset> = app
        .world()
        .resource::<AssetServer>()
        .load("scenes/honey.ron");
    let scene = app
        .world_mut()
        .spawn(SphScene {
            handle: handle.clone(),
            spacing: Some(SPACING),
        })
        .id();
    until_applied(&mut app, scene, 1);
    assert_eq!(app.world().resource::<SphConfig>().spacing, SPACING);
    let first_bowls = bowls(&mut app);
    assert_eq!(first_bowls.len(), 1, "one bowl");
    for _ in 0..8 {
        app.update();
    }
    let n1 = app.world().resource::<FluidParticles>().len();
    let t1 = app.world().resource::<SphDiagnostics>().simulated_seconds;
    println!("applied: {n1} particles, {t1:.3} s simulated");
    assert!(n1 > 100, "{n1} particles");
    assert!(t1 > 0.1, "the fluid did not step: {t1} s");

    // The file changes (as a hot reload would change it): half the honey.
    {
        let mut assets = app.world_mut().resource_mut::<Assets<SceneAsset>>();
        let mut asset = assets.get_mut(handle.id()).expect("loaded");
        for f in &mut asset.scene.fluids {
            if let SceneFluid::Block { min, max, .. } = f {
                max[1] = min[1] + 0.5 * (max[1] - min[1]);
            }
        }
    }
    until_applied(&mut app, scene, 2);
    for _ in 0..3 {
        app.update();
    }
    let n2 = app.world().resource::<FluidParticles>().len();
    let t2 = app.world().resource::<SphDiagnostics>().simulated_seconds;
    let second_bowls = bowls(&mut app);
    println!(
        "re-applied: {n2} particles, {t2:.3} s simulated, bowls {first_bowls:?} → {second_bowls:?}"
    );
    assert!(
        n2 > 0 && n2 < n1 * 3 / 4,
        "{n2} particles after halving {n1}"
    );
    assert!(t2 < t1, "the clock restarted: {t2} s");
    assert_eq!(second_bowls.len(), 1, "the old bowl is gone");
    assert_ne!(second_bowls, first_bowls);

    // A bad change: refused, the running scene goes on.
    {
        let mut assets = app.world_mut().resource_mut::<Assets<SceneAsset>>();
        assets.get_mut(handle.id()).unwrap().scene.solver.cfl = Some(-1.0);
    }
    for _ in 0..5 {
        app.update();
    }
    let error = app.world().resource::<SphDiagnostics>().error.clone();
    println!("bad change: {error:?}");
    assert!(error.is_some_and(|e| e.to_string().contains("cfl")));
    assert_eq!(app.world().get::<SceneSpawned>(scene).unwrap().applied, 2);
    assert_eq!(app.world().resource::<FluidParticles>().len(), n2);
    assert_eq!(bowls(&mut app), second_bowls);
}
