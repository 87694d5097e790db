// Dissolved gas and boiling (paper §4.3, eq. 9-12, as REFERENCE.md §1 and §3 correct them),
// once per frame after the heat stage; the model is written down in src/gas/boiling.rs.
//
// - `release` (per particle): a liquid particle above the boiling point is held there and
//   stores the heat above it; beyond the vapour threshold the store turns liquid mass into
//   vapour; below the boiling point the store returns to sensible heat. Dissolved air beyond
//   the Henry's-law solubility at the particle's temperature is released. Both go to the
//   particle's cell, in whole units of a gas particle's mass / SEED_UNITS; what is left of a
//   unit stays with the particle, so the books are exact.
// - `seed_gather`, `seed` (gas/seeding.wgsl): a cell holding a gas particle's worth that has a
//   nucleation site turns it into gas particles in free slots of the seed pool.
// - condensation runs between the two (gas/condense.wgsl).
// - `books_*`: the books' sums for the statistics (stats_out words 39-70 and 74-80).
#import phasefluid::common::{
    params, thermal, state_u, counters, p_pos, p_temp, p_phase, p_gas, cell_total,
    particle_count, PHASE_LIQUID, PHASE_SOLID, PHASE_GAS, PHASE_BUBBLE, is_gas, PHASE_OUTFLOW,
    PHASE_EVAPORATED, C_SEEDED, C_REL_AIR, C_REL_VAP, C_PEND_AIR, C_PEND_VAP, C_EVAPORATED,
    C_BOILING, heat_cell, add64, C_FREE_TOP, C_COND_VAP,
}
#import phasefluid::boiling::{
    boiling, cell_release, BOIL_DISSOLVED, BOIL_VAPOUR, flag, cell_of, units, is_seeded,
}

@group(3) @binding(1) var<storage, read_write> stats_out: array<u32>;
@group(3) @binding(10) var<storage, read_write> gas_partials: array<vec4<f32>>;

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
