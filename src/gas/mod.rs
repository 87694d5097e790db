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
//! - [`GasInjector`]: bubbles released at a rate from a region (a component and a scene body).
//! - dissolved air and boiling ([`boiling`], `materials.boiling`): the `release` stage, after
//!   the heat stage, releases gas by Henry's law and turns liquid above the boiling point into
//!   vapour, and seeds gas particles at nucleation sites into a pool of slots reserved here.
//! - sub-grid bubbles ([`subgrid`], `materials.subgrid_bubbles`): gas alone in the liquid
//!   leaves the grid and rises under buoyancy and drag, with the IISPH pressure between the
//!   bubbles (the `subgrid` stage, each substep before the pressure), and joins the grid's gas
//!   again where it meets a large bubble.
//!
//! The stages are culled until the scene has spawned gas (or can release some). A scene without gas solves exactly
//! what it did before this feature: every gas term is zero there and the kernels take the
//! liquid's path (bit for bit; see `scripts/same-state.sh`).

pub mod boiling;
pub mod injector;
pub mod stages;
pub mod subgrid;

pub use injector::{GasInjector, InjectorRegion};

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
            .init_resource::<SeedPool>()
            .register_type::<GasInjector>()
            .add_plugins(ExtractResourcePlugin::<GasFrame>::default())
            .add_systems(
                PostUpdate,
                (
                    injector::sync_injectors.in_set(FluidSystems::Configure),
                    reserve_seed_pool
                        .in_set(FluidSystems::Spawn)
                        .after(crate::sim::plan_spawns),
                    publish_gas
                        .in_set(FluidSystems::Publish)
                        .after(crate::sim::publish_frame),
                ),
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
    /// The domain holds gas (some was spawned in this generation, or it may release some),
    /// or culling is off.
    pub active: bool,
    /// The gas kernels are wanted: `active`, or a [`GasInjector`] exists (enabled or not),
    /// so an injector's first gas does not wait for their compilation
    /// ([`crate::sim::registry::FluidRegistry::add_kernels_on_demand`]).
    pub compile: bool,
    /// The release stage's constants, when the domain's liquid has dissolved gas or boils.
    pub release: Option<boiling::GpuBoiling>,
    /// The sub-grid bubbles' constants, when the domain has them.
    pub subgrid: Option<subgrid::GpuSubgrid>,
}

/// What the gas stage records this frame (render world).
#[derive(Resource, Clone, Copy, Debug, Default)]
pub struct GasPlan {
    /// Record the gas's kernels (its splat, its blend, separation and bursting).
    pub active: bool,
    /// Record the release stage (dissolved gas, boiling, seeding).
    pub release: bool,
    /// Record the sub-grid bubbles' kernels.
    pub subgrid: bool,
    /// IISPH iterations between the sub-grid bubbles, each substep (0: none recorded).
    pub subgrid_iterations: u32,
}

/// The slots reserved for seeded gas particles in this domain generation (main world).
#[derive(Resource, Clone, Copy, Debug, Default)]
pub struct SeedPool {
    /// Domain generation the pool belongs to.
    pub generation: u64,
    /// First slot and length (length 0: none reserved).
    pub slots: (u32, u32),
    /// Reserved (or found impossible) in this generation.
    pub done: bool,
}

/// Reserve the seed pool of a domain whose liquid can release gas, once its first matter is
/// planned: a spawn of free slots (`PHASE_FREE`) that the release stage fills with gas.
fn reserve_seed_pool(
    mut active: ResMut<ActiveDomain>,
    mut ledger: ResMut<crate::sim::ParticleLedger>,
    mut pending: ResMut<crate::sim::PendingSpawns>,
    mut diag: ResMut<crate::sim::stats::FluidDiagnostics>,
    mut pool: ResMut<SeedPool>,
) {
    if pool.generation != active.generation {
        *pool = SeedPool {
            generation: active.generation,
            ..default()
        };
    }
    let Some((b, origin, size)) = active
        .domain
        .as_ref()
        .and_then(|(d, o)| d.materials.boiling.map(|b| (b, *o, d.size)))
    else {
        return;
    };
    // liquid that can release gas makes the gas's stages needed
    active.gas_present = true;
    if pool.done || ledger.count == 0 {
        return;
    }
    pool.done = true;
    let len = b.pool_size(ledger.capacity, ledger.capacity - ledger.count);
    if len == 0 {
        diag.warn(format!(
            "materials.boiling: no capacity is left for the seed pool (capacity {}); released gas \
             stays dissolved in its cells until slots are free: raise FluidDomain::capacity",
            ledger.capacity
        ));
        return;
    }
    let hi = origin + size;
    let cmd = crate::sim::gpu::buffers::GpuSpawn {
        a: [origin.x, origin.y, origin.z, b.boiling_point],
        b: [hi.x, hi.y, hi.z, 0.0],
        vel: [0.0, 0.0, 0.0, 0.0],
        // a random box (the positions are never used), phase PHASE_FREE
        info: [2, ledger.count, len, 0],
        lat: [len, 1, 1, 0],
        extra: [PHASE_FREE, 0, 0, 0],
    };
    pool.slots = (ledger.count, len);
    ledger.count += len;
    pending.0.push(crate::sim::gpu::buffers::SpawnCmd {
        gpu: cmd,
        mask: None,
    });
}

/// `PHASE_FREE` in common.wgsl: a slot of the seed pool not yet holding gas.
pub const PHASE_FREE: u32 = 17;

fn publish_gas(
    active: Res<ActiveDomain>,
    settings: Res<crate::settings::PhaseFluidSettings>,
    pool: Res<SeedPool>,
    injectors: Query<(), With<GasInjector>>,
    mut frame: ResMut<GasFrame>,
) {
    let release = active.domain.as_ref().and_then(|(d, _)| {
        d.materials.boiling.map(|b| {
            boiling::GpuBoiling::new(
                &b,
                d.gas_particle_mass(),
                pool.slots,
                settings.thermal_time_scale,
            )
        })
    });
    let subgrid = active.domain.as_ref().and_then(|(d, _)| {
        d.materials
            .subgrid_bubbles
            .map(|s| subgrid::GpuSubgrid::new(&s))
    });
    // `cull_idle_stages = false` runs it regardless, as it does every optional stage
    let running = active.gas_present || !settings.cull_idle_stages;
    *frame = GasFrame {
        active: running,
        compile: running || !injectors.is_empty(),
        release,
        subgrid,
    };
}

fn prepare_gas(
    frame: Res<GasFrame>,
    gpu: Res<FluidGpu>,
    queue: Res<bevy::render::renderer::RenderQueue>,
    mut plan: ResMut<GasPlan>,
) {
    let run = frame.active && gpu.plan.run && gpu.plan.substeps > 0;
    if let (Some(b), Some(bufs)) = (frame.release.as_ref(), gpu.buffers()) {
        queue.write_buffer(&bufs.boiling, 0, bytemuck::bytes_of(b));
    }
    if let (Some(s), Some(bufs)) = (frame.subgrid.as_ref(), gpu.buffers()) {
        queue.write_buffer(&bufs.subgrid, 0, bytemuck::bytes_of(s));
    }
    *plan = GasPlan {
        active: run,
        release: run && frame.release.is_some(),
        subgrid: run && frame.subgrid.is_some(),
        subgrid_iterations: frame.subgrid.map_or(0, |s| s.mode[1] as u32),
    };
}
