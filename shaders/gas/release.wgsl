// Dissolved gas and boiling (paper §4.3, eq. 9-12, as REFERENCE.md §1 and §3 correct them),
// once per frame after the heat stage; the model is written down in src/gas/boiling.rs.
//
// - `release` (per particle): a liquid particle above the boiling point is held there and
//   stores the heat above it; beyond the vapour threshold the store turns liquid mass into
//   vapour; below the boiling point the store returns to sensible heat. Dissolved air beyond
//   the Henry's-law solubility at the particle's temperature is released. Both go to the
//   particle's cell, in whole units of a gas particle's mass / SEED_UNITS; what is left of a
//   unit stays with the particle, so the books are exact.
// - `seed_gather`, `seed`: a cell holding a gas particle's worth that has a nucleation site (a
//   preset site on a closed wall, or gas already there) turns it into gas particles in free
//   slots of the seed pool (deterministically: see seed_gather).
// - condensation runs between the two (gas/condense.wgsl).
// - `books_*`: the books' sums for the statistics (stats_out words 39-70 and 74-80).
#import phasefluid::common::{
    params, thermal, state_u, counters, p_pos, p_vel, p_temp, p_phase, p_gas, cell_count, cell_total,
    particle_count, dims, cell_index, cell_coord, wall_open, PHASE_LIQUID, PHASE_SOLID,
    PHASE_GAS, PHASE_BUBBLE, is_gas, PHASE_BURST, PHASE_OUTFLOW, PHASE_EVAPORATED, PHASE_FREE, C_SEEDED, C_REL_AIR, C_REL_VAP,
    C_SEED_AIR, C_SEED_VAP, C_PEND_AIR, C_PEND_VAP, C_EVAPORATED, C_BOILING, gas_on, heat_cell,
    add64, C_FREE_TOP, C_GONE, C_GONE_AIR, C_GONE_VAP, C_SEEDS, C_COND_VAP, hash,
}
#import phasefluid::boiling::{
    boiling, cell_release, SEED_UNITS, BOIL_DISSOLVED, BOIL_VAPOUR, flag, cell_of, units, is_seeded,
    seeded_books,
}

@group(3) @binding(1) var<storage, read_write> stats_out: array<u32>;
@group(3) @binding(10) var<storage, read_write> gas_partials: array<vec4<f32>>;
// the seed pool's free slots in index order (scratch of `seed`)
@group(3) @binding(11) var<storage, read_write> seed_free: array<u32>;

// gas particles one cell seeds per frame at most
const MAX_SEEDS: u32 = 4u;
const T_STANDARD: f32 = 298.15;

// Saturation vapour pressure of water, Pa (Buck 1981).
fn vapour_pressure(t: f32) -> f32 {
    let c = t - 273.15;
    return 611.21 * exp((18.678 - c / 234.5) * (c / (257.14 + c)));
}

fn henry(g: vec4<f32>, inv: f32) -> f32 {
    return g.x * exp(g.y * inv) * g.z * g.w;
}

// Air a cubic metre of water holds at temperature t, kg/m^3 (`air_solubility` in Rust).
fn saturation(t: f32) -> f32 {
    let p_air = max(boiling.vapour.w - vapour_pressure(t), 0.0);
    let inv = 1.0 / max(t, 1.0) - 1.0 / T_STANDARD;
    return (henry(boiling.oxygen, inv) + henry(boiling.nitrogen, inv)) * p_air;
}

// Air a liquid particle holding `mass` kg of water dissolves at saturation, kg.
fn capacity_kg(t: f32, mass: f32) -> f32 {
    return mass / params.material.x * saturation(t);
}

// At the start of a frame, after the spawns: a new liquid particle holds its air at
// saturation for its spawn temperature.
@compute @workgroup_size(64)
fn dissolve(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= particle_count() || p_phase[i] != PHASE_LIQUID || p_gas[i].w != 0.0 {
        return;
    }
    let s = select(0.0, capacity_kg(p_temp[i], params.material.y), flag(BOIL_DISSOLVED));
    p_gas[i] = vec4<f32>(s, 0.0, 0.0, 1.0);
}

@compute @workgroup_size(64)
fn release(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= particle_count() {
        return;
    }
    if is_gas(i) {
        // gas takes its cell's temperature (this frame's heat splat; the heat stage does
        // not update gas, which must not melt or freeze)
        let cell = heat_cell[cell_of(p_pos[i].xyz)];
        if cell.w != 0.0 {
            p_temp[i] = cell.x;
        }
        return;
    }
    if p_phase[i] != PHASE_LIQUID {
        return;
    }
    let m = params.material.y;
    let unit_kg = boiling.misc.x;
    var g = p_gas[i];
    var t = p_temp[i];
    let c = cell_of(p_pos[i].xyz);
    if flag(BOIL_VAPOUR) {
        let tb = boiling.vapour.x;
        let left = m - g.y;
        let cap = left * thermal.liquid.z;
        if t > tb {
            g.z += cap * (t - tb);
            t = tb;
        } else if g.z > 0.0 {
            // cooled below the boiling point: the store is sensible heat again
            let back = min(g.z / cap, tb - t);
            t += back;
            g.z = max(g.z - back * cap, 0.0);
        }
        let threshold = boiling.vapour.z * left;
        if g.z > threshold {
            let u = units(min((g.z - threshold) / boiling.vapour.y, left));
            if u > 0u {
                let kg = f32(u) * unit_kg;
                g.y += kg;
                g.z = max(g.z - kg * boiling.vapour.y, 0.0);
                add64(C_REL_VAP, u);
                atomicAdd(&cell_release[cell_total() + c], u);
            }
            atomicAdd(&counters[C_BOILING], 1u);
        }
    }
    if flag(BOIL_DISSOLVED) {
        let u = units(g.x - capacity_kg(t, m - g.y));
        if u > 0u {
            g.x -= f32(u) * unit_kg;
            add64(C_REL_AIR, u);
            atomicAdd(&cell_release[c], u);
        }
    }
    p_gas[i] = g;
    p_temp[i] = t;
    if g.y >= m - unit_kg {
        // all of it is vapour now (what is left of the last unit stays in its books)
        p_phase[i] = PHASE_EVAPORATED;
    }
}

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

@compute @workgroup_size(1)
fn books_begin() {
    for (var k = C_PEND_AIR; k <= C_BOILING; k++) {
        atomicStore(&counters[k], 0u);
    }
}

var<workgroup> red: array<vec4<f32>, 64>;
var<workgroup> red_b: array<vec4<f32>, 64>;

// Sum a and b over the workgroup's 64 threads into red[0] and red_b[0].
fn sum_workgroup(lid: u32, a: vec4<f32>, b: vec4<f32>) {
    red[lid] = a;
    red_b[lid] = b;
    workgroupBarrier();
    for (var off = 32u; off > 0u; off = off >> 1u) {
        if lid < off {
            red[lid] += red[lid + off];
            red_b[lid] += red_b[lid + off];
        }
        workgroupBarrier();
    }
}

// Per workgroup: (dissolved air kg, vapour taken kg, stored heat J, solubility kg at the
// particles' temperatures) over matter, and (air kg, vapour kg) over gas and burst gas.
@compute @workgroup_size(64)
fn books_particles(
    @builtin(global_invocation_id) id: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
) {
    let i = id.x;
    var a = vec4<f32>(0.0);
    var b = vec4<f32>(0.0);
    if i < particle_count() {
        let ph = p_phase[i];
        let g = p_gas[i];
        if is_seeded(g) {
            // seeded gas: in a bubble, or gone (burst, or out through an open wall)
            if ph == PHASE_GAS || ph == PHASE_BUBBLE {
                b = vec4<f32>(g.x, g.y, 0.0, 0.0);
            } else {
                b = vec4<f32>(0.0, 0.0, g.x, g.y);
            }
        } else if ph == PHASE_LIQUID || ph == PHASE_SOLID || ph == PHASE_EVAPORATED || ph == PHASE_OUTFLOW {
            var s = 0.0;
            if ph == PHASE_LIQUID && flag(BOIL_DISSOLVED) {
                s = capacity_kg(p_temp[i], params.material.y - g.y);
            }
            a = vec4<f32>(g.x, g.y, g.z, s);
            if ph == PHASE_EVAPORATED {
                atomicAdd(&counters[C_EVAPORATED], 1u);
            }
        }
    }
    sum_workgroup(lid, a, b);
    if lid == 0u {
        gas_partials[2u * wg.x] = red[0];
        gas_partials[2u * wg.x + 1u] = red_b[0];
    }
}

@compute @workgroup_size(64)
fn books_cells(@builtin(global_invocation_id) id: vec3<u32>) {
    let c = id.x;
    if c >= cell_total() {
        return;
    }
    let a = atomicLoad(&cell_release[c]);
    let v = atomicLoad(&cell_release[cell_total() + c]);
    if a > 0u {
        add64(C_PEND_AIR, a);
    }
    if v > 0u {
        add64(C_PEND_VAP, v);
    }
}

@compute @workgroup_size(64)
fn books_finish(@builtin(local_invocation_index) lid: u32) {
    let groups = (particle_count() + 63u) / 64u;
    var a = vec4<f32>(0.0);
    var b = vec4<f32>(0.0);
    for (var k = lid; k < groups; k += 64u) {
        a += gas_partials[2u * k];
        b += gas_partials[2u * k + 1u];
    }
    sum_workgroup(lid, a, b);
    if lid != 0u {
        return;
    }
    // the step this row belongs to (the core's stats stage counts it after this one)
    stats_out[39] = state_u.step + 1u;
    let s = red[0];
    let g = red_b[0];
    let words = array<f32, 8>(s.x, s.y, s.z, s.w, g.x, g.y, g.z, g.w);
    for (var k = 0u; k < 8u; k++) {
        stats_out[40u + k] = bitcast<u32>(words[k]);
    }
    for (var k = 0u; k < 12u; k++) {
        stats_out[48u + k] = atomicLoad(&counters[C_REL_AIR + k]);
    }
    stats_out[60] = atomicLoad(&counters[C_SEEDED]);
    stats_out[61] = boiling.pool.y;
    stats_out[62] = atomicLoad(&counters[C_EVAPORATED]);
    stats_out[63] = atomicLoad(&counters[C_BOILING]);
    // the recycled slots and the gas that burst from them
    for (var k = 0u; k < 7u; k++) {
        stats_out[64u + k] = atomicLoad(&counters[C_FREE_TOP + k]);
    }
    // the condensation's books (gas/condense.wgsl)
    for (var k = 0u; k < 7u; k++) {
        stats_out[74u + k] = atomicLoad(&counters[C_COND_VAP + k]);
    }
}
