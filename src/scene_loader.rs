//! The scene asset: its loader, and the component and plugin that spawn a loaded scene.

use bevy::{
    asset::{AssetLoader, LoadContext, io::Reader},
    prelude::*,
};

use super::{FluidScene, SceneError};

/// Loads `.ron` scene files as [`FluidScene`] assets.
#[derive(Default, TypePath)]
pub struct FluidSceneLoader;

impl AssetLoader for FluidSceneLoader {
    type Asset = FluidScene;
    type Settings = ();
    type Error = SceneError;

    async fn load(
        &self,
        reader: &mut dyn Reader,
        _: &(),
        ctx: &mut LoadContext<'_>,
    ) -> Result<FluidScene, SceneError> {
        let path = ctx.path().to_string();
        let mut bytes = Vec::new();
        reader
            .read_to_end(&mut bytes)
            .await
            .map_err(|e| SceneError::Io {
                path: path.clone(),
                message: e.to_string(),
            })?;
        let text = String::from_utf8(bytes).map_err(|e| SceneError::Io {
            path: path.clone(),
            message: e.to_string(),
        })?;
        // mesh paths are relative to the scene, under the asset folder
        FluidScene::from_ron(&text, &format!("assets/{path}"))
    }

    fn extensions(&self) -> &[&str] {
        &["fluid.ron", "ron"]
    }
}

/// Spawn a scene asset once it has loaded: `commands.spawn(FluidSceneRoot(handle))`.
#[derive(Component, Clone, Debug)]
pub struct FluidSceneRoot(pub Handle<FluidScene>);

#[derive(Component)]
struct FluidSceneSpawned;

fn spawn_loaded_scenes(
    mut commands: Commands,
    roots: Query<(Entity, &FluidSceneRoot), Without<FluidSceneSpawned>>,
    scenes: Res<Assets<FluidScene>>,
    mut diag: ResMut<crate::stats::FluidDiagnostics>,
) {
    for (e, root) in roots.iter() {
        if let Some(scene) = scenes.get(&root.0) {
            if let Err(m) = scene.spawn(&mut commands) {
                diag.error(format!("scene: {m}"));
            }
            commands.entity(e).insert(FluidSceneSpawned);
        }
    }
}

/// Registers the scene asset and loader.
pub struct FluidScenePlugin;

impl Plugin for FluidScenePlugin {
    fn build(&self, app: &mut App) {
        app.init_asset::<FluidScene>()
            .init_asset_loader::<FluidSceneLoader>()
            .add_systems(Update, spawn_loaded_scenes);
    }
}
