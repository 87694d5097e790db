// The multigrid's hierarchy, built once per solve (shaders/solver/multigrid.wgsl gives the
// method): `coarsen` makes each coarse level's operator from the level above, and
// `mark_live` lists the coarse tiles that hold an unknown within LIVE_REACH cells.
#import phasefluid::common::{partials, mg_a, mg_b, mg_x, mg_r, state_u, counters, C_MG_LIVE}
#import phasefluid::lattice::{unit, identity_row}
#import phasefluid::mg_levels::{
    NONE, level, lidx, a_at, LIVE_REACH, run_slot, tile_origin, job_whole, aggregate,
}

// Coarse operator of level l from level l - 1 (see the top of multigrid.wgsl).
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
    // aggregating, the coarse operator is P0^T A P0: the summed couplings and the summed
    // excess, whatever its kind (see multigrid.wgsl)
    let share = select(0.5, 1.0, aggregate());
    let excess_share = select(state_u.mg_excess, 1.0, aggregate());
    let diag = share * couplings + excess_share * max(excess, 0.0);
    // no unknown among the children, or only a sealed pocket of them with no excess (a
    // pure-Neumann null space this level cannot correct): a zero row, whose x is 0
    if diag <= 0.0 {
        mg_a[lv.off + i] = vec4<f32>(0.0);
        return;
    }
    mg_a[lv.off + i] = vec4<f32>(diag, share * upper);
}

var<workgroup> live_any: atomic<u32>;

// Mark workgroup wg of coarse level l (1 <= l < mg_tail_level) as working or not (see "Where
// matter is" in multigrid.wgsl), and zero the values of one that does not. Once per solve,
// after the coarse operators, over the whole level: the tile widened by LIVE_REACH cells, 64
// threads looking for a diagonal > 0.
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
