//! Scene files as Bevy assets (feature `asset`, on by default): load one with the
//! `AssetServer`, put its handle in a [`SphScene`] component, and the plugin applies it when it
//! has loaded and again each time it changes. With Bevy's `file_watcher` feature that is hot
//! reload: edit the file (or a mesh it names) and the scene restarts from it.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use bevy::asset::io::Reader;
use bevy::asset::{Asset, AssetApp, AssetEvent, AssetLoader, Assets, Handle, LoadContext};
use bevy::prelude::*;

use super::SceneFile;
use super::load::SceneError;
use super::spawn::{MeshSource, ObjMesh, parse_obj};
use crate::diagnostics::SphDiagnostics;
use crate::error::SphError;
use crate::fluid::FluidParticles;
use crate::scene::SceneShape;

/// A scene file read by [`SceneAssetLoader`], with the meshes it names.
#[derive(Asset, TypePath, Debug, Clone)]
pub struct SceneAsset {
    /// The parsed file.
    pub scene: SceneFile,
    /// The folder of the file inside the asset source (for `export`, relative paths).
    pub dir: PathBuf,
    /// Meshes (vertices unscaled, triangles) by the path written in the file.
    meshes: HashMap<String, ObjMesh>,
}

/// Reads scene files (`.sph.ron`, or any file loaded as `Handle<SceneAsset>`) and the OBJ
/// meshes they name, which become dependencies of the asset (a changed mesh reloads it).
#[derive(Default, TypePath)]
pub struct SceneAssetLoader;

impl AssetLoader for SceneAssetLoader {
    type Asset = SceneAsset;
    type Settings = ();
    type Error = SceneError;

    async fn load(
        &self,
        reader: &mut dyn Reader,
        _settings: &(),
        load_context: &mut LoadContext<'_>,
    ) -> Result<SceneAsset, SceneError> {
        let path = load_context.path().path().to_path_buf();
        let name = path.display().to_string();
        let mut bytes = Vec::new();
        reader
            .read_to_end(&mut bytes)
            .await
            .map_err(|e| SceneError::at(&name, e.to_string()))?;
        let text = String::from_utf8(bytes)
            .map_err(|e| SceneError::at(&name, format!("not UTF-8: {e}")))?;
        let scene = SceneFile::parse(&text).map_err(|mut e| {
            e.file = Some(path.clone());
            e
        })?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let mut meshes = HashMap::new();
        for (k, b) in scene.bodies.iter().enumerate() {
            if let SceneShape::Mesh { path: mesh, .. } = &b.shape {
                if meshes.contains_key(mesh) {
                    continue;
                }
                let at = dir.join(mesh);
                let field = format!("bodies[{k}]");
                let bytes = load_context
                    .read_asset_bytes(at.clone())
                    .await
                    .map_err(|e| SceneError::at(&field, format!("mesh {mesh}: {e}")))?;
                let text = String::from_utf8(bytes)
                    .map_err(|e| SceneError::at(&field, format!("mesh {mesh}: not UTF-8: {e}")))?;
                let obj = parse_obj(&text, &at.display().to_string(), 1.0)
                    .map_err(|m| SceneError::at(&field, m))?;
                meshes.insert(mesh.clone(), obj);
            }
        }
        Ok(SceneAsset { scene, dir, meshes })
    }

    fn extensions(&self) -> &[&str] {
        &["sph.ron"]
    }
}

/// Put on an entity to run a scene asset: when the asset has loaded, and every time it changes,
/// the plugin removes the fluid and every entity the scene spawned before, inserts the scene's
/// configuration and probes, spawns its fluids, bodies and sinks, and restarts the fluid clock.
/// A scene that cannot be applied leaves the world as it was and reports in
/// [`SphDiagnostics::error`].
#[derive(Component, Clone, Debug)]
pub struct SphScene {
    /// The scene file.
    pub handle: Handle<SceneAsset>,
    /// Particle spacing Δ (m) that replaces the file's, as the runner's `--spacing`.
    pub spacing: Option<f32>,
}

impl SphScene {
    /// Runs the scene `handle` at its own spacing.
    pub fn new(handle: Handle<SceneAsset>) -> Self {
        Self {
            handle,
            spacing: None,
        }
    }
}

/// What the last application of a [`SphScene`] spawned, kept on its entity.
#[derive(Component, Clone, Debug, Default)]
pub struct SceneSpawned {
    /// The spawned entities.
    pub entities: Vec<Entity>,
    /// How many times the scene has been applied.
    pub applied: u32,
}

/// Registers [`SceneAsset`] and its loader and applies [`SphScene`]s; done by
/// [`crate::SphPlugin`] once, when the app has an `AssetPlugin`.
pub(crate) fn build(app: &mut App) {
    if !app.is_plugin_added::<bevy::asset::AssetPlugin>()
        || app.world().contains_resource::<Assets<SceneAsset>>()
    {
        return;
    }
    app.init_asset::<SceneAsset>()
        .register_asset_loader(SceneAssetLoader)
        .add_systems(PreUpdate, watch_scene_assets);
}

/// Queues an application for every scene whose asset loaded or changed, and for new
/// [`SphScene`] components whose asset is already there.
fn watch_scene_assets(
    mut events: MessageReader<AssetEvent<SceneAsset>>,
    scenes: Query<(Entity, &SphScene)>,
    added: Query<(Entity, &SphScene), Added<SphScene>>,
    assets: Res<Assets<SceneAsset>>,
    mut commands: Commands,
) {
    let mut due: Vec<Entity> = Vec::new();
    for event in events.read() {
        if let AssetEvent::LoadedWithDependencies { id } | AssetEvent::Modified { id } = event {
            due.extend(
                scenes
                    .iter()
                    .filter(|(_, s)| s.handle.id() == *id)
                    .map(|(e, _)| e),
            );
        }
    }
    due.extend(
        added
            .iter()
            .filter(|(_, s)| assets.contains(s.handle.id()))
            .map(|(e, _)| e),
    );
    due.sort();
    due.dedup();
    for entity in due {
        commands.queue(move |world: &mut World| apply_scene(world, entity));
    }
}

/// Applies the scene of `entity`'s [`SphScene`] (see there).
fn apply_scene(world: &mut World, entity: Entity) {
    let Some(scene) = world.get::<SphScene>(entity).cloned() else {
        return;
    };
    // The assets are taken out of the world while the scene spawns (no copy of its meshes).
    world.resource_scope(|world, assets: Mut<Assets<SceneAsset>>| {
        if let Some(asset) = assets.get(scene.handle.id()) {
            apply_asset(world, entity, &scene, asset);
        }
    });
}

/// [`apply_scene`] with the scene's asset.
fn apply_asset(world: &mut World, entity: Entity, scene: &SphScene, asset: &SceneAsset) {
    // Check before anything is removed: a bad edit keeps the running scene.
    if let Err(e) = asset.scene.config(scene.spacing).validate() {
        return report(world, SceneError::at("solver", e.to_string()));
    }
    let previous = world
        .get_mut::<SceneSpawned>(entity)
        .map(|mut s| std::mem::take(&mut *s))
        .unwrap_or_default();
    let applied = previous.applied;
    for e in previous.entities {
        if let Ok(e) = world.get_entity_mut(e) {
            e.despawn();
        }
    }
    *world.resource_mut::<FluidParticles>() = FluidParticles::default();
    {
        let mut diag = world.resource_mut::<SphDiagnostics>();
        diag.simulated_seconds = 0.0;
        diag.steps = 0;
        diag.error = None;
    }
    match asset.scene.apply_world(
        world,
        MeshSource::Loaded(&asset.dir, &asset.meshes),
        scene.spacing,
    ) {
        Ok(entities) => {
            world.entity_mut(entity).insert(SceneSpawned {
                entities,
                applied: applied + 1,
            });
            info!("bevy_viscous_sph: scene {} applied", asset.dir.display());
        }
        Err(e) => {
            world.entity_mut(entity).insert(SceneSpawned {
                entities: Vec::new(),
                applied,
            });
            report(world, e)
        }
    }
}

fn report(world: &mut World, e: SceneError) {
    let e = SphError::Scene(e.to_string());
    warn!("bevy_viscous_sph: {e}");
    world.resource_mut::<SphDiagnostics>().error = Some(e);
}
