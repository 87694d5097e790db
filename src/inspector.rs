//! An egui inspector for a running simulation (feature `inspector`, part of `viewer`):
//! GPU time per stage, particle counts, masses and mean temperatures per phase, the surface
//! renderer's cost, sliders for the heat emitters, `thermal_time_scale` and the FLIP ratio,
//! switches for the optional stages, and the camera's view (shaded surface, phase colours,
//! temperature with a legend, speed).
//!
//! ```no_run
//! # use bevy::prelude::*;
//! # use phasefluid::{prelude::*, inspector::PhaseFluidInspectorPlugin};
//! App::new().add_plugins((DefaultPlugins, PhaseFluidPlugin, PhaseFluidInspectorPlugin));
//! ```

use bevy::prelude::*;
use bevy_egui::{EguiContexts, EguiPlugin, EguiPrimaryContextPass, egui};

use crate::{
    heat::{HeatEmitter, HeatOutput},
    ice::IceBodyState,
    render::{
        FluidParticleRenderPlugin, FluidParticleView, FluidSurfaceRenderPlugin, FluidSurfaceStats,
        FluidSurfaceView, ParticleColor, SurfaceMode,
    },
    settings::PhaseFluidSettings,
    stats::{FluidDiagnostics, FluidStats},
};

/// Adds the inspector window (and egui and both renderers when they are missing).
pub struct PhaseFluidInspectorPlugin;

/// What the inspector's view switch shows on every fluid camera.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct InspectorView {
    /// The view.
    pub view: FluidViewKind,
    /// Temperature drawn blue, K.
    pub cold: f32,
    /// Temperature drawn red, K.
    pub hot: f32,
}

impl Default for InspectorView {
    fn default() -> Self {
        Self {
            view: FluidViewKind::Surface,
            cold: 263.15,
            hot: 353.15,
        }
    }
}

/// The run-time switchable views.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FluidViewKind {
    /// Shaded liquid and ice surfaces.
    Surface,
    /// Surfaces in flat phase colours.
    SurfacePhases,
    /// Particles coloured by phase.
    ParticlePhases,
    /// Particles coloured by temperature.
    Temperature,
    /// Particles coloured by speed.
    Speed,
}

impl FluidViewKind {
    const ALL: [(Self, &'static str); 5] = [
        (Self::Surface, "surface"),
        (Self::SurfacePhases, "surface, phase colours"),
        (Self::ParticlePhases, "particles, phase"),
        (Self::Temperature, "particles, temperature"),
        (Self::Speed, "particles, speed"),
    ];
}

impl Plugin for PhaseFluidInspectorPlugin {
    fn build(&self, app: &mut App) {
        if !app.is_plugin_added::<EguiPlugin>() {
            app.add_plugins(EguiPlugin::default());
        }
        if !app.is_plugin_added::<FluidSurfaceRenderPlugin>() {
            app.add_plugins(FluidSurfaceRenderPlugin);
        }
        if !app.is_plugin_added::<FluidParticleRenderPlugin>() {
            app.add_plugins(FluidParticleRenderPlugin);
        }
        app.init_resource::<InspectorView>()
            .add_systems(Update, apply_view)
            .add_systems(EguiPrimaryContextPass, inspector);
    }
}

/// Put the chosen view's component on every camera that shows the fluid.
#[allow(clippy::type_complexity)]
fn apply_view(
    mut commands: Commands,
    view: Res<InspectorView>,
    cameras: Query<
        (
            Entity,
            Option<&FluidSurfaceView>,
            Option<&FluidParticleView>,
        ),
        Or<(With<FluidSurfaceView>, With<FluidParticleView>)>,
    >,
) {
    if !view.is_changed() {
        return;
    }
    for (e, surface, particles) in cameras.iter() {
        let mut cam = commands.entity(e);
        let surface = surface.copied().unwrap_or_default();
        let particles = particles.copied().unwrap_or_default();
        match view.view {
            FluidViewKind::Surface | FluidViewKind::SurfacePhases => {
                let mode = if view.view == FluidViewKind::Surface {
                    SurfaceMode::Shaded
                } else {
                    SurfaceMode::Phase
                };
                // the sub-grid bubbles stay drawn over the surfaces
                cam.insert((
                    FluidSurfaceView { mode, ..surface },
                    FluidParticleView {
                        bubbles_only: true,
                        ..particles
                    },
                ));
            }
            other => {
                let color = match other {
                    FluidViewKind::Temperature => ParticleColor::Temperature {
                        cold: view.cold,
                        hot: view.hot,
                    },
                    FluidViewKind::Speed => ParticleColor::Speed,
                    _ => ParticleColor::Phase,
                };
                cam.remove::<FluidSurfaceView>().insert(FluidParticleView {
                    color,
                    bubbles_only: false,
                    ..particles
                });
            }
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn inspector(
    mut contexts: EguiContexts,
    stats: Res<FluidStats>,
    surface: Option<Res<FluidSurfaceStats>>,
    diag: Res<FluidDiagnostics>,
    mut settings: ResMut<PhaseFluidSettings>,
    mut view: ResMut<InspectorView>,
    mut emitters: Query<&mut HeatEmitter>,
    bodies: Query<&IceBodyState>,
    time: Res<Time<Real>>,
) -> Result {
    egui::Window::new("phasefluid inspector")
        .default_pos([10.0, 10.0])
        .show(contexts.ctx_mut()?, |ui| {
            ui.label(format!("adapter: {}", stats.adapter));
            for e in diag.errors.iter().chain(diag.warnings.iter()).take(4) {
                ui.colored_label(egui::Color32::from_rgb(230, 120, 80), e);
            }
            ui.collapsing("view", |ui| {
                let mut current = view.view;
                for (kind, label) in FluidViewKind::ALL {
                    ui.radio_value(&mut current, kind, label);
                }
                if current != view.view {
                    view.view = current;
                }
                if view.view == FluidViewKind::Temperature {
                    legend(ui, view.cold, view.hot);
                }
            });
            ui.collapsing("simulation", |ui| {
                ui.checkbox(&mut settings.paused, "paused");
                let mut scale = settings.thermal_time_scale;
                if ui
                    .add(
                        egui::Slider::new(&mut scale, 1.0..=1.0e6)
                            .logarithmic(true)
                            .text("thermal_time_scale"),
                    )
                    .changed()
                {
                    settings.thermal_time_scale = scale;
                }
                let mut alpha = settings.flip_alpha;
                if ui
                    .add(egui::Slider::new(&mut alpha, 0.0..=1.0).text("FLIP ratio α"))
                    .changed()
                {
                    settings.flip_alpha = alpha;
                }
                ui.label("optional stages:");
                let mut dc = settings.density_correction;
                if ui.checkbox(&mut dc, "position correction").changed() {
                    settings.density_correction = dc;
                }
                let mut heat = settings.heat_transfer;
                if ui
                    .checkbox(&mut heat, "heat transfer and phase change")
                    .changed()
                {
                    settings.heat_transfer = heat;
                }
                ui.label("(each runs only when the scene needs it: heat with a temperature difference or an emitter, rigid with dynamic ice)");
            });
            ui.collapsing("heat emitters", |ui| {
                if emitters.is_empty() {
                    ui.label("none");
                }
                for (i, mut e) in emitters.iter_mut().enumerate() {
                    ui.horizontal(|ui| {
                        let mut on = e.enabled;
                        if ui.checkbox(&mut on, format!("#{i}")).changed() {
                            e.enabled = on;
                        }
                        match e.output {
                            HeatOutput::Temperature(t) => {
                                let mut c = t - 273.15;
                                if ui
                                    .add(egui::Slider::new(&mut c, -60.0..=1000.0).text("°C"))
                                    .changed()
                                {
                                    e.output = HeatOutput::Temperature(c + 273.15);
                                }
                            }
                            HeatOutput::Power(w) => {
                                let mut w2 = w;
                                if ui
                                    .add(egui::Slider::new(&mut w2, -5000.0..=5000.0).text("W"))
                                    .changed()
                                {
                                    e.output = HeatOutput::Power(w2);
                                }
                            }
                        }
                    });
                }
            });
            let Some(row) = stats.latest.as_ref() else {
                ui.label("waiting for the GPU…");
                return;
            };
            ui.separator();
            ui.label(format!(
                "step {}  t = {:.3} s  ({} substeps{})",
                row.step,
                row.time,
                row.substeps,
                if row.cfl_clamped { ", CFL-limited" } else { "" }
            ));
            egui::Grid::new("phases").striped(true).show(ui, |ui| {
                ui.label("phase");
                ui.label("particles");
                ui.label("mass, kg");
                ui.label("mean T, °C");
                ui.end_row();
                ui.label("liquid");
                ui.label(row.liquid.to_string());
                ui.label(format!("{:.4}", row.liquid_mass()));
                ui.label(format!("{:.2}", row.mean_temp_liquid - 273.15));
                ui.end_row();
                ui.label("ice");
                ui.label(row.solid.to_string());
                ui.label(format!("{:.4}", row.solid_mass()));
                ui.label(if row.solid > 0 {
                    format!("{:.2}", row.mean_temp_solid - 273.15)
                } else {
                    "–".into()
                });
                ui.end_row();
                ui.label("gas");
                ui.label(row.gas.to_string());
                ui.label(format!("{:.3e}", row.gas_mass()));
                ui.label("–");
                ui.end_row();
                if row.bubbles > 0 {
                    ui.label("large bubbles (cells)");
                    ui.label(row.bubbles.to_string());
                    ui.label(row.bubble_cells.to_string());
                    ui.label("–");
                    ui.end_row();
                }
                if row.subgrid_bubbles > 0 {
                    ui.label(format!(
                        "sub-grid bubbles, rising {:.2} m/s",
                        row.subgrid_rise
                    ));
                    ui.label(row.subgrid_bubbles.to_string());
                    ui.label("–");
                    ui.label("–");
                    ui.end_row();
                }
                if row.burst > 0 {
                    ui.label("burst at the surface");
                    ui.label(row.burst.to_string());
                    ui.label(format!("{:.3e}", row.burst_mass()));
                    ui.end_row();
                }
                if row.outflow > 0 {
                    ui.label("left by open walls");
                    ui.label(row.outflow.to_string());
                    ui.end_row();
                }
            });
            if let Some(b) = &row.gas_books {
                let (pa, pv) = b.pending();
                ui.label(format!(
                    "air: {:.2} mg dissolved, {:.2} mg released ({:.2} mg waiting at no site)",
                    b.dissolved * 1e6,
                    b.released_air() * 1e6,
                    pa * 1e6
                ));
                ui.label(format!(
                    "vapour: {:.3} g made ({:.3} g waiting, {:.3} g condensed back); {}",
                    b.released_vapour() * 1e3,
                    pv * 1e3,
                    b.condensed() * 1e3,
                    if b.boiling > 0 {
                        format!("boiling ({} particles)", b.boiling)
                    } else {
                        "not boiling".into()
                    }
                ));
                ui.label(format!("seed pool: {} of {} slots used", b.seeded, b.pool));
            }
            for b in bodies.iter() {
                ui.label(format!(
                    "ice body {}: {:.4} kg, {} particles, at ({:.3}, {:.3}, {:.3})",
                    b.slot, b.mass, b.particles, b.center.x, b.center.y, b.center.z
                ));
            }
            ui.separator();
            if stats.gpu_timestamps && !row.stage_ms.is_empty() {
                ui.label("GPU time per stage (timestamp queries), ms");
                egui::Grid::new("stages").striped(true).show(ui, |ui| {
                    for (name, ms) in row.stage_names.iter().zip(row.stage_ms.iter()) {
                        if *ms > 0.0 {
                            ui.label(*name);
                            ui.label(format!("{ms:.3}"));
                            ui.end_row();
                        }
                    }
                    ui.label("total");
                    ui.label(format!("{:.3}", row.stage_ms.iter().sum::<f32>()));
                    ui.end_row();
                });
            } else {
                ui.label(format!(
                    "no GPU timestamp queries on this device: CPU-side frame time {:.2} ms",
                    time.delta_secs() * 1e3
                ));
            }
            if let Some(s) = surface {
                let ms = |v: Option<f32>| v.map_or("n/a".to_string(), |m| format!("{m:.3} ms"));
                ui.label(format!(
                    "surface: {} liquid + {} ice triangles{}, extract {}, draw {}",
                    s.liquid_triangles,
                    s.ice_triangles,
                    if s.truncated { " (truncated)" } else { "" },
                    ms(s.extract_ms),
                    ms(s.draw_ms)
                ));
            }
        });
    Ok(())
}

/// The temperature colour map as a bar, with its end temperatures.
pub fn legend(ui: &mut egui::Ui, cold: f32, hot: f32) {
    let (rect, _) = ui.allocate_exact_size(egui::vec2(200.0, 14.0), egui::Sense::hover());
    let painter = ui.painter();
    let n = 32;
    for i in 0..n {
        let u = (i as f32 + 0.5) / n as f32;
        let [r, g, b] = ParticleColor::temperature_ramp(u);
        let c = egui::Color32::from(egui::Rgba::from_rgb(r, g, b));
        let x0 = rect.left() + rect.width() * i as f32 / n as f32;
        let x1 = rect.left() + rect.width() * (i + 1) as f32 / n as f32;
        painter.rect_filled(
            egui::Rect::from_min_max(egui::pos2(x0, rect.top()), egui::pos2(x1, rect.bottom())),
            0.0,
            c,
        );
    }
    ui.horizontal(|ui| {
        ui.label(format!("{:.0} °C", cold - 273.15));
        ui.add_space(120.0);
        ui.label(format!("{:.0} °C", hot - 273.15));
    });
}
