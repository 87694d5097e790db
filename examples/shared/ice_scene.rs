//! What the `melting_ice` and `freezing` examples share: a scene with fixed ice and a liquid
//! source, drawn by temperature (blue cold, red hot; ice pale), and an egui panel with the
//! source and emitter temperatures, the heat time scale and the mass of each phase.
//!
//! Controls: `Space` pauses, `R` restarts the scene.

use bevy::{prelude::*, render::view::Msaa};
use bevy_egui::{EguiContexts, EguiPlugin, EguiPrimaryContextPass, egui};
use phasefluid::prelude::*;

/// The scene to run and how to draw it.
#[derive(Resource, Clone)]
pub struct Example {
    /// RON text of the scene.
    pub scene: &'static str,
    /// Path shown in error messages.
    pub path: &'static str,
    /// Temperatures drawn blue and red, K.
    pub cold: f32,
    /// See `cold`.
    pub hot: f32,
}

/// Run the example app.
pub fn run(example: Example) {
    App::new()
        .add_plugins((
            DefaultPlugins,
            PhaseFluidPlugin::default(),
            FluidParticleRenderPlugin,
        ))
        .add_plugins(EguiPlugin::default())
        .insert_resource(example)
        .add_systems(Startup, setup)
        .add_systems(Update, controls)
        .add_systems(EguiPrimaryContextPass, panel)
        .run();
}

fn spawn_scene(commands: &mut Commands, ex: &Example) {
    match FluidScene::from_ron(ex.scene, ex.path) {
        Ok(scene) => {
            if let Err(e) = scene.spawn(commands) {
                error!("{e}");
            }
        }
        Err(e) => error!("{e}"),
    }
}

fn setup(mut commands: Commands, ex: Res<Example>) {
    commands.spawn((
        Camera3d::default(),
        Msaa::Off,
        FluidParticleView {
            radius_cells: 0.35,
            color: ParticleColor::Temperature {
                cold: ex.cold,
                hot: ex.hot,
            },
            ..default()
        },
        Transform::from_xyz(0.32, 0.7, 1.35).looking_at(Vec3::new(0.32, 0.15, 0.32), Vec3::Y),
    ));
    spawn_scene(&mut commands, &ex);
}

#[allow(clippy::type_complexity)]
fn controls(
    keys: Res<ButtonInput<KeyCode>>,
    mut settings: ResMut<PhaseFluidSettings>,
    mut commands: Commands,
    ex: Res<Example>,
    matter: Query<
        Entity,
        Or<(
            With<FluidDomain>,
            With<FluidSpawner>,
            With<IceBody>,
            With<HeatEmitter>,
        )>,
    >,
) {
    if keys.just_pressed(KeyCode::Space) {
        settings.paused = !settings.paused;
    }
    if keys.just_pressed(KeyCode::KeyR) {
        for e in matter.iter() {
            commands.entity(e).despawn();
        }
        spawn_scene(&mut commands, &ex);
    }
}

fn panel(
    mut contexts: EguiContexts,
    stats: Res<FluidStats>,
    mut settings: ResMut<PhaseFluidSettings>,
    mut sources: Query<&mut FluidSpawner>,
    mut emitters: Query<&mut HeatEmitter>,
    bodies: Query<&IceBodyState>,
) -> Result {
    egui::Window::new("phasefluid").show(contexts.ctx_mut()?, |ui| {
        ui.label(format!("adapter: {}", stats.adapter));
        ui.label(if settings.paused {
            "paused (Space)"
        } else {
            "running (Space pauses, R restarts)"
        });
        let mut scale = settings.thermal_time_scale;
        if ui
            .add(
                egui::Slider::new(&mut scale, 1.0..=1.0e5)
                    .logarithmic(true)
                    .text("heat time scale"),
            )
            .changed()
        {
            settings.thermal_time_scale = scale;
        }
        for mut s in sources.iter_mut() {
            if matches!(s.mode, SpawnMode::Rate { .. }) {
                let mut c = s.temperature - 273.15;
                if ui
                    .add(egui::Slider::new(&mut c, 0.0..=99.0).text("poured water (°C)"))
                    .changed()
                {
                    s.temperature = c + 273.15;
                }
            }
        }
        for mut e in emitters.iter_mut() {
            if let HeatOutput::Temperature(t) = e.output {
                let mut c = t - 273.15;
                if ui
                    .add(egui::Slider::new(&mut c, -60.0..=200.0).text("emitter (°C)"))
                    .changed()
                {
                    e.output = HeatOutput::Temperature(c + 273.15);
                }
                ui.checkbox(&mut e.enabled, "emitter on");
            }
        }
        ui.separator();
        let Some(row) = stats.latest.as_ref() else {
            ui.label("waiting for the GPU…");
            return;
        };
        ui.label(format!("step {}  t = {:.2} s", row.step, row.time));
        ui.label(format!(
            "water {:.3} kg ({} particles, mean {:.1} °C)",
            row.liquid_mass(),
            row.liquid,
            row.mean_temp_liquid - 273.15
        ));
        ui.label(format!(
            "ice {:.3} kg ({} particles, mean {:.1} °C)",
            row.solid_mass(),
            row.solid,
            row.mean_temp_solid - 273.15
        ));
        for b in bodies.iter() {
            ui.label(format!("ice body {}: {:.3} kg", b.slot, b.mass));
        }
        ui.label(format!("enthalpy {:.1} J", row.enthalpy));
    });
    Ok(())
}
