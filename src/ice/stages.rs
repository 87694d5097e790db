//! The ice stages: each body's mass properties measured before the pressure solve, the
//! coupling of dynamic bodies into that solve (their response J^T M^-1 J to each search
//! direction, and their velocity from its pressure), and the `rigid` stage: wall contact and
//! integration of every body, then the rigid move of its particles.

use bevy::{prelude::*, render::render_resource::ComputePass, render::renderer::RenderQueue};

use super::IceFrame;
use crate::sim::{
    gpu::{
        FluidGpu,
        buffers::{ARGS_BODY, ARGS_ONE, ARGS_PARTICLES, GpuBody},
        dispatch::StageCtx,
    },
    registry::{FluidRegistry, Place, StageDef},
};

crate::kernels! {
    RIGID_MEASURE => ("rigid_bodies", "measure"),
    RIGID_SOLVE => ("rigid_bodies", "solve"),
    RIGID_APPLY => ("rigid_bodies", "apply"),
    COUPLE_REDUCE => ("rigid_coupling", "couple_reduce"),
    COUPLE_SUM => ("rigid_coupling", "couple_sum"),
    COUPLE_VELOCITY => ("rigid_coupling", "couple_velocity"),
}

/// Register the ice shaders, kernels and stage.
pub(crate) fn register(r: &mut FluidRegistry) {
    r.features.push("ice");
    r.add_shader(
        "rigid_bodies",
        include_str!("../../shaders/ice/rigid_bodies.wgsl"),
    )
    .add_shader(
        "rigid_coupling",
        include_str!("../../shaders/ice/rigid_coupling.wgsl"),
    )
    .add_kernels_on_demand(KERNELS, demanded)
    .add_stage(StageDef::new("rigid", "ice", Place::Substep, 80, record_rigid).culled_by(needed));
}

/// What the ice stages record this frame (render world).
#[derive(Resource, Clone, Copy, Debug, Default)]
pub struct IcePlan {
    /// The rigid-body stage runs (some ice body exists).
    pub rigid: bool,
    /// Dynamic bodies are coupled into the pressure solve.
    pub coupled: bool,
}

/// Body states waiting for their upload.
#[derive(Resource, Default)]
pub(crate) struct IceUploads {
    last_frame: u64,
    generation: u64,
    pending: Vec<(u32, GpuBody)>,
}

/// `Render`, after the core's prepare: upload new bodies' states and plan the stages.
pub(crate) fn prepare_ice(
    frame: Res<IceFrame>,
    gpu: Res<FluidGpu>,
    queue: Res<RenderQueue>,
    mut uploads: ResMut<IceUploads>,
    mut plan: ResMut<IcePlan>,
) {
    *plan = IcePlan::default();
    let Some(bufs) = gpu.buffers() else {
        return;
    };
    if uploads.generation != gpu.generation() {
        // the buffers were rebuilt: states planned for the old ones are void
        uploads.generation = gpu.generation();
        uploads.pending.clear();
    }
    if frame.frame_id != uploads.last_frame {
        uploads.last_frame = frame.frame_id;
        uploads.pending.extend(frame.body_writes.iter().copied());
    }
    for (slot, body) in uploads.pending.drain(..) {
        let size = std::mem::size_of::<GpuBody>() as u64;
        queue.write_buffer(&bufs.bodies, slot as u64 * size, bytemuck::bytes_of(&body));
    }
    let run = gpu.plan.run && gpu.plan.substeps > 0;
    *plan = IcePlan {
        rigid: run && frame.rigid,
        coupled: run && frame.rigid && frame.coupled,
    };
}

/// The rigid-body kernels are compiled once the domain holds an ice body (which every frame
/// that records them has: [`IcePlan::rigid`]).
fn demanded(world: &World) -> bool {
    world.get_resource::<IceFrame>().is_some_and(|f| f.rigid)
}

fn needed(world: &World) -> bool {
    world.get_resource::<IcePlan>().is_some_and(|p| p.rigid)
}

/// Measure every body's mass properties (before the pressure solve of a substep).
pub fn record_measure(ctx: &StageCtx, pass: &mut ComputePass) {
    ctx.indirect(pass, RIGID_MEASURE, ARGS_ONE);
}

/// The bodies' response to the CG's search direction, before each operator product.
pub fn record_coupling_response(ctx: &StageCtx, pass: &mut ComputePass) {
    ctx.indirect(pass, COUPLE_REDUCE, ARGS_BODY);
    ctx.direct(pass, COUPLE_SUM, 1);
}

/// The dynamic bodies' velocity from the solved pressure.
pub fn record_coupling_velocity(ctx: &StageCtx, pass: &mut ComputePass) {
    ctx.indirect(pass, COUPLE_REDUCE, ARGS_BODY);
    ctx.direct(pass, COUPLE_VELOCITY, 1);
}

/// Wall contact and integration of each body, then the rigid move of its particles.
fn record_rigid(ctx: &StageCtx, pass: &mut ComputePass, _: &World) {
    ctx.indirect(pass, RIGID_SOLVE, ARGS_ONE);
    ctx.indirect(pass, RIGID_APPLY, ARGS_PARTICLES);
}
