// Heat transfer (paper eq. 4-6) and latent heat (eq. 7-8), once per frame:
//  relax    - (heat_subcell_rate) sub-cell conduction, before the splat (heat_subcell.wgsl)
//  splat    - particle temperatures to cells with W(d, h) = max(0, 1 - d^2/h^2), mass-weighted
//  residual - (heat_sharpen) each particle's difference from the splat's interpolant at its
//             position, splatted again: one Van Cittert step, so a smooth field reaches the
//             grid without the kernel's O(h^2) smoothing; the correction sums to zero
//  cells    - per-cell temperature, conductivity k and heat capacity rho*c from the mix
//  assemble - backward Euler for the change dT: (rho c h^2/dt) dT - sum_f k_f (dT_j - dT_i)
//             = sum_f k_f (T_j - T_i) + Q h^2, harmonic-mean face conductivities, air cells
//             and emitters Dirichlet, closed walls insulated unless an emitter holds them
//  update   - FLIP: particles add the interpolated dT (heat_flip_alpha, default 1), clamped
//             to the physical range;
//             then the enthalpy e = l + c (T - T_m) is split into temperature and latent heat;
//             a solid melts when l reaches L_f, a liquid freezes when l reaches 0.
#import phasefluid::common::{
    params, thermal, p_pos, p_vel, p_temp, p_phase, face_acc, heat_cell, cg_a, cg_b, cg_x,
    cell_coord, cell_index, cell_total, particle_count, frame_advanced, to_grid, dims, in_grid,
    unit, counters, counter_u, C_T_MIN, C_T_MAX, C_STAGES_RUN, cell_start, sorted_particle,
    PHASE_LIQUID, PHASE_SOLID, PHASE_GAS, removed, is_gas, gas_ratio, FACE_ACC, grid_coord,
    tile_cell, tile_count, tile_flags_word, TILE_LISTED, TILE_HEAT,
}
#import phasefluid::bodies::{
    bodies, body_of, nearest_ice, BODY_DYNAMIC,
}
#import phasefluid::heat_shared::{
    T_SCALE, W_SCALE, heat_slot, sharp_slot, group_slot, capacity, split_enthalpy, heat_dt,
}

// Mirrors `GpuEmitter`: a region or a wall held at a temperature or heating with a power.
struct Emitter {
    // box min or sphere centre; temperature (K) or power density (W/m^3)
    a: vec4<f32>,
    // box max or (radius, -, -); -
    b: vec4<f32>,
    // shape (0 box, 1 sphere, 2 wall), mode (0 temperature, 1 power), wall side, enabled
    info: vec4<u32>,
}

// Uniform: the CPU writes the enabled emitters every frame.
@group(3) @binding(5) var<uniform> emitters: array<Emitter, #{MAX_EMITTERS}>;

const HEAT_NONE: f32 = 0.0;
const HEAT_MATTER: f32 = 1.0;
const HEAT_FIXED: f32 = 2.0;
// at the melting point: a phase front, held at T_m while its latent heat absorbs the flux
const HEAT_FRONT: f32 = 3.0;
// a cell within this of T_m holds only particles at T_m (the splat's resolution is ~1e-3 K)
const FRONT_EPS: f32 = 0.01;

// eq. 5 kernel with radius r (in cells, thermal.misc.z); d2 in cells^2
fn kernel(d2: f32) -> f32 {
    let r = thermal.misc.z;
    return max(0.0, 1.0 - d2 / (r * r));
}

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

fn world_center(c: vec3<i32>) -> vec3<f32> {
    return params.origin_h.xyz + (vec3<f32>(c) + vec3<f32>(0.5)) * params.origin_h.w;
}

fn in_region(e: Emitter, x: vec3<f32>) -> bool {
    if e.info.x == 0u {
        return all(x >= e.a.xyz) && all(x <= e.b.xyz);
    }
    if e.info.x == 1u {
        return distance(x, e.a.xyz) <= e.b.x;
    }
    return false;
}

fn emitter_count() -> u32 {
    return min(u32(thermal.misc.y), #{MAX_EMITTERS}u);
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

fn harmonic(a: f32, b: f32) -> f32 {
    return 2.0 * a * b / max(a + b, 1e-30);
}

// Conductivity of the face between cells a and b: the harmonic mean, except next to a front
// (isothermal at T_m, its own k is meaningless): there the heat reaches the front through
// the other cell's material, so the face takes that cell's k.
fn face_conductivity(a: vec4<f32>, b: vec4<f32>) -> f32 {
    if a.w == HEAT_FRONT && b.w == HEAT_MATTER {
        return b.y;
    }
    if b.w == HEAT_FRONT && a.w == HEAT_MATTER {
        return a.y;
    }
    return harmonic(a.y, b.y);
}

// Conductivity between a cell and a wall held at temperature tw, half a cell away.
fn wall_conductivity(me: vec4<f32>, tw: f32) -> f32 {
    if me.w == HEAT_FRONT {
        // the half cell between the wall and the front is melt (tw > T_m) or ice
        return 2.0 * select(thermal.solid.x, thermal.liquid.x, tw > me.x);
    }
    return 2.0 * me.y;
}

// Dirichlet temperature of closed-wall side `side` when an enabled wall emitter holds it.
fn wall_temperature(side: u32) -> vec2<f32> {
    for (var e = 0u; e < emitter_count(); e++) {
        let em = emitters[e];
        if em.info.w != 0u && em.info.x == 2u && em.info.y == 0u && em.info.z == side {
            return vec2<f32>(em.a.w, 1.0);
        }
    }
    return vec2<f32>(0.0, 0.0);
}

// One face of cell `c` (f = 2 axis + side): its conductivity, the temperature across it
// (the neighbour's before the solve, or a held wall's), and the neighbour's index (-1 for a
// wall). An insulated wall has k = 0.
struct FaceTerm {
    k: f32,
    t: f32,
    j: i32,
}

fn face_term(me: vec4<f32>, c: vec3<i32>, f: u32) -> FaceTerm {
    let ax = f / 2u;
    let n = c + select(-unit(ax), unit(ax), f % 2u == 1u);
    if !in_grid(n) {
        let wt = wall_temperature(f);
        if wt.y > 0.0 {
            return FaceTerm(wall_conductivity(me, wt.x), wt.x, -1);
        }
        return FaceTerm(0.0, me.x, -1);
    }
    let j = cell_index(n);
    let other = heat_cell[j];
    return FaceTerm(face_conductivity(me, other), other.x, i32(j));
}

// Power density of the enabled power emitters at x, W/m^3 (a row gains Q h^2).
fn power_density(x: vec3<f32>) -> f32 {
    var q = 0.0;
    for (var e = 0u; e < emitter_count(); e++) {
        let em = emitters[e];
        if em.info.w != 0u && em.info.y == 1u && in_region(em, x) {
            q += em.a.w;
        }
    }
    return q;
}

@compute @workgroup_size(64)
fn heat_assemble(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let c = grid_coord(wg.x, nwg.x, lid);
    if c.x >= 0 {
        assemble_cell(cell_index(c));
    }
}

fn assemble_cell(i: u32) {
    let me = heat_cell[i];
    if me.w != HEAT_MATTER {
        cg_a[i] = vec4<f32>(1.0, 0.0, 0.0, 0.0);
        cg_b[i] = select(0.0, cg_x[i], me.w == HEAT_FIXED);
        return;
    }
    let h = params.origin_h.w;
    let c = cell_coord(i);
    var a = vec4<f32>(me.z * h * h / max(heat_dt(), 1e-30), 0.0, 0.0, 0.0);
    var b = power_density(world_center(c)) * h * h;
    for (var f = 0u; f < 6u; f++) {
        let ft = face_term(me, c, f);
        a.x += ft.k;
        b += ft.k * (ft.t - me.x);
        // the upper neighbour's coupling (the operator's +x, +y, +z slots) if it is solved
        if ft.j >= 0 && f % 2u == 1u && heat_cell[u32(ft.j)].w == HEAT_MATTER {
            a[f / 2u + 1u] = -ft.k;
        }
    }
    cg_a[i] = a;
    cg_b[i] = b;
}

// Temperature of a cell after the solve (held cells keep theirs).
fn solved_temperature(j: u32) -> f32 {
    let c = heat_cell[j];
    return c.x + select(0.0, cg_x[j], c.w == HEAT_MATTER);
}

// After the solve: a front cell (held at T_m) takes the heat its neighbours gave it through
// the same faces, as an equivalent temperature change Q / C_m of its particles at T_m
// (capacity C_m), which the particle update below stores as their latent heat. Its
// neighbours lost exactly this, so heat is conserved.
@compute @workgroup_size(64)
fn heat_front(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let c = grid_coord(wg.x, nwg.x, lid);
    if c.x >= 0 {
        front_cell(cell_index(c));
    }
}

fn front_cell(i: u32) {
    let me = heat_cell[i];
    if me.w != HEAT_FRONT {
        return;
    }
    let h = params.origin_h.w;
    let c = cell_coord(i);
    var q = power_density(world_center(c)) * h * h;
    for (var f = 0u; f < 6u; f++) {
        let ft = face_term(me, c, f);
        var t = ft.t;
        if ft.j >= 0 {
            t = solved_temperature(u32(ft.j));
        }
        q += ft.k * (t - me.x);
    }
    cg_x[i] = q * heat_dt() / max(me.z * h * h, 1e-30);
}

// Maximum principle: with no power source, no temperature leaves the range of this frame's
// particles, the held regions and walls, and the air. Returns (lowest, highest).
fn physical_bounds() -> vec2<f32> {
    var lo = min(bitcast<f32>(counter_u(C_T_MIN)), params.material.w);
    var hi = max(bitcast<f32>(counter_u(C_T_MAX)), params.material.w);
    for (var e = 0u; e < emitter_count(); e++) {
        let em = emitters[e];
        if em.info.w == 0u {
            continue;
        }
        if em.info.y == 0u {
            lo = min(lo, em.a.w);
            hi = max(hi, em.a.w);
        } else if em.a.w > 0.0 {
            hi = 1e30;
        } else if em.a.w < 0.0 {
            lo = 0.0;
        }
    }
    return vec2<f32>(lo, hi);
}

// Old and new temperature of cell `ci` in this solve (a held cell's new value is its hold).
fn cell_temperatures(ci: u32) -> vec2<f32> {
    let cell = heat_cell[ci];
    if cell.w == HEAT_FIXED {
        return vec2<f32>(cell.x - cg_x[ci], cell.x);
    }
    return vec2<f32>(cell.x, cell.x + cg_x[ci]);
}

@compute @workgroup_size(64)
fn heat_update(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    // gas splats with its own small capacity (see `capacity`) and takes no update (it must
    // not melt or freeze): the gas's release stage gives it its cell's temperature
    if i >= particle_count() || removed(i) || is_gas(i) {
        return;
    }
    let g = to_grid(p_pos[i].xyz);
    let base = vec3<i32>(floor(g));
    // the splat's test: this particle's capacity counts in the fronts' C_m
    let at_melting_point = abs(p_temp[i] - thermal.phase.x) <= 1e-4;
    var flip = 0.0;
    var pic = 0.0;
    var wsum = 0.0;
    for (var k = 0; k < 27; k++) {
        let c = base + vec3<i32>(k % 3 - 1, (k / 3) % 3 - 1, k / 9 - 1);
        if !in_grid(c) {
            continue;
        }
        let d = g - (vec3<f32>(c) + vec3<f32>(0.5));
        let w = kernel(dot(d, d));
        if w > 0.0 {
            let ci = cell_index(c);
            var tc = cell_temperatures(ci);
            if heat_cell[ci].w == HEAT_FRONT && !at_melting_point {
                // a front's heat is latent, for its particles at T_m only
                tc.y = tc.x;
            }
            flip += w * (tc.y - tc.x);
            pic += w * tc.y;
            wsum += w;
        }
    }
    if wsum <= 0.0 {
        return;
    }
    let tm = thermal.phase.x;
    let lf = thermal.phase.y;
    let cl = thermal.liquid.z;
    let cs = thermal.solid.z;
    let solid = p_phase[i] == PHASE_SOLID;
    let t0 = p_temp[i];
    // The transpose of the splat's normalised weights: both the FLIP part (t0 + dT) and the
    // PIC part (the grid's new T) hand the particles exactly the heat the grid gained. A
    // FLIP particle far from its cell's mean can overshoot a stiff change (a cold particle
    // in a cell that a 1000 °C emitter heats); the clamp to the physical range only acts then.
    let bounds = physical_bounds();
    let target_t = mix(pic / wsum, t0 + flip / wsum, thermal.misc.w);

    // specific enthalpy relative to solid at the melting point
    var e = p_vel[i].w + select(cs, cl, t0 > tm) * (t0 - tm);
    e += select(cl, cs, solid) * (target_t - t0);
    var t = tm;
    var l = e;
    if e < 0.0 {
        t = tm + e / cs;
        l = 0.0;
    } else if e > lf {
        t = tm + (e - lf) / cl;
        l = lf;
    }
    // the clamp acts on the temperature after latent heat took its share
    t = clamp(t, bounds.x, bounds.y);
    var ph = p_phase[i];
    if solid && e >= lf {
        ph = PHASE_LIQUID;
    } else if !solid && e <= 0.0 {
        ph = PHASE_SOLID;
    }
    p_temp[i] = t;
    var v = p_vel[i].xyz;
    var body = p_pos[i].w;
    if solid && ph == PHASE_LIQUID {
        // melted: the particle leaves its body (whose mass, centre and inertia the next
        // rigid solve recomputes from the particles left) and keeps the body's velocity
        body = 0.0;
    } else if !solid && ph == PHASE_SOLID {
        // frozen: it joins the body of the nearest ice within one cell (the ice grows,
        // paper Fig. 8), moving with it; away from any body it joins the domain's fixed
        // FrozenIce body (params.rigid.y = its slot + 1; 0: none, body-less static ice)
        var b = nearest_body(i);
        if b < 0 {
            b = i32(params.rigid.y) - 1;
        }
        body = f32(b + 1);
        v = vec3<f32>(0.0);
        if b >= 0 && bodies[u32(b)].vel.w == BODY_DYNAMIC {
            let bd = bodies[u32(b)];
            v = bd.vel.xyz + cross(bd.omega.xyz, p_pos[i].xyz - bd.com.xyz);
        }
    }
    p_pos[i] = vec4<f32>(p_pos[i].xyz, body);
    p_vel[i] = vec4<f32>(v, l);
    p_phase[i] = ph;
}

// Body of the nearest ice particle within one cell of particle i (-1: none).
fn nearest_body(i: u32) -> i32 {
    let h = params.origin_h.w;
    let near = nearest_ice(i, p_pos[i].xyz, h * h, false);
    if near.index == 0xffffffffu {
        return -1;
    }
    return body_of(near.index);
}
