//! The core's stages: spawning (with the frame's start), the counting sort that opens every
//! substep, and the statistics (with the particle dump) that close the frame. Also the NaN/Inf
//! scan run after every checked stage.

use bevy::{prelude::*, render::render_resource::ComputePass};

use super::{
    gpu::{
        FluidGpu, FramePlan,
        buffers::{ARGS_CLEAR, ARGS_END, ARGS_GRID, ARGS_ONE, ARGS_PARTICLES, ARGS_TILES},
        dispatch::{StageCtx, groups},
    },
    registry::{FluidRegistry, Place, StageDef},
};

crate::kernels! {
    FRAME_BEGIN => ("control", "frame_begin"),
    SUBSTEP_BEGIN => ("control", "substep_begin"),
    SPAWN_BEGIN => ("spawn_particles", "spawn_begin"),
    SPAWN => ("spawn_particles", "spawn"),
    END_ARGS => ("control", "end_args"),
    END_ARGS_SUBSTEP => ("control", "end_args_substep"),
    SORT_CLEAR_MARKS => ("sort_particles", "clear_marks"),
    SORT_CLEAR_TILES => ("sort_particles", "clear_tiles"),
    SORT_COUNT => ("sort_particles", "count"),
    SORT_COUNT_FRAME => ("sort_particles", "count_frame"),
    SORT_SCAN => ("sort_particles", "scan"),
    SORT_SCATTER => ("sort_particles", "scatter"),
    SORT_RECOUNT => ("sort_particles", "recount"),
    GRID_NEAR_X => ("sort_particles", "grid_near_x"),
    GRID_NEAR_Y => ("sort_particles", "grid_near_y"),
    GRID_LIST => ("sort_particles", "grid_list"),
    GRID_ARGS => ("control", "grid_args"),
    STATS_BEGIN => ("stats_reduce", "stats_begin"),
    STATS_PARTICLES => ("stats_reduce", "stats_particles"),
    STATS_ZERO_TILES => ("stats_reduce", "stats_zero_tiles"),
    STATS_CELLS => ("stats_reduce", "stats_cells"),
    STATS_FINISH => ("stats_reduce", "stats_finish"),
    DUMP => ("stats_reduce", "dump"),
    FINITE_MARK => ("finite_check", "mark"),
    FINITE_CHECK_PARTICLES => ("finite_check", "check_particles"),
    FINITE_CHECK_GRID => ("finite_check", "check_grid"),
}

/// The core's WGSL, import modules first.
const SHADERS: [(&str, &str); 9] = [
    ("common", include_str!("../../shaders/core/common.wgsl")),
    ("lattice", include_str!("../../shaders/core/lattice.wgsl")),
    ("tiles", include_str!("../../shaders/core/tiles.wgsl")),
    ("bodies", include_str!("../../shaders/core/bodies.wgsl")),
    ("control", include_str!("../../shaders/core/control.wgsl")),
    (
        "spawn_particles",
        include_str!("../../shaders/core/spawn_particles.wgsl"),
    ),
    (
        "sort_particles",
        include_str!("../../shaders/core/sort_particles.wgsl"),
    ),
    (
        "stats_reduce",
        include_str!("../../shaders/core/stats_reduce.wgsl"),
    ),
    (
        "finite_check",
        include_str!("../../shaders/core/finite_check.wgsl"),
    ),
];

/// Register the core's shaders, kernels and stages.
pub(crate) fn register(r: &mut FluidRegistry) {
    for (stem, src) in SHADERS {
        r.add_shader(stem, src);
    }
    r.add_kernels(KERNELS)
        .add_stage(StageDef::new(
            "spawn",
            "core",
            Place::Begin,
            0,
            record_spawn,
        ))
        .add_stage(StageDef::new(
            "sort",
            "core",
            Place::Substep,
            10,
            record_sort,
        ))
        .add_stage(StageDef::new("stats", "core", Place::End, 1000, record_stats).unchecked());
}

fn plan(world: &World) -> &FramePlan {
    &world.resource::<FluidGpu>().plan
}

/// Frame start and spawning (direct dispatch: the CPU knows the spawn sizes).
fn record_spawn(ctx: &StageCtx, pass: &mut ComputePass, world: &World) {
    let plan = plan(world);
    if plan.substeps > 0 {
        ctx.direct(pass, FRAME_BEGIN, 1);
    }
    if plan.spawn_threads > 0 {
        ctx.direct(pass, SPAWN_BEGIN, 1);
        ctx.direct(pass, SPAWN, groups(plan.spawn_threads));
    }
}

/// The substep's CFL step, then the counting sort by cell, and the list of the tiles near
/// particles that the substep's grid passes work on (`ARGS_GRID`; `grid_tile` in
/// tiles.wgsl).
fn record_sort(ctx: &StageCtx, pass: &mut ComputePass, _: &World) {
    ctx.direct(pass, SUBSTEP_BEGIN, 1);
    ctx.indirect(pass, SORT_CLEAR_TILES, ARGS_CLEAR);
    ctx.indirect(pass, SORT_COUNT, ARGS_PARTICLES);
    ctx.indirect(pass, SORT_SCAN, ARGS_ONE);
    ctx.indirect(pass, SORT_SCATTER, ARGS_PARTICLES);
    ctx.indirect(pass, GRID_NEAR_X, ARGS_TILES);
    ctx.indirect(pass, GRID_NEAR_Y, ARGS_TILES);
    ctx.indirect(pass, GRID_LIST, ARGS_TILES);
    ctx.direct(pass, GRID_ARGS, 1);
    ctx.indirect(pass, SORT_RECOUNT, ARGS_GRID);
}

/// The once-a-frame stages' grid tiles, the last active substep's (`ARGS_END`; `end_args` in
/// control.wgsl says why they hold every particle). Each once-a-frame stage that works on
/// them records this first (it reads a count that nothing changes after the substeps), so
/// none depends on another feature's stage having run.
pub fn record_end_args(ctx: &StageCtx, pass: &mut ComputePass) {
    ctx.direct(pass, END_ARGS, 1);
}

/// A once-per-frame count of every particle by cell, for the stages after the substeps,
/// on the last active substep's grid tiles ([`record_end_args`]).
pub fn record_frame_sort(ctx: &StageCtx, pass: &mut ComputePass) {
    record_end_args(ctx, pass);
    ctx.direct(pass, SORT_CLEAR_MARKS, groups(ctx.bufs.tiles));
    ctx.indirect(pass, SORT_CLEAR_TILES, ARGS_END);
    ctx.direct(pass, SORT_COUNT_FRAME, groups(ctx.particles));
}

/// [`record_frame_sort`] at a substep's end (the position correction after every substep):
/// the same count on the substep's grid tiles, and nothing in an idle substep (its particle
/// and grid passes are empty indirect dispatches, `end_args_substep` in control.wgsl).
pub fn record_substep_end_sort(ctx: &StageCtx, pass: &mut ComputePass) {
    ctx.direct(pass, END_ARGS_SUBSTEP, 1);
    ctx.direct(pass, SORT_CLEAR_MARKS, groups(ctx.bufs.tiles));
    ctx.indirect(pass, SORT_CLEAR_TILES, ARGS_END);
    ctx.indirect(pass, SORT_COUNT_FRAME, ARGS_PARTICLES);
}

/// Statistics (and the particle dump when due).
fn record_stats(ctx: &StageCtx, pass: &mut ComputePass, world: &World) {
    let n = ctx.particles;
    ctx.direct(pass, STATS_BEGIN, 1);
    ctx.direct(pass, STATS_PARTICLES, groups(n));
    // the cells on the frame's grid tiles (stats_cells says why that sums the same as every
    // cell)
    record_end_args(ctx, pass);
    ctx.direct(pass, STATS_ZERO_TILES, groups(ctx.bufs.tiles));
    ctx.indirect(pass, STATS_CELLS, ARGS_END);
    ctx.direct(pass, STATS_FINISH, 1);
    if plan(world).dump {
        ctx.direct(pass, DUMP, groups(n));
    }
}
