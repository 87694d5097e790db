//! The liquid's stages: particle-to-grid transfer, cell classification, gravity, the
//! pressure projection, velocity extrapolation, grid-to-particle transfer, advection, walls,
//! and the once-per-frame position correction.

use bevy::{prelude::*, render::render_resource::ComputePass};

use super::LiquidPlan;
use crate::{
    ice::stages::{IcePlan, record_coupling_response, record_coupling_velocity, record_measure},
    sim::{
        gpu::{
            buffers::{ARGS_END, ARGS_GRID, ARGS_PARTICLES},
            dispatch::{StageCtx, groups},
        },
        registry::{FluidRegistry, Place, StageDef},
        stages::{record_frame_sort, record_substep_end_sort},
    },
    solver::{
        CG_START_DENSITY, CG_START_DENSITY_SUBSTEP, CG_START_SUBSTEP, record_cg, record_frame_solve,
    },
};

crate::kernels! {
    P2G_SPLAT => ("transfer_p2g", "splat"),
    P2G_NORMALIZE => ("transfer_p2g", "normalize"),
    P2G_GAS => ("transfer_p2g", "splat_gas_particles"),
    P2G_BLEND_GAS => ("transfer_p2g", "blend_gas"),
    CLASSIFY => ("transfer_p2g", "classify"),
    CLASSIFY_EXPOSED => ("transfer_p2g", "classify_exposed"),
    CLASSIFY_RESOLVE => ("transfer_p2g", "classify_resolve"),
    GRAVITY => ("forces_apply", "gravity"),
    PRESSURE_ASSEMBLE => ("pressure_project", "assemble"),
    PRESSURE_WARM_START => ("pressure_project", "warm_start"),
    PRESSURE_KEEP => ("pressure_project", "keep_pressure"),
    CG_FINISH_PRESSURE => ("control", "cg_finish_pressure"),
    PRESSURE_GRADIENT => ("pressure_project", "gradient"),
    EXTRAPOLATE_1 => ("extrapolate_velocity", "extrapolate", 1),
    EXTRAPOLATE_2 => ("extrapolate_velocity", "extrapolate", 2),
    EXTRAPOLATE_3 => ("extrapolate_velocity", "extrapolate", 3),
    G2P => ("transfer_g2p", "g2p"),
    ADVECT => ("advect_particles", "advect"),
    WALLS => ("advect_particles", "walls"),
    DENSITY_SPLAT => ("transfer_p2g", "splat_density_only"),
    DENSITY_ASSEMBLE => ("density_correct", "assemble"),
    CG_FINISH_DENSITY => ("control", "cg_finish_density"),
    CG_FINISH_DENSITY_SUBSTEP => ("control", "cg_finish_density_substep"),
    DENSITY_GRADIENT => ("density_correct", "gradient"),
    DENSITY_SHIFT => ("density_correct", "shift"),
}

const SHADERS: [(&str, &str); 8] = [
    // the liquid-gas interface, imported by the transfer and the pressure (first: imports
    // come before their importers)
    (
        "two_phase",
        include_str!("../../shaders/liquid/two_phase.wgsl"),
    ),
    (
        "transfer_p2g",
        include_str!("../../shaders/liquid/transfer_p2g.wgsl"),
    ),
    (
        "forces_apply",
        include_str!("../../shaders/liquid/forces_apply.wgsl"),
    ),
    (
        "pressure_project",
        include_str!("../../shaders/liquid/pressure_project.wgsl"),
    ),
    (
        "extrapolate_velocity",
        include_str!("../../shaders/liquid/extrapolate_velocity.wgsl"),
    ),
    (
        "transfer_g2p",
        include_str!("../../shaders/liquid/transfer_g2p.wgsl"),
    ),
    (
        "advect_particles",
        include_str!("../../shaders/liquid/advect_particles.wgsl"),
    ),
    (
        "density_correct",
        include_str!("../../shaders/liquid/density_correct.wgsl"),
    ),
];

/// Register the liquid's shaders, kernels and stages.
pub(crate) fn register(r: &mut FluidRegistry) {
    r.features.push("liquid");
    for (stem, src) in SHADERS {
        r.add_shader(stem, src);
    }
    const L: &str = "liquid";
    r.add_kernels(KERNELS)
        .add_stage(StageDef::new("p2g", L, Place::Substep, 20, record_p2g))
        .add_stage(StageDef::new(
            "classify",
            L,
            Place::Substep,
            30,
            record_classify,
        ))
        .add_stage(StageDef::new(
            "forces",
            L,
            Place::Substep,
            40,
            record_forces,
        ))
        .add_stage(StageDef::new(
            "pressure",
            L,
            Place::Substep,
            50,
            record_pressure,
        ))
        .add_stage(StageDef::new(
            "extrapolate",
            L,
            Place::Substep,
            60,
            record_extrapolate,
        ))
        .add_stage(StageDef::new("g2p", L, Place::Substep, 70, record_g2p))
        .add_stage(StageDef::new(
            "advect",
            L,
            Place::Substep,
            90,
            record_advect,
        ))
        .add_stage(StageDef::new("walls", L, Place::Substep, 100, record_walls))
        .add_stage(
            StageDef::new(
                "correct_substep",
                L,
                Place::Substep,
                105,
                record_correct_substep,
            )
            .culled_by(corrects_every_substep),
        )
        .add_stage(StageDef::new("correct", L, Place::End, 10, record_correct));
}

fn plan(world: &World) -> LiquidPlan {
    world
        .get_resource::<LiquidPlan>()
        .copied()
        .unwrap_or_default()
}

/// The particle-to-grid transfer; with gas (the gas feature's plan), the gas's own splat
/// and its blend into the face velocities (MultiFLIP).
fn record_p2g(ctx: &StageCtx, pass: &mut ComputePass, world: &World) {
    let gas = world
        .get_resource::<crate::gas::GasPlan>()
        .is_some_and(|p| p.active);
    ctx.indirect(pass, P2G_SPLAT, ARGS_PARTICLES);
    if gas {
        ctx.indirect(pass, P2G_GAS, ARGS_PARTICLES);
    }
    ctx.indirect(pass, P2G_NORMALIZE, ARGS_GRID);
    if gas {
        ctx.indirect(pass, P2G_BLEND_GAS, ARGS_GRID);
    }
}

fn record_classify(ctx: &StageCtx, pass: &mut ComputePass, _: &World) {
    ctx.indirect(pass, CLASSIFY, ARGS_GRID);
    ctx.indirect(pass, CLASSIFY_EXPOSED, ARGS_GRID);
    ctx.indirect(pass, CLASSIFY_RESOLVE, ARGS_GRID);
}

fn record_forces(ctx: &StageCtx, pass: &mut ComputePass, _: &World) {
    ctx.indirect(pass, GRAVITY, ARGS_GRID);
}

/// The pressure projection. With ice bodies, their mass properties are measured first
/// (positions do not change before advection); dynamic bodies are coupled into the solve
/// (Batty et al. 2007), and their new velocities come from its pressure. With
/// `pressure_warm_start` the solve starts from the last substep's pressure (the GPU starts
/// it from zero while a body is coupled in: the body term of A x0 would need the coupling's
/// passes too), and each solution is kept for the next.
fn record_pressure(ctx: &StageCtx, pass: &mut ComputePass, world: &World) {
    let ice = world.get_resource::<IcePlan>().copied().unwrap_or_default();
    let plan = plan(world);
    if ice.rigid {
        record_measure(ctx, pass);
    }
    ctx.indirect(pass, PRESSURE_ASSEMBLE, ARGS_GRID);
    let coupling: &dyn Fn(&StageCtx, &mut ComputePass) = &record_coupling_response;
    let before_apply = ice.coupled.then_some(coupling);
    let warm = plan.warm_start.then_some(PRESSURE_WARM_START);
    record_cg(
        ctx,
        pass,
        CG_START_SUBSTEP,
        plan.iterations.0,
        before_apply,
        warm,
    );
    ctx.direct(pass, CG_FINISH_PRESSURE, 1);
    if plan.warm_start {
        ctx.indirect(pass, PRESSURE_KEEP, ARGS_GRID);
    }
    if ice.coupled {
        record_coupling_velocity(ctx, pass);
    }
    ctx.indirect(pass, PRESSURE_GRADIENT, ARGS_GRID);
}

fn record_extrapolate(ctx: &StageCtx, pass: &mut ComputePass, world: &World) {
    let layers = [EXTRAPOLATE_1, EXTRAPOLATE_2, EXTRAPOLATE_3];
    for k in layers.iter().take(plan(world).layers as usize) {
        ctx.indirect(pass, *k, ARGS_GRID);
    }
}

fn record_g2p(ctx: &StageCtx, pass: &mut ComputePass, _: &World) {
    ctx.indirect(pass, G2P, ARGS_PARTICLES);
}

fn record_advect(ctx: &StageCtx, pass: &mut ComputePass, _: &World) {
    ctx.indirect(pass, ADVECT, ARGS_PARTICLES);
}

fn record_walls(ctx: &StageCtx, pass: &mut ComputePass, _: &World) {
    ctx.indirect(pass, WALLS, ARGS_PARTICLES);
}

fn corrects_every_substep(world: &World) -> bool {
    let p = plan(world);
    p.density_correction && p.correct_every_substep
}

/// The position correction after a substep (`correct_every_substep`): the same passes as
/// the frame's, on this substep's particles and grid tiles, and none in an idle substep (a
/// frame that needs fewer than `max_substeps`). The next substep sorts and splats afresh.
fn record_correct_substep(ctx: &StageCtx, pass: &mut ComputePass, world: &World) {
    record_correction(ctx, pass, world, Correction::Substep);
}

/// Position correction, once per frame: its particle passes over every particle, its grid
/// passes on the last active substep's grid tiles (`ARGS_END`, set by the frame sort), in
/// `density_passes` passes, then the density splatted once more for the statistics (and
/// the gas's once-a-frame stages) from where the last pass moved the particles. With
/// `correct_every_substep` the substeps have corrected already, and this only sorts and
/// splats.
fn record_correct(ctx: &StageCtx, pass: &mut ComputePass, world: &World) {
    let at_end = if plan(world).correct_every_substep {
        Correction::SplatOnly
    } else {
        Correction::Frame
    };
    record_correction(ctx, pass, world, at_end);
}

/// Where a position correction is recorded, and whether it solves.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Correction {
    /// At the frame's end, over every particle.
    Frame,
    /// At the frame's end, only the count and the density splat (for the statistics).
    SplatOnly,
    /// At a substep's end: gated by the GPU on the substep being active.
    Substep,
}

fn record_correction(ctx: &StageCtx, pass: &mut ComputePass, world: &World, at: Correction) {
    let p = plan(world);
    let solves = p.density_correction && p.iterations.1 > 0;
    let passes = if at == Correction::SplatOnly || !solves {
        1
    } else {
        p.density_passes.max(1)
    };
    for _ in 0..passes {
        record_correction_pass(ctx, pass, &p, at);
    }
    if at == Correction::Frame && solves {
        // the statistics read the density of the particles as they end the frame, not as
        // the last pass found them before it moved them (as after a substep's correction)
        record_correction_pass(ctx, pass, &p, Correction::SplatOnly);
    }
}

/// One pass: the count and splat of the particles' density, then the solve and the shift.
fn record_correction_pass(ctx: &StageCtx, pass: &mut ComputePass, p: &LiquidPlan, at: Correction) {
    let n = ctx.particles;
    let substep = at == Correction::Substep;
    if substep {
        record_substep_end_sort(ctx, pass);
    } else {
        record_frame_sort(ctx, pass);
    }
    ctx.indirect(pass, CLASSIFY, ARGS_END);
    let particles = |pass: &mut ComputePass, k| {
        if substep {
            ctx.indirect(pass, k, ARGS_PARTICLES);
        } else {
            ctx.direct(pass, k, groups(n));
        }
    };
    particles(pass, DENSITY_SPLAT);
    if at != Correction::SplatOnly && p.density_correction && p.iterations.1 > 0 {
        let (start, finish) = if substep {
            (CG_START_DENSITY_SUBSTEP, CG_FINISH_DENSITY_SUBSTEP)
        } else {
            (CG_START_DENSITY, CG_FINISH_DENSITY)
        };
        record_frame_solve(ctx, pass, DENSITY_ASSEMBLE, start, finish, p.iterations.1);
        ctx.indirect(pass, DENSITY_GRADIENT, ARGS_END);
        particles(pass, DENSITY_SHIFT);
    }
}
