//! The shared preconditioned conjugate-gradient solver on the GPU, used by the pressure
//! projection, the density correction and the heat transfer. A solve's matrix is assembled
//! by its user into `cg_a`/`cg_b`; the solver runs on the 4×4×4 tiles that hold unknowns, and
//! its convergence is decided on the GPU, which turns the remaining iterations into empty
//! indirect dispatches. The preconditioner is a geometric multigrid V-cycle
//! ([`multigrid`]; the default) or Jacobi ([`crate::Preconditioner`]).

pub mod multigrid;

use bevy::render::render_resource::ComputePass;

use crate::sim::{
    gpu::{
        buffers::{ARGS_CG, ARGS_END, ARGS_GRID, ARGS_TILES},
        dispatch::{StageCtx, groups},
    },
    registry::{FluidRegistry, KernelDef},
};

crate::kernels! {
    CG_START_SUBSTEP => ("control", "cg_start_substep"),
    CG_START_DENSITY => ("control", "cg_start_density"),
    CG_START_DENSITY_SUBSTEP => ("control", "cg_start_density_substep"),
    CG_START_HEAT => ("control", "cg_start_heat"),
    CG_FIRST => ("control", "cg_first"),
    CG_ALPHA => ("control", "cg_alpha"),
    CG_BETA => ("control", "cg_beta"),
    CG_ZERO_PARTIALS => ("cg_solve", "zero_partials"),
    CG_INIT_GRID => ("cg_solve", "init_grid"),
    CG_INIT_WARM_GRID => ("cg_solve", "init_warm_grid"),
    CG_BLOCKS_GRID => ("cg_solve", "blocks_grid"),
    CG_APPLY => ("cg_solve", "apply"),
    CG_UPDATE_X => ("cg_solve", "update_x"),
    CG_UPDATE_P => ("cg_solve", "update_p"),
}

/// Register the solver's shaders and kernels (by the core: every solving feature needs it).
pub(crate) fn register(r: &mut FluidRegistry) {
    // the rigid-coupling term of the operator, imported by the solve and the pressure
    r.add_shader(
        "coupling",
        include_str!("../../shaders/solver/coupling.wgsl"),
    )
    .add_shader(
        "cg_solve",
        include_str!("../../shaders/solver/cg_solve.wgsl"),
    )
    .add_shader(
        "mg_levels",
        include_str!("../../shaders/solver/mg_levels.wgsl"),
    )
    .add_shader(
        "multigrid",
        include_str!("../../shaders/solver/multigrid.wgsl"),
    )
    .add_shader(
        "mg_build",
        include_str!("../../shaders/solver/mg_build.wgsl"),
    )
    .add_kernels(KERNELS)
    .add_kernels(multigrid::kernels());
}

/// Something recorded before each operator product (the rigid bodies' response to the
/// search direction, when dynamic ice is coupled into the pressure solve).
pub type BeforeApply<'a> = Option<&'a dyn Fn(&StageCtx, &mut ComputePass)>;

/// The PCG loop: `start` decides (on the GPU) whether the solve runs at all, then
/// `iterations` iterations are recorded, each gated by the GPU's convergence test. With the
/// multigrid (`ctx.mg_levels > 0`) each preconditioning is a V-cycle, and the coarse
/// operators are built once, after `start`. `warm`, one workgroup per tile, writes a first
/// guess x0 into `cg_x` and b − A x0 into `cg_r`; without it the solve starts from x = 0.
pub fn record_cg(
    ctx: &StageCtx,
    pass: &mut ComputePass,
    start: KernelDef,
    iterations: u32,
    before_apply: BeforeApply,
    warm: Option<KernelDef>,
) {
    // on the grid tiles: the substep's for the pressure, the last active substep's for the
    // once-a-frame solves (`init_grid` in cg_solve.wgsl says why the rest needs only its
    // partials zeroed); then the list of tiles with work, one workgroup per tile. An idle
    // substep zeroes ARGS_TILES, so the frame's end zeroes the partials by direct dispatch.
    let grid = if start == CG_START_SUBSTEP {
        ctx.indirect(pass, CG_ZERO_PARTIALS, ARGS_TILES);
        ARGS_GRID
    } else {
        ctx.direct(pass, CG_ZERO_PARTIALS, groups(ctx.bufs.tiles));
        ARGS_END
    };
    if let Some(w) = warm {
        ctx.indirect(pass, w, grid);
        ctx.indirect(pass, CG_INIT_WARM_GRID, grid);
    } else {
        ctx.indirect(pass, CG_INIT_GRID, grid);
    }
    ctx.indirect(pass, CG_BLOCKS_GRID, grid);
    ctx.direct(pass, start, 1);
    let (levels, tail) = (ctx.mg_levels, ctx.mg_tail);
    let iterations = multigrid::budget(iterations, ctx.auto_jacobi, start == CG_START_SUBSTEP);
    if levels > 0 {
        multigrid::record_coarsen(ctx, pass, levels, tail);
        multigrid::record_vcycle(ctx, pass, tail, false);
        ctx.direct(pass, CG_FIRST, 1);
        ctx.indirect(pass, CG_UPDATE_P, ARGS_CG);
    }
    for k in 0..iterations {
        // the last recorded iteration's preconditioning and new direction would serve only
        // an iteration that is not recorded: it updates x and r (the same arithmetic as the
        // V-cycle's fused first sweep, so x is the same bit for bit) and tests convergence
        let last = k + 1 == iterations;
        if let Some(f) = before_apply {
            f(ctx, pass);
        }
        ctx.indirect(pass, CG_APPLY, ARGS_CG);
        ctx.direct(pass, CG_ALPHA, 1);
        if levels > 0 && !last {
            // the CG's update of x and r is fused into the V-cycle's first sweep
            multigrid::record_vcycle(ctx, pass, tail, true);
        } else {
            ctx.indirect(pass, CG_UPDATE_X, ARGS_CG);
        }
        ctx.direct(pass, CG_BETA, 1);
        if !last {
            ctx.indirect(pass, CG_UPDATE_P, ARGS_CG);
        }
    }
}

/// A once-per-frame solve on the last active substep's grid tiles (`ARGS_END`, which the
/// calling stage has set: `record_end_args`): assemble (one workgroup per tile), solve (from `start`:
/// [`CG_START_DENSITY`] or [`CG_START_HEAT`], which pick the tolerance), finish.
pub fn record_frame_solve(
    ctx: &StageCtx,
    pass: &mut ComputePass,
    assemble: KernelDef,
    start: KernelDef,
    finish: KernelDef,
    iterations: u32,
) {
    ctx.indirect(pass, assemble, ARGS_END);
    record_cg(ctx, pass, start, iterations, None, None);
    ctx.direct(pass, finish, 1);
}
