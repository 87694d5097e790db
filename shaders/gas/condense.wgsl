// Vapour condensing in subcooled liquid (issue #16 item 4: the boil must stop when ice drops
// in, paper Fig. 9; the paper itself leaves condensation out, §7). Once per frame in the release
// stage, after `release` and before the seeding; the model is written down in src/gas/boiling.rs.
//
// A seeded gas particle's vapour condenses into the liquid of its cell while that liquid is
// below the boiling point, as fast as the liquid can take the latent heat without passing the
// boiling point: each liquid particle offers the heat that would bring it to T_b (its "sink"),
// and the cell's gas particles share the cell's sink in proportion to their vapour. The
// condensed mass and its latent heat go to the cell's liquid
// particles in proportion to their sinks, so energy and mass are conserved and no particle
// passes T_b. The heat solve refills the sink at the conduction rate, so a vapour bubble in
// cold water shrinks over frames. A gas particle whose vapour has all condensed gives its air
// back to its cell (to be seeded again with other released air) and its slot to the pool.
// All sums are in integer units, so the result does not depend on thread order.
#import phasefluid::common::{
    params, thermal, counters, p_pos, p_temp, p_phase, p_gas, cell_total, particle_count,
    PHASE_LIQUID, PHASE_GAS, PHASE_FREE, add64, C_FREE_TOP, C_COND_VAP, C_RET_AIR, C_COLLAPSED,
}
#import phasefluid::boiling::{boiling, cell_release, cell_of, is_seeded, vapour_units, seeded_books}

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
    if p_phase[i] != PHASE_GAS || !is_seeded(g) {
        return 0u;
    }
    return vapour_units(g);
}

@compute @workgroup_size(64)
fn condense_clear(@builtin(global_invocation_id) id: vec3<u32>) {
    let c = id.x;
    let n = cell_total();
    if c >= n {
        return;
    }
    atomicStore(&cell_release[2u * n + c], 0u);
    atomicStore(&cell_release[3u * n + c], 0u);
    atomicStore(&cell_release[4u * n + c], 0u);
}

// Each cell's sink (liquid) and vapour (seeded gas).
@compute @workgroup_size(64)
fn condense_sum(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= particle_count() {
        return;
    }
    let n = cell_total();
    let s = sink_units(i);
    let v = vapour_of(i);
    if s > 0u {
        atomicAdd(&cell_release[2u * n + cell_of(p_pos[i].xyz)], s);
    } else if v > 0u {
        atomicAdd(&cell_release[3u * n + cell_of(p_pos[i].xyz)], v);
    }
}

// A gas particle condenses its share of its cell's sink.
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
    let n = cell_total();
    let c = cell_of(p_pos[i].xyz);
    let sink = atomicLoad(&cell_release[2u * n + c]);
    let vap = atomicLoad(&cell_release[3u * n + c]);
    if sink == 0u {
        return;
    }
    var u = uv;
    if sink < vap {
        // a share rounded down (one unit below the f32 product, so the shares never sum
        // past the sink)
        u = min(uv, u32(max(floor(f32(uv) * (f32(sink) / f32(vap))) - 1.0, 0.0)));
    }
    if u == 0u {
        return;
    }
    atomicAdd(&cell_release[4u * n + c], u);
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

// The cell's liquid takes the condensed mass and its heat, in proportion to its sinks.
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
    let n = cell_total();
    let c = cell_of(p_pos[i].xyz);
    let cond = atomicLoad(&cell_release[4u * n + c]);
    if cond == 0u {
        return;
    }
    let sink = atomicLoad(&cell_release[2u * n + c]);
    let dm = f32(s) / f32(sink) * f32(cond) * boiling.misc.x;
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
