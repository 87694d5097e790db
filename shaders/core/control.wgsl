// GPU-side control: CFL substep sizing, indirect dispatch arguments, and the scalar steps of
// CG with its convergence test. Nothing here is read back to decide what runs next: a
// finished substep or a converged solve zeroes the indirect arguments of what follows.
#import phasefluid::common::{
    params, state, counters, partials, cell_total, particle_count, C_MAX_SPEED,
    FLAG_KEEP_REAL_TIME, C_CHECK_SEQ, C_NONFINITE, C_CG_BLOCKS, C_CG_BLOCKS_SEEN, C_STAGES_RUN,
    FLAG_MULTIGRID, C_MG_LIVE, C_GRID_TILES, C_GRID_TILES_SEEN, C_AIR_CELLS, C_PIN_CELL,
}
#import phasefluid::tiles::{tile_count, level_count, level_tiles, mg_tail_level}

// Indirect dispatch arguments, 3 u32 per slot (see ARGS_* in src/gpu/buffers.rs).
@group(3) @binding(0) var<storage, read_write> args: array<u32>;

const ARGS_PARTICLES: u32 = 0u;
const ARGS_CELLS: u32 = 3u;
const ARGS_FACES: u32 = 6u;
const ARGS_ONE: u32 = 9u;
const ARGS_CG: u32 = 12u;
const ARGS_BODY: u32 = 15u;
// the multigrid's coarse levels 1.., one slot each (x, level + 1, 1)
const ARGS_MG: u32 = 18u;
// the multigrid's tail (one workgroup), after the 9 level slots
const ARGS_MG_TAIL: u32 = 45u;
// one thread per tile, and one workgroup per listed grid tile (after the bursting's slot, 48)
const ARGS_TILES: u32 = 51u;
const ARGS_GRID: u32 = 54u;
// the last substep's grid tiles, for the sort's clear
const ARGS_CLEAR: u32 = 57u;
// the once-a-frame stages' grid tiles (end_args)
const ARGS_END: u32 = 60u;

fn groups(n: u32) -> u32 {
    return (n + 63u) / 64u;
}

fn set_args(slot: u32, x: u32) {
    args[slot] = x;
    args[slot + 1u] = 1u;
    args[slot + 2u] = 1u;
}

@compute @workgroup_size(1)
fn frame_begin() {
    state.remaining = params.gravity_dt.w;
    state.substep = 0u;
    state.cfl_clamped = 0u;
    state.p_iters = 0u;
    state.p_residual = 0.0;
    state.d_iters = 0u;
    state.d_residual = 0.0;
    state.h_iters = 0u;
    state.h_residual = 0.0;
    state.couple_groups = 0u;
    atomicStore(&counters[C_CHECK_SEQ], 0u);
    atomicStore(&counters[C_CG_BLOCKS_SEEN], 0u);
    atomicStore(&counters[C_GRID_TILES_SEEN], 0u);
    atomicStore(&counters[C_STAGES_RUN], 0u);
    atomicStore(&counters[C_NONFINITE], 0xffffffffu);
    set_args(ARGS_PARTICLES, groups(particle_count()));
    set_args(ARGS_CELLS, groups(cell_total()));
    set_args(ARGS_FACES, groups(params.counts.z));
    set_args(ARGS_ONE, 1u);
    set_args(ARGS_TILES, groups(tile_count()));
}

@compute @workgroup_size(1)
fn substep_begin() {
    let frame_dt = params.gravity_dt.w;
    if state.remaining <= 1e-6 * frame_dt {
        state.is_active = 0u;
        set_args(ARGS_PARTICLES, 0u);
        set_args(ARGS_CELLS, 0u);
        set_args(ARGS_FACES, 0u);
        set_args(ARGS_ONE, 0u);
        set_args(ARGS_CG, 0u);
        set_args(ARGS_BODY, 0u);
        set_args(ARGS_TILES, 0u);
        set_args(ARGS_GRID, 0u);
        set_args(ARGS_CLEAR, 0u);
        return;
    }
    let h = params.origin_h.w;
    let g = length(params.gravity_dt.xyz);
    // Bridson's bound: the speed a particle can gain from gravity within one cell.
    let umax = bitcast<f32>(atomicLoad(&counters[C_MAX_SPEED])) + sqrt(5.0 * h * g) + 1e-6;
    let dt_cfl = params.solver.y * h / umax;
    var dt = dt_cfl;
    let last = state.substep + 1u >= params.walls.y;
    if state.remaining <= dt_cfl {
        dt = state.remaining;
    } else if last {
        // out of substeps: keep the CFL step and drop the rest of the frame (the simulation
        // runs slower than real time but stays stable), unless the scene asks to keep time
        state.cfl_clamped = 1u;
        if (params.walls.w & FLAG_KEEP_REAL_TIME) != 0u {
            dt = state.remaining;
        }
    } else if state.remaining < 2.0 * dt_cfl {
        dt = 0.5 * state.remaining;
    }
    state.dt = dt;
    state.remaining = state.remaining - dt;
    if state.remaining < 1e-6 * frame_dt {
        state.remaining = 0.0;
    }
    state.time += dt;
    state.substep += 1u;
    state.is_active = 1u;
    atomicStore(&counters[C_MAX_SPEED], 0u);
    // the sort clears the last substep's grid tiles (every tile in the first frame), and
    // lists this substep's afresh
    let listed = atomicLoad(&counters[C_GRID_TILES]);
    set_args(ARGS_CLEAR, select(listed, tile_count(), state.step == 0u));
    atomicStore(&counters[C_AIR_CELLS], 0u);
    atomicStore(&counters[C_PIN_CELL], 0xffffffffu);
    atomicStore(&counters[C_GRID_TILES], 0u);
    set_args(ARGS_PARTICLES, groups(particle_count()));
    set_args(ARGS_CELLS, groups(cell_total()));
    set_args(ARGS_FACES, groups(params.counts.z));
    set_args(ARGS_ONE, 1u);
    set_args(ARGS_TILES, groups(tile_count()));
}

// After `grid_list` (sort_particles.wgsl): the substep's grid passes run on its tiles.
@compute @workgroup_size(1)
fn grid_args() {
    let n = select(0u, atomicLoad(&counters[C_GRID_TILES]), state.is_active != 0u);
    set_args(ARGS_GRID, n);
    atomicMax(&counters[C_GRID_TILES_SEEN], n);
}

// Recorded first by each once-a-frame stage that works on grid tiles (the position
// correction, the heat, the statistics): they run on the last active substep's grid tiles. An idle substep zeroes ARGS_GRID but leaves the list and
// its count (substep_begin returns first), and the first frame lists every tile. Every
// particle lies within them by the substeps' margin less one substep's path and the
// correction's half-cell shift, which leaves 3.5 cells at least (grid_reach in
// sort_particles.wgsl): the heat's splat, its neighbour reads and the correction's stencils
// need no more.
@compute @workgroup_size(1)
fn end_args() {
    set_args(ARGS_END, atomicLoad(&counters[C_GRID_TILES]));
}

// The same for a pass at a substep's end (the position correction after every substep,
// `correct_every_substep`): none in an idle substep, whose particles were corrected at the
// end of the last active one.
@compute @workgroup_size(1)
fn end_args_substep() {
    set_args(ARGS_END, select(0u, atomicLoad(&counters[C_GRID_TILES]), state.is_active != 0u));
}

var<workgroup> red: array<vec3<f32>, 64>;

// Sum partials[0..tiles) in a fixed order (bitwise reproducible).
fn reduce_partials(lid: u32) -> vec3<f32> {
    let n = tile_count();
    var s = vec3<f32>(0.0);
    for (var i = lid; i < n; i += 64u) {
        s += partials[i].xyz;
    }
    red[lid] = s;
    workgroupBarrier();
    for (var off = 32u; off > 0u; off = off >> 1u) {
        if lid < off {
            red[lid] += red[lid + off];
        }
        workgroupBarrier();
    }
    return red[0];
}

// The CG's indirect arguments: its tiles, the coupling's bodies, the multigrid's levels
// (all zero once the solve is done).
fn set_solve_args(tiles: u32, done: bool) {
    set_args(ARGS_CG, select(tiles, 0u, done));
    set_args(ARGS_BODY, select(state.couple_groups, 0u, done));
    if (params.walls.w & FLAG_MULTIGRID) != 0u {
        let levels = level_count();
        for (var l = 1u; l < levels; l++) {
            let slot = ARGS_MG + 3u * (l - 1u);
            args[slot] = select(level_tiles(l), 0u, done);
            args[slot + 1u] = l + 1u;
            args[slot + 2u] = 1u;
        }
        set_args(ARGS_MG_TAIL, select(1u, 0u, done));
    }
}

// init's partials: (r.z, b.b, r.r). Started cold r = b; started warm (the pressure from the
// last substep's) r = b - A x0, which may already meet the tolerance.
fn cg_start(lid: u32, gate: bool, tol: f32, excess: f32) {
    let s = reduce_partials(lid);
    if lid != 0u {
        return;
    }
    state.tol = tol;
    state.mg_excess = excess;
    state.rz = s.x;
    state.bb = s.y;
    state.rr = s.z;
    state.iters = 0u;
    // (a cold start's r.r is its b.b, bit for bit: never below it, so only a warm start can
    // stop here, and a non-finite system runs on as it did)
    let done = !gate || s.y <= 0.0 || (s.z < s.y && s.z <= tol * tol * s.y);
    state.done = select(0u, 1u, done);
    // the blocks kernel listed the active blocks; take the count and reset it for the next solve
    let listed = atomicLoad(&counters[C_CG_BLOCKS]);
    atomicStore(&counters[C_CG_BLOCKS], 0u);
    // the multigrid's mark_live lists each coarse level's live tiles afresh
    for (var l = 0u; l < 12u; l++) {
        atomicStore(&counters[C_MG_LIVE + l], 0u);
    }
    if !done {
        atomicMax(&counters[C_CG_BLOCKS_SEEN], listed);
    }
    set_solve_args(listed, done);
}

// After the multigrid's mark_live: each coarse level above the tail sweeps one workgroup
// per live tile (a solve already done keeps its zeros).
@compute @workgroup_size(1)
fn mg_live_args() {
    let tail = min(mg_tail_level(), level_count());
    for (var l = 1u; l < tail; l++) {
        let slot = ARGS_MG + 3u * (l - 1u);
        args[slot] = select(0u, atomicLoad(&counters[C_MG_LIVE + l]), args[slot] != 0u);
    }
}

// Start of a solve inside a substep: skipped when the substep is inactive.
@compute @workgroup_size(64)
fn cg_start_substep(@builtin(local_invocation_index) lid: u32) {
    // the pressure: its Dirichlet terms are surface terms
    cg_start(lid, state.is_active != 0u, params.tolerances.x, 0.5);
}

// Start of a once-per-frame solve.
fn cg_start_frame(lid: u32, gate: bool, tol: f32, excess: f32) {
    // the rigid-fluid coupling belongs to the pressure solve only
    if lid == 0u {
        state.couple_groups = 0u;
    }
    workgroupBarrier();
    cg_start(lid, gate, tol, excess);
}

@compute @workgroup_size(64)
fn cg_start_density(@builtin(local_invocation_index) lid: u32) {
    cg_start_frame(lid, true, params.tolerances.y, 0.5);
}

// The density correction at a substep's end: skipped when the substep is inactive.
@compute @workgroup_size(64)
fn cg_start_density_substep(@builtin(local_invocation_index) lid: u32) {
    cg_start_frame(lid, state.is_active != 0u, params.tolerances.y, 0.5);
}

// the heat solve: its diagonal excess is the cells' heat capacity, a volume term
@compute @workgroup_size(64)
fn cg_start_heat(@builtin(local_invocation_index) lid: u32) {
    cg_start_frame(lid, true, params.tolerances.z, 1.0);
}

// Multigrid: the first preconditioned residual z = M b is in, with (b.z, b.b) in partials.
@compute @workgroup_size(64)
fn cg_first(@builtin(local_invocation_index) lid: u32) {
    if state.done != 0u {
        return;
    }
    let s = reduce_partials(lid);
    if lid != 0u {
        return;
    }
    state.beta = 0.0;
    state.rz = s.x;
    if s.x <= 0.0 {
        state.done = 1u;
        set_solve_args(0u, true);
    }
}

@compute @workgroup_size(64)
fn cg_alpha(@builtin(local_invocation_index) lid: u32) {
    if state.done != 0u {
        return;
    }
    let s = reduce_partials(lid);
    if lid != 0u {
        return;
    }
    if s.x <= 0.0 {
        state.done = 1u;
        set_solve_args(0u, true);
        state.alpha = 0.0;
        return;
    }
    state.alpha = state.rz / s.x;
}

@compute @workgroup_size(64)
fn cg_beta(@builtin(local_invocation_index) lid: u32) {
    if state.done != 0u {
        return;
    }
    let s = reduce_partials(lid);
    if lid != 0u {
        return;
    }
    state.iters += 1u;
    state.rr = s.y;
    let tol = state.tol;
    if s.y <= tol * tol * state.bb {
        state.done = 1u;
        set_solve_args(0u, true);
        state.beta = 0.0;
        return;
    }
    state.beta = s.x / state.rz;
    state.rz = s.x;
}

fn relative_residual() -> f32 {
    if state.bb <= 0.0 {
        return 0.0;
    }
    return sqrt(state.rr / state.bb);
}

@compute @workgroup_size(1)
fn cg_finish_pressure() {
    if state.is_active == 0u {
        return;
    }
    state.p_iters = max(state.p_iters, state.iters);
    state.p_residual = max(state.p_residual, relative_residual());
    // the coupling's last pass reads the solution (rigid_coupling.wgsl: done selects x)
    state.done = 1u;
    set_args(ARGS_BODY, state.couple_groups);
}

@compute @workgroup_size(1)
fn cg_finish_heat() {
    state.h_iters = state.iters;
    state.h_residual = relative_residual();
}

@compute @workgroup_size(1)
fn cg_finish_density() {
    finish_density();
}

fn finish_density() {
    state.d_iters = state.iters;
    state.d_residual = relative_residual();
}

// At a substep's end: an idle substep leaves the last active one's figures.
@compute @workgroup_size(1)
fn cg_finish_density_substep() {
    if state.is_active != 0u {
        finish_density();
    }
}
