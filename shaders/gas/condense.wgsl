// Vapour condensing in subcooled liquid (issue #16 item 4: the boil must stop when ice drops
// in, paper Fig. 9; the paper itself leaves condensation out, §7). Once per frame in the release
// stage, after `release` and before the seeding; the model is written down in src/gas/boiling.rs.
//
// A seeded gas particle's vapour condenses into the liquid within one cell of it (the 3x3x3
// block around its cell) while that liquid is below the boiling point, as fast as the liquid
// can take the latent heat without passing the boiling point: each liquid particle offers the
// heat that would bring it to T_b (its "sink"); each cell's sink is shared among the gas
// within reach of it in proportion to its vapour; the condensed mass and its latent heat go
// back to the liquid of those cells in proportion to their sinks. So energy and mass are
// conserved and no particle passes T_b; the heat solve refills the sinks at the conduction
// rate. A gas particle whose vapour has all condensed gives its air back to its cell (to be
// seeded again with other released air) and its slot to the pool. The shares are computed
// per cell, from integer sums, so the result does not depend on thread order.
#import phasefluid::common::{
    params, thermal, counters, p_pos, p_temp, p_phase, p_gas, cell_total, particle_count,
    PHASE_LIQUID, PHASE_GAS, is_gas, PHASE_FREE, add64, C_FREE_TOP, C_COND_VAP, C_RET_AIR,
    C_COLLAPSED, C_COND_PEND,
}
#import phasefluid::lattice::{cell_coord, cell_index, in_grid}
#import phasefluid::boiling::{boiling, cell_release, cell_of, is_seeded, vapour_units, seeded_books}

// The condensation's runs of cell_release (phasefluid::boiling), each cell_total() long: the
// cell's sink and its gas's vapour (units); the vapour condensed from the cell's gas (units);
// the vapour (in gas and waiting) within reach of the cell's sink (units, f32 bits); the share of its vapour the cell's gas
// may condense (f32 bits); the condensed units the cell's liquid takes (f32 bits).
const R_SINK: u32 = 2u;
const R_VAP: u32 = 3u;
const R_COND: u32 = 4u;
const R_DEMAND: u32 = 5u;
const R_SHARE: u32 = 6u;
const R_DEPOSIT: u32 = 7u;

fn at(run: u32, c: u32) -> u32 {
    return run * cell_total() + c;
}

fn load(run: u32, c: u32) -> u32 {
    return atomicLoad(&cell_release[at(run, c)]);
}

// Vapour in cell c, units: its gas particles', and what waits there to be seeded (released,
// less than a gas particle's worth, or no site near). In f32: where a full seed pool leaves
// much vapour waiting, 27 cells of it may pass u32 (only the shares' ratios use it).
fn vapour_in(c: u32) -> f32 {
    return f32(load(R_VAP, c)) + f32(atomicLoad(&cell_release[cell_total() + c]));
}

// The part of `v` units a cell whose share is `share` condenses.
fn condensing(v: u32, share: f32) -> u32 {
    if share >= 1.0 {
        return v;
    }
    // rounded down (one unit below the f32 product, so that no sink gives more than it has)
    return min(v, u32(max(floor(f32(v) * share) - 1.0, 0.0)));
}

// The k-th cell (0..27) of the block around c, if it is in the grid.
fn reach(c: vec3<i32>, k: i32) -> vec4<i32> {
    let n = c + vec3<i32>(k % 3 - 1, (k / 3) % 3 - 1, k / 9 - 1);
    return vec4<i32>(n, select(0, 1, in_grid(n)));
}

// Largest sink one particle offers, units (a cell's gas holds at most a few times SEED_UNITS of
// vapour, so this never limits, and the cell sums fit u32).
const SINK_MAX: f32 = 16777216.0;

// Units of vapour liquid particle i can condense before it reaches the boiling point.
fn sink_units(i: u32) -> u32 {
    let dt = boiling.vapour.x - p_temp[i];
    if p_phase[i] != PHASE_LIQUID || dt <= 0.0 {
        return 0u;
    }
    let left = params.material.y - p_gas[i].y;
    let e = left * thermal.liquid.z * dt;
    return u32(clamp(floor(e / (boiling.vapour.y * boiling.misc.x)), 0.0, SINK_MAX));
}

fn vapour_of(i: u32) -> u32 {
    let g = p_gas[i];
    if !is_gas(i) || !is_seeded(g) {
        return 0u;
    }
    return vapour_units(g);
}

@compute @workgroup_size(64)
fn condense_clear(@builtin(global_invocation_id) id: vec3<u32>) {
    let c = id.x;
    if c >= cell_total() {
        return;
    }
    for (var r = R_SINK; r <= R_DEPOSIT; r++) {
        atomicStore(&cell_release[at(r, c)], 0u);
    }
}

// Each cell's sink (liquid) and vapour (seeded gas).
@compute @workgroup_size(64)
fn condense_sum(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= particle_count() {
        return;
    }
    let s = sink_units(i);
    let v = vapour_of(i);
    if s > 0u {
        atomicAdd(&cell_release[at(R_SINK, cell_of(p_pos[i].xyz))], s);
    } else if v > 0u {
        atomicAdd(&cell_release[at(R_VAP, cell_of(p_pos[i].xyz))], v);
    }
}

// The vapour within reach of each cell's sink.
@compute @workgroup_size(64)
fn condense_demand(@builtin(global_invocation_id) id: vec3<u32>) {
    let c = id.x;
    if c >= cell_total() || load(R_SINK, c) == 0u {
        return;
    }
    let x = cell_coord(c);
    var d = 0.0;
    for (var k = 0; k < 27; k++) {
        let n = reach(x, k);
        if n.w != 0 {
            d += vapour_in(cell_index(n.xyz));
        }
    }
    atomicStore(&cell_release[at(R_DEMAND, c)], bitcast<u32>(d));
}

// The share of its vapour a gas cell may condense: what each sink in reach gives it, in
// proportion to its vapour, over its vapour.
@compute @workgroup_size(64)
fn condense_share(@builtin(global_invocation_id) id: vec3<u32>) {
    let g = id.x;
    if g >= cell_total() || vapour_in(g) == 0.0 {
        return;
    }
    let x = cell_coord(g);
    var share = 0.0;
    for (var k = 0; k < 27; k++) {
        let n = reach(x, k);
        if n.w != 0 {
            let c = cell_index(n.xyz);
            let d = bitcast<f32>(load(R_DEMAND, c));
            if d > 0.0 {
                share += f32(load(R_SINK, c)) / d;
            }
        }
    }
    atomicStore(&cell_release[at(R_SHARE, g)], bitcast<u32>(share));
}

// A gas particle condenses its cell's share of its vapour.
@compute @workgroup_size(64)
fn condense_take(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= particle_count() {
        return;
    }
    let uv = vapour_of(i);
    if uv == 0u {
        return;
    }
    let c = cell_of(p_pos[i].xyz);
    let share = bitcast<f32>(load(R_SHARE, c));
    if share <= 0.0 {
        return;
    }
    let u = condensing(uv, share);
    if u == 0u {
        return;
    }
    atomicAdd(&cell_release[at(R_COND, c)], u);
    add64(C_COND_VAP, u);
    let g = p_gas[i];
    let ua = u32(g.z);
    if u < uv {
        p_gas[i] = seeded_books(ua, uv - u);
        return;
    }
    // all its vapour is liquid again: its air waits in the cell, its slot goes back
    if ua > 0u {
        atomicAdd(&cell_release[c], ua);
        add64(C_RET_AIR, ua);
    }
    atomicAdd(&counters[C_COLLAPSED], 1u);
    atomicAdd(&counters[C_FREE_TOP], 1u);
    p_phase[i] = PHASE_FREE;
    p_gas[i] = vec4<f32>(0.0);
}

// The vapour waiting in a cell condenses by the cell's share too.
@compute @workgroup_size(64)
fn condense_pending(@builtin(global_invocation_id) id: vec3<u32>) {
    let g = id.x;
    if g >= cell_total() {
        return;
    }
    let v = atomicLoad(&cell_release[cell_total() + g]);
    let share = bitcast<f32>(load(R_SHARE, g));
    if v == 0u || share <= 0.0 {
        return;
    }
    let u = condensing(v, share);
    if u == 0u {
        return;
    }
    atomicSub(&cell_release[cell_total() + g], u);
    atomicAdd(&cell_release[at(R_COND, g)], u);
    add64(C_COND_PEND, u);
}

// What each sink gives: to every gas cell in reach, its part of that cell's condensed vapour
// (the sink's term of the cell's share). Summed over the sinks this is all that condensed,
// and no sink gives more than it has.
@compute @workgroup_size(64)
fn condense_deposit(@builtin(global_invocation_id) id: vec3<u32>) {
    let c = id.x;
    if c >= cell_total() {
        return;
    }
    let d = bitcast<f32>(load(R_DEMAND, c));
    if d <= 0.0 {
        return;
    }
    let x = cell_coord(c);
    var taken = 0.0;
    for (var k = 0; k < 27; k++) {
        let n = reach(x, k);
        if n.w != 0 {
            let g = cell_index(n.xyz);
            let cond = load(R_COND, g);
            if cond > 0u {
                taken += f32(cond) / bitcast<f32>(load(R_SHARE, g));
            }
        }
    }
    let give = min(f32(load(R_SINK, c)) / d * taken, f32(load(R_SINK, c)));
    atomicStore(&cell_release[at(R_DEPOSIT, c)], bitcast<u32>(give));
}

// The cell's liquid takes what its sink gave, mass and latent heat, in proportion to its
// particles' sinks.
@compute @workgroup_size(64)
fn condense_heat(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= particle_count() {
        return;
    }
    let s = sink_units(i);
    if s == 0u {
        return;
    }
    let c = cell_of(p_pos[i].xyz);
    let give = bitcast<f32>(load(R_DEPOSIT, c));
    if give <= 0.0 {
        return;
    }
    let dm = f32(s) / f32(load(R_SINK, c)) * give * boiling.misc.x;
    var g = p_gas[i];
    let left = params.material.y - g.y;
    // the latent heat warms the particle at the heat capacity the release stage gives it
    // (left c): at most to T_b, since dm L_v <= left c (T_b - T) (the vapour's sensible heat
    // never left the particle's temperature: making vapour keeps it at T_b)
    let tb = boiling.vapour.x;
    p_temp[i] = min(p_temp[i] + dm * boiling.vapour.y / (left * thermal.liquid.z), tb);
    g.y -= dm;
    p_gas[i] = g;
}
