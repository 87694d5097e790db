//! Dam break: a column of water collapses in a tank. The liquid is drawn as instanced
//! spheres straight from the GPU particle buffers, coloured by speed (blue at rest, white
//! fast). The egui panel shows the particle count and the GPU time of every stage.
//!
//! Controls: `Space` pauses, `R` restarts the scene. Run with
//! `cargo run --release --features viewer --example dam_break`.

use bevy::{prelude::*, render::view::Msaa};
use bevy_egui::{EguiContexts, EguiPlugin, EguiPrimaryContextPass, egui};
use phasefluid::{prelude::*, stats::STAGES};

const SCENE: &str = include_str!("../assets/scenes/dam_break.ron");

fn main() {
    App::new()
        .add_plugins((
            DefaultPlugins,
            PhaseFluidPlugin::default(),
            FluidParticleRenderPlugin,
        ))
        .add_plugins(EguiPlugin::default())
        .add_systems(Startup, setup)
        .add_systems(Update, controls)
        .add_systems(EguiPrimaryContextPass, panel)
        .run();
}

#[derive(Component)]
struct SceneEntity;

fn spawn_scene(commands: &mut Commands) {
    match FluidScene::from_ron(SCENE, "assets/scenes/dam_break.ron") {
        Ok(scene) => {
            if let Ok(e) = scene.spawn(commands) {
                commands.entity(e).insert(SceneEntity);
            }
        }
        Err(e) => error!("{e}"),
    }
}

fn setup(mut commands: Commands) {
    commands.spawn((
        Camera3d::default(),
        Msaa::Off,
        FluidParticleView {
            radius_cells: 0.3,
            speed_scale: 3.0,
            ..default()
        },
        Transform::from_xyz(1.0, 1.1, 2.6).looking_at(Vec3::new(1.0, 0.3, 0.25), Vec3::Y),
    ));
    spawn_scene(&mut commands);
}

fn controls(
    keys: Res<ButtonInput<KeyCode>>,
    mut settings: ResMut<PhaseFluidSettings>,
    mut commands: Commands,
    scene: Query<Entity, With<FluidDomain>>,
    spawners: Query<Entity, With<FluidSpawner>>,
) {
    if keys.just_pressed(KeyCode::Space) {
        settings.paused = !settings.paused;
    }
    if keys.just_pressed(KeyCode::KeyR) {
        for e in scene.iter().chain(spawners.iter()) {
            commands.entity(e).despawn();
        }
        spawn_scene(&mut commands);
    }
}

fn panel(
    mut contexts: EguiContexts,
    stats: Res<FluidStats>,
    settings: Res<PhaseFluidSettings>,
) -> Result {
    egui::Window::new("phasefluid").show(contexts.ctx_mut()?, |ui| {
        ui.label(format!("adapter: {}", stats.adapter));
        ui.label(if settings.paused {
            "paused (Space)"
        } else {
            "running (Space pauses, R restarts)"
        });
        let Some(row) = stats.latest.as_ref() else {
            ui.label("waiting for the GPU…");
            return;
        };
        ui.label(format!(
            "step {}  t = {:.2} s  substeps {}",
            row.step, row.time, row.substeps
        ));
        ui.label(format!(
            "particles {}  (liquid {}, outflow {})",
            row.particles, row.liquid, row.outflow
        ));
        ui.label(format!(
            "volume {:.4} m³  max speed {:.2} m/s",
            row.volume, row.max_speed
        ));
        ui.label(format!(
            "pressure CG {} it, residual {:.1e}",
            row.pressure_iterations, row.pressure_residual
        ));
        ui.separator();
        if row.stage_ms.is_empty() {
            ui.label("no GPU timestamps on this device");
        } else {
            egui::Grid::new("stages").show(ui, |ui| {
                for (s, ms) in STAGES.iter().zip(&row.stage_ms) {
                    ui.label(*s);
                    ui.label(format!("{ms:.2} ms"));
                    ui.end_row();
                }
                ui.label("total");
                ui.label(format!("{:.2} ms", row.stage_ms.iter().sum::<f32>()));
                ui.end_row();
            });
        }
    });
    Ok(())
}
