//! The core of the simulation ([`CorePlugin`]): the domain, the particles and their counting
//! sort, spawning, the frame handed to the render world, statistics and readback, and the
//! [`registry`] the features register their shaders, kernels and stages into.
//!
//! Main world, `PostUpdate`, in [`FluidSystems`] order: configure (validate the domain,
//! rebuild on change) → spawn (plan spawners, then the features' bodies) → publish (the
//! core's frame, then each feature's). Render world: extract → prepare (buffers, uploads,
//! the frame plan; then each feature's plan) → dispatch (the registered stages in order, in
//! the `RenderGraph` schedule) → readback.

pub mod domain;
mod frame;
pub mod gpu;
mod readback;
pub mod registry;
mod spawn;
pub mod stages;
pub mod stats;

use bevy::{prelude::*, render::RenderApp};
use std::sync::Arc;

use crate::{FluidSystems, settings::PhaseFluidSettings};
use domain::FluidDomain;
use gpu::{FluidFrame, FluidShared, pipelines::ReflectedLayouts};
use registry::{FluidRegistry, Registry, RegistryAppExt};

pub use frame::{FLAG_SUBGRID, gpu_params, gpu_thermal};
pub(crate) use frame::{configure_domain, publish_frame};
pub(crate) use readback::ReadbackBuffers;
pub use spawn::FluidSpawnerState;
pub(crate) use spawn::{PendingSpawns, plan_one, plan_spawns};

/// The core plugin: domain, particles, sort, spawning, statistics and readback, and the
/// shared solver. Every feature needs it; [`crate::PhaseFluidPlugins`] adds it first.
#[derive(Default, Clone)]
pub struct CorePlugin {
    /// Initial settings (used only if the app has no [`PhaseFluidSettings`] yet).
    pub settings: Option<PhaseFluidSettings>,
}

/// The core's and the shared solver's shaders, kernels and stages.
pub(crate) fn register_core(r: &mut FluidRegistry) {
    r.features.push("core");
    stages::register(r);
    crate::solver::register(r);
}

impl Plugin for CorePlugin {
    fn build(&self, app: &mut App) {
        if !app.world().contains_resource::<PhaseFluidSettings>() {
            app.insert_resource(self.settings.clone().unwrap_or_default());
        }
        register_core(&mut app.fluid_registry());
        let shared = FluidShared::default();
        app.register_type::<PhaseFluidSettings>()
            .register_type::<FluidDomain>()
            .register_type::<domain::FluidSpawner>()
            .register_type::<FluidSpawnerState>()
            .register_type::<stats::FluidStats>()
            .insert_resource(shared.clone())
            .init_resource::<ActiveDomain>()
            .init_resource::<ParticleLedger>()
            .init_resource::<PendingSpawns>()
            .init_resource::<ReadbackBuffers>()
            .init_resource::<stats::FluidStats>()
            .init_resource::<stats::FluidStatsLog>()
            .init_resource::<stats::RecentSolves>()
            .init_resource::<stats::FluidDumps>()
            .init_resource::<stats::FluidDiagnostics>()
            .init_resource::<FluidFrame>()
            .add_plugins(crate::scene::FluidScenePlugin)
            .configure_sets(
                PostUpdate,
                (
                    FluidSystems::Configure,
                    FluidSystems::Spawn,
                    FluidSystems::Publish,
                )
                    .chain(),
            )
            .add_systems(Startup, readback::setup_readback)
            .add_systems(
                PostUpdate,
                (
                    (configure_domain, crate::plugin::report_disabled_features)
                        .in_set(FluidSystems::Configure),
                    // spawns need the validated domain and its generation
                    plan_spawns.in_set(FluidSystems::Spawn),
                    // the frame carries this frame's spawns
                    publish_frame.in_set(FluidSystems::Publish),
                ),
            );
        gpu::build_render(app, shared);
    }

    fn finish(&self, app: &mut App) {
        // every feature has registered by now: freeze the registry and share it
        let mut reg = app
            .world_mut()
            .remove_resource::<FluidRegistry>()
            .unwrap_or_default();
        reg.freeze();
        let reg = Registry(Arc::new(reg));
        let shaders = gpu::shaders::register(app, &reg);
        let shared = app.world().resource::<FluidShared>().clone();
        let problem = match gpu::layout::reflect(&reg) {
            Err(e) => Some(format!("the shaders do not compose: {e}")),
            Ok(layouts) => {
                let layouts = ReflectedLayouts(Arc::new(layouts));
                let problem = gpu::check_device(app, &layouts, &shared);
                app.insert_resource(layouts.clone());
                if let Some(render_app) = app.get_sub_app_mut(RenderApp) {
                    render_app
                        .insert_resource(layouts)
                        .insert_resource(shaders)
                        .insert_resource(reg.clone());
                }
                problem
            }
        };
        app.insert_resource(reg);
        if let Some(p) = problem {
            let msg = format!("phasefluid is disabled: {p}");
            error!("{msg}");
            if let Ok(mut s) = shared.0.lock() {
                s.disabled = Some(msg.clone());
            }
            app.world_mut()
                .resource_mut::<stats::FluidDiagnostics>()
                .errors
                .push(msg);
        }
    }
}

/// The domain being simulated, as validated.
#[derive(Resource, Default, Debug)]
pub struct ActiveDomain {
    /// Entity holding the [`FluidDomain`].
    pub entity: Option<Entity>,
    /// The validated domain and its minimum corner.
    pub domain: Option<(FluidDomain, Vec3)>,
    /// Bumped whenever the domain is rebuilt (particles are cleared).
    pub generation: u64,
    /// Some matter was spawned at a temperature other than the air's, or as ice, so the
    /// heat stage has work.
    pub thermal_needed: bool,
    /// Some gas was spawned in this generation, so the gas stages have work.
    pub gas_present: bool,
    /// Ice bodies by GPU slot (the ice feature's): the entity and whether it is dynamic.
    pub bodies: Vec<(Entity, bool)>,
    /// Slot of the [`FrozenIce`](crate::ice::FrozenIce) body, once reserved.
    pub frozen_slot: Option<u32>,
    /// Spawners planned so far in this generation (the next one's serial).
    pub spawners_seen: u32,
}

/// Particle bookkeeping on the CPU, exact: the CPU decides every spawn's size.
#[derive(Resource, Default, Debug, Clone, Copy, Reflect)]
#[reflect(Resource)]
pub struct ParticleLedger {
    /// Particles spawned into the domain.
    pub count: u32,
    /// Capacity of the domain.
    pub capacity: u32,
    /// Particles refused because the domain was full.
    pub rejected: u64,
}
