// The multigrid preconditioner of the shared CG: z = M r by one geometric V-cycle, in the
// manner of McAdams, Sifakis & Teran 2010 (red-black Gauss-Seidel smoothing, trilinear
// prolongation, restriction its transpose), with coarse operators built on the GPU at the
// start of every solve from the fine one, so the same V-cycle serves the pressure (ghost-fluid
// free surface, walls, ice coupling on the diagonal), the density correction and the heat
// solve (variable conductivity).
//
// Coarse operator. With P0 the piecewise-constant injection of a coarse cell into its 2x2x2
// children, P0^T A P0 is again a 7-point operator: a coarse face couples by the sum of the 4
// fine couplings across it, and a coarse cell's diagonal excess (its diagonal less its
// couplings: the Dirichlet terms of the free surface, or the heat capacity) is the sum of its
// children's. Against the trilinear prolongation that operator is twice too stiff in its
// couplings (the energy of a smooth field is P^T A P = 2 L on the coarse grid, P0^T A P0 =
// 4 L), so the coarse level takes half the summed couplings; the excess is halved too when it
// is a surface term (pressure, density: like a coupling, it scales with the face) and kept
// when it is a volume term (heat capacity). For the 7-point Laplacian this is the coarse
// grid's own Laplacian (rediscretisation, as in McAdams et al.), and it stays exact for
// variable coefficients, free surfaces and walls at every level, since it is built from the
// assembled rows. A coarse cell is an unknown where any child is one; elsewhere its row is
// zero (diagonal 0 marks it) and its value 0.
//
// Symmetry (PCG needs M symmetric positive definite): pre-smoothing is red then black from a
// zero guess, post-smoothing black then red, restriction is exactly the transpose of the
// prolongation (the same weights, clamped at the grid's edge so that a wall folds them back
// onto the cell), and the coarsest level runs a palindromic sequence of colour sweeps.
//
// Dispatch. Level 0 runs over the CG's active tiles (ARGS_CG, one workgroup per tile); level l
// >= 1 over its own 4x4x4 tiles, one workgroup each, from argument slot ARGS_MG + 3 (l - 1),
// written as (tiles, l + 1, 1) by the solve's start and zeroed with the CG's own on convergence. The
// level is num_workgroups.y - 1: only the workgroups of the last row work (the others, l of
// each, return at once), so one pipeline serves every level. From the first level of at most
// MG_TAIL_CELLS cells down (mg_tail_level), the rest of the V-cycle runs in one workgroup
// (`tail`, with storage barriers between its sweeps): small levels cost a dispatch each
// however little they hold, and on a software adapter a dispatch costs about as much as a
// sweep over 30k cells.
//
// Where matter is. On a coarse level below the tail, a 4x4x4 tile of the level is swept
// only if an unknown of its level (diagonal > 0) lies within LIVE_REACH cells of its cells:
// `mark_live`, once per solve after the coarse operators, lists those tiles, and
// `mg_live_args` (control.wgsl) sets the level's sweeps to one workgroup per listed tile, so
// a sparse level launches no workgroups for its empty tiles. Elsewhere every value is
// 0 whenever it is read, as a sweep over it would leave it: a cell with no unknown within 3
// cells has a zero row, no coupling into it, b = 0 and r = 0, and its prolonged x draws only
// on coarse cells whose children are all within 3 cells, so without unknowns and at 0 after
// their own smoothing. `mark_live` writes those zeros once, so the result is the same, bit
// for bit, as sweeping the whole level.
#import phasefluid::common::{
    cg_a, cg_r, cg_z, cg_q, cg_x, cg_p, partials, mg_a, mg_b, mg_x, mg_r, state_u, unit,
    cg_block, cg_block_slot, level_dims, level_cells, level_count, level_offset, level_tiles,
    mg_tail_level, params, identity_row, counters, C_MG_LIVE,
}

const NONE: u32 = 0xffffffffu;
// colour sweeps each way on the coarsest level (at most 4 cells a side)
const COARSEST_SWEEPS: u32 = 8u;
// threads of the tail's one workgroup
const TAIL_THREADS: u32 = 64u;

struct Level {
    l: u32,
    n: vec3<i32>,
    off: u32,
}

fn level(l: u32) -> Level {
    return Level(l, vec3<i32>(level_dims(l)), select(level_offset(l), 0u, l == 0u));
}

fn lidx(lv: Level, c: vec3<i32>) -> u32 {
    return u32(c.x + lv.n.x * (c.y + lv.n.y * c.z));
}

fn lcoord(lv: Level, i: u32) -> vec3<i32> {
    let n = vec3<u32>(lv.n);
    return vec3<i32>(vec3<u32>(i % n.x, (i / n.x) % n.y, i / (n.x * n.y)));
}

fn a_at(lv: Level, i: u32) -> vec4<f32> {
    if lv.l == 0u {
        return cg_a[i];
    }
    return mg_a[lv.off + i];
}

fn x_at(lv: Level, i: u32) -> f32 {
    if lv.l == 0u {
        return cg_z[i];
    }
    return mg_x[lv.off + i];
}

fn set_x(lv: Level, i: u32, v: f32) {
    if lv.l == 0u {
        cg_z[i] = v;
    } else {
        mg_x[lv.off + i] = v;
    }
}

fn b_at(lv: Level, i: u32) -> f32 {
    if lv.l == 0u {
        return cg_r[i];
    }
    return mg_b[lv.off + i];
}

// See "Where matter is" above.
const LIVE_REACH: i32 = 3;

// The first of level l's live tiles, listed in the .y of the CG's block list slots (whose .x
// hold the level-0 tiles): the coarse levels' tiles together are fewer than the fine ones.
fn run_base(l: u32) -> u32 {
    var s = 0u;
    for (var m = 1u; m < l; m++) {
        s += level_tiles(m);
    }
    return s;
}

fn run_slot(l: u32, k: u32) -> u32 {
    return cg_block_slot(run_base(l) + k);
}

// The tile workgroup wg of a sweep over level lv works on: on level 0 the CG's (cell_of
// reads its list), on a coarse level the wg-th of its live tiles (mark_live lists them, and
// mg_live_args dispatches as many workgroups).
fn run_tile(lv: Level, wg: u32) -> u32 {
    if lv.l == 0u {
        return wg;
    }
    return bitcast<u32>(partials[run_slot(lv.l, wg)].y);
}

// The cell a thread works on at its level (index NONE: none), with its coordinate: on level
// 0 from the tile's (no integer division per thread).
struct At {
    i: u32,
    c: vec3<i32>,
}

fn cell_of(lv: Level, wg: u32, lid: u32) -> At {
    if lv.l == 0u {
        let t = cg_block(wg);
        let td = (params.dims.xyz + vec3<u32>(3u)) / 4u;
        let tc = vec3<u32>(t % td.x, (t / td.x) % td.y, t / (td.x * td.y));
        let c = 4u * tc + vec3<u32>(lid & 3u, (lid >> 2u) & 3u, lid >> 4u);
        if any(c >= params.dims.xyz) {
            return At(NONE, vec3<i32>(0));
        }
        return At(c.x + params.dims.x * (c.y + params.dims.y * c.z), vec3<i32>(c));
    }
    let c = tile_origin(lv, wg) + vec3<i32>(vec3<u32>(lid & 3u, (lid >> 2u) & 3u, lid >> 4u));
    if any(c >= lv.n) {
        return At(NONE, vec3<i32>(0));
    }
    return At(lidx(lv, c), c);
}

// The first cell of tile t of level lv.
fn tile_origin(lv: Level, t: u32) -> vec3<i32> {
    let td = (vec3<u32>(lv.n) + vec3<u32>(3u)) / 4u;
    return vec3<i32>(4u * vec3<u32>(t % td.x, (t / td.x) % td.y, t / (td.x * td.y)));
}

// A thread of a dispatch over one level (the level is num_workgroups.y - 1: only the
// workgroups of the last row work, and on a coarse level above the tail only its live
// tiles): the level and the thread's cell. `work` is the same for the whole workgroup.
struct Job {
    lv: Level,
    i: u32,
    c: vec3<i32>,
    work: bool,
}

fn job(lid: u32, wg: vec3<u32>, nwg: vec3<u32>) -> Job {
    let lv = level(nwg.y - 1u);
    if wg.y != nwg.y - 1u {
        return Job(lv, NONE, vec3<i32>(0), false);
    }
    let at = cell_of(lv, run_tile(lv, wg.x), lid);
    return Job(lv, at.i, at.c, true);
}

// The same for the passes over a whole level, once per solve (coarsen, mark_live).
fn job_whole(lid: u32, wg: vec3<u32>, nwg: vec3<u32>) -> Job {
    let lv = level(nwg.y - 1u);
    if wg.y != nwg.y - 1u {
        return Job(lv, NONE, vec3<i32>(0), false);
    }
    let at = cell_of(lv, wg.x, lid);
    return Job(lv, at.i, at.c, true);
}

// Sum over the six neighbours j of a_ij x_j (the operator is stored by its upper half: the
// lower neighbour's coupling is in that neighbour's row).
fn off_sum(lv: Level, c: vec3<i32>, a: vec4<f32>) -> f32 {
    var s = 0.0;
    for (var ax = 0u; ax < 3u; ax++) {
        let e = unit(ax);
        let p = c + e;
        if p[ax] < lv.n[ax] && a[ax + 1u] != 0.0 {
            s += a[ax + 1u] * x_at(lv, lidx(lv, p));
        }
        let m = c - e;
        if m[ax] >= 0 {
            let j = lidx(lv, m);
            let am = a_at(lv, j)[ax + 1u];
            if am != 0.0 {
                s += am * x_at(lv, j);
            }
        }
    }
    return s;
}

fn parity(c: vec3<i32>) -> u32 {
    return u32(c.x + c.y + c.z) & 1u;
}

// One Gauss-Seidel update of cell i if it has colour `colour` (first: the other colour is
// still zero, whatever the buffer holds).
fn relax(lv: Level, i: u32, c: vec3<i32>, colour: u32, first: bool) {
    if parity(c) != colour {
        return;
    }
    let a = a_at(lv, i);
    if a.x <= 0.0 {
        // a coarse cell without an unknown
        set_x(lv, i, 0.0);
        return;
    }
    var s = 0.0;
    if !first {
        s = off_sum(lv, c, a);
    }
    set_x(lv, i, (b_at(lv, i) - s) / a.x);
}

var<workgroup> red: array<vec2<f32>, 64>;

@compute @workgroup_size(64)
fn smooth_first(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let at = job(lid, wg, nwg);
    let lv = at.lv;
    if !at.work {
        return;
    }
    if at.i != NONE {
        relax(lv, at.i, at.c, 0u, true);
    }
}

// Level 0 of an iteration's V-cycle, fused with the CG step before it (cg_solve's update_x):
// x += alpha p, r -= alpha q, then the first (red) sweep from zero, z = r / diag, which reads
// only the cell's own r. One pass instead of two, with the same arithmetic in the same order:
// the result is bit for bit that of update_x followed by smooth_first. Level 0's cells only
// (no coarse buffer is bound).
@compute @workgroup_size(64)
fn update_x_smooth_first(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
) {
    let at = cell_of(level(0u), wg.x, lid);
    if at.i == NONE {
        return;
    }
    let i = at.i;
    let alpha = state_u.alpha;
    cg_x[i] += alpha * cg_p[i];
    let r = cg_r[i] - alpha * cg_q[i];
    cg_r[i] = r;
    if parity(at.c) == 0u {
        // relax(level 0, red, first): (r - 0) / diag, and r - 0 is r exactly
        let a = cg_a[i];
        cg_z[i] = select(r / a.x, 0.0, a.x <= 0.0);
    }
}

@compute @workgroup_size(64)
fn smooth_black(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let at = job(lid, wg, nwg);
    let lv = at.lv;
    if !at.work {
        return;
    }
    if at.i != NONE {
        relax(lv, at.i, at.c, 1u, false);
    }
}

// The last sweep of the V-cycle. On level 0 it also leaves each tile's (r.z, r.r) in
// partials[tile], for the CG's beta and its convergence test (control.wgsl).
@compute @workgroup_size(64)
fn smooth_red(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let at = job(lid, wg, nwg);
    let lv = at.lv;
    if !at.work {
        return;
    }
    if at.i != NONE {
        relax(lv, at.i, at.c, 0u, false);
    }
    if lv.l != 0u {
        return;
    }
    var v = vec2<f32>(0.0);
    if at.i != NONE {
        let r = cg_r[at.i];
        v = vec2<f32>(r * cg_z[at.i], r * r);
    }
    red[lid] = v;
    workgroupBarrier();
    for (var off = 32u; off > 0u; off = off >> 1u) {
        if lid < off {
            red[lid] += red[lid + off];
        }
        workgroupBarrier();
    }
    if lid == 0u {
        partials[cg_block(wg.x)] = vec4<f32>(red[0], 0.0, 0.0);
    }
}

// Residual of level 0 into cg_q (which the CG does not need between update_x and apply).
@compute @workgroup_size(64)
fn residual_fine(@builtin(local_invocation_index) lid: u32, @builtin(workgroup_id) wg: vec3<u32>) {
    let lv = level(0u);
    let at = cell_of(lv, wg.x, lid);
    if at.i == NONE {
        return;
    }
    let a = cg_a[at.i];
    cg_q[at.i] = cg_r[at.i] - a.x * cg_z[at.i] - off_sum(lv, at.c, a);
}

fn residual_coarse_cell(lv: Level, i: u32) {
    let a = mg_a[lv.off + i];
    mg_r[lv.off + i] = mg_b[lv.off + i] - a.x * mg_x[lv.off + i] - off_sum(lv, lcoord(lv, i), a);
}

@compute @workgroup_size(64)
fn residual_coarse(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let at = job(lid, wg, nwg);
    let lv = at.lv;
    if !at.work {
        return;
    }
    if at.i != NONE {
        residual_coarse_cell(lv, at.i);
    }
}

// Trilinear weight with which fine coordinate f (one axis) draws on coarse coordinate k of a
// level n cells long: 3/4 from its parent, 1/4 from the parent's neighbour on its side, which
// at the edge of the grid is the parent itself.
fn weight(f: i32, k: i32, n: i32) -> f32 {
    let p = f >> 1u;
    let q = clamp(p + select(-1, 1, (f & 1) == 1), 0, n - 1);
    return select(0.0, 0.75, p == k) + select(0.0, 0.25, q == k);
}

fn residual_at(fine: Level, j: u32) -> f32 {
    if fine.l == 0u {
        return cg_q[j];
    }
    return mg_r[fine.off + j];
}

// b of coarse cell i of level lv = P^T (residual of the level above), on its unknowns.
fn restrict_cell(lv: Level, i: u32) {
    if mg_a[lv.off + i].x <= 0.0 {
        mg_b[lv.off + i] = 0.0;
        return;
    }
    let fine = level(lv.l - 1u);
    let k = lcoord(lv, i);
    // the fine cells 2k - 1 .. 2k + 2 of each axis, and their weights (0 outside the grid)
    var w: array<vec4<f32>, 3>;
    for (var ax = 0u; ax < 3u; ax++) {
        for (var d = 0; d < 4; d++) {
            let f = 2 * k[ax] + d - 1;
            var v = 0.0;
            if f >= 0 && f < fine.n[ax] {
                v = weight(f, k[ax], lv.n[ax]);
            }
            w[ax][d] = v;
        }
    }
    let base = 2 * k - vec3<i32>(1);
    var s = 0.0;
    for (var dz = 0; dz < 4; dz++) {
        if w[2][dz] == 0.0 {
            continue;
        }
        for (var dy = 0; dy < 4; dy++) {
            let wy = w[2][dz] * w[1][dy];
            if wy == 0.0 {
                continue;
            }
            // the row's first cell (x = 2k - 1, which is -1 only where its weight is 0)
            let row = base.x + fine.n.x * (base.y + dy + fine.n.y * (base.z + dz));
            for (var dx = 0; dx < 4; dx++) {
                let wx = w[0][dx];
                if wx != 0.0 {
                    s += wy * wx * residual_at(fine, u32(row + dx));
                }
            }
        }
    }
    mg_b[lv.off + i] = s;
}

@compute @workgroup_size(64)
fn restrict_residual(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let at = job(lid, wg, nwg);
    let lv = at.lv;
    if !at.work {
        return;
    }
    if at.i != NONE {
        restrict_cell(lv, at.i);
    }
}

// x of cell i of level lv += (P x of the level below) there.
fn prolong_cell(lv: Level, i: u32, c: vec3<i32>) {
    let co = level(lv.l + 1u);
    let p = c >> vec3<u32>(1u);
    let side = select(vec3<i32>(-1), vec3<i32>(1), (c & vec3<i32>(1)) == vec3<i32>(1));
    let q = clamp(p + side, vec3<i32>(0), co.n - vec3<i32>(1));
    var s = 0.0;
    for (var k = 0u; k < 8u; k++) {
        let pick = vec3<bool>((k & 1u) != 0u, (k & 2u) != 0u, (k & 4u) != 0u);
        let w = select(vec3<f32>(0.75), vec3<f32>(0.25), pick);
        s += w.x * w.y * w.z * mg_x[co.off + lidx(co, select(p, q, pick))];
    }
    set_x(lv, i, x_at(lv, i) + s);
}

@compute @workgroup_size(64)
fn prolong(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let at = job(lid, wg, nwg);
    let lv = at.lv;
    if !at.work {
        return;
    }
    if at.i != NONE {
        prolong_cell(lv, at.i, at.c);
    }
}

// Coarse operator of level l from level l - 1 (see the top of this file).
@compute @workgroup_size(64)
fn coarsen(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let at = job_whole(lid, wg, nwg);
    if at.i == NONE {
        return;
    }
    let lv = at.lv;
    let i = at.i;
    let fine = level(lv.l - 1u);
    let k = at.c;
    var excess = 0.0;
    // couplings across the coarse cell's upper faces (negative), and the magnitude of those
    // across its lower faces
    var upper = vec3<f32>(0.0);
    var lower = 0.0;
    for (var o = 0u; o < 8u; o++) {
        let oc = vec3<i32>(vec3<u32>(o & 1u, (o >> 1u) & 1u, o >> 2u));
        let f = 2 * k + oc;
        if any(f >= fine.n) {
            continue;
        }
        let a = a_at(fine, lidx(fine, f));
        // the couplings into the child from its lower neighbours (in their rows)
        var am = vec3<f32>(0.0);
        for (var ax = 0u; ax < 3u; ax++) {
            if f[ax] > 0 {
                am[ax] = a_at(fine, lidx(fine, f - unit(ax)))[ax + 1u];
            }
        }
        // An unknown by structure, not by value: on level 0 a row equal to the identity
        // can still be coupled from below (a liquid cell whose one open face leads down to
        // a neighbour); on the coarse levels a cell without one has a zero diagonal.
        var child = a.x > 0.0;
        if fine.l == 0u {
            child = !identity_row(a) || any(am != vec3<f32>(0.0));
        }
        if !child {
            continue;
        }
        var ex = a.x;
        for (var ax = 0u; ax < 3u; ax++) {
            ex += a[ax + 1u] + am[ax];
            if oc[ax] == 1 {
                upper[ax] += a[ax + 1u];
            } else {
                lower -= am[ax];
            }
        }
        excess += ex;
    }
    let couplings = lower - upper.x - upper.y - upper.z;
    let diag = 0.5 * couplings + state_u.mg_excess * max(excess, 0.0);
    // no unknown among the children, or only a sealed pocket of them with no excess (a
    // pure-Neumann null space this level cannot correct): a zero row, whose x is 0
    if diag <= 0.0 {
        mg_a[lv.off + i] = vec4<f32>(0.0);
        return;
    }
    mg_a[lv.off + i] = vec4<f32>(diag, 0.5 * upper);
}

var<workgroup> live_any: atomic<u32>;

// Mark workgroup wg of coarse level l (1 <= l < mg_tail_level) as working or not (see "Where
// matter is" above), and zero the values of one that does not. Once per solve, after the
// coarse operators, over the whole level: the tile widened by LIVE_REACH cells, 64 threads
// looking for a diagonal > 0.
@compute @workgroup_size(64)
fn mark_live(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let at = job_whole(lid, wg, nwg);
    if !at.work {
        return;
    }
    let lv = at.lv;
    if lid == 0u {
        atomicStore(&live_any, 0u);
    }
    workgroupBarrier();
    let o = tile_origin(lv, wg.x);
    let lo = max(o - vec3<i32>(LIVE_REACH), vec3<i32>(0));
    let hi = min(o + vec3<i32>(3 + LIVE_REACH), lv.n - vec3<i32>(1));
    let ext = vec3<u32>(hi - lo + vec3<i32>(1));
    let count = ext.x * ext.y * ext.z;
    var found = false;
    for (var k = lid; k < count && !found; k += 64u) {
        let d = vec3<u32>(k % ext.x, (k / ext.x) % ext.y, k / (ext.x * ext.y));
        found = mg_a[lv.off + lidx(lv, lo + vec3<i32>(d))].x > 0.0;
    }
    if found {
        atomicStore(&live_any, 1u);
    }
    workgroupBarrier();
    let live = atomicLoad(&live_any) != 0u;
    if lid == 0u && live {
        let k = atomicAdd(&counters[C_MG_LIVE + lv.l], 1u);
        partials[run_slot(lv.l, k)].y = bitcast<f32>(wg.x);
    }
    if !live && at.i != NONE {
        mg_x[lv.off + at.i] = 0.0;
        mg_r[lv.off + at.i] = 0.0;
        mg_b[lv.off + at.i] = 0.0;
    }
}

// The V-cycle from level mg_tail_level down, in one workgroup: restrict into that level,
// smooth, restrict, ... the coarsest level (at most 4x4x4 cells: COARSEST_SWEEPS red-black
// sweeps, then as many black-red, from zero), and back up to that level, whose x the
// prolongation of the level above then reads.
@compute @workgroup_size(64)
fn tail(@builtin(local_invocation_index) t: u32) {
    let top = mg_tail_level();
    let levels = level_count();
    let lt = level(top);
    for (var i = t; i < level_cells(top); i += TAIL_THREADS) {
        restrict_cell(lt, i);
    }
    storageBarrier();
    for (var l = top; l + 1u < levels; l++) {
        let lv = level(l);
        let n = level_cells(l);
        for (var i = t; i < n; i += TAIL_THREADS) {
            relax(lv, i, lcoord(lv, i), 0u, true);
        }
        storageBarrier();
        for (var i = t; i < n; i += TAIL_THREADS) {
            relax(lv, i, lcoord(lv, i), 1u, false);
        }
        storageBarrier();
        for (var i = t; i < n; i += TAIL_THREADS) {
            residual_coarse_cell(lv, i);
        }
        storageBarrier();
        let lc = level(l + 1u);
        for (var i = t; i < level_cells(l + 1u); i += TAIL_THREADS) {
            restrict_cell(lc, i);
        }
        storageBarrier();
    }
    let lb = level(levels - 1u);
    let nb = level_cells(levels - 1u);
    for (var s = 0u; s < 4u * COARSEST_SWEEPS; s++) {
        // forward: red, black, red, ...; backward: black, red, ... (a palindrome)
        let colour = select((s + 1u) & 1u, s & 1u, s < 2u * COARSEST_SWEEPS);
        for (var i = t; i < nb; i += TAIL_THREADS) {
            relax(lb, i, lcoord(lb, i), colour, s == 0u);
        }
        storageBarrier();
    }
    for (var l = levels - 1u; l > top; l--) {
        let lv = level(l - 1u);
        let n = level_cells(l - 1u);
        for (var i = t; i < n; i += TAIL_THREADS) {
            prolong_cell(lv, i, lcoord(lv, i));
        }
        storageBarrier();
        for (var i = t; i < n; i += TAIL_THREADS) {
            relax(lv, i, lcoord(lv, i), 1u, false);
        }
        storageBarrier();
        for (var i = t; i < n; i += TAIL_THREADS) {
            relax(lv, i, lcoord(lv, i), 0u, false);
        }
        storageBarrier();
    }
}
