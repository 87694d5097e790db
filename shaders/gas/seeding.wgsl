// Seeding (paper §4.3): after the release (release.wgsl) and the condensation
// (condense.wgsl), once per frame, a cell holding a gas particle's worth of released gas that
// has a nucleation site (a preset site on a closed wall, or gas already there) turns it into
// gas particles in free slots of the seed pool, deterministically (see seed_gather).
#import phasefluid::common::{
    params, state_u, counters, p_pos, p_vel, p_phase, p_gas, cell_count, cell_total, dims,
    PHASE_GAS, PHASE_FREE, C_SEEDED, C_SEED_AIR, C_SEED_VAP, gas_on, add64, C_FREE_TOP, C_SEEDS,
    hash,
}
#import phasefluid::lattice::{cell_index, cell_coord, wall_open}
#import phasefluid::boiling::{
    boiling, cell_release, SEED_UNITS, seeded_books,
}

// the seed pool's free slots in index order (scratch of `seed`)
@group(3) @binding(11) var<storage, read_write> seed_free: array<u32>;

// gas particles one cell seeds per frame at most
const MAX_SEEDS: u32 = 4u;

// A preset nucleation site: a cell on a closed wall of the domain, chosen at random (fixed
// for the run) with the share boiling.misc.y.
fn preset_site(c: u32) -> bool {
    let x = cell_coord(c);
    let n = dims();
    var wall = false;
    for (var a = 0u; a < 3u; a++) {
        wall = wall || (x[a] == 0 && !wall_open(2u * a)) || (x[a] == n[a] - 1 && !wall_open(2u * a + 1u));
    }
    if !wall {
        return false;
    }
    return f32(hash(c ^ boiling.pool.w) >> 8u) < boiling.misc.y * 16777216.0;
}

// A nucleation site: a preset one, or a cell that already holds gas (the last sort's count).
fn is_site(c: u32) -> bool {
    return preset_site(c) || (gas_on() && atomicLoad(&cell_count[cell_total() + c]) > 0u);
}

// Seeding runs in two deterministic passes, so that a run repeats bit for bit (with atomics
// racing for the same units or slots, which site took a cell's release and which slot a seed
// got changed from run to run):
// - `seed_gather` (per cell): a cell that is not a site hands what it released to the nearest
//   site within two cells (the first in scan order on a tie), as gas collects at the sites on a
//   pot's wall and on a rising bubble: a cell's own release is a small part of a gas particle
//   (water at 20 °C holds a fiftieth of its volume of air). Only sites receive, and a site
//   never hands on, so no unit is moved twice. Release with no site in reach waits in its
//   cell for one.
// - `seed` (one workgroup): the sites seed in cell order into the pool's free slots in index
//   order (slots that burst gas gave back sit below the pool's high-water mark, so they are
//   used first), through two prefix sums; when the pool is used up the gas waits in its cell,
//   counted.
@compute @workgroup_size(64)
fn seed_gather(@builtin(global_invocation_id) id: vec3<u32>) {
    let c = id.x;
    if c >= cell_total() {
        return;
    }
    let a = atomicLoad(&cell_release[c]);
    let v = atomicLoad(&cell_release[cell_total() + c]);
    if (a == 0u && v == 0u) || is_site(c) {
        return;
    }
    let x = cell_coord(c);
    var best = 0xffffffffu;
    var best_d = 13;
    for (var k = 0; k < 125; k++) {
        let o = vec3<i32>(k % 5 - 2, (k / 5) % 5 - 2, k / 25 - 2);
        let d = dot(o, o);
        let y = x + o;
        if d >= best_d || any(y < vec3<i32>(0)) || any(y >= dims()) {
            continue;
        }
        let j = cell_index(y);
        if is_site(j) {
            best = j;
            best_d = d;
        }
    }
    if best == 0xffffffffu {
        return;
    }
    atomicStore(&cell_release[c], 0u);
    atomicStore(&cell_release[cell_total() + c], 0u);
    atomicAdd(&cell_release[best], a);
    atomicAdd(&cell_release[cell_total() + best], v);
}

// Gas particles cell c seeds this frame: one per whole gas particle's worth, MAX_SEEDS at most.
fn seeds_wanted(c: u32) -> u32 {
    let a = atomicLoad(&cell_release[c]);
    let v = atomicLoad(&cell_release[cell_total() + c]);
    let whole = a / SEED_UNITS + v / SEED_UNITS + (a % SEED_UNITS + v % SEED_UNITS) / SEED_UNITS;
    if whole == 0u || !is_site(c) {
        return 0u;
    }
    return min(whole, MAX_SEEDS);
}

const PLAN_WG: u32 = 256u;
var<workgroup> plan_sums: array<u32, 256>;

// Exclusive prefix sum of s over the workgroup's threads (in thread order), and the total in
// plan_sums[PLAN_WG - 1] after the call.
fn plan_scan(lid: u32, s: u32) -> u32 {
    // (seed_free's writes before the call are seen by every thread after it)
    storageBarrier();
    workgroupBarrier();
    plan_sums[lid] = s;
    workgroupBarrier();
    for (var off = 1u; off < PLAN_WG; off = off << 1u) {
        var t = 0u;
        if lid >= off {
            t = plan_sums[lid - off];
        }
        workgroupBarrier();
        plan_sums[lid] += t;
        workgroupBarrier();
    }
    return plan_sums[lid] - s;
}

// Seed one gas particle into slot i from site c (its k-th this frame), taking one gas
// particle's worth of the composition (a, v) left there; returns what is left.
fn seed_one(c: u32, k: u32, i: u32, av: vec2<u32>) -> vec2<u32> {
    var a = av.x;
    var v = av.y;
    // the particle's composition is the cell's, in whole units
    var ua = u32(round(f32(SEED_UNITS) * f32(a) / (f32(a) + f32(v))));
    ua = min(ua, a);
    var uv = SEED_UNITS - ua;
    if uv > v {
        uv = v;
        ua = SEED_UNITS - v;
    }
    add64(C_SEED_AIR, ua);
    add64(C_SEED_VAP, uv);
    let h = params.origin_h.w;
    let lo = params.origin_h.xyz + vec3<f32>(cell_coord(c)) * h;
    let r = vec3<f32>(
        f32(hash(c * 3u + k * 7919u + state_u.step * 104729u) >> 8u),
        f32(hash(c * 5u + k * 6151u + state_u.step * 15485863u) >> 8u),
        f32(hash(c * 11u + k * 3571u + state_u.step * 32452843u) >> 8u),
    ) / 16777216.0;
    p_pos[i] = vec4<f32>(lo + (0.1 + 0.8 * r) * h, 0.0);
    // the units go back to the books when it bursts or condenses (phasefluid::boiling)
    p_gas[i] = seeded_books(ua, uv);
    p_vel[i] = vec4<f32>(0.0);
    p_phase[i] = PHASE_GAS;
    return vec2<u32>(a - ua, v - uv);
}

@compute @workgroup_size(256)
fn seed(@builtin(local_invocation_id) lid3: vec3<u32>) {
    let lid = lid3.x;
    // the pool's free slots, in index order, into seed_free
    let np = boiling.pool.y;
    let per_p = (np + PLAN_WG - 1u) / PLAN_WG;
    let p0 = min(lid * per_p, np);
    let p1 = min(p0 + per_p, np);
    var nf = 0u;
    for (var t = p0; t < p1; t++) {
        nf += u32(p_phase[boiling.pool.x + t] == PHASE_FREE);
    }
    var at = plan_scan(lid, nf);
    let free = plan_sums[PLAN_WG - 1u];
    for (var t = p0; t < p1; t++) {
        if p_phase[boiling.pool.x + t] == PHASE_FREE {
            seed_free[at] = boiling.pool.x + t;
            at++;
        }
    }
    // the sites' seeds, in cell order, take the free slots in that order
    let n = cell_total();
    let per = (n + PLAN_WG - 1u) / PLAN_WG;
    let c0 = min(lid * per, n);
    let c1 = min(c0 + per, n);
    var ns = 0u;
    for (var c = c0; c < c1; c++) {
        ns += seeds_wanted(c);
    }
    var r = plan_scan(lid, ns);
    storageBarrier();
    let wanted = plan_sums[PLAN_WG - 1u];
    for (var c = c0; c < c1 && r < free; c++) {
        let w = seeds_wanted(c);
        if w == 0u {
            continue;
        }
        var av = vec2<u32>(atomicLoad(&cell_release[c]), atomicLoad(&cell_release[cell_total() + c]));
        for (var k = 0u; k < w && r < free; k++) {
            av = seed_one(c, k, seed_free[r], av);
            r++;
        }
        // what is left waits in the site's cell
        atomicStore(&cell_release[c], av.x);
        atomicStore(&cell_release[cell_total() + c], av.y);
    }
    if lid == 0u {
        // the returned slots (below the high-water mark) went first, then new ones above it
        let taken = min(wanted, free);
        let back = min(taken, atomicLoad(&counters[C_FREE_TOP]));
        atomicSub(&counters[C_FREE_TOP], back);
        atomicAdd(&counters[C_SEEDED], taken - back);
        atomicAdd(&counters[C_SEEDS], taken);
    }
}
