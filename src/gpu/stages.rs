//! The compute stages, one function each, recorded in order by [`dispatch_frame`]. Every
//! stage opens its own labelled compute pass, timed with GPU timestamp queries where the
//! device has them.

use bevy::{
    prelude::*,
    render::{
        render_asset::RenderAssets,
        render_resource::*,
        renderer::{RenderContext, RenderGraph, RenderGraphSystems},
        storage::GpuShaderBuffer,
    },
};

use wgpu::ComputePassTimestampWrites;

use super::{
    FluidFrame, FluidGpu, FluidRenderSystems,
    buffers::{
        ARGS_BODY, ARGS_CELLS, ARGS_CG, ARGS_FACES, ARGS_ONE, ARGS_PARTICLES, FluidBuffers,
        args_offset,
    },
    pipelines::{FluidPipelines, Kernel},
};
use crate::stats::{STAGES, STATS_TIMESTAMP_OFFSET};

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

fn groups(n: u32) -> u32 {
    n.div_ceil(64).max(1)
}

/// Everything a stage needs to record.
pub struct StageCtx<'a> {
    cache: &'a PipelineCache,
    pipes: &'a FluidPipelines,
    bufs: &'a FluidBuffers,
    group3: &'a BindGroup,
    queries: u32,
}

impl StageCtx<'_> {
    fn begin<'e>(&mut self, encoder: &'e mut CommandEncoder, stage: usize) -> ComputePass<'e> {
        let timestamp_writes = self.bufs.timestamps.as_ref().map(|(set, _)| {
            let q = self.queries;
            ComputePassTimestampWrites {
                query_set: set,
                beginning_of_pass_write_index: Some(q),
                end_of_pass_write_index: Some(q + 1),
            }
        });
        self.queries += 2;
        encoder.begin_compute_pass(&ComputePassDescriptor {
            label: Some(STAGE_LABELS[stage]),
            timestamp_writes,
        })
    }

    fn bind(&self, pass: &mut ComputePass, k: Kernel) -> bool {
        let Some(p) = self.cache.get_compute_pipeline(self.pipes.id(k)) else {
            return false;
        };
        pass.set_pipeline(p);
        for (i, g) in self.bufs.groups.iter().enumerate() {
            pass.set_bind_group(i as u32, g, &[]);
        }
        if k.source().2 {
            pass.set_bind_group(3, self.group3, &[]);
        }
        true
    }

    /// Dispatch `x` workgroups.
    fn direct(&self, pass: &mut ComputePass, k: Kernel, x: u32) {
        if self.bind(pass, k) {
            pass.dispatch_workgroups(x, 1, 1);
        }
    }

    /// With `check_finite`: number this check, then scan the state for NaN/Inf (sizes are
    /// the CPU's, so it runs even where the GPU ended the frame's substeps early).
    fn finite_check(&self, pass: &mut ComputePass, enabled: bool, n: u32) {
        if enabled {
            self.direct(pass, Kernel::FiniteMark, 1);
            let size = n.max(self.bufs.cells).max(self.bufs.faces);
            self.direct(pass, Kernel::FiniteCheck, groups(size));
        }
    }

    /// Dispatch with GPU-written arguments from slot `slot`.
    fn indirect(&self, pass: &mut ComputePass, k: Kernel, slot: u64) {
        if self.bind(pass, k) {
            pass.dispatch_workgroups_indirect(&self.bufs.args, args_offset(slot));
        }
    }
}

const STAGE_LABELS: [&str; 14] = [
    "phasefluid/spawn",
    "phasefluid/sort",
    "phasefluid/p2g",
    "phasefluid/classify",
    "phasefluid/forces",
    "phasefluid/pressure",
    "phasefluid/extrapolate",
    "phasefluid/g2p",
    "phasefluid/rigid",
    "phasefluid/advect",
    "phasefluid/walls",
    "phasefluid/correct",
    "phasefluid/heat",
    "phasefluid/stats",
];

/// Frame start and spawning (direct dispatch: the CPU knows the spawn sizes).
fn stage_spawn(ctx: &StageCtx, pass: &mut ComputePass, threads: u32, simulate: bool) {
    if simulate {
        ctx.direct(pass, Kernel::FrameBegin, 1);
    }
    if threads > 0 {
        ctx.direct(pass, Kernel::SpawnBegin, 1);
        ctx.direct(pass, Kernel::Spawn, groups(threads));
    }
}

/// Stage 1 (and the substep's CFL step): counting sort by cell.
fn stage_sort(ctx: &StageCtx, pass: &mut ComputePass) {
    ctx.direct(pass, Kernel::SubstepBegin, 1);
    ctx.indirect(pass, Kernel::SortClear, ARGS_FACES);
    ctx.indirect(pass, Kernel::SortCount, ARGS_PARTICLES);
    ctx.indirect(pass, Kernel::SortScan, ARGS_ONE);
    ctx.indirect(pass, Kernel::SortScatter, ARGS_PARTICLES);
    ctx.indirect(pass, Kernel::SortRecount, ARGS_CELLS);
}

/// Stage 2: particle-to-grid transfer.
fn stage_p2g(ctx: &StageCtx, pass: &mut ComputePass) {
    ctx.indirect(pass, Kernel::P2gSplat, ARGS_PARTICLES);
    ctx.indirect(pass, Kernel::P2gNormalize, ARGS_FACES);
}

/// Stage 3: cell classification.
fn stage_classify(ctx: &StageCtx, pass: &mut ComputePass) {
    ctx.indirect(pass, Kernel::Classify, ARGS_CELLS);
    ctx.indirect(pass, Kernel::ClassifyExposed, ARGS_CELLS);
    ctx.indirect(pass, Kernel::ClassifyResolve, ARGS_CELLS);
}

/// Stage 4: gravity.
fn stage_forces(ctx: &StageCtx, pass: &mut ComputePass) {
    ctx.indirect(pass, Kernel::Gravity, ARGS_FACES);
}

/// The shared PCG: `start` decides (on the GPU) whether the solve runs at all.
fn record_cg(
    ctx: &StageCtx,
    pass: &mut ComputePass,
    start: Kernel,
    iterations: u32,
    coupled: bool,
) {
    // one workgroup per 4x4x4 tile (direct: a GPU-skipped substep's init is harmless, its
    // solve is gated off by `start`), then the list of tiles with work, one thread per tile
    ctx.direct(pass, Kernel::CgInit, ctx.bufs.tiles);
    ctx.direct(pass, Kernel::CgBlocks, groups(ctx.bufs.tiles));
    ctx.direct(pass, start, 1);
    for _ in 0..iterations {
        if coupled {
            // the bodies' response to this direction, J^T M^-1 J p, before the product
            ctx.indirect(pass, Kernel::CoupleReduce, ARGS_BODY);
            ctx.direct(pass, Kernel::CoupleSum, 1);
        }
        ctx.indirect(pass, Kernel::CgApply, ARGS_CG);
        ctx.direct(pass, Kernel::CgAlpha, 1);
        ctx.indirect(pass, Kernel::CgUpdateX, ARGS_CG);
        ctx.direct(pass, Kernel::CgBeta, 1);
        ctx.indirect(pass, Kernel::CgUpdateP, ARGS_CG);
    }
}

/// Stage 5: pressure projection. With ice bodies, their mass properties are measured first
/// (positions do not change before advection); dynamic bodies are coupled into the solve
/// (Batty et al. 2007), and their new velocities come from its pressure.
fn stage_pressure(ctx: &StageCtx, pass: &mut ComputePass, plan: &FramePlanRef) {
    if plan.rigid {
        ctx.indirect(pass, Kernel::RigidMeasure, ARGS_ONE);
    }
    ctx.indirect(pass, Kernel::PressureAssemble, ARGS_CELLS);
    record_cg(
        ctx,
        pass,
        Kernel::CgStartSubstep,
        plan.iterations.0,
        plan.coupled,
    );
    ctx.direct(pass, Kernel::CgFinishPressure, 1);
    if plan.coupled {
        ctx.indirect(pass, Kernel::CoupleReduce, ARGS_BODY);
        ctx.direct(pass, Kernel::CoupleVelocity, 1);
    }
    ctx.indirect(pass, Kernel::PressureGradient, ARGS_FACES);
}

/// Stage 6: velocity extrapolation.
fn stage_extrapolate(ctx: &StageCtx, pass: &mut ComputePass, layers: u32) {
    let ks = [
        Kernel::Extrapolate1,
        Kernel::Extrapolate2,
        Kernel::Extrapolate3,
    ];
    for k in ks.iter().take(layers as usize) {
        ctx.indirect(pass, *k, ARGS_FACES);
    }
}

/// Stage 7: grid-to-particle transfer.
fn stage_g2p(ctx: &StageCtx, pass: &mut ComputePass) {
    ctx.indirect(pass, Kernel::G2p, ARGS_PARTICLES);
}

/// Stage 8: rigid ice bodies (when any exists): wall contact and integration of each body
/// (measured before the pressure solve), then the rigid move of its particles.
fn stage_rigid(ctx: &StageCtx, pass: &mut ComputePass, rigid: bool) {
    if rigid {
        ctx.indirect(pass, Kernel::RigidSolve, ARGS_ONE);
        ctx.indirect(pass, Kernel::RigidApply, ARGS_PARTICLES);
    }
}

/// Stage 9: RK2 advection.
fn stage_advect(ctx: &StageCtx, pass: &mut ComputePass) {
    ctx.indirect(pass, Kernel::Advect, ARGS_PARTICLES);
}

/// Stage 10: walls.
fn stage_walls(ctx: &StageCtx, pass: &mut ComputePass) {
    ctx.indirect(pass, Kernel::Walls, ARGS_PARTICLES);
}

/// A once-per-frame CG solve over every cell (direct dispatch): assemble, solve, finish.
fn frame_solve(
    ctx: &StageCtx,
    pass: &mut ComputePass,
    assemble: Kernel,
    finish: Kernel,
    iterations: u32,
) {
    let cells = groups(ctx.bufs.cells);
    ctx.direct(pass, assemble, cells);
    record_cg(ctx, pass, Kernel::CgStartFrame, iterations, false);
    ctx.direct(pass, finish, 1);
}

/// Stage 11: position correction, once per frame (direct dispatch, CPU-known sizes).
fn stage_correct(ctx: &StageCtx, pass: &mut ComputePass, n: u32, iterations: u32, enabled: bool) {
    let (cells, faces) = (ctx.bufs.cells, ctx.bufs.faces);
    ctx.direct(pass, Kernel::SortClear, groups(faces.max(cells)));
    ctx.direct(pass, Kernel::SortCountFrame, groups(n));
    ctx.direct(pass, Kernel::Classify, groups(cells));
    ctx.direct(pass, Kernel::DensitySplat, groups(n));
    if enabled && iterations > 0 {
        frame_solve(
            ctx,
            pass,
            Kernel::DensityAssemble,
            Kernel::CgFinishDensity,
            iterations,
        );
        ctx.direct(pass, Kernel::DensityGradient, groups(faces));
        ctx.direct(pass, Kernel::DensityShift, groups(n));
    }
}

/// Heat transfer and latent heat, once per frame (paper §4.1-4.2).
fn stage_heat(ctx: &StageCtx, pass: &mut ComputePass, n: u32, iterations: u32) {
    let cells = ctx.bufs.cells;
    ctx.direct(pass, Kernel::HeatClear, groups(cells));
    ctx.direct(pass, Kernel::HeatSplat, groups(n));
    ctx.direct(pass, Kernel::HeatCells, groups(cells));
    frame_solve(
        ctx,
        pass,
        Kernel::HeatAssemble,
        Kernel::CgFinishHeat,
        iterations,
    );
    ctx.direct(pass, Kernel::HeatFront, groups(cells));
    ctx.direct(pass, Kernel::HeatUpdate, groups(n));
}

/// Statistics (and the particle dump when due).
fn stage_stats(ctx: &StageCtx, pass: &mut ComputePass, n: u32, dump: bool) {
    ctx.direct(pass, Kernel::StatsBegin, 1);
    ctx.direct(pass, Kernel::StatsParticles, groups(n));
    ctx.direct(pass, Kernel::StatsCells, groups(ctx.bufs.cells));
    ctx.direct(pass, Kernel::StatsFinish, 1);
    if dump {
        ctx.direct(pass, Kernel::Dump, groups(n));
    }
}

/// `RenderGraph` system: record the whole frame.
pub fn dispatch_frame(
    mut render_context: RenderContext,
    gpu: Res<FluidGpu>,
    frame: Res<FluidFrame>,
    cache: Res<PipelineCache>,
    pipes: Option<Res<FluidPipelines>>,
    shader_buffers: Res<RenderAssets<GpuShaderBuffer>>,
) {
    let plan = &gpu.plan;
    let (true, Some(pipes), Some(bufs), Some(group3)) = (
        plan.run,
        pipes.as_ref(),
        gpu.buffers.as_ref(),
        gpu.group3.as_ref(),
    ) else {
        return;
    };
    let n = gpu.params.counts[0];
    let mut ctx = StageCtx {
        cache: &cache,
        pipes,
        bufs,
        group3,
        queries: 0,
    };
    let encoder = render_context.command_encoder();
    let simulate = plan.substeps > 0;
    {
        let mut pass = ctx.begin(encoder, 0);
        stage_spawn(&ctx, &mut pass, plan.spawn_threads, simulate);
        ctx.finite_check(&mut pass, simulate && plan.check_finite, n);
    }
    if !simulate {
        return;
    }
    type Stage = fn(&StageCtx, &mut ComputePass, &FramePlanRef);
    let substep: [(usize, Stage); 10] = [
        (1, |c, p, _| stage_sort(c, p)),
        (2, |c, p, _| stage_p2g(c, p)),
        (3, |c, p, _| stage_classify(c, p)),
        (4, |c, p, _| stage_forces(c, p)),
        (5, |c, p, f| stage_pressure(c, p, f)),
        (6, |c, p, f| stage_extrapolate(c, p, f.layers)),
        (7, |c, p, _| stage_g2p(c, p)),
        (8, |c, p, f| stage_rigid(c, p, f.rigid)),
        (9, |c, p, _| stage_advect(c, p)),
        (10, |c, p, _| stage_walls(c, p)),
    ];
    let fref = FramePlanRef {
        iterations: plan.iterations,
        layers: plan.layers,
        rigid: plan.rigid,
        coupled: plan.coupled,
    };
    for _ in 0..plan.substeps {
        for (stage, record) in substep.iter() {
            let mut pass = ctx.begin(encoder, *stage);
            record(&ctx, &mut pass, &fref);
            ctx.finite_check(&mut pass, plan.check_finite, n);
        }
    }
    {
        let mut pass = ctx.begin(encoder, 11);
        stage_correct(
            &ctx,
            &mut pass,
            n,
            plan.iterations.1,
            plan.density_correction,
        );
        ctx.finite_check(&mut pass, plan.check_finite, n);
    }
    {
        let mut pass = ctx.begin(encoder, 12);
        if plan.heat_iterations > 0 {
            for _ in 0..plan.heat_substeps {
                stage_heat(&ctx, &mut pass, n, plan.heat_iterations);
            }
        }
        ctx.finite_check(&mut pass, plan.check_finite, n);
    }
    {
        let mut pass = ctx.begin(encoder, 13);
        stage_stats(&ctx, &mut pass, n, plan.dump);
    }
    debug_assert_eq!(STAGES.len(), STAGE_LABELS.len());
    if let (Some((set, resolve)), Some(stats)) =
        (bufs.timestamps.as_ref(), shader_buffers.get(&frame.stats))
    {
        let q = ctx.queries;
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

/// The parts of the frame plan a substep stage reads.
struct FramePlanRef {
    iterations: (u32, u32),
    layers: u32,
    rigid: bool,
    coupled: bool,
}
