//! Render-world half of the plugin: GPU buffers, pipelines, and the compute stages recorded
//! each frame in Bevy 0.19's top-level `RenderGraph` schedule.
//!
//! A frame is: spawn → `max_substeps` × (sort, p2g, classify, forces, pressure,
//! extrapolate, g2p, advect, walls) → correct → stats. Bevy runs a system once per schedule
//! run, but substeps interleave the stages, so one system per frame phase
//! ([`FluidRenderSystems`]) records its stages through the per-stage functions in
//! [`stages`], each with its own WGSL file and its own timed compute pass. The substep count
//! and the CG convergence are decided on the GPU, through indirect dispatch arguments.

pub mod buffers;
pub mod pipelines;
pub mod shaders;
pub mod stages;

use bevy::{
    prelude::*,
    render::{
        Extract, ExtractSchedule, Render, RenderApp, RenderStartup, RenderSystems,
        render_asset::RenderAssets,
        render_resource::*,
        renderer::{RenderAdapterInfo, RenderDevice, RenderQueue},
        storage::{GpuShaderBuffer, ShaderBuffer},
    },
};
use std::sync::{Arc, Mutex};

use buffers::{
    FluidBuffers, GpuEmitter, GpuParams, GpuSpawn, GpuThermal, MAX_EMITTERS, MAX_SPAWNS_PER_FRAME,
};
use pipelines::FluidPipelines;

/// What the main world hands the render world each frame.
#[derive(Resource, Clone, Default)]
pub struct FluidFrame {
    /// Increments every main-world update.
    pub frame_id: u64,
    /// Increments whenever the domain is (re)created; buffers are rebuilt on change.
    pub generation: u64,
    /// Parameters of the active domain (`None`: nothing to simulate).
    pub params: Option<GpuParams>,
    /// Spawn commands issued this frame.
    pub spawns: Vec<buffers::SpawnCmd>,
    /// Simulate this frame.
    pub run: bool,
    /// Density correction enabled.
    pub density_correction: bool,
    /// CG budgets (pressure, density).
    pub iterations: (u32, u32),
    /// Dump particles every K steps (0 = never).
    pub dump_every: u32,
    /// Read-back buffer for statistics.
    pub stats: Handle<ShaderBuffer>,
    /// Read-back buffer for particle dumps.
    pub dump: Option<Handle<ShaderBuffer>>,
    /// Thermal constants.
    pub thermal: GpuThermal,
    /// Enabled heat emitters.
    pub emitters: Vec<GpuEmitter>,
    /// Run the heat stage (some temperature differs, an emitter or ice exists).
    pub heat: bool,
    /// CG budget of the heat solve.
    pub heat_iterations: u32,
    /// Heat substeps this frame (`thermal.phase[3]` is one substep's step).
    pub heat_substeps: u32,
    /// Initial states of ice bodies created this frame, by slot.
    pub body_writes: Vec<(u32, buffers::GpuBody)>,
    /// Run the rigid-body stage (some ice body exists).
    pub rigid: bool,
    /// Couple dynamic ice bodies to the pressure solve (some ice body is dynamic).
    pub coupled: bool,
    /// Scan for NaN/Inf after every stage.
    pub check_finite: bool,
}

/// State shared between the two worlds (adapter, timestamp support, GPU-side failures).
#[derive(Resource, Clone, Default)]
pub struct FluidShared(pub Arc<Mutex<SharedInfo>>);

/// See [`FluidShared`].
#[derive(Clone, Debug, Default)]
pub struct SharedInfo {
    /// Adapter name.
    pub adapter: String,
    /// The adapter is a CPU (software) implementation, e.g. lavapipe.
    pub software: bool,
    /// Timestamp tick length, ns, when the device has timestamp queries.
    pub timestamp_period_ns: Option<f32>,
    /// Every pipeline compiled.
    pub ready: bool,
    /// A pipeline failed, or the device lacks something: the simulation is disabled.
    pub disabled: Option<String>,
    /// Steps dispatched so far.
    pub steps_dispatched: u32,
    /// Largest storage-buffer binding of the device, bytes.
    pub max_binding: u64,
}

/// Render-world system sets, in order.
#[derive(SystemSet, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FluidRenderSystems {
    /// `Render` schedule, `PrepareResources`: buffers, parameters, spawn uploads.
    Prepare,
    /// `RenderGraph` schedule: record every compute stage of the frame.
    Dispatch,
}

/// Render-world state of the active domain.
#[derive(Resource, Default)]
pub struct FluidGpu {
    buffers: Option<FluidBuffers>,
    group3: Option<BindGroup>,
    group3_has_dump: bool,
    generation: u64,
    last_frame: u64,
    pending: Vec<buffers::SpawnCmd>,
    pending_bodies: Vec<(u32, buffers::GpuBody)>,
    particles: u32,
    steps: u32,
    params: GpuParams,
    /// What this frame's dispatch records.
    plan: FramePlan,
}

impl FluidGpu {
    /// The domain's buffers, once created.
    pub fn buffers(&self) -> Option<&FluidBuffers> {
        self.buffers.as_ref()
    }

    /// Particles in the buffers (after this frame's spawns).
    pub fn particle_count(&self) -> u32 {
        self.params.counts[0]
    }

    /// Cell size, m.
    pub fn cell_size(&self) -> f32 {
        self.params.origin_h[3]
    }

    /// The domain's uniform parameters (grid, counts, materials).
    pub fn params(&self) -> &GpuParams {
        &self.params
    }

    /// Changes whenever the domain's buffers are rebuilt.
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// Steps recorded so far.
    pub fn steps(&self) -> u32 {
        self.steps
    }
}

/// Decided in `Prepare`, recorded in `Dispatch`.
#[derive(Clone, Debug, Default)]
pub struct FramePlan {
    /// Record the frame at all.
    pub run: bool,
    /// Threads of the spawn dispatch (0: no spawn this frame).
    pub spawn_threads: u32,
    /// Substeps recorded.
    pub substeps: u32,
    /// CG budgets.
    pub iterations: (u32, u32),
    /// Density correction.
    pub density_correction: bool,
    /// Dump this frame.
    pub dump: bool,
    /// Extrapolation layers.
    pub layers: u32,
    /// Heat stage with this CG budget (0: skipped).
    pub heat_iterations: u32,
    /// Heat stage repeats (substeps) this frame.
    pub heat_substeps: u32,
    /// Rigid-body stage (some ice body exists).
    pub rigid: bool,
    /// Rigid-fluid coupling in the pressure solve (some ice body is dynamic).
    pub coupled: bool,
    /// NaN/Inf check after every stage.
    pub check_finite: bool,
}

pub(crate) fn build_render(app: &mut App, shared: FluidShared) {
    let shaders = shaders::register(app);
    let Some(render_app) = app.get_sub_app_mut(RenderApp) else {
        return;
    };
    render_app
        .insert_resource(shaders)
        .insert_resource(shared)
        .init_resource::<FluidGpu>()
        .init_resource::<FluidFrame>()
        .add_systems(RenderStartup, (pipelines::queue_pipelines, publish_adapter))
        .add_systems(ExtractSchedule, extract_frame)
        .add_systems(
            Render,
            prepare_fluid
                .in_set(FluidRenderSystems::Prepare)
                .in_set(RenderSystems::PrepareResources),
        );
    stages::add_dispatch(render_app);
}

fn publish_adapter(
    shared: Res<FluidShared>,
    info: Res<RenderAdapterInfo>,
    device: Res<RenderDevice>,
    queue: Res<RenderQueue>,
) {
    if let Ok(mut s) = shared.0.lock() {
        s.adapter = info.name.clone();
        s.software = info.device_type == wgpu::DeviceType::Cpu;
        if device.features().contains(WgpuFeatures::TIMESTAMP_QUERY) {
            s.timestamp_period_ns = Some(queue.get_timestamp_period());
        }
    }
}

fn extract_frame(mut commands: Commands, frame: Extract<Option<Res<FluidFrame>>>) {
    if let Some(frame) = frame.as_ref() {
        commands.insert_resource((**frame).clone());
    }
}

/// Check every pipeline; a failed one disables the simulation with its message.
fn pipelines_ready(cache: &PipelineCache, pipes: &FluidPipelines, shared: &FluidShared) -> bool {
    let mut ready = true;
    for (k, id) in pipes.all() {
        match cache.get_compute_pipeline_state(*id) {
            CachedPipelineState::Ok(_) => {}
            CachedPipelineState::Err(e) => {
                if let Ok(mut s) = shared.0.lock()
                    && s.disabled.is_none()
                {
                    let msg = format!("compute pipeline {k:?} failed to build: {e}");
                    error!("phasefluid: {msg}; the simulation is disabled");
                    s.disabled = Some(msg);
                }
                return false;
            }
            _ => ready = false,
        }
    }
    ready
}

#[allow(clippy::too_many_arguments)]
fn prepare_fluid(
    mut gpu: ResMut<FluidGpu>,
    frame: Res<FluidFrame>,
    device: Res<RenderDevice>,
    queue: Res<RenderQueue>,
    cache: Res<PipelineCache>,
    pipes: Option<Res<FluidPipelines>>,
    shader_buffers: Res<RenderAssets<GpuShaderBuffer>>,
    shared: Res<FluidShared>,
) {
    let gpu = &mut *gpu;
    gpu.plan = FramePlan::default();
    let (Some(pipes), Some(params)) = (pipes, frame.params) else {
        gpu.buffers = None;
        return;
    };
    let (disabled, timestamps) = shared
        .0
        .lock()
        .map(|s| (s.disabled.is_some(), s.timestamp_period_ns.is_some()))
        .unwrap_or((true, false));
    if disabled {
        return;
    }
    if gpu.buffers.is_none() || gpu.generation != frame.generation {
        let layouts = [
            cache.get_bind_group_layout(&pipes.layouts[0]),
            cache.get_bind_group_layout(&pipes.layouts[1]),
            cache.get_bind_group_layout(&pipes.layouts[2]),
        ];
        gpu.buffers = Some(FluidBuffers::new(&device, &layouts, &params, timestamps));
        gpu.group3 = None;
        gpu.generation = frame.generation;
        gpu.pending.clear();
        gpu.pending_bodies.clear();
        gpu.particles = 0;
        gpu.steps = 0;
    }
    if frame.frame_id != gpu.last_frame {
        gpu.last_frame = frame.frame_id;
        gpu.pending.extend(frame.spawns.iter().cloned());
        gpu.pending_bodies.extend(frame.body_writes.iter().copied());
    }
    let Some(bufs) = gpu.buffers.as_ref() else {
        return;
    };
    for (slot, body) in gpu.pending_bodies.drain(..) {
        let size = std::mem::size_of::<buffers::GpuBody>() as u64;
        queue.write_buffer(&bufs.bodies, slot as u64 * size, bytemuck::bytes_of(&body));
    }
    let want_dump = frame.dump.is_some();
    if gpu.group3.is_none() || gpu.group3_has_dump != want_dump {
        let Some(stats) = shader_buffers.get(&frame.stats) else {
            return;
        };
        let dump = frame.dump.as_ref().and_then(|h| shader_buffers.get(h));
        if want_dump && dump.is_none() {
            return;
        }
        let layout = cache.get_bind_group_layout(&pipes.layouts[3]);
        let dump_binding = dump
            .map(|d| d.buffer.as_entire_binding())
            .unwrap_or(stats.buffer.as_entire_binding());
        gpu.group3 = Some(device.create_bind_group(
            "phasefluid/group3",
            &layout,
            &BindGroupEntries::sequential((
                bufs.args.as_entire_binding(),
                stats.buffer.as_entire_binding(),
                dump_binding,
                bufs.spawns.as_entire_binding(),
                bufs.thermal.as_entire_binding(),
                bufs.emitters.as_entire_binding(),
            )),
        ));
        gpu.group3_has_dump = want_dump;
    }
    if !pipelines_ready(&cache, &pipes, &shared) {
        return;
    }
    if let Ok(mut s) = shared.0.lock() {
        s.ready = true;
    }
    // take this frame's spawns (one cursor each, and their masks' words within the
    // buffer's room), lay their threads end to end and their masks after the commands
    let mut take = 0;
    let mut words = 0u32;
    for c in gpu.pending.iter().take(MAX_SPAWNS_PER_FRAME) {
        // each mask word travels with the count of set bits before it
        let w = c.mask.as_ref().map_or(0, |m| 2 * m.len() as u32);
        if take > 0 && words + w > buffers::MAX_MASK_WORDS {
            break;
        }
        words += w;
        take += 1;
    }
    let mut spawns: Vec<GpuSpawn> = Vec::with_capacity(take);
    let mut mask_words: Vec<u32> = Vec::new();
    let mut threads = 0u32;
    for mut c in gpu.pending.drain(..take) {
        c.gpu.info[3] = threads;
        threads += c.gpu.threads();
        gpu.particles += c.gpu.count();
        if let Some(m) = c.mask.as_ref() {
            c.gpu.extra[2] = mask_words.len() as u32;
            let mut before = 0u32;
            for &word in m.iter() {
                mask_words.extend([word, before]);
                before += word.count_ones();
            }
        }
        spawns.push(c.gpu);
    }
    let run = frame.run;
    if !spawns.is_empty() {
        queue.write_buffer(&bufs.spawns, 0, bytemuck::cast_slice(&spawns));
    }
    if !mask_words.is_empty() {
        let at = (std::mem::size_of::<GpuSpawn>() * MAX_SPAWNS_PER_FRAME) as u64;
        let records = buffers::mask_records(&mask_words);
        queue.write_buffer(&bufs.spawns, at, bytemuck::cast_slice(&records));
    }
    gpu.params = params;
    gpu.params.counts[0] = gpu.particles;
    gpu.params.counts[3] = spawns.len() as u32;
    queue.write_buffer(&bufs.params, 0, bytemuck::bytes_of(&gpu.params));
    let mut thermal = frame.thermal;
    let n_emit = frame.emitters.len().min(MAX_EMITTERS);
    thermal.misc[1] = n_emit as f32;
    queue.write_buffer(&bufs.thermal, 0, bytemuck::bytes_of(&thermal));
    if n_emit > 0 {
        queue.write_buffer(
            &bufs.emitters,
            0,
            bytemuck::cast_slice(&frame.emitters[..n_emit]),
        );
    }
    let steps_after = gpu.steps + u32::from(run);
    gpu.plan = FramePlan {
        run: run || !spawns.is_empty(),
        spawn_threads: threads,
        substeps: if run { params.walls[1] } else { 0 },
        iterations: frame.iterations,
        density_correction: frame.density_correction,
        dump: run && want_dump && frame.dump_every > 0 && steps_after % frame.dump_every == 0,
        layers: params.walls[2],
        heat_iterations: if run && frame.heat {
            frame.heat_iterations
        } else {
            0
        },
        heat_substeps: frame.heat_substeps.max(1),
        rigid: run && frame.rigid,
        coupled: run && frame.rigid && frame.coupled,
        check_finite: frame.check_finite,
    };
    gpu.steps = steps_after;
    if let Ok(mut s) = shared.0.lock() {
        s.steps_dispatched = gpu.steps;
    }
}
