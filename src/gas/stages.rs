//! The `burst` stage, once per frame after the position correction: phase separation (each
//! particle back to its own side of the liquid–gas interface), the flood fill that finds the
//! bubbles open to free air, and the removal of their gas (`shaders/gas/bubbles.wgsl`); and
//! the `release` stage, after the heat stage: dissolved gas, boiling, condensation and the
//! seeding of gas particles (`shaders/gas/release.wgsl`, `shaders/gas/condense.wgsl`,
//! `shaders/gas/seeding.wgsl`).

use bevy::{prelude::*, render::render_resource::ComputePass};

use super::GasPlan;
use crate::sim::{
    gpu::{
        buffers::{ARGS_BUBBLES, ARGS_BURST, ARGS_GRID},
        dispatch::{StageCtx, groups},
    },
    registry::{FluidRegistry, Place, StageDef},
};

crate::kernels! {
    SEPARATE => ("bubbles", "separate", 1),
    BURST_CLEAR => ("bubbles", "burst_clear", 1),
    BURST_START => ("bubbles", "burst_start", 1),
    BURST_SWEEP_X => ("bubbles", "burst_sweep", 1),
    BURST_SWEEP_Y => ("bubbles", "burst_sweep", 2),
    BURST_SWEEP_Z => ("bubbles", "burst_sweep", 3),
    BURST_CHECK => ("bubbles", "burst_check", 1),
    BURST_REMOVE => ("bubbles", "burst_remove", 1),
    BUBBLE_INIT => ("bubbles", "bubble_init", 1),
    BUBBLE_SWEEP_X => ("bubbles", "bubble_sweep", 1),
    BUBBLE_SWEEP_Y => ("bubbles", "bubble_sweep", 2),
    BUBBLE_SWEEP_Z => ("bubbles", "bubble_sweep", 3),
    BUBBLE_COUNT => ("bubbles", "bubble_count", 1),
    DISSOLVE => ("release", "dissolve"),
    BOOKS_BEGIN => ("release", "books_begin"),
    RELEASE => ("release", "release"),
    CONDENSE_CLEAR => ("condense", "condense_clear"),
    CONDENSE_SUM => ("condense", "condense_sum"),
    CONDENSE_DEMAND => ("condense", "condense_demand"),
    CONDENSE_SHARE => ("condense", "condense_share"),
    CONDENSE_TAKE => ("condense", "condense_take"),
    CONDENSE_PENDING => ("condense", "condense_pending"),
    CONDENSE_DEPOSIT => ("condense", "condense_deposit"),
    CONDENSE_HEAT => ("condense", "condense_heat"),
    SEED_GATHER => ("seeding", "seed_gather"),
    SEED => ("seeding", "seed"),
    BOOKS_PARTICLES => ("release", "books_particles"),
    BOOKS_CELLS => ("release", "books_cells"),
    BOOKS_FINISH => ("release", "books_finish"),
    SUBGRID_CLEAR => ("subgrid", "subgrid_clear"),
    SUBGRID_MOVE => ("subgrid", "subgrid_move"),
    SUBGRID_PUSH => ("subgrid", "subgrid_push"),
    IISPH_LINK => ("iisph", "iisph_link"),
    IISPH_ARGS => ("iisph", "iisph_args"),
    IISPH_ORDER => ("iisph", "iisph_order"),
    IISPH_DENSITY => ("iisph", "iisph_density"),
    IISPH_SUM => ("iisph", "iisph_sum"),
    IISPH_PRESSURE => ("iisph", "iisph_pressure"),
    IISPH_FORCE => ("iisph", "iisph_force"),
    SUBGRID_ADVANCE => ("iisph", "subgrid_advance"),
    SUBGRID_MODE => ("subgrid", "subgrid_mode"),
}

/// Rounds of the flood fill (three line sweeps each) recorded per frame; the GPU stops at
/// the first round that opens nothing, and the rest are empty dispatches. A round opens
/// whole runs of gas along each axis, so a bubble whose path to the free air turns fewer
/// than this many times opens in one frame; a longer path keeps opening over the next
/// frames' fills only if it is reached again, so it is the practical limit on bubble shape.
pub const BURST_ROUNDS: u32 = 6;

/// Register the gas shader, kernels and stage.
pub(crate) fn register(r: &mut FluidRegistry) {
    r.features.push("gas");
    r.add_shader("bubbles", include_str!("../../shaders/gas/bubbles.wgsl"))
        // the import module first (the registry's rule for `#define_import_path`)
        .add_shader("boiling", include_str!("../../shaders/gas/boiling.wgsl"))
        .add_shader("release", include_str!("../../shaders/gas/release.wgsl"))
        .add_shader("seeding", include_str!("../../shaders/gas/seeding.wgsl"))
        .add_shader("condense", include_str!("../../shaders/gas/condense.wgsl"))
        .add_shader(
            "subgrid_shared",
            include_str!("../../shaders/gas/subgrid_shared.wgsl"),
        )
        .add_shader("subgrid", include_str!("../../shaders/gas/subgrid.wgsl"))
        .add_shader(
            "iisph_neighbours",
            include_str!("../../shaders/gas/iisph_neighbours.wgsl"),
        )
        .add_shader("iisph", include_str!("../../shaders/gas/iisph.wgsl"))
        .add_kernels_on_demand(KERNELS, demanded)
        .add_stage(StageDef::new("burst", "gas", Place::End, 15, record_burst).culled_by(needed))
        // after gravity (Substep 40), before the pressure (50): the drag's reaction is
        // projected with the liquid
        .add_stage(
            StageDef::new("subgrid", "gas", Place::Substep, 45, record_subgrid)
                .culled_by(subgrid_on),
        )
        // after the spawns (Begin 0): new liquid starts saturated at its spawn temperature
        .add_stage(
            StageDef::new("dissolve", "gas", Place::Begin, 5, record_dissolve).culled_by(releasing),
        )
        // after the heat stage (End 20): the temperatures it releases by are this frame's
        .add_stage(
            StageDef::new("release", "gas", Place::End, 25, record_release).culled_by(releasing),
        );
}

/// The gas kernels are compiled once the domain holds gas, can release some, or has an
/// injector (every frame that records them has one of these: [`GasPlan::active`]).
fn demanded(world: &World) -> bool {
    world
        .get_resource::<crate::gas::GasFrame>()
        .is_some_and(|f| f.compile)
}

fn needed(world: &World) -> bool {
    world.get_resource::<GasPlan>().is_some_and(|p| p.active)
}

fn subgrid_on(world: &World) -> bool {
    world
        .get_resource::<GasPlan>()
        .is_some_and(|p| p.active && p.subgrid)
}

/// Sub-grid bubbles, each substep (`shaders/gas/subgrid.wgsl`, `shaders/gas/iisph.wgsl`): the drag's reaction is
/// gathered in the faces' gas momentum slots, free after the transfer's blend; then the
/// IISPH pressure between the bubbles (its iterations, where the scene asks for any), and
/// the bubbles move.
fn record_subgrid(ctx: &StageCtx, pass: &mut ComputePass, world: &World) {
    let n = groups(ctx.particles);
    ctx.indirect(pass, SUBGRID_CLEAR, ARGS_GRID);
    ctx.direct(pass, SUBGRID_MOVE, n);
    ctx.indirect(pass, SUBGRID_PUSH, ARGS_GRID);
    let iterations = world
        .get_resource::<GasPlan>()
        .map_or(0, |p| p.subgrid_iterations);
    if iterations > 0 {
        // the bubbles listed, then passes over the list alone
        ctx.direct(pass, IISPH_LINK, n);
        ctx.direct(pass, IISPH_ARGS, 1);
        ctx.indirect(pass, IISPH_ORDER, ARGS_BUBBLES);
        ctx.indirect(pass, IISPH_DENSITY, ARGS_BUBBLES);
        for _ in 0..iterations {
            ctx.indirect(pass, IISPH_SUM, ARGS_BUBBLES);
            ctx.indirect(pass, IISPH_PRESSURE, ARGS_BUBBLES);
        }
        ctx.indirect(pass, IISPH_FORCE, ARGS_BUBBLES);
    }
    ctx.direct(pass, SUBGRID_ADVANCE, n);
}

fn releasing(world: &World) -> bool {
    world
        .get_resource::<GasPlan>()
        .is_some_and(|p| p.active && p.release)
}

/// New liquid's dissolved air (`shaders/gas/release.wgsl`).
fn record_dissolve(ctx: &StageCtx, pass: &mut ComputePass, _: &World) {
    ctx.direct(pass, DISSOLVE, groups(ctx.particles));
}

/// Dissolved gas and boiling (`shaders/gas/release.wgsl`): release, condensation
/// (`condense.wgsl`), seeding (`seeding.wgsl`), and the books.
fn record_release(ctx: &StageCtx, pass: &mut ComputePass, _: &World) {
    let (n, cells) = (groups(ctx.particles), groups(ctx.bufs.cells));
    ctx.direct(pass, BOOKS_BEGIN, 1);
    ctx.direct(pass, RELEASE, n);
    // vapour in subcooled liquid condenses before the seeding (its air may seed again)
    ctx.direct(pass, CONDENSE_CLEAR, cells);
    ctx.direct(pass, CONDENSE_SUM, n);
    ctx.direct(pass, CONDENSE_DEMAND, cells);
    ctx.direct(pass, CONDENSE_SHARE, cells);
    ctx.direct(pass, CONDENSE_TAKE, n);
    ctx.direct(pass, CONDENSE_PENDING, cells);
    ctx.direct(pass, CONDENSE_DEPOSIT, cells);
    ctx.direct(pass, CONDENSE_HEAT, n);
    ctx.direct(pass, SEED_GATHER, cells);
    // one workgroup: the seeds in cell order take the free slots in index order
    ctx.direct(pass, SEED, 1);
    ctx.direct(pass, BOOKS_PARTICLES, n);
    ctx.direct(pass, BOOKS_CELLS, cells);
    ctx.direct(pass, BOOKS_FINISH, 1);
}

fn record_burst(ctx: &StageCtx, pass: &mut ComputePass, world: &World) {
    ctx.direct(pass, SEPARATE, groups(ctx.particles));
    ctx.direct(pass, BURST_CLEAR, groups(ctx.bufs.cells));
    ctx.direct(pass, BURST_START, 1);
    for _ in 0..BURST_ROUNDS {
        for sweep in [BURST_SWEEP_X, BURST_SWEEP_Y, BURST_SWEEP_Z] {
            ctx.indirect(pass, sweep, ARGS_BURST);
        }
        ctx.direct(pass, BURST_CHECK, 1);
    }
    ctx.direct(pass, BURST_REMOVE, groups(ctx.particles));
    // the bubbles that stay, labelled by component for the statistics (the fill's marks and
    // indirect slot are reused)
    ctx.direct(pass, BUBBLE_INIT, groups(ctx.bufs.cells));
    for _ in 0..BURST_ROUNDS {
        for sweep in [BUBBLE_SWEEP_X, BUBBLE_SWEEP_Y, BUBBLE_SWEEP_Z] {
            ctx.indirect(pass, sweep, ARGS_BURST);
        }
        ctx.direct(pass, BURST_CHECK, 1);
    }
    ctx.direct(pass, BUBBLE_COUNT, groups(ctx.bufs.cells));
    if subgrid_on(world) {
        // which gas is sub-grid, the sub-grid bubbles that reached the surface, and the
        // statistics of the bubbles that moved this frame
        ctx.direct(pass, SUBGRID_MODE, groups(ctx.particles));
    }
}

#[cfg(test)]
mod tests {
    /// The WGSL's indirect slots are the ones Rust allocates.
    #[test]
    fn burst_slot_matches() {
        assert_eq!(
            slot(include_str!("../../shaders/gas/bubbles.wgsl"), "ARGS_BURST"),
            super::ARGS_BURST
        );
        assert_eq!(
            slot(include_str!("../../shaders/gas/iisph.wgsl"), "ARGS_BUBBLES"),
            super::ARGS_BUBBLES
        );
    }

    fn slot(src: &str, name: &str) -> u64 {
        let line = src
            .lines()
            .find(|l| l.starts_with(&format!("const {name}")))
            .expect("the slot's constant");
        let v: u64 = line
            .split('=')
            .nth(1)
            .and_then(|s| {
                s.trim()
                    .trim_end_matches(';')
                    .trim_end_matches('u')
                    .parse()
                    .ok()
            })
            .expect("a u32 literal");
        v
    }
}
