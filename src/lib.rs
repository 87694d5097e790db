//! # phasefluid
//!
//! Heat-driven solid–liquid–gas fluids for Bevy, after Gao et al., "An efficient heat-based
//! model for solid-liquid-gas phase transition and dynamic interaction" (Graphical Models
//! 2017). Everything per particle and per cell runs in WGSL compute shaders; the CPU only
//! plans and reads back small statistics asynchronously.
//!
//! ```no_run
//! use bevy::prelude::*;
//! use phasefluid::prelude::*;
//!
//! fn setup(mut commands: Commands) {
//!     commands.spawn(FluidDomain::new(Vec3::new(1.0, 0.5, 0.5), 1.0 / 32.0, 200_000));
//!     commands.spawn((FluidSpawner::liquid_box(Vec3::new(0.2, 0.2, 0.25)), Transform::from_xyz(0.2, 0.2, 0.25)));
//! }
//!
//! App::new()
//!     .add_plugins((DefaultPlugins, PhaseFluidPlugin::default()))
//!     .add_systems(Startup, setup)
//!     .run();
//! ```
//!
//! | feature | status |
//! |---|---|
//! | FLIP/PIC liquid (α = 0.95), MAC grid, GPU PCG pressure, CFL substeps | yes |
//! | deterministic particle-to-grid (fixed-point atomics) | yes |
//! | position correction by implicit density projection | yes |
//! | open and closed walls, GPU spawning, capacity clamping | yes |
//! | RON scenes as Bevy assets, headless runner (`phasefluid run/validate/bench`) | yes |
//! | heat transfer (implicit CG), latent-heat melting/freezing, heat emitters, static ice | yes |
//! | ice from meshes (`IceMesh`), frozen liquid collected in a `FrozenIce` body | yes |
//! | dynamic ice rigid bodies (two-way coupling through the pressure solve) | yes (floats ~0.1 too high) |
//! | boiling, bubbles, MultiFLIP gas | not yet |
#![warn(missing_docs)]

pub mod domain;
pub mod gpu;
pub mod headless;
#[cfg(feature = "inspector")]
pub mod inspector;
pub mod mesh;
pub mod render;
pub mod scene;
pub mod settings;
pub mod sim;
pub mod stats;
pub mod validate;

use bevy::{
    prelude::*,
    render::{RenderApp, renderer::RenderDevice},
};

use gpu::{FluidFrame, FluidShared, pipelines::STORAGE_BUFFERS_PER_STAGE};

/// The types a game needs.
pub mod prelude {
    pub use crate::{
        FluidSystems, PhaseFluidPlugin,
        domain::{
            EmitterRegion, FluidDomain, FluidSpawner, HeatEmitter, HeatOutput, IceBody,
            IceBodyState, IceMotion, Materials, SpawnMode, SpawnPhase, SpawnShape, WallKind,
            WallSide, Walls,
        },
        render::{
            FluidParticleRenderPlugin, FluidParticleView, FluidSurfaceRenderPlugin,
            FluidSurfaceSettings, FluidSurfaceStats, FluidSurfaceView, ParticleColor, SurfaceMode,
        },
        scene::{FluidScene, FluidSceneRoot},
        settings::PhaseFluidSettings,
        stats::{FluidDiagnostics, FluidStats},
    };
}

/// Main-world system sets, run in `PostUpdate` in this order.
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FluidSystems {
    /// Validate the domain and settings; rebuild the GPU state when the domain changes.
    Configure,
    /// Turn [`domain::FluidSpawner`]s into GPU spawn commands.
    Spawn,
    /// Hand the frame (parameters, spawns) to the render world for extraction.
    Publish,
}

/// The plugin. `app.add_plugins(PhaseFluidPlugin::default())`; the settings are also a
/// resource ([`settings::PhaseFluidSettings`]) that may change at run time.
#[derive(Default, Clone)]
pub struct PhaseFluidPlugin {
    /// Initial settings (ignored if the app already has the resource).
    pub settings: settings::PhaseFluidSettings,
}

impl Plugin for PhaseFluidPlugin {
    fn build(&self, app: &mut App) {
        let shared = FluidShared::default();
        if !app
            .world()
            .contains_resource::<settings::PhaseFluidSettings>()
        {
            app.insert_resource(self.settings.clone());
        }
        app.register_type::<settings::PhaseFluidSettings>()
            .register_type::<domain::FluidDomain>()
            .register_type::<domain::FluidSpawner>()
            .register_type::<domain::HeatEmitter>()
            .register_type::<domain::IceBody>()
            .register_type::<domain::IceBodyState>()
            .register_type::<sim::FluidSpawnerState>()
            .register_type::<stats::FluidStats>()
            .insert_resource(shared.clone())
            .init_resource::<sim::ActiveDomain>()
            .init_resource::<sim::ParticleLedger>()
            .init_resource::<sim::PendingSpawns>()
            .init_resource::<sim::PendingBodies>()
            .init_resource::<sim::ReadbackBuffers>()
            .init_resource::<stats::FluidStats>()
            .init_resource::<stats::FluidStatsLog>()
            .init_resource::<stats::FluidDumps>()
            .init_resource::<stats::FluidDiagnostics>()
            .init_resource::<FluidFrame>()
            .add_plugins(scene::FluidScenePlugin)
            .configure_sets(
                PostUpdate,
                (
                    FluidSystems::Configure,
                    FluidSystems::Spawn,
                    FluidSystems::Publish,
                )
                    .chain(),
            )
            .add_systems(Startup, sim::setup_readback)
            .add_systems(
                PostUpdate,
                (
                    sim::configure_domain.in_set(FluidSystems::Configure),
                    // spawns need the validated domain and its generation
                    (
                        sim::plan_spawns,
                        sim::plan_ice_bodies,
                        sim::reserve_frozen_body,
                    )
                        .chain()
                        .in_set(FluidSystems::Spawn),
                    // bodies follow the latest readback
                    sim::write_back_bodies.in_set(FluidSystems::Configure),
                    // the frame carries this frame's spawns
                    sim::publish_frame.in_set(FluidSystems::Publish),
                ),
            );
        gpu::build_render(app, shared);
    }

    fn finish(&self, app: &mut App) {
        let shared = app.world().resource::<FluidShared>().clone();
        let problem = match app
            .get_sub_app(RenderApp)
            .and_then(|r| r.world().get_resource::<RenderDevice>())
        {
            None => Some("no render device (RenderPlugin missing or no GPU adapter)".to_string()),
            Some(device) => {
                let l = device.limits();
                if let Ok(mut s) = shared.0.lock() {
                    s.max_binding = l.max_storage_buffer_binding_size as u64;
                }
                if l.max_storage_buffers_per_shader_stage < STORAGE_BUFFERS_PER_STAGE {
                    Some(format!(
                        "the device binds {} storage buffers per shader stage; phasefluid needs {STORAGE_BUFFERS_PER_STAGE}",
                        l.max_storage_buffers_per_shader_stage
                    ))
                } else if l.max_bind_groups < 4 {
                    Some(format!(
                        "the device has {} bind groups; phasefluid needs 4",
                        l.max_bind_groups
                    ))
                } else if l.max_compute_workgroups_per_dimension < 65_535 {
                    Some(
                        "the device dispatches fewer than 65535 workgroups per dimension"
                            .to_string(),
                    )
                } else {
                    None
                }
            }
        };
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
