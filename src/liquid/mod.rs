//! The liquid: FLIP/PIC on a MAC grid (α = `flip_alpha`), the ghost-fluid pressure
//! projection with the shared CG ([`crate::solver`]), velocity extrapolation, RK2
//! advection, open and closed walls, and position correction by implicit density projection.
//!
//! [`LiquidPlugin`] registers the stages in [`stages`]; its frame data is
//! [`LiquidFrame`] (main world, extracted) and [`LiquidPlan`] (render world).

pub mod stages;

use bevy::{
    prelude::*,
    render::{
        Render, RenderApp, RenderSystems,
        extract_resource::{ExtractResource, ExtractResourcePlugin},
    },
};

use crate::{
    FluidSystems,
    settings::PhaseFluidSettings,
    sim::{
        gpu::{FluidGpu, FluidRenderSystems},
        registry::RegistryAppExt,
    },
};

/// The liquid feature (FLIP, pressure, extrapolation, advection, walls, position
/// correction). Part of [`crate::PhaseFluidPlugins`].
#[derive(Default)]
pub struct LiquidPlugin;

impl Plugin for LiquidPlugin {
    fn build(&self, app: &mut App) {
        stages::register(&mut app.fluid_registry());
        app.init_resource::<LiquidFrame>()
            .add_plugins(ExtractResourcePlugin::<LiquidFrame>::default())
            .add_systems(
                PostUpdate,
                publish_liquid
                    .in_set(FluidSystems::Publish)
                    .after(crate::sim::publish_frame),
            );
        if let Some(render_app) = app.get_sub_app_mut(RenderApp) {
            render_app.init_resource::<LiquidPlan>().add_systems(
                Render,
                prepare_liquid
                    .in_set(FluidRenderSystems::PrepareFeatures)
                    .in_set(RenderSystems::PrepareResources),
            );
        }
    }
}

/// What the main world hands the liquid's stages each frame.
#[derive(Resource, Clone, Copy, Debug, Default, ExtractResource)]
pub struct LiquidFrame {
    /// CG budgets (pressure, density).
    pub iterations: (u32, u32),
    /// Position correction enabled.
    pub density_correction: bool,
    /// The correction runs after every substep, not once a frame.
    pub correct_every_substep: bool,
    /// Passes of the correction each time it runs.
    pub density_passes: u32,
    /// The pressure solve starts from the last substep's pressure.
    pub warm_start: bool,
}

/// What the liquid's stages record this frame (render world).
#[derive(Resource, Clone, Copy, Debug, Default)]
pub struct LiquidPlan {
    /// CG budgets (pressure, density).
    pub iterations: (u32, u32),
    /// Position correction enabled.
    pub density_correction: bool,
    /// The correction runs after every substep, not once a frame.
    pub correct_every_substep: bool,
    /// Passes of the correction each time it runs.
    pub density_passes: u32,
    /// The pressure solve starts from the last substep's pressure.
    pub warm_start: bool,
    /// Velocity extrapolation layers.
    pub layers: u32,
}

fn publish_liquid(
    settings: Res<PhaseFluidSettings>,
    active: Res<crate::sim::ActiveDomain>,
    mut frame: ResMut<LiquidFrame>,
) {
    // with gas the 1000:1 density ratio needs a larger budget (converged iterations
    // dispatch nothing, so a budget it does not use costs only empty dispatches)
    let pressure = if active.gas_present {
        settings
            .pressure_iterations
            .max(settings.gas_pressure_iterations)
    } else {
        settings.pressure_iterations
    };
    *frame = LiquidFrame {
        iterations: (pressure, settings.density_iterations),
        density_correction: settings.density_correction,
        correct_every_substep: settings.correct_every_substep,
        density_passes: settings.density_passes,
        warm_start: settings.pressure_warm_start,
    };
}

fn prepare_liquid(frame: Res<LiquidFrame>, gpu: Res<FluidGpu>, mut plan: ResMut<LiquidPlan>) {
    *plan = LiquidPlan {
        iterations: frame.iterations,
        density_correction: frame.density_correction,
        correct_every_substep: frame.correct_every_substep,
        density_passes: frame.density_passes,
        warm_start: frame.warm_start,
        layers: gpu.params().walls[2],
    };
}
