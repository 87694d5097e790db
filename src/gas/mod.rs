//! The gas: bubbles as a second phase of the flow (MultiFLIP, Boyd and Bridson 2012, as the
//! paper's §3.1 and §5.1 use it), and bubbles that burst when they reach free air.
//!
//! What this feature adds, and where:
//! - gas particles ([`crate::domain::SpawnPhase::Gas`], scene bodies `GasBox`/`GasSphere`), on
//!   the liquid's lattice at [`crate::domain::Materials::gas_density`]. There are no particles
//!   for free air: a cell with no particle is free air at p = 0.
//! - the two-phase flow lives in the liquid's kernels, since it is one solve: the gas has its
//!   own velocity field (the `p2g` splat's gas accumulators), blended with the liquid's by the
//!   liquid fraction of each face from the liquid–gas level set; the pressure projection
//!   weighs each face by 1/ρ of its blended density (ghost-fluid treatment of the density
//!   jump); position correction holds the two phases' joint density.
//! - the `burst` stage ([`stages`]): a flood fill from the free air through gas cells, on the
//!   GPU, and the removal of the gas of every bubble it reaches (counted as `burst`, never
//!   lost).
//!
//! The stage is culled until the scene has spawned gas. A scene without gas solves exactly
//! what it did before this feature: every gas term is zero there and the kernels take the
//! liquid's path (bit for bit; see `scripts/same-state.sh`).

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
    sim::{
        ActiveDomain,
        gpu::{FluidGpu, FluidRenderSystems},
        registry::RegistryAppExt,
    },
};

/// The gas feature (bubbles and their bursting). Part of [`crate::PhaseFluidPlugins`].
#[derive(Default)]
pub struct GasPlugin;

impl Plugin for GasPlugin {
    fn build(&self, app: &mut App) {
        stages::register(&mut app.fluid_registry());
        app.init_resource::<GasFrame>()
            .add_plugins(ExtractResourcePlugin::<GasFrame>::default())
            .add_systems(
                PostUpdate,
                publish_gas
                    .in_set(FluidSystems::Publish)
                    .after(crate::sim::publish_frame),
            );
        if let Some(render_app) = app.get_sub_app_mut(RenderApp) {
            render_app.init_resource::<GasPlan>().add_systems(
                Render,
                prepare_gas
                    .in_set(FluidRenderSystems::PrepareFeatures)
                    .in_set(RenderSystems::PrepareResources),
            );
        }
    }
}

/// What the main world hands the gas stage each frame.
#[derive(Resource, Clone, Copy, Debug, Default, ExtractResource)]
pub struct GasFrame {
    /// The domain holds gas (some was spawned in this generation), or culling is off.
    pub active: bool,
}

/// What the gas stage records this frame (render world).
#[derive(Resource, Clone, Copy, Debug, Default)]
pub struct GasPlan {
    /// Record the gas's kernels (its splat, its blend, separation and bursting).
    pub active: bool,
}

fn publish_gas(
    active: Res<ActiveDomain>,
    settings: Res<crate::settings::PhaseFluidSettings>,
    mut frame: ResMut<GasFrame>,
) {
    *frame = GasFrame {
        // `cull_idle_stages = false` runs it regardless, as it does every optional stage
        active: active.gas_present || !settings.cull_idle_stages,
    };
}

fn prepare_gas(frame: Res<GasFrame>, gpu: Res<FluidGpu>, mut plan: ResMut<GasPlan>) {
    *plan = GasPlan {
        active: frame.active && gpu.plan.run && gpu.plan.substeps > 0,
    };
}
