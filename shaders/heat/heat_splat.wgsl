// The heat's grid from the particles (paper eq. 5), once per heat substep, before the solve
// (heat_transfer.wgsl):
//  relax    - (heat_subcell_rate) sub-cell conduction, before the splat (heat_subcell.wgsl)
//  splat    - particle temperatures to cells with W(d, h) = max(0, 1 - d^2/h^2), mass-weighted
//  residual - (heat_sharpen) each particle's difference from the splat's interpolant at its
//             position, splatted again: one Van Cittert step, so a smooth field reaches the
//             grid without the kernel's O(h^2) smoothing; the correction sums to zero
//  cells    - per-cell temperature, conductivity k and heat capacity rho*c from the mix
#import phasefluid::common::{
    params, thermal, p_pos, p_temp, face_acc, heat_cell, cg_x, particle_count, counters,
    C_T_MIN, C_T_MAX, C_STAGES_RUN, removed,
}
#import phasefluid::lattice::{cell_coord, cell_index, to_grid, in_grid}
#import phasefluid::tiles::{
    grid_coord, tile_cell, tile_count, tile_flags_word, TILE_LISTED, TILE_HEAT,
}
#import phasefluid::heat_shared::{
    T_SCALE, W_SCALE, heat_slot, sharp_slot, group_slot, capacity, emitters, HEAT_NONE,
    HEAT_MATTER, HEAT_FIXED, HEAT_FRONT, kernel, world_center, in_region, emitter_count,
}

// a cell within this of T_m holds only particles at T_m (the splat's resolution is ~1e-3 K)
const FRONT_EPS: f32 = 0.01;

// Each heat substep, first: the stage ran, and the range of the particles' temperatures
// starts afresh (heat_splat widens it).
@compute @workgroup_size(1)
fn heat_begin() {
    atomicOr(&counters[C_STAGES_RUN], 1u << #{STAGE_HEAT}u);
    atomicStore(&counters[C_T_MIN], 0x7f7fffffu);
    atomicStore(&counters[C_T_MAX], 0u);
}

// The grid passes run on the frame's grid tiles (ARGS_END: the last active substep's, which
// every particle's splat and update stay within; end_args in control.wgsl). Outside them no
// cell holds matter, so heat_cells would make it the empty cell (none_cell), heat_assemble
// its identity row, and heat_front nothing. The accumulators are cleared here before each
// splat, and nothing reads them outside the tiles; the empty cells are what heat_reset keeps.
@compute @workgroup_size(64)
fn heat_clear(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let cc = grid_coord(wg.x, nwg.x, lid);
    if cc.x < 0 {
        return;
    }
    let c = cell_index(cc);
    for (var k = 0u; k < 5u; k++) {
        atomicStore(&face_acc[heat_slot(c) + k], 0);
    }
    atomicStore(&face_acc[sharp_slot(c)], 0);
    for (var k = 0u; k < 5u; k++) {
        atomicStore(&face_acc[group_slot(c, k)], 0);
    }
}

// What heat_cells makes of a cell that holds no matter: free air at the air temperature.
fn none_cell() -> vec4<f32> {
    return vec4<f32>(params.material.w, thermal.phase.z, 0.0, HEAT_NONE);
}

// Once a frame, before the heat substeps, one thread per tile: a tile that the last heat
// stage ran on (TILE_HEAT) and that has left the frame's tiles (TILE_LISTED clear) holds no
// matter now, so its cells become the empty cell, as heat_cells over the whole grid would
// make them. So every cell outside the frame's tiles is the empty cell (or, never written,
// zero, which every reader takes for one: .w is HEAT_NONE), and the thermal buoyancy, which
// reads heat_cell on the next frame's substep tiles, reads the same as without the tiles.
@compute @workgroup_size(64)
fn heat_reset(@builtin(global_invocation_id) id: vec3<u32>) {
    let t = id.x;
    if t >= tile_count() {
        return;
    }
    let w = atomicLoad(&face_acc[tile_flags_word(t)]);
    let listed = (w & TILE_LISTED) != 0;
    if (w & TILE_HEAT) != 0 && !listed {
        for (var k = 0u; k < 64u; k++) {
            let i = tile_cell(t, k);
            if i != 0xffffffffu {
                heat_cell[i] = none_cell();
            }
        }
    }
    if listed {
        atomicOr(&face_acc[tile_flags_word(t)], TILE_HEAT);
    } else {
        atomicAnd(&face_acc[tile_flags_word(t)], ~TILE_HEAT);
    }
}

// Kernel weights normalised per particle (w / sum of its in-grid weights), so that the
// grid-to-particle update below is the exact transpose of this splat and heat is conserved:
// sum_p C_p dT_p = sum_c C_c dT_c.
fn particle_weight_sum(g: vec3<f32>) -> f32 {
    let base = vec3<i32>(floor(g));
    var ws = 0.0;
    for (var k = 0; k < 27; k++) {
        let c = base + vec3<i32>(k % 3 - 1, (k / 3) % 3 - 1, k / 9 - 1);
        if in_grid(c) {
            let d = g - (vec3<f32>(c) + vec3<f32>(0.5));
            ws += kernel(dot(d, d));
        }
    }
    return ws;
}

// Per cell: [sum w C (T - Tref)], [sum w C], [sum w f_solid], [sum w C at T_m], [sum w]
// over sensible particles, fixed point.
@compute @workgroup_size(64)
fn heat_splat(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= particle_count() || removed(i) {
        return;
    }
    let g = to_grid(p_pos[i].xyz);
    let base = vec3<i32>(floor(g));
    let ws = particle_weight_sum(g);
    if ws <= 0.0 {
        return;
    }
    let cap = capacity(i);
    atomicMin(&counters[C_T_MIN], bitcast<u32>(max(p_temp[i], 0.0)));
    atomicMax(&counters[C_T_MAX], bitcast<u32>(max(p_temp[i], 0.0)));
    let t = p_temp[i] - thermal.misc.x;
    // Conductivity mixes only particles away from the melting point: one at T_m is
    // isothermal (melting or freezing), so which phase it is does not conduct heat anywhere;
    // a cell of them only is a front (see heat_cells), whose faces take the other side's k.
    let sensible = abs(p_temp[i] - thermal.phase.x) > 1e-4;
    let fsolid = select(0.0, 1.0, p_temp[i] < thermal.phase.x);
    let ksw = select(0.0, 1.0, sensible);
    for (var k = 0; k < 27; k++) {
        let c = base + vec3<i32>(k % 3 - 1, (k / 3) % 3 - 1, k / 9 - 1);
        if !in_grid(c) {
            continue;
        }
        let d = g - (vec3<f32>(c) + vec3<f32>(0.5));
        let w = kernel(dot(d, d)) / ws;
        if w <= 0.0 {
            continue;
        }
        let ci = cell_index(c);
        atomicAdd(&face_acc[heat_slot(ci)], i32(round(w * cap * t * T_SCALE)));
        atomicAdd(&face_acc[heat_slot(ci) + 1u], i32(round(w * cap * W_SCALE)));
        atomicAdd(&face_acc[heat_slot(ci) + 2u], i32(round(w * ksw * fsolid * W_SCALE)));
        atomicAdd(&face_acc[heat_slot(ci) + 3u], i32(round(w * (1.0 - ksw) * cap * W_SCALE)));
        atomicAdd(&face_acc[heat_slot(ci) + 4u], i32(round(w * ksw * W_SCALE)));
    }
}

// The splat's temperature of cell ci (before sharpening); `valid` false where nothing reached it.
struct RawCell {
    t: f32,
    valid: bool,
}

fn raw_cell(ci: u32) -> RawCell {
    let cap = f32(atomicLoad(&face_acc[heat_slot(ci) + 1u])) / W_SCALE;
    if cap <= 0.0 {
        return RawCell(0.0, false);
    }
    return RawCell(thermal.misc.x + f32(atomicLoad(&face_acc[heat_slot(ci)])) / T_SCALE / cap, true);
}

// Sharpening: the particle's temperature less the splat's interpolant at its position (the
// transpose weights of the update), splatted with the splat's own weights. Summed over the
// particles, C_p times this is zero, so the correction moves heat between cells and makes
// none.
@compute @workgroup_size(64)
fn heat_residual(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= particle_count() || removed(i) {
        return;
    }
    let g = to_grid(p_pos[i].xyz);
    let base = vec3<i32>(floor(g));
    let ws = particle_weight_sum(g);
    if ws <= 0.0 {
        return;
    }
    var interp = 0.0;
    var wsum = 0.0;
    for (var k = 0; k < 27; k++) {
        let c = base + vec3<i32>(k % 3 - 1, (k / 3) % 3 - 1, k / 9 - 1);
        if !in_grid(c) {
            continue;
        }
        let d = g - (vec3<f32>(c) + vec3<f32>(0.5));
        let w = kernel(dot(d, d)) / ws;
        let raw = raw_cell(cell_index(c));
        if w > 0.0 && raw.valid {
            interp += w * raw.t;
            wsum += w;
        }
    }
    if wsum <= 0.0 {
        return;
    }
    let r = capacity(i) * (p_temp[i] - interp / wsum);
    for (var k = 0; k < 27; k++) {
        let c = base + vec3<i32>(k % 3 - 1, (k / 3) % 3 - 1, k / 9 - 1);
        if !in_grid(c) {
            continue;
        }
        let d = g - (vec3<f32>(c) + vec3<f32>(0.5));
        let w = kernel(dot(d, d)) / ws;
        if w > 0.0 {
            atomicAdd(&face_acc[sharp_slot(cell_index(c))], i32(round(w * r * T_SCALE)));
        }
    }
}

@compute @workgroup_size(64)
fn heat_cells(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let c = grid_coord(wg.x, nwg.x, lid);
    if c.x >= 0 {
        heat_cell_at(cell_index(c));
    }
}

fn heat_cell_at(i: u32) {
    let cap = f32(atomicLoad(&face_acc[heat_slot(i) + 1u])) / W_SCALE;
    let cap_m = f32(atomicLoad(&face_acc[heat_slot(i) + 3u])) / W_SCALE;
    let w_sensible = f32(atomicLoad(&face_acc[heat_slot(i) + 4u])) / W_SCALE;
    if cap <= 0.0 {
        heat_cell[i] = none_cell();
        return;
    }
    let t = thermal.misc.x + f32(atomicLoad(&face_acc[heat_slot(i)])) / T_SCALE / cap;
    // the sharpened temperature (the raw splat's where sharpening is off): the solve's
    // temperature of a matter cell, and what the particles relax toward
    var ts = t;
    if thermal.subcell.y > 0.5 {
        ts = t + f32(atomicLoad(&face_acc[sharp_slot(i)])) / T_SCALE / cap;
    }
    atomicStore(&face_acc[sharp_slot(i)], bitcast<i32>(ts));
    var fs = 0.5;
    if w_sensible > 0.0 {
        fs = clamp(f32(atomicLoad(&face_acc[heat_slot(i) + 2u])) / W_SCALE / w_sensible, 0.0, 1.0);
    }
    let k = mix(thermal.liquid.x, thermal.solid.x, fs);
    // heat capacity per volume from the particles that splat here (exactly what they hold)
    let h = params.origin_h.w;
    let rc = cap * params.material.y * thermal.liquid.z / (h * h * h);
    var cell = vec4<f32>(ts, k, rc, HEAT_MATTER);
    if abs(t - thermal.phase.x) < FRONT_EPS && cap_m >= 0.5 * cap {
        // sharp-front enthalpy method: the cell stays at T_m in the solve (a capacity-only
        // cell would pass sensible heat on into ice at T_m within the step and smear the
        // front by sqrt(a_ice dt)); what flows in becomes latent heat below (heat_front).
        // Only its particles at T_m (mostly so) can take it as latent heat, so .z holds their
        // capacity: a liquid or ice particle of the kernel's fringe must not be heated (or
        // cooled) by the latent share, or the front lags while the melt overheats.
        cell = vec4<f32>(thermal.phase.x, k, cap_m * rc / cap, HEAT_FRONT);
    }
    let x = world_center(cell_coord(i));
    for (var e = 0u; e < emitter_count(); e++) {
        let em = emitters[e];
        if em.info.w != 0u && em.info.y == 0u && in_region(em, x) {
            // held at the emitter's temperature; its own change is solved exactly
            cell = vec4<f32>(em.a.w, k, rc, HEAT_FIXED);
            cg_x[i] = em.a.w - t;
        }
    }
    heat_cell[i] = cell;
}
