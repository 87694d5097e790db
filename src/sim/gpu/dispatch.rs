//! Recording a frame: the registered stages in order ([`FluidRegistry::pass_layout`]), each
//! in its own labelled compute pass, timed with GPU timestamp queries where the device has
//! them. Stages record through a [`StageCtx`], which binds a kernel's pipeline and its own
//! bind groups.

use bevy::{
    prelude::*,
    render::{
        render_asset::RenderAssets,
        render_resource::*,
        renderer::{RenderContext, RenderGraph, RenderGraphSystems},
        storage::GpuShaderBuffer,
    },
};
use std::cell::Cell;

use wgpu::ComputePassTimestampWrites;

use super::{
    FluidFrame, FluidGpu, FluidRenderSystems,
    buffers::{FluidBuffers, MAX_BODIES, args_offset},
    pipelines::FluidPipelines,
};
use crate::sim::registry::{FluidRegistry, KernelDef, Place, Registry, STATS_TIMESTAMP_OFFSET};

pub(crate) fn add_dispatch(render_app: &mut SubApp) {
    render_app
        .configure_sets(
            RenderGraph,
            // command buffers recorded here are submitted by RenderGraphSystems::Submit
            FluidRenderSystems::Dispatch.in_set(RenderGraphSystems::Render),
        )
        .add_systems(
            RenderGraph,
            dispatch_frame.in_set(FluidRenderSystems::Dispatch),
        );
    render_app.configure_sets(
        RenderGraph,
        // simulate before cameras draw, so a frame shows the particles it just moved
        FluidRenderSystems::Dispatch.before(bevy::core_pipeline::schedule::camera_driver),
    );
}

/// Workgroups of 64 threads for `n` items (at least one).
pub fn groups(n: u32) -> u32 {
    n.div_ceil(64).max(1)
}

/// Everything a stage needs to record.
pub struct StageCtx<'a> {
    cache: &'a PipelineCache,
    pipes: &'a FluidPipelines,
    /// The domain's buffers (sizes: `cells`, `faces`, `tiles`).
    pub bufs: &'a FluidBuffers,
    bind_groups: &'a [Vec<BindGroup>],
    /// Particles in the buffers this frame.
    pub particles: u32,
    /// Levels of the multigrid preconditioner (0: Jacobi).
    pub mg_levels: u32,
    /// Its first level handled by the V-cycle's one-workgroup tail.
    pub mg_tail: u32,
    /// `Auto` chose Jacobi this frame: the budgets, which are the multigrid's, are scaled
    /// ([`crate::solver::multigrid::budget`]).
    pub auto_jacobi: bool,
    queries: Cell<u32>,
}

impl StageCtx<'_> {
    fn begin<'e>(&self, encoder: &'e mut CommandEncoder, label: &str) -> ComputePass<'e> {
        let q = self.queries.get();
        let timestamp_writes = self.bufs.timestamps.as_ref().and_then(|(set, _, count)| {
            (q + 2 <= *count).then_some(ComputePassTimestampWrites {
                query_set: set,
                beginning_of_pass_write_index: Some(q),
                end_of_pass_write_index: Some(q + 1),
            })
        });
        self.queries.set(q + 2);
        encoder.begin_compute_pass(&ComputePassDescriptor {
            label: Some(label),
            timestamp_writes,
        })
    }

    /// Set a kernel's pipeline and bind groups; false while it is not ready (or its feature
    /// is not registered).
    fn bind(&self, pass: &mut ComputePass, k: KernelDef) -> bool {
        let Some(i) = self.pipes.index(k) else {
            return false;
        };
        let kp = &self.pipes.all()[i];
        // a frame runs only once every queued pipeline is ready (`prepare_fluid`), so a
        // missing one was never queued: its feature's demand did not hold on a frame that
        // dispatches it
        let Some(p) = kp.id.and_then(|id| self.cache.get_compute_pipeline(id)) else {
            debug_assert!(
                false,
                "{k:?} dispatched before its pipeline was queued: its demand missed this frame"
            );
            return false;
        };
        pass.set_pipeline(p);
        for (g, bg) in self.bind_groups[i].iter().enumerate() {
            pass.set_bind_group(g as u32, bg, &[]);
        }
        true
    }

    /// Dispatch `x` workgroups.
    pub fn direct(&self, pass: &mut ComputePass, k: KernelDef, x: u32) {
        if self.bind(pass, k) {
            pass.dispatch_workgroups(x, 1, 1);
        }
    }

    /// Dispatch with GPU-written arguments from slot `slot` (`buffers::ARGS_*`). A kernel
    /// that binds the arguments buffer itself must be dispatched directly (one buffer may not
    /// be storage and indirect arguments in one dispatch).
    pub fn indirect(&self, pass: &mut ComputePass, k: KernelDef, slot: u64) {
        debug_assert!(
            self.pipes
                .index(k)
                .is_none_or(|i| !self.pipes.all()[i].binds("args")),
            "{k:?} binds the indirect arguments: dispatch it directly"
        );
        if self.bind(pass, k) {
            pass.dispatch_workgroups_indirect(&self.bufs.args, args_offset(slot));
        }
    }

    /// With `check_finite`: number this check, then scan the state for NaN/Inf (sizes are
    /// the CPU's, so it runs even where the GPU ended the frame's substeps early).
    fn finite_check(&self, pass: &mut ComputePass) {
        use crate::sim::stages::{FINITE_CHECK_GRID, FINITE_CHECK_PARTICLES, FINITE_MARK};
        self.direct(pass, FINITE_MARK, 1);
        self.direct(pass, FINITE_CHECK_PARTICLES, groups(self.particles));
        let grid = self.bufs.cells.max(self.bufs.faces).max(MAX_BODIES as u32);
        self.direct(pass, FINITE_CHECK_GRID, groups(grid));
    }

    fn record_stage(
        &self,
        encoder: &mut CommandEncoder,
        reg: &FluidRegistry,
        i: usize,
        world: &World,
        check: bool,
    ) {
        let s = &reg.stages[i];
        let mut pass = self.begin(encoder, &reg.labels[i]);
        if (s.needed)(world) {
            (s.record)(self, &mut pass, world);
        }
        if check && s.finite_check {
            self.finite_check(&mut pass);
        }
    }
}

/// `RenderGraph` system: record the whole frame, stage by stage, as registered.
pub fn dispatch_frame(world: &World, mut render_context: RenderContext) {
    let (Some(gpu), Some(frame), Some(cache), Some(pipes), Some(reg), Some(shader_buffers)) = (
        world.get_resource::<FluidGpu>(),
        world.get_resource::<FluidFrame>(),
        world.get_resource::<PipelineCache>(),
        world.get_resource::<FluidPipelines>(),
        world.get_resource::<Registry>(),
        world.get_resource::<RenderAssets<GpuShaderBuffer>>(),
    ) else {
        return;
    };
    let plan = &gpu.plan;
    let (true, Some(bufs), Some(bind_groups)) =
        (plan.run, gpu.buffers.as_ref(), gpu.bind_groups.as_ref())
    else {
        return;
    };
    let dims = [gpu.params.dims[0], gpu.params.dims[1], gpu.params.dims[2]];
    let multigrid = gpu.params.walls[3] & crate::solver::multigrid::FLAG_MULTIGRID != 0;
    let ctx = StageCtx {
        cache,
        pipes,
        bufs,
        bind_groups,
        particles: gpu.params.counts[0],
        mg_levels: if multigrid {
            crate::solver::multigrid::level_count(dims)
        } else {
            0
        },
        mg_tail: crate::solver::multigrid::tail_level(dims),
        auto_jacobi: crate::solver::multigrid::auto_chose_jacobi(gpu.params.walls[3]),
        queries: Cell::new(0),
    };
    let encoder = render_context.command_encoder();
    let simulate = plan.substeps > 0;
    let place = |p: Place| {
        reg.stages
            .iter()
            .enumerate()
            .filter(move |(_, s)| s.place == p)
    };
    for (i, _) in place(Place::Begin) {
        ctx.record_stage(encoder, reg, i, world, simulate && plan.check_finite);
    }
    if !simulate {
        return;
    }
    for _ in 0..plan.substeps {
        for (i, _) in place(Place::Substep) {
            ctx.record_stage(encoder, reg, i, world, plan.check_finite);
        }
    }
    for (i, _) in place(Place::End) {
        ctx.record_stage(encoder, reg, i, world, plan.check_finite);
    }
    if let (Some((set, resolve, count)), Some(stats)) =
        (bufs.timestamps.as_ref(), shader_buffers.get(&frame.stats))
    {
        let q = ctx.queries.get().min(*count);
        encoder.resolve_query_set(set, 0..q, resolve, 0);
        encoder.copy_buffer_to_buffer(
            resolve,
            0,
            &stats.buffer,
            STATS_TIMESTAMP_OFFSET,
            8 * q as u64,
        );
    }
}
