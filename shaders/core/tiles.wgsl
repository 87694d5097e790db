// The 4x4x4 tiles the CG and the grid passes work on, their lists, the faces each cell
// owns, and the multigrid's level shapes.
#define_import_path phasefluid::tiles

#import phasefluid::common::{FACE_ACC, params, face_acc, partials, dims, cell_total}
#import phasefluid::lattice::{face_index, unit}

// The CG's active 64-cell blocks (block index = workgroup of a full-grid dispatch), in any
// order, C_CG_BLOCKS of them: kept in `partials` past the reductions' slots (x, as bits;
// lavapipe binds at most 32 storage buffers per stage, so no buffer of its own).
fn cg_block_slot(k: u32) -> u32 {
    return 2u * ((params.counts.y + 63u) / 64u) + tile_count() + 16u + k;
}

// The rigid-fluid coupling's per-(body, tile) sums, two slots each (linear, angular), after
// the block list (sized in src/gpu/buffers.rs: MAX_BODIES * tiles pairs).
fn couple_slot(k: u32) -> u32 {
    let gp = (params.counts.y + 63u) / 64u;
    let gc = (cell_total() + 63u) / 64u;
    return 2u * gp + 2u * max(tile_count(), gc) + 16u + 2u * k;
}

// The CG works on 4x4x4 tiles of cells, one workgroup each (partials[tile] holds a tile's
// share of a dot product), so that an idle region is a set of whole idle tiles.
fn tile_dims() -> vec3<u32> {
    return (params.dims.xyz + vec3<u32>(3u)) / 4u;
}

fn tile_count() -> u32 {
    let t = tile_dims();
    return t.x * t.y * t.z;
}

// Cell coordinate of thread `lid` of tile `t` (it may overhang the grid).
fn tile_coord(t: u32, lid: u32) -> vec3<u32> {
    let td = tile_dims();
    let tc = vec3<u32>(t % td.x, (t / td.x) % td.y, t / (td.x * td.y));
    return 4u * tc + vec3<u32>(lid & 3u, (lid >> 2u) & 3u, lid >> 4u);
}

// Cell of thread `lid` of tile `t`, or 0xffffffff where the tile overhangs the grid.
fn tile_cell(t: u32, lid: u32) -> u32 {
    let c = tile_coord(t, lid);
    if any(c >= params.dims.xyz) {
        return 0xffffffffu;
    }
    return c.x + params.dims.x * (c.y + params.dims.y * c.z);
}

// The grid passes' tiles (issue #15 item 3). Each substep, after the sort, `grid_list`
// (sort_particles.wgsl) lists the tiles within `grid_reach()` tiles of a particle, in the .w
// of the CG's block-list slots, and the per-cell and per-face passes of the substep (the
// transfer's normalisation, classification, gravity, the pressure solve's assembly and
// set-up, the pressure gradient, extrapolation) run one workgroup per listed tile (`ARGS_GRID`). A dispatch of every tile (the
// once-a-frame stages' direct ones, or a full list) takes tile k as workgroup k: any order of
// the tiles gives the same bits, since these passes write each cell or face from values no
// other thread of the pass writes. Why the tiles left out are never read where it matters is
// argued at `grid_list`.
fn grid_tile(wg: u32, nwg: u32) -> u32 {
    if nwg >= tile_count() {
        return wg;
    }
    return bitcast<u32>(partials[cg_block_slot(wg)].w);
}

// The same list, copied into the words of face_acc after the faces', the gas's and the
// heat's: for the kernels that bind face_acc but not partials, and have no storage binding
// to spare under WebGPU's default 8 (the pressure's assembly and gradient).
fn grid_list_word(k: u32) -> u32 {
    return (FACE_ACC + 2u) * params.counts.z + 11u * cell_total() + k;
}

// A word of flags per tile after the list's copy: TILE_LISTED, which grid_list sets on the
// tiles it lists and clears on the rest (so between substeps it says whether a tile is in
// the last active substep's list), and TILE_HEAT (heat_splat.wgsl, heat_reset).
fn tile_flags_word(t: u32) -> u32 {
    return grid_list_word(tile_count()) + t;
}

const TILE_LISTED: i32 = 1;
const TILE_HEAT: i32 = 2;

fn grid_tile_acc(wg: u32, nwg: u32) -> u32 {
    if nwg >= tile_count() {
        return wg;
    }
    return u32(atomicLoad(&face_acc[grid_list_word(wg)]));
}

// Cell of thread `lid` of tile `t`; x = -1 where the tile overhangs the grid.
fn tile_cell_coord(t: u32, lid: u32) -> vec3<i32> {
    let c = tile_coord(t, lid);
    if any(c >= params.dims.xyz) {
        return vec3<i32>(-1);
    }
    return vec3<i32>(c);
}

// Cell of thread `lid` of grid workgroup `wg` of `nwg`; x = -1 where the tile overhangs the grid.
fn grid_coord(wg: u32, nwg: u32, lid: u32) -> vec3<i32> {
    return tile_cell_coord(grid_tile(wg, nwg), lid);
}

// Face k (0..5) that cell c owns: its low face on axis k (k < 3) and, on the grid's high side
// of axis k - 3, its high face too; NO_FACE otherwise. Every face has one owner.
const NO_FACE: u32 = 0xffffffffu;

fn owned_face(c: vec3<i32>, k: u32) -> u32 {
    if k < 3u {
        return face_index(k, c);
    }
    let a = k - 3u;
    if c[a] == dims()[a] - 1 {
        return face_index(a, c + unit(a));
    }
    return NO_FACE;
}

// The faces thread `lid` of grid workgroup `wg` of `nwg` works on: those its cell owns
// (NO_FACE for the rest, and for all six where the tile overhangs the grid).
fn grid_faces(wg: u32, nwg: u32, lid: u32) -> array<u32, 6> {
    return cell_faces(grid_coord(wg, nwg, lid));
}

// The faces cell c owns (all NO_FACE where c.x < 0).
fn cell_faces(c: vec3<i32>) -> array<u32, 6> {
    var fs = array<u32, 6>(NO_FACE, NO_FACE, NO_FACE, NO_FACE, NO_FACE, NO_FACE);
    if c.x >= 0 {
        for (var k = 0u; k < 6u; k++) {
            fs[k] = owned_face(c, k);
        }
    }
    return fs;
}

fn cg_block(k: u32) -> u32 {
    return bitcast<u32>(partials[cg_block_slot(k)].x);
}

// Multigrid levels: level 0 is the grid, level l + 1 halves level l (rounding up) until no
// axis is longer than MG_COARSEST cells (src/solver/multigrid.rs mirrors this).
const MG_COARSEST: u32 = 4u;

fn level_dims(l: u32) -> vec3<u32> {
    var n = params.dims.xyz;
    for (var k = 0u; k < l; k++) {
        n = (n + vec3<u32>(1u)) / 2u;
    }
    return n;
}

// 4x4x4 tiles of level l (the coarse levels' sweeps run one workgroup per tile).
fn level_tiles(l: u32) -> u32 {
    let t = (level_dims(l) + vec3<u32>(3u)) / 4u;
    return t.x * t.y * t.z;
}

fn level_cells(l: u32) -> u32 {
    let n = level_dims(l);
    return n.x * n.y * n.z;
}

fn level_count() -> u32 {
    var n = params.dims.xyz;
    var l = 1u;
    while max(n.x, max(n.y, n.z)) > MG_COARSEST {
        n = (n + vec3<u32>(1u)) / 2u;
        l++;
    }
    return l;
}

// The V-cycle's levels from this one down run in one workgroup (multigrid.wgsl, `tail`):
// the first coarse level of at most MG_TAIL_CELLS cells, or the coarsest.
const MG_TAIL_CELLS: u32 = 512u;

fn mg_tail_level() -> u32 {
    let levels = level_count();
    var l = 1u;
    while l + 1u < levels && level_cells(l) > MG_TAIL_CELLS {
        l++;
    }
    return l;
}

// First slot of coarse level l (>= 1) in mg_a, mg_b, mg_x, mg_r.
fn level_offset(l: u32) -> u32 {
    var n = params.dims.xyz;
    var off = 0u;
    for (var k = 1u; k < l; k++) {
        n = (n + vec3<u32>(1u)) / 2u;
        off += n.x * n.y * n.z;
    }
    return off;
}
