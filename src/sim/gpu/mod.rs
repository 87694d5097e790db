//! Render-world half of the core: the domain's GPU buffers, every registered kernel's
//! pipeline and bind groups, the frame plan, and the recording of the registered stages in
//! Bevy 0.19's top-level `RenderGraph` schedule ([`dispatch`]).
//!
//! Bevy runs a system once per schedule run, but substeps interleave the stages, so one
//! system records the whole frame by calling each registered stage's function in order, each
//! in its own timed compute pass. The substep count and the CG convergence are decided on the
//! GPU, through indirect dispatch arguments.

pub mod buffers;
pub mod dispatch;
pub mod layout;
pub mod pipelines;
pub mod shaders;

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

use crate::sim::registry::Registry;
use buffers::{FluidBuffers, GpuParams, GpuSpawn, GpuThermal, MAX_SPAWNS_PER_FRAME};
use pipelines::{FluidPipelines, ReflectedLayouts};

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
    /// Dump particles every K steps (0 = never).
    pub dump_every: u32,
    /// Read-back buffer for statistics.
    pub stats: Handle<ShaderBuffer>,
    /// Read-back buffer for particle dumps.
    pub dump: Option<Handle<ShaderBuffer>>,
    /// Material constants (`thermal` in the WGSL); the heat feature sets its step and the
    /// emitter count.
    pub thermal: GpuThermal,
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
    /// Every pipeline the scene has needed so far compiled (a feature's first use queues its
    /// own: [`pipelines::demand_pipelines`]).
    pub ready: bool,
    /// The kernels whose pipelines have been queued so far (the core's from the start, a
    /// feature's once a frame needed it).
    pub queued_kernels: Vec<crate::sim::registry::KernelDef>,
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
    /// `Render` schedule, `PrepareResources`, after `Prepare`: each feature's uploads and plan.
    PrepareFeatures,
    /// `RenderGraph` schedule: record every compute stage of the frame.
    Dispatch,
}

/// Render-world state of the active domain.
#[derive(Resource, Default)]
pub struct FluidGpu {
    buffers: Option<FluidBuffers>,
    /// Each kernel's bind groups, in [`pipelines::Kernel::ALL`] order.
    bind_groups: Option<Vec<Vec<BindGroup>>>,
    bind_groups_have_dump: bool,
    generation: u64,
    last_frame: u64,
    pending: Vec<buffers::SpawnCmd>,
    particles: u32,
    steps: u32,
    params: GpuParams,
    /// What this frame's dispatch records (the core's part).
    pub plan: FramePlan,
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

/// The core's part of the frame, decided in `Prepare`, recorded in `Dispatch` (each
/// feature keeps its own plan beside it).
#[derive(Clone, Debug, Default)]
pub struct FramePlan {
    /// Record the frame at all.
    pub run: bool,
    /// Threads of the spawn dispatch (0: no spawn this frame).
    pub spawn_threads: u32,
    /// Substeps recorded (0: spawning only).
    pub substeps: u32,
    /// Dump this frame.
    pub dump: bool,
    /// NaN/Inf check after every stage.
    pub check_finite: bool,
}

pub(crate) fn build_render(app: &mut App, shared: FluidShared) {
    let Some(render_app) = app.get_sub_app_mut(RenderApp) else {
        return;
    };
    render_app
        .insert_resource(shared)
        .init_resource::<FluidGpu>()
        .init_resource::<FluidFrame>()
        .add_systems(RenderStartup, (pipelines::queue_pipelines, publish_adapter))
        .add_systems(ExtractSchedule, extract_frame)
        .configure_sets(
            Render,
            // a feature's plan reads the core's (run, substeps, buffers)
            FluidRenderSystems::PrepareFeatures.after(FluidRenderSystems::Prepare),
        )
        .add_systems(
            Render,
            (
                pipelines::demand_pipelines
                    .in_set(RenderSystems::PrepareResources)
                    .before(FluidRenderSystems::Prepare),
                prepare_fluid
                    .in_set(FluidRenderSystems::Prepare)
                    .in_set(RenderSystems::PrepareResources),
            ),
        );
    dispatch::add_dispatch(render_app);
}

/// Check the device against what the registered kernels need (from their reflected
/// layouts), naming the first limit it lacks; also record its largest binding.
pub(crate) fn check_device(
    app: &App,
    layouts: &ReflectedLayouts,
    shared: &FluidShared,
) -> Option<String> {
    let Some(device) = app
        .get_sub_app(RenderApp)
        .and_then(|r| r.world().get_resource::<RenderDevice>())
    else {
        return Some("no render device (RenderPlugin missing or no GPU adapter)".to_string());
    };
    let l = device.limits();
    if let Ok(mut s) = shared.0.lock() {
        s.max_binding = l.max_storage_buffer_binding_size as u64;
    }
    let needs = &layouts.0.needs;
    let checks = [
        (
            "max_storage_buffers_per_shader_stage",
            l.max_storage_buffers_per_shader_stage,
            needs.storage_buffers.clone(),
        ),
        (
            "max_uniform_buffers_per_shader_stage",
            l.max_uniform_buffers_per_shader_stage,
            needs.uniform_buffers.clone(),
        ),
        (
            "max_bind_groups",
            l.max_bind_groups,
            needs.bind_groups.clone(),
        ),
        (
            "max_compute_workgroups_per_dimension",
            l.max_compute_workgroups_per_dimension,
            (65_535, "the dispatches of the largest grid".to_string()),
        ),
    ];
    checks
        .into_iter()
        .find(|(_, have, (need, _))| have < need)
        .map(|(name, have, (need, by))| {
            format!("the device's {name} is {have}; phasefluid needs {need} (for {by})")
        })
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

/// Every kernel's bind groups, each holding only the buffers its layout names, found by the
/// name of their WGSL variable. Kernels that bind the same buffers share one bind group.
fn kernel_bind_groups(
    device: &RenderDevice,
    cache: &PipelineCache,
    pipes: &FluidPipelines,
    bufs: &FluidBuffers,
    stats: &Buffer,
    dump: &Buffer,
) -> Result<Vec<Vec<BindGroup>>, String> {
    let find = |name: &str| -> Option<&Buffer> {
        // `<name>_u`: a uniform view of the buffer `<name>`
        let name = name.strip_suffix("_u").unwrap_or(name);
        match name {
            "stats_out" => Some(stats),
            "dump_out" => Some(dump),
            _ => bufs.slots.iter().find(|(n, _)| *n == name).map(|(_, b)| b),
        }
    };
    // (group, bindings) of each bind group made so far
    let mut made: Vec<(usize, &[layout::Binding], BindGroup)> = Vec::new();
    let mut all = Vec::with_capacity(pipes.all().len());
    for kp in pipes.all() {
        let mut groups = Vec::with_capacity(kp.layouts.len());
        for (g, desc) in kp.layouts.iter().enumerate() {
            let want = kp.bindings.groups[g].as_slice();
            if let Some((.., bg)) = made.iter().find(|(mg, b, _)| *mg == g && *b == want) {
                groups.push(bg.clone());
                continue;
            }
            let mut entries = Vec::with_capacity(want.len());
            for b in want {
                let buffer = find(&b.name).ok_or_else(|| {
                    format!(
                        "{:?} binds `{}` (group {g}, binding {}), which no buffer provides",
                        kp.kernel, b.name, b.binding
                    )
                })?;
                entries.push(BindGroupEntry {
                    binding: b.binding,
                    resource: buffer.as_entire_binding(),
                });
            }
            let layout = cache.get_bind_group_layout(desc);
            let bg = device.create_bind_group(desc.label.as_ref(), &layout, &entries);
            made.push((g, want, bg.clone()));
            groups.push(bg);
        }
        all.push(groups);
    }
    Ok(all)
}

/// Check every queued pipeline (those not yet queued are of features no frame has needed
/// yet: [`pipelines::demand_pipelines`]); a failed one disables the simulation with its
/// message.
fn pipelines_ready(cache: &PipelineCache, pipes: &FluidPipelines, shared: &FluidShared) -> bool {
    let mut ready = true;
    for kp in pipes.all() {
        let k = kp.kernel;
        let Some(id) = kp.id else {
            continue;
        };
        match cache.get_compute_pipeline_state(id) {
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
    registry: Option<Res<Registry>>,
) {
    let gpu = &mut *gpu;
    gpu.plan = FramePlan::default();
    let (Some(pipes), Some(params), Some(registry)) = (pipes, frame.params, registry) else {
        gpu.buffers = None;
        return;
    };
    let (disabled, timestamps) = shared
        .0
        .lock()
        .map(|s| (s.disabled.is_some(), s.timestamp_period_ns.is_some()))
        .unwrap_or((true, false));
    let timestamps = timestamps.then(|| registry.max_queries());
    if disabled {
        return;
    }
    if gpu.buffers.is_none() || gpu.generation != frame.generation {
        gpu.buffers = Some(FluidBuffers::new(&device, &params, timestamps));
        gpu.bind_groups = None;
        gpu.generation = frame.generation;
        gpu.pending.clear();
        gpu.particles = 0;
        gpu.steps = 0;
    }
    if frame.frame_id != gpu.last_frame {
        gpu.last_frame = frame.frame_id;
        gpu.pending.extend(frame.spawns.iter().cloned());
    }
    let Some(bufs) = gpu.buffers.as_ref() else {
        return;
    };
    let want_dump = frame.dump.is_some();
    if gpu.bind_groups.is_none() || gpu.bind_groups_have_dump != want_dump {
        let Some(stats) = shader_buffers.get(&frame.stats) else {
            return;
        };
        let dump = frame.dump.as_ref().and_then(|h| shader_buffers.get(h));
        if want_dump && dump.is_none() {
            return;
        }
        // without a dump, its binding holds the statistics buffer (the dump kernel is not
        // dispatched then)
        let dump = dump.unwrap_or(stats);
        match kernel_bind_groups(&device, &cache, &pipes, bufs, &stats.buffer, &dump.buffer) {
            Ok(groups) => gpu.bind_groups = Some(groups),
            Err(msg) => {
                if let Ok(mut s) = shared.0.lock() {
                    error!("phasefluid: {msg}; the simulation is disabled");
                    s.disabled = Some(msg);
                }
                return;
            }
        }
        gpu.bind_groups_have_dump = want_dump;
    }
    if !pipelines_ready(&cache, &pipes, &shared) {
        return;
    }
    if let Ok(mut s) = shared.0.lock() {
        s.ready = true;
        let queued = pipes.all().iter().filter(|kp| kp.id.is_some()).count();
        if s.queued_kernels.len() != queued {
            s.queued_kernels = pipes
                .all()
                .iter()
                .filter(|kp| kp.id.is_some())
                .map(|kp| kp.kernel)
                .collect();
        }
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
    gpu.params.walls[3] =
        crate::solver::multigrid::settle_auto(params.walls[3], gpu.particles, params.dims[3]);
    gpu.params.counts[3] = spawns.len() as u32;
    queue.write_buffer(&bufs.params, 0, bytemuck::bytes_of(&gpu.params));
    queue.write_buffer(&bufs.thermal, 0, bytemuck::bytes_of(&frame.thermal));
    let steps_after = gpu.steps + u32::from(run);
    gpu.plan = FramePlan {
        run: run || !spawns.is_empty(),
        spawn_threads: threads,
        substeps: if run { params.walls[1] } else { 0 },
        dump: run && want_dump && frame.dump_every > 0 && steps_after % frame.dump_every == 0,
        check_finite: frame.check_finite,
    };
    gpu.steps = steps_after;
    if let Ok(mut s) = shared.0.lock() {
        s.steps_dispatched = gpu.steps;
    }
}
