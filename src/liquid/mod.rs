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
        stats::RecentSolves,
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
    /// While gas is present and `adaptive_gas_budget` is on: the least pressure budget
    /// (`pressure_iterations`) and the read-back counts `(step, iterations)` of the newest
    /// steps, oldest first (unused slots are step 0), for [`gas_budget`].
    pub adaptive: Option<(u32, [(u32, u32); BUDGET_WINDOW as usize + 4])>,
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
    recent: Res<RecentSolves>,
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
    let adaptive = (active.gas_present && settings.adaptive_gas_budget).then(|| {
        let mut counts = [(0u32, 0u32); BUDGET_WINDOW as usize + 4];
        let skip = recent.0.len().saturating_sub(counts.len());
        for (slot, &row) in counts.iter_mut().zip(recent.0.iter().skip(skip)) {
            *slot = row;
        }
        (settings.pressure_iterations, counts)
    });
    *frame = LiquidFrame {
        iterations: (pressure, settings.density_iterations),
        adaptive,
        density_correction: settings.density_correction,
        correct_every_substep: settings.correct_every_substep,
        density_passes: settings.density_passes,
        warm_start: settings.pressure_warm_start,
    };
}

/// Steps between a step and the newest read-back count its gas budget is set from. A
/// statistics row comes back one or two frames after its step is recorded, and one frame
/// later again where rendering is pipelined.
pub const BUDGET_LAG: u32 = 4;
/// Steps of read-back counts the gas budget looks at.
pub const BUDGET_WINDOW: u32 = 8;

/// The pressure budget of step `step` while gas is present (`adaptive_gas_budget`): twice
/// the most iterations of steps `step - BUDGET_LAG - BUDGET_WINDOW + 1 ..= step -
/// BUDGET_LAG` plus 10, within `floor..=cap`; the whole `cap` while the count of step `step
/// - BUDGET_LAG` is not among `recent`. The margin covers a count that doubles within the
/// lag; a step that needs more ends unconverged and raises the budgets after it. Only step
/// numbers decide which counts are used, never when they arrived, so where every count is
/// back in time two runs record the same budgets.
pub fn gas_budget(recent: &[(u32, u32)], step: u32, floor: u32, cap: u32) -> u32 {
    let Some(newest) = step.checked_sub(BUDGET_LAG).filter(|&s| s > 0) else {
        return cap;
    };
    if !recent.iter().any(|&(s, _)| s == newest) {
        return cap;
    }
    let most = recent
        .iter()
        .filter(|&&(s, _)| s <= newest && s + BUDGET_WINDOW > newest)
        .map(|&(_, n)| n)
        .max()
        .unwrap_or(cap);
    most.saturating_mul(2)
        .saturating_add(10)
        .clamp(floor.min(cap), cap)
}

fn prepare_liquid(frame: Res<LiquidFrame>, gpu: Res<FluidGpu>, mut plan: ResMut<LiquidPlan>) {
    let mut iterations = frame.iterations;
    if let Some((floor, recent)) = &frame.adaptive {
        // gpu.steps() is the step this frame records (the core's Prepare ran before)
        iterations.0 = gas_budget(recent, gpu.steps(), *floor, iterations.0);
    }
    *plan = LiquidPlan {
        iterations,
        density_correction: frame.density_correction,
        correct_every_substep: frame.correct_every_substep,
        density_passes: frame.density_passes,
        warm_start: frame.warm_start,
        layers: gpu.params().walls[2],
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gas_budget_follows_the_counts_of_its_window() {
        // no count back yet, or not the lagged step's: the whole budget
        assert_eq!(gas_budget(&[], 9, 20, 200), 200);
        assert_eq!(gas_budget(&[(3, 5), (4, 6)], 9, 20, 200), 200);
        assert_eq!(gas_budget(&[(1, 5)], BUDGET_LAG, 20, 200), 200);
        // twice the most of steps 1..=8 for step 12, plus 10; step 9 is not looked at yet
        let recent: Vec<(u32, u32)> = (1..=9).map(|s| (s, if s == 9 { 90 } else { s })).collect();
        assert_eq!(gas_budget(&recent, 8 + BUDGET_LAG, 1, 200), 2 * 8 + 10);
        // the floor and the cap bound it
        assert_eq!(gas_budget(&recent, 8 + BUDGET_LAG, 40, 200), 40);
        assert_eq!(gas_budget(&recent, 9 + BUDGET_LAG, 20, 150), 150);
        // a step that ran out of budget raises the next ones: 28 -> 66
        let capped = [(5, 2), (6, 28)];
        assert_eq!(gas_budget(&capped, 6 + BUDGET_LAG, 20, 200), 66);
        // a count older than the window is forgotten
        let old = [(1, 100), (1 + BUDGET_WINDOW, 3)];
        assert_eq!(gas_budget(&old, 1 + BUDGET_WINDOW + BUDGET_LAG, 1, 200), 16);
    }
}
