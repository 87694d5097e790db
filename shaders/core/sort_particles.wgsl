// Stage 1: counting sort of particles by cell. `count` builds per-cell counts, `scan` turns
// them into start offsets (one workgroup), `scatter` writes particle indices in cell order.
#import phasefluid::common::{
    params, counters, p_pos, p_phase, sorting, cell_count, cell_weight, cell_flag, face_acc,
    cell_solid, off_grid, gas_on, gas_acc, dims, cell_total, particle_count, FACE_ACC,
    PHASE_SOLID, PHASE_GAS, DYNAMIC_ICE_UNIT, C_AIR_CELLS, C_PIN_CELL, C_GRID_TILES, FLAG_CULL,
    state, partials,
}
#import phasefluid::lattice::{cell_start, to_grid, cell_index}
#import phasefluid::tiles::{
    cg_block_slot, tile_count, tile_dims, tile_cell, grid_tile, grid_coord, grid_faces, NO_FACE,
    grid_list_word, tile_flags_word, TILE_LISTED,
}
#import phasefluid::bodies::{
    dynamic_ice,
}

fn particle_coord(i: u32) -> vec3<i32> {
    let g = to_grid(p_pos[i].xyz);
    return clamp(vec3<i32>(floor(g)), vec3<i32>(0), dims() - vec3<i32>(1));
}

fn particle_cell(i: u32) -> u32 {
    return cell_index(particle_coord(i));
}

// Zero the per-cell counters and the particle-to-grid accumulators on the last substep's grid
// tiles, the only place where they can be other than zero: every particle-to-grid splat of a
// substep or of the frame's end lands within 2 cells of particles that the substep's tiles
// reach by more than that (see grid_list). The sort runs it on ARGS_CLEAR (every tile in the
// first frame), the frame's end on ARGS_END (clear_marks).
@compute @workgroup_size(64)
fn clear_tiles(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    if lid == 0u {
        partials[cg_block_slot(grid_tile(wg.x, nwg.x))].z = 0.0;
    }
    let c = grid_coord(wg.x, nwg.x, lid);
    if c.x >= 0 {
        clear_cell(cell_index(c));
    }
    let fs = grid_faces(wg.x, nwg.x, lid);
    for (var k = 0u; k < 6u; k++) {
        if fs[k] != NO_FACE {
            clear_face(fs[k]);
        }
    }
}

fn clear_cell(i: u32) {
    atomicStore(&cell_count[i], 0u);
    atomicStore(&cell_weight[i], 0);
    atomicStore(&cell_solid[i], 0u);
    if gas_on() {
        atomicStore(&cell_count[cell_total() + i], 0u);
        atomicStore(&cell_weight[cell_total() + i], 0);
    }
}

fn clear_face(f: u32) {
    for (var k = 0u; k < FACE_ACC; k++) {
        atomicStore(&face_acc[FACE_ACC * f + k], 0);
    }
    if gas_on() {
        atomicStore(&face_acc[gas_acc(f)], 0);
        atomicStore(&face_acc[gas_acc(f) + 1u], 0);
    }
}

@compute @workgroup_size(64)
fn count(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= particle_count() || off_grid(i) {
        return;
    }
    let cc = particle_coord(i);
    let c = cell_index(cc);
    atomicAdd(&cell_count[c], 1u);
    // the particle's tile is occupied (grid_list); every writer writes the same value
    let td = vec3<i32>(tile_dims());
    let t = cc / 4;
    partials[cg_block_slot(u32(t.x + td.x * (t.y + td.y * t.z)))].z = 1.0;
    if p_phase[i] == PHASE_GAS {
        atomicAdd(&cell_count[cell_total() + c], 1u);
    }
    if p_phase[i] == PHASE_SOLID {
        // static ice blocks the flow; dynamic ice is part of it (counted apart, for classify)
        atomicAdd(&cell_solid[c], select(1u, DYNAMIC_ICE_UNIT, dynamic_ice(i)));
    }
}

// The position correction's count: dynamic ice is a wall there too, so over-dense liquid is
// spread away from the ice rather than into it.
@compute @workgroup_size(64)
fn count_frame(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= particle_count() || off_grid(i) {
        return;
    }
    let c = particle_cell(i);
    atomicAdd(&cell_count[c], 1u);
    if p_phase[i] == PHASE_GAS {
        atomicAdd(&cell_count[cell_total() + c], 1u);
    }
    if p_phase[i] == PHASE_SOLID {
        atomicAdd(&cell_solid[c], 1u);
    }
}

const SCAN_WG: u32 = 256u;
var<workgroup> chunk_sums: array<u32, 256>;

// Exclusive prefix sum of cell counts into the cell starts (cells + 1 of them), by one workgroup:
// each thread sums a contiguous chunk, the chunk sums are scanned in shared memory.
@compute @workgroup_size(256)
fn scan(@builtin(local_invocation_id) lid: vec3<u32>) {
    let n = cell_total();
    let per = (n + SCAN_WG - 1u) / SCAN_WG;
    let begin = min(lid.x * per, n);
    let end = min(begin + per, n);
    var s = 0u;
    for (var i = begin; i < end; i++) {
        s += atomicLoad(&cell_count[i]);
    }
    chunk_sums[lid.x] = s;
    workgroupBarrier();
    // Hillis-Steele inclusive scan of the 256 chunk sums
    for (var off = 1u; off < SCAN_WG; off = off << 1u) {
        var v = 0u;
        if lid.x >= off {
            v = chunk_sums[lid.x - off];
        }
        workgroupBarrier();
        chunk_sums[lid.x] += v;
        workgroupBarrier();
    }
    var run = chunk_sums[lid.x] - s;
    for (var i = begin; i < end; i++) {
        sorting[i] = run;
        run += atomicLoad(&cell_count[i]);
    }
    if lid.x == SCAN_WG - 1u {
        sorting[n] = chunk_sums[SCAN_WG - 1u];
    }
}

// Scatter particle indices into cell order; cell_count is reused as the per-cell cursor.
@compute @workgroup_size(64)
fn scatter(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= particle_count() || off_grid(i) {
        return;
    }
    let c = particle_cell(i);
    let slot = atomicSub(&cell_count[c], 1u) - 1u;
    sorting[cell_total() + 1u + cell_start(c) + slot] = i;
}

// After scatter the counters are zero; restore them from the start offsets, on the grid
// tiles (no particle lies outside them).
@compute @workgroup_size(64)
fn recount(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let cc = grid_coord(wg.x, nwg.x, lid);
    if cc.x < 0 {
        return;
    }
    let c = cell_index(cc);
    atomicStore(&cell_count[c], cell_start(c + 1u) - cell_start(c));
}

// The grid passes' tiles (grid_tile in tiles.wgsl), after the scatter. A tile is occupied
// where a particle on the grid (of any phase) lies in it (`count` marks it, in the .z of its
// block-list slot, which `clear_tiles` and `clear_marks` zero; the .y is scratch here, which the multigrid writes
// afresh in every solve before it reads it). `grid_near_x`, `grid_near_y` and `grid_list`
// widen the marks one axis at a time: a tile is listed where an occupied tile lies within
// `grid_reach()` tiles (Chebyshev), or every tile in the first frame or without culling.
//
// Why the tiles left out change no particle, bit for bit. A particle lies at least
// 4 grid_reach() cells from every unlisted tile. Within a substep it reads the grid within
// 2 cells of its path (the transfers' stencils), and its path is at most about cfl cells
// long (the CFL step is sized from the last substep's speeds, so allow 2 cfl). Inside the
// listed tiles every face and cell is recomputed each substep from the accumulators, which
// are zero wherever no splat reached since the last clear (`clear_tiles` clears the last
// substep's tiles, which cover every splat since; the frame's end clears the same tiles
// before its own splats, which its next substep's tiles cover), and the heat keeps its own
// words apart (heat_slot); only a listed face next to an unlisted one may read a
// stale value there, in the extrapolation (one face deeper per layer) and in the
// classification's neighbour test (one cell). So the stale values reach no particle while
// 4 grid_reach() >= 2 ceil(cfl) + layers + 3. What an unlisted tile holds is what the
// whole grid would hold there where a pass over the whole grid reads it (the multigrid's
// coarsening, the statistics): its cells were last classified when no particle was in them (a tile with
// particles stays listed the substep after, since no particle crosses 4 grid_reach() cells
// in one), so they are air, as the whole grid makes empty cells; its faces hold no
// particle weight, so their ice share is 0 (face_beta 1); every solve gives their cells the
// identity row and leaves their CG vectors at 0 (cg_solve.wgsl, init_grid); the once-a-frame
// stages run on the last substep's tiles too (end_args in control.wgsl), and the heat resets
// what it wrote on tiles that have left them (heat_reset). The first frame
// lists every tile, so that no buffer's initial zeros stand in for that.

// Reach of the grid tiles, in tiles (see above).
fn grid_reach() -> i32 {
    let cells = 2.0 * ceil(params.solver.y) + f32(params.walls.z) + 3.0;
    return i32(ceil(cells / 4.0));
}

fn tile_of(t: u32) -> vec3<i32> {
    let td = vec3<i32>(tile_dims());
    return vec3<i32>(i32(t) % td.x, (i32(t) / td.x) % td.y, i32(t) / (td.x * td.y));
}

// Is a tile within grid_reach() of tile t along `axis` marked in component `comp` of the
// block-list slots? (The reach is a box, taken one axis at a time: .z -> .y -> .z -> list.)
fn near_along(t: u32, axis: u32, comp: u32) -> bool {
    let td = vec3<i32>(tile_dims());
    let tc = tile_of(t);
    let r = grid_reach();
    let step = select(select(td.x * td.y, td.x, axis == 1u), 1, axis == 0u);
    let lo = max(tc[axis] - r, 0) - tc[axis];
    let hi = min(tc[axis] + r, td[axis] - 1) - tc[axis];
    for (var d = lo; d <= hi; d++) {
        if partials[cg_block_slot(u32(i32(t) + d * step))][comp] != 0.0 {
            return true;
        }
    }
    return false;
}

@compute @workgroup_size(64)
fn grid_near_x(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x < tile_count() {
        partials[cg_block_slot(id.x)].y = select(0.0, 1.0, near_along(id.x, 0u, 2u));
    }
}

@compute @workgroup_size(64)
fn grid_near_y(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x < tile_count() {
        partials[cg_block_slot(id.x)].z = select(0.0, 1.0, near_along(id.x, 1u, 1u));
    }
}

@compute @workgroup_size(64)
fn grid_list(@builtin(global_invocation_id) id: vec3<u32>) {
    let t = id.x;
    if t >= tile_count() {
        return;
    }
    let all = (params.walls.w & FLAG_CULL) == 0u || state.step == 0u;
    if all || near_along(t, 2u, 2u) {
        let k = atomicAdd(&counters[C_GRID_TILES], 1u);
        partials[cg_block_slot(k)].w = bitcast<f32>(t);
        atomicStore(&face_acc[grid_list_word(k)], i32(t));
        atomicOr(&face_acc[tile_flags_word(t)], TILE_LISTED);
    } else {
        // an unlisted tile holds no particle: it is free air (classify counts the rest)
        atomicAdd(&counters[C_AIR_CELLS], 1u);
        atomicAnd(&face_acc[tile_flags_word(t)], ~TILE_LISTED);
    }
}

// The frame's end clears the tiles' occupancy marks everywhere (grid_near_y leaves its
// y-widened marks on tiles it does not list), then the accumulators on the last substep's
// tiles (clear_tiles on ARGS_END): nothing outside them was splatted since they were last
// cleared. The counters C_AIR_CELLS and C_PIN_CELL that the classification adds to are
// left as they are: only the pressure reads them, after substep_begin has reset them.
@compute @workgroup_size(64)
fn clear_marks(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x < tile_count() {
        partials[cg_block_slot(id.x)].z = 0.0;
    }
}
