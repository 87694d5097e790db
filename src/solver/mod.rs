//! The shared preconditioned conjugate-gradient solver on the GPU, used by the pressure
//! projection, the density correction and the heat transfer. A solve's matrix is assembled
//! by its user into `cg_a`/`cg_b`; the solver runs on the 4×4×4 tiles that hold unknowns, and
//! its convergence is decided on the GPU, which turns the remaining iterations into empty
//! indirect dispatches.

use bevy::render::render_resource::ComputePass;

use crate::sim::{
    gpu::{
        buffers::ARGS_CG,
        dispatch::{StageCtx, groups},
    },
    registry::{FluidRegistry, KernelDef},
};

crate::kernels! {
    CG_START_SUBSTEP => ("control", "cg_start_substep"),
    CG_START_FRAME => ("control", "cg_start_frame"),
    CG_ALPHA => ("control", "cg_alpha"),
    CG_BETA => ("control", "cg_beta"),
    CG_INIT => ("cg_solve", "init"),
    CG_BLOCKS => ("cg_solve", "blocks"),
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
    .add_kernels(KERNELS);
}

/// Something recorded before each operator product (the rigid bodies' response to the
/// search direction, when dynamic ice is coupled into the pressure solve).
pub type BeforeApply<'a> = Option<&'a dyn Fn(&StageCtx, &mut ComputePass)>;

/// The PCG loop: `start` decides (on the GPU) whether the solve runs at all, then
/// `iterations` iterations are recorded, each gated by the GPU's convergence test.
pub fn record_cg(
    ctx: &StageCtx,
    pass: &mut ComputePass,
    start: KernelDef,
    iterations: u32,
    before_apply: BeforeApply,
) {
    // one workgroup per 4x4x4 tile (direct: a GPU-skipped substep's init is harmless, its
    // solve is gated off by `start`), then the list of tiles with work, one thread per tile
    ctx.direct(pass, CG_INIT, ctx.bufs.tiles);
    ctx.direct(pass, CG_BLOCKS, groups(ctx.bufs.tiles));
    ctx.direct(pass, start, 1);
    for _ in 0..iterations {
        if let Some(f) = before_apply {
            f(ctx, pass);
        }
        ctx.indirect(pass, CG_APPLY, ARGS_CG);
        ctx.direct(pass, CG_ALPHA, 1);
        ctx.indirect(pass, CG_UPDATE_X, ARGS_CG);
        ctx.direct(pass, CG_BETA, 1);
        ctx.indirect(pass, CG_UPDATE_P, ARGS_CG);
    }
}

/// A once-per-frame solve over every cell (direct dispatch): assemble, solve, finish.
pub fn record_frame_solve(
    ctx: &StageCtx,
    pass: &mut ComputePass,
    assemble: KernelDef,
    finish: KernelDef,
    iterations: u32,
) {
    ctx.direct(pass, assemble, groups(ctx.bufs.cells));
    record_cg(ctx, pass, CG_START_FRAME, iterations, None);
    ctx.direct(pass, finish, 1);
}
