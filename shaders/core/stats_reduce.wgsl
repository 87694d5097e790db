// Per-frame statistics: particle counts per phase, kinetic energy, largest speed, liquid
// volume from the cell fill fraction; written to the read-back buffer with the step number,
// so the CPU may receive it frames later without confusion. Also the particle dump.
#import phasefluid::common::{
    params, thermal, state, frame_advanced, counters, partials, p_vel, p_phase, p_pos, p_temp,
    cell_weight, cell_count, cell_total, particle_count, FIXED_SCALE, C_MAX_SPEED, C_OUTFLOW,
    C_LIQUID, C_SOLID, C_GAS, C_OCCUPIED, C_REJECTED, C_FRONT, C_OUTSIDE, C_CG_BLOCKS_SEEN,
    C_GRID_TILES_SEEN, C_STAGES_RUN, C_STAT_T_MIN, C_STAT_T_MAX, C_CHECK_SEQ, C_NONFINITE,
    PHASE_LIQUID, PHASE_SOLID, PHASE_GAS, PHASE_BUBBLE, PHASE_OUTFLOW, PHASE_BURST, C_BURST,
    gas_ratio, C_BUBBLES, C_BUBBLE_CELLS, C_SUBGRID, C_SUBGRID_SLIP, C_SUBGRID_RISE,
}
#import phasefluid::lattice::{cell_coord, cell_index, in_grid}
#import phasefluid::tiles::{tile_count, grid_tile, tile_cell_coord}
#import phasefluid::bodies::{
    bodies, body_slots,
}

@group(3) @binding(1) var<storage, read_write> stats_out: array<u32>;
@group(3) @binding(2) var<storage, read_write> dump_out: array<f32>;


var<workgroup> red2: array<vec4<f32>, 64>;
var<workgroup> red3: array<vec4<f32>, 64>;

// Specific enthalpy relative to solid at the melting point: e = l + c (T - T_m), J/kg.
fn enthalpy(i: u32) -> f32 {
    let tm = thermal.phase.x;
    let t = p_temp[i];
    return p_vel[i].w + select(thermal.solid.z, thermal.liquid.z, t > tm) * (t - tm);
}

var<workgroup> red: array<vec2<f32>, 64>;

fn groups(n: u32) -> u32 {
    return (n + 63u) / 64u;
}

@compute @workgroup_size(1)
fn stats_begin() {
    for (var c = C_OUTFLOW; c <= C_OCCUPIED; c++) {
        atomicStore(&counters[c], 0u);
    }
    atomicStore(&counters[C_FRONT], 0u);
    atomicStore(&counters[C_OUTSIDE], 0u);
    atomicStore(&counters[C_BURST], 0u);
    atomicStore(&counters[C_STAT_T_MIN], 0x7f7fffffu);
    atomicStore(&counters[C_STAT_T_MAX], 0u);
}

// partials[2 wg] = (kinetic energy, max speed, enthalpy, potential energy), partials[2 wg + 1] = (sum T liquid,
// sum T solid)
@compute @workgroup_size(64)
fn stats_particles(@builtin(global_invocation_id) id: vec3<u32>, @builtin(local_invocation_index) lid: u32, @builtin(workgroup_id) wg: vec3<u32>) {
    let i = id.x;
    var v = vec4<f32>(0.0);
    var t = vec4<f32>(0.0);
    if i < particle_count() {
        let ph = p_phase[i];
        if ph == PHASE_OUTFLOW {
            atomicAdd(&counters[C_OUTFLOW], 1u);
        } else if ph == PHASE_BURST {
            atomicAdd(&counters[C_BURST], 1u);
        } else if ph < PHASE_BURST {
            let c = select(select(C_GAS, C_SOLID, ph == PHASE_SOLID), C_LIQUID, ph == PHASE_LIQUID);
            atomicAdd(&counters[c], 1u);
            if ph == PHASE_LIQUID {
                atomicMax(&counters[C_FRONT], bitcast<u32>(max(p_pos[i].x - params.origin_h.x, 0.0)));
                t.x = p_temp[i];
            } else if ph == PHASE_SOLID {
                t.y = p_temp[i];
            }
            t.z = p_vel[i].w / thermal.phase.y;
            let s = length(p_vel[i].xyz);
            // a gas particle fills a liquid one's volume at the gas density
            let m = select(params.material.y, params.material.y * gas_ratio(), ph == PHASE_GAS || ph == PHASE_BUBBLE);
            let x = p_pos[i].xyz - params.origin_h.xyz;
            let extent = vec3<f32>(params.dims.xyz) * params.origin_h.w;
            let tk = bitcast<u32>(max(p_temp[i], 0.0));
            atomicMin(&counters[C_STAT_T_MIN], tk);
            atomicMax(&counters[C_STAT_T_MAX], tk);
            if any(x < vec3<f32>(0.0)) || any(x > extent) {
                atomicAdd(&counters[C_OUTSIDE], 1u);
            }
            // potential energy relative to the domain's minimum corner: -m g . x
            v = vec4<f32>(0.5 * m * s * s, s, m * enthalpy(i), -m * dot(params.gravity_dt.xyz, x));
        }
    }
    red2[lid] = v;
    red3[lid] = t;
    workgroupBarrier();
    for (var off = 32u; off > 0u; off = off >> 1u) {
        if lid < off {
            let a = red2[lid];
            let b = red2[lid + off];
            red2[lid] = vec4<f32>(a.x + b.x, max(a.y, b.y), a.z + b.z, a.w + b.w);
            red3[lid] += red3[lid + off];
        }
        workgroupBarrier();
    }
    if lid == 0u {
        partials[2u * wg.x] = red2[0];
        partials[2u * wg.x + 1u] = red3[0];
    }
}

// Mean density of the liquid and ice (relative to rest) over the 3x3x3 block of in-grid
// cells around c. Over-density at this scale is compression; within a cell or two it is
// mostly the particles' sampling noise.
fn block_density(c: vec3<i32>) -> f32 {
    var sum = 0.0;
    var n = 0.0;
    for (var k = 0; k < 27; k++) {
        let o = c + vec3<i32>(k % 3 - 1, (k / 3) % 3 - 1, k / 9 - 1);
        if in_grid(o) {
            sum += f32(atomicLoad(&cell_weight[cell_index(o)]));
            n += 1.0;
        }
    }
    return sum / n / FIXED_SCALE / params.material.z;
}

// partials[offset + tile] = (fill volume in cells, the same at the 3-cell scale: density less
// the over-density of the 3x3x3 block mean, so sampling noise of the particles within a few
// cells does not read as lost volume), on the frame's grid tiles (ARGS_END). A cell outside
// them adds exactly 0 to both (no weight within a cell of it), so its tile's slot keeps the
// zero that stats_zero_tiles writes first, and stats_finish's fixed-order sum over every
// tile's slot is the same, bit for bit, as over every tile's cells.
@compute @workgroup_size(64)
fn stats_zero_tiles(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x < tile_count() {
        partials[2u * groups(particle_count()) + id.x] = vec4<f32>(0.0);
    }
}

@compute @workgroup_size(64)
fn stats_cells(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let t = grid_tile(wg.x, nwg.x);
    let c = tile_cell_coord(t, lid);
    var v = vec2<f32>(0.0);
    if c.x >= 0 {
        let i = cell_index(c);
        let w = f32(atomicLoad(&cell_weight[i])) / FIXED_SCALE / params.material.z;
        v = vec2<f32>(min(w, 1.0), w - max(block_density(c) - 1.0, 0.0));
        if atomicLoad(&cell_count[i]) > 0u {
            atomicAdd(&counters[C_OCCUPIED], 1u);
        }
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
        partials[2u * groups(particle_count()) + t] = vec4<f32>(red[0], 0.0, 0.0);
    }
}

@compute @workgroup_size(64)
fn stats_finish(@builtin(local_invocation_index) lid: u32) {
    let pg = groups(particle_count());
    let cg = tile_count();
    var a = vec4<f32>(0.0);
    var b = vec4<f32>(0.0);
    for (var i = lid; i < pg; i += 64u) {
        let p = partials[2u * i];
        a = vec4<f32>(a.x + p.x, max(a.y, p.y), a.z + p.z, a.w + p.w);
        b += partials[2u * i + 1u];
    }
    var block = 0.0;
    for (var i = lid; i < cg; i += 64u) {
        b.w += partials[2u * pg + i].x;
        block += partials[2u * pg + i].y;
    }
    red2[lid] = a;
    workgroupBarrier();
    for (var off = 32u; off > 0u; off = off >> 1u) {
        if lid < off {
            let x = red2[lid];
            let y = red2[lid + off];
            red2[lid] = vec4<f32>(x.x + y.x, max(x.y, y.y), x.z + y.z, x.w + y.w);
        }
        workgroupBarrier();
    }
    let pr = red2[0];
    workgroupBarrier();
    red2[lid] = b;
    workgroupBarrier();
    for (var off = 32u; off > 0u; off = off >> 1u) {
        if lid < off {
            red2[lid] += red2[lid + off];
        }
        workgroupBarrier();
    }
    let sums = red2[0];
    workgroupBarrier();
    red2[lid] = vec4<f32>(block, 0.0, 0.0, 0.0);
    workgroupBarrier();
    for (var off = 32u; off > 0u; off = off >> 1u) {
        if lid < off {
            red2[lid] += red2[lid + off];
        }
        workgroupBarrier();
    }
    if lid != 0u {
        return;
    }
    let block_volume = red2[0].x;
    let h = params.origin_h.w;
    let n_liquid = atomicLoad(&counters[C_LIQUID]);
    let n_solid = atomicLoad(&counters[C_SOLID]);
    state.step += 1u;
    stats_out[0] = state.step;
    stats_out[1] = state.substep;
    stats_out[2] = particle_count();
    stats_out[3] = n_liquid;
    stats_out[4] = n_solid;
    stats_out[5] = atomicLoad(&counters[C_GAS]);
    stats_out[6] = atomicLoad(&counters[C_OUTFLOW]);
    stats_out[7] = atomicLoad(&counters[C_REJECTED]);
    stats_out[8] = bitcast<u32>(state.time);
    stats_out[9] = bitcast<u32>(frame_advanced());
    stats_out[10] = bitcast<u32>(pr.x);
    stats_out[11] = bitcast<u32>(pr.y);
    stats_out[12] = bitcast<u32>(sums.w * h * h * h);
    stats_out[13] = atomicLoad(&counters[C_OCCUPIED]);
    stats_out[14] = state.p_iters;
    stats_out[15] = bitcast<u32>(state.p_residual);
    stats_out[16] = state.d_iters;
    stats_out[17] = bitcast<u32>(state.d_residual);
    stats_out[18] = state.cfl_clamped;
    stats_out[19] = params.walls.y;
    stats_out[20] = atomicLoad(&counters[C_FRONT]);
    stats_out[21] = bitcast<u32>(pr.z);
    stats_out[22] = bitcast<u32>(sums.x / max(f32(n_liquid), 1.0));
    stats_out[23] = bitcast<u32>(sums.y / max(f32(n_solid), 1.0));
    stats_out[24] = state.h_iters;
    stats_out[25] = bitcast<u32>(state.h_residual);
    stats_out[26] = bitcast<u32>(params.material.y);
    stats_out[27] = bitcast<u32>(sums.z);
    stats_out[28] = body_slots();
    stats_out[29] = bitcast<u32>(pr.w);
    stats_out[30] = atomicLoad(&counters[C_OUTSIDE]);
    stats_out[31] = atomicLoad(&counters[C_NONFINITE]);
    stats_out[32] = atomicLoad(&counters[C_CHECK_SEQ]);
    stats_out[33] = atomicLoad(&counters[C_STAT_T_MIN]);
    stats_out[34] = atomicLoad(&counters[C_STAT_T_MAX]);
    stats_out[35] = atomicLoad(&counters[C_CG_BLOCKS_SEEN]);
    stats_out[36] = atomicLoad(&counters[C_STAGES_RUN]);
    stats_out[37] = atomicLoad(&counters[C_BURST]);
    stats_out[38] = bitcast<u32>(params.material.y * gas_ratio());
    stats_out[71] = bitcast<u32>(block_volume * h * h * h);
    // the burst stage's bubble count (0 where it did not run this frame)
    stats_out[72] = atomicExchange(&counters[C_BUBBLES], 0u);
    stats_out[73] = atomicExchange(&counters[C_BUBBLE_CELLS], 0u);
    // the sub-grid bubbles' count, slip and rise sums (gas/subgrid.wgsl; 0 where it did not run)
    stats_out[81] = atomicExchange(&counters[C_SUBGRID], 0u);
    stats_out[82] = atomicExchange(&counters[C_SUBGRID_SLIP], 0u);
    stats_out[83] = atomicExchange(&counters[C_SUBGRID_RISE], 0u);
    // the grid passes' tiles: the most any substep listed, of all the grid's
    stats_out[84] = atomicLoad(&counters[C_GRID_TILES_SEEN]);
    stats_out[85] = tile_count();
    for (var b = 0u; b < body_slots(); b++) {
        let o = STATS_BODY_WORD + 20u * b;
        let bd = bodies[b];
        let words = array<vec4<f32>, 5>(bd.com, bd.vel, bd.omega, bd.rot, bd.shift);
        for (var k = 0u; k < 5u; k++) {
            for (var c = 0u; c < 4u; c++) {
                stats_out[o + 4u * k + c] = bitcast<u32>(words[k][c]);
            }
        }
    }
}

// Word offset of the body states in stats_out (FluidRegistry::stats_body_offset / 4).
const STATS_BODY_WORD: u32 = #{STATS_BODY_WORD}u;

// Pack particles as (phase, x, y, z, vx, vy, vz, T) after a 4-float header, for the
// runner's CSV dump.
@compute @workgroup_size(64)
fn dump(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= particle_count() {
        return;
    }
    if i == 0u {
        // header: the step these particles belong to, and their count
        dump_out[0] = f32(state.step);
        dump_out[1] = f32(particle_count());
    }
    let o = 4u + 8u * i;
    dump_out[o] = f32(p_phase[i]);
    dump_out[o + 1u] = p_pos[i].x;
    dump_out[o + 2u] = p_pos[i].y;
    dump_out[o + 3u] = p_pos[i].z;
    dump_out[o + 4u] = p_vel[i].x;
    dump_out[o + 5u] = p_vel[i].y;
    dump_out[o + 6u] = p_vel[i].z;
    dump_out[o + 7u] = p_temp[i];
}
