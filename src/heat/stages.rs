//! The heat stage, once per frame and repeated per heat substep: particle heat to the grid,
//! the implicit transfer solve (the shared CG), the melting and freezing fronts, and the
//! grid's temperature back to the particles (paper §4.1–4.2).

use bevy::{prelude::*, render::render_resource::ComputePass, render::renderer::RenderQueue};

use super::HeatFrame;
use crate::{
    sim::{
        gpu::{
            FluidGpu,
            buffers::{ARGS_END, ARGS_GRID, MAX_EMITTERS},
            dispatch::{StageCtx, groups},
        },
        registry::{FluidRegistry, Place, StageDef},
        stages::record_end_args,
    },
    solver::{CG_START_HEAT, record_frame_solve},
};

crate::kernels! {
    HEAT_BEGIN => ("heat_splat", "heat_begin"),
    HEAT_RESET => ("heat_splat", "heat_reset"),
    HEAT_CLEAR => ("heat_splat", "heat_clear"),
    HEAT_GROUP_SPLAT => ("heat_subcell", "heat_group_splat"),
    HEAT_RELAX => ("heat_subcell", "heat_relax"),
    HEAT_SPLAT => ("heat_splat", "heat_splat"),
    HEAT_RESIDUAL => ("heat_splat", "heat_residual"),
    HEAT_CELLS => ("heat_splat", "heat_cells"),
    HEAT_ASSEMBLE => ("heat_transfer", "heat_assemble"),
    CG_FINISH_HEAT => ("control", "cg_finish_heat"),
    HEAT_FRONT => ("heat_transfer", "heat_front"),
    HEAT_UPDATE => ("heat_transfer", "heat_update"),
    THERMAL_BUOYANCY => ("buoyancy", "thermal_buoyancy"),
}

/// Register the heat shader, kernels and stage.
pub(crate) fn register(r: &mut FluidRegistry) {
    r.features.push("heat");
    // the shared module first: imports come before their importers
    r.add_shader(
        "heat_shared",
        include_str!("../../shaders/heat/heat_shared.wgsl"),
    )
    .add_shader(
        "heat_splat",
        include_str!("../../shaders/heat/heat_splat.wgsl"),
    )
    .add_shader(
        "heat_transfer",
        include_str!("../../shaders/heat/heat_transfer.wgsl"),
    )
    .add_shader(
        "heat_subcell",
        include_str!("../../shaders/heat/heat_subcell.wgsl"),
    )
    .add_shader("buoyancy", include_str!("../../shaders/heat/buoyancy.wgsl"))
    .add_kernels_on_demand(KERNELS, demanded)
    .add_stage(StageDef::new("heat", "heat", Place::End, 20, record_heat).culled_by(needed))
    // after gravity (Substep 40), before the sub-grid bubbles (45) and the pressure (50)
    .add_stage(
        StageDef::new("buoyancy", "heat", Place::Substep, 42, record_buoyancy).culled_by(buoyant),
    );
}

/// What the heat stage records this frame (render world).
#[derive(Resource, Clone, Copy, Debug, Default)]
pub struct HeatPlan {
    /// CG budget of each solve (0: the stage is culled).
    pub iterations: u32,
    /// Repeats (heat substeps).
    pub substeps: u32,
    /// Record the sharpening pass.
    pub sharpen: bool,
    /// Record the sub-cell relaxation passes.
    pub relax: bool,
    /// Record the thermal buoyancy each substep ([`super::buoyancy`]).
    pub buoyancy: bool,
}

/// `Render`, after the core's prepare: upload the emitters and plan the stage.
pub(crate) fn prepare_heat(
    frame: Res<HeatFrame>,
    gpu: Res<FluidGpu>,
    queue: Res<RenderQueue>,
    mut plan: ResMut<HeatPlan>,
) {
    *plan = HeatPlan::default();
    let Some(bufs) = gpu.buffers() else {
        return;
    };
    let n = frame.emitters.len().min(MAX_EMITTERS);
    if n > 0 {
        queue.write_buffer(
            &bufs.emitters,
            0,
            bytemuck::cast_slice(&frame.emitters[..n]),
        );
    }
    let run = gpu.plan.run && gpu.plan.substeps > 0;
    *plan = HeatPlan {
        iterations: if run && frame.heat {
            frame.iterations
        } else {
            0
        },
        substeps: frame.substeps.max(1),
        sharpen: frame.sharpen,
        relax: frame.relax,
        buoyancy: run && frame.heat && frame.buoyancy,
    };
}

/// The heat kernels are compiled once a frame has heat to transfer (an emitter, ice, or a
/// temperature that differs), which every frame that records them has.
fn demanded(world: &World) -> bool {
    world.get_resource::<HeatFrame>().is_some_and(|f| f.heat)
}

fn needed(world: &World) -> bool {
    world
        .get_resource::<HeatPlan>()
        .is_some_and(|p| p.iterations > 0)
}

fn buoyant(world: &World) -> bool {
    world.get_resource::<HeatPlan>().is_some_and(|p| p.buoyancy)
}

/// Thermal buoyancy on the liquid's faces (`shaders/heat/buoyancy.wgsl`).
fn record_buoyancy(ctx: &StageCtx, pass: &mut ComputePass, _: &World) {
    ctx.indirect(pass, THERMAL_BUOYANCY, ARGS_GRID);
}

fn record_heat(ctx: &StageCtx, pass: &mut ComputePass, world: &World) {
    let plan = world
        .get_resource::<HeatPlan>()
        .copied()
        .unwrap_or_default();
    // the particle passes over every particle, the grid passes on the frame's grid tiles
    let n = ctx.particles;
    record_end_args(ctx, pass);
    ctx.direct(pass, HEAT_RESET, groups(ctx.bufs.tiles));
    for _ in 0..plan.substeps {
        ctx.direct(pass, HEAT_BEGIN, 1);
        ctx.indirect(pass, HEAT_CLEAR, ARGS_END);
        if plan.relax {
            ctx.direct(pass, HEAT_GROUP_SPLAT, groups(n));
            ctx.direct(pass, HEAT_RELAX, groups(n));
        }
        ctx.direct(pass, HEAT_SPLAT, groups(n));
        if plan.sharpen {
            ctx.direct(pass, HEAT_RESIDUAL, groups(n));
        }
        ctx.indirect(pass, HEAT_CELLS, ARGS_END);
        record_frame_solve(
            ctx,
            pass,
            HEAT_ASSEMBLE,
            CG_START_HEAT,
            CG_FINISH_HEAT,
            plan.iterations,
        );
        ctx.indirect(pass, HEAT_FRONT, ARGS_END);
        ctx.direct(pass, HEAT_UPDATE, groups(n));
    }
}
