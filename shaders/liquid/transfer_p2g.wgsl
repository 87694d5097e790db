// Stages 2-3: deterministic particle-to-grid transfer (fixed-point integer atomics, so the
// sum does not depend on the order particles arrive in) and cell classification.
#import phasefluid::common::{
    params, counters, p_pos, p_vel, p_phase, face_vel, face_old, face_acc, face_valid,
    face_beta, FACE_ACC, cell_count, cell_flag, cell_weight, cell_solid, dims, cell_total,
    particle_count, FIXED_SCALE, PHASE_SOLID, PHASE_GAS, CELL_AIR, CELL_LIQUID, CELL_SOLID,
    CELL_GAS, C_OCCUPIED, CELL_ICE_ONLY, CELL_ICE_EXPOSED, CELL_ICE_INNER, DYNAMIC_ICE_UNIT,
    off_grid, removed, is_gas, PHASE_BUBBLE, is_fluid, C_AIR_CELLS, C_PIN_CELL, gas_on, gas_acc, pin_key,
}
#import phasefluid::lattice::{
    to_grid, face_dims, face_index, face_decode, face_stencil, stencil, corner, cell_index,
    wall_open, cell_coord, flag_at, unit,
}
#import phasefluid::tiles::{grid_faces, grid_coord, NO_FACE}
#import phasefluid::bodies::{
    dynamic_ice, body_of, face_body, rigid_face_velocity,
}
#import phasefluid::two_phase::liquid_fraction

fn fixed(x: f32) -> i32 {
    return i32(round(x * FIXED_SCALE));
}

// Splat with trilinear weights: per face, the liquid's momentum and weight, and the volume
// weight of dynamic ice with the slot of its body; per cell centre, a volume weight. Dynamic
// ice carries no momentum to the grid: its velocity is the body's, and the pressure solve
// couples the body to the liquid through the ice share of each face (pressure_project).
// Gas has a velocity field of its own (MultiFLIP): its momentum and weight go to the face's
// gas accumulators, its volume weight to the gas half of cell_weight.
@compute @workgroup_size(64)
fn splat(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= particle_count() || off_grid(i) {
        return;
    }
    if p_phase[i] == PHASE_GAS {
        // splat_gas_particles
        return;
    }
    let g = to_grid(p_pos[i].xyz);
    let v = p_vel[i].xyz;
    let ice = p_phase[i] == PHASE_SOLID;
    if ice && !dynamic_ice(i) {
        // static ice: a boundary for the flow, not a carrier of momentum
        splat_density(g, volume_of(i));
        return;
    }
    let vol = volume_of(i);
    for (var a = 0u; a < 3u; a++) {
        let st = face_stencil(g, a);
        let d = face_dims(a);
        for (var k = 0u; k < 8u; k++) {
            let cw = corner(st, k, d);
            if cw.w > 0.0 {
                let f = FACE_ACC * face_index(a, vec3<i32>(cw.xyz));
                if ice {
                    atomicAdd(&face_acc[f + 2u], fixed(cw.w * vol));
                    atomicMax(&face_acc[f + 3u], body_of(i) + 1);
                } else {
                    atomicAdd(&face_acc[f], fixed(cw.w * v[a]));
                    atomicAdd(&face_acc[f + 1u], fixed(cw.w));
                }
            }
        }
    }
    splat_density(g, vol);
}

// The gas's splat (dispatched only while the domain holds gas). A sub-grid bubble
// (gas/subgrid.wgsl) carries no momentum to the grid but fills its volume: the level set and
// the joint density count it, so the grid keeps the volume the bubble takes.
@compute @workgroup_size(64)
fn splat_gas_particles(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= particle_count() {
        return;
    }
    if p_phase[i] == PHASE_BUBBLE {
        splat_gas_density(to_grid(p_pos[i].xyz));
        return;
    }
    if p_phase[i] != PHASE_GAS {
        return;
    }
    splat_gas(to_grid(p_pos[i].xyz), p_vel[i].xyz);
}

fn splat_gas(g: vec3<f32>, v: vec3<f32>) {
    for (var a = 0u; a < 3u; a++) {
        let st = face_stencil(g, a);
        let d = face_dims(a);
        for (var k = 0u; k < 8u; k++) {
            let cw = corner(st, k, d);
            if cw.w > 0.0 {
                let f = gas_acc(face_index(a, vec3<i32>(cw.xyz)));
                atomicAdd(&face_acc[f], fixed(cw.w * v[a]));
                atomicAdd(&face_acc[f + 1u], fixed(cw.w));
            }
        }
    }
    splat_gas_density(g);
}

// Gas volume weight at cell centres (gas particles sit on the liquid's lattice).
fn splat_gas_density(g: vec3<f32>) {
    let st = stencil(g - vec3<f32>(0.5));
    for (var k = 0u; k < 8u; k++) {
        let cw = corner(st, k, dims());
        if cw.w > 0.0 {
            atomicAdd(&cell_weight[cell_total() + cell_index(vec3<i32>(cw.xyz))], fixed(cw.w));
        }
    }
}

// Volume of a particle relative to a liquid one: every particle has the same mass, so ice
// (spawned on a wider lattice) fills rho_liquid / rho_ice as much.
fn volume_of(i: u32) -> f32 {
    return select(1.0, 1.0 / params.rigid.x, p_phase[i] == PHASE_SOLID);
}

// Volume fraction at cell centres (rest value params.material.z).
fn splat_density(g: vec3<f32>, vol: f32) {
    let st = stencil(g - vec3<f32>(0.5));
    for (var k = 0u; k < 8u; k++) {
        let cw = corner(st, k, dims());
        if cw.w > 0.0 {
            atomicAdd(&cell_weight[cell_index(vec3<i32>(cw.xyz))], fixed(cw.w * vol));
        }
    }
}

// Density only (used by the position-correction pass at the end of a frame).
@compute @workgroup_size(64)
fn splat_density_only(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= particle_count() || removed(i) {
        return;
    }
    if is_gas(i) {
        splat_gas_density(to_grid(p_pos[i].xyz));
        return;
    }
    splat_density(to_grid(p_pos[i].xyz), volume_of(i));
}

// Is the face on a closed domain wall?
fn on_closed_wall(axis: u32, c: vec3<i32>) -> bool {
    let n = dims();
    return (c[axis] == 0 && !wall_open(2u * axis)) || (c[axis] == n[axis] && !wall_open(2u * axis + 1u));
}

// Ice shares below this are liquid faces, above 1 - this all-ice faces: keeps the coupled
// operator away from vanishing weights.
const PHI_EPS: f32 = 1e-3;


// Divide the liquid's momentum by its weight; set each face's liquid share 1 - phi (phi: the
// dynamic ice's share of the face's particle volume); faces reached only by ice move with
// their body. Remember which faces received particles.
@compute @workgroup_size(64)
fn normalize(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let fs = grid_faces(wg.x, nwg.x, lid);
    for (var k = 0u; k < 6u; k++) {
        if fs[k] != NO_FACE {
            normalize_face(fs[k]);
        }
    }
}

fn normalize_face(f: u32) {
    let fc = face_decode(f);
    let w = atomicLoad(&face_acc[FACE_ACC * f + 1u]);
    let wi = atomicLoad(&face_acc[FACE_ACC * f + 2u]);
    var v = 0.0;
    var phi = 0.0;
    if wi > 0 {
        // the ice's volume over a full face where ice and water do not fill it (the gap
        // between the two particle lattices is liquid), else its share of what is there
        let rest = params.material.z * FIXED_SCALE;
        phi = f32(wi) / f32(wi + w);
        if w > 0 {
            phi = min(f32(wi) / rest, 1.0);
        }
        if phi < PHI_EPS {
            phi = 0.0;
        } else if phi > 1.0 - PHI_EPS {
            phi = 1.0;
        }
    }
    if w > 0 {
        v = f32(atomicLoad(&face_acc[FACE_ACC * f])) / f32(w);
    } else if phi > 0.0 {
        v = rigid_face_velocity(u32(face_body(f)), f);
    }
    if phi == 0.0 {
        atomicStore(&face_acc[FACE_ACC * f + 3u], 0);
    }
    face_beta[f] = 1.0 - phi;
    if on_closed_wall(u32(fc.w), fc.xyz) {
        v = 0.0;
    }
    face_vel[f] = v;
    face_old[f] = v;
    face_valid[f] = select(0u, 1u, w > 0 || wi > 0);
}

// With gas (dispatched only while the domain holds gas, after `normalize`): the gas's own
// field, blended with the liquid's by the face's liquid fraction (MultiFLIP).
@compute @workgroup_size(64)
fn blend_gas(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let fs = grid_faces(wg.x, nwg.x, lid);
    for (var k = 0u; k < 6u; k++) {
        if fs[k] != NO_FACE {
            blend_gas_face(fs[k]);
        }
    }
}

fn blend_gas_face(f: u32) {
    let wg = atomicLoad(&face_acc[gas_acc(f) + 1u]);
    if wg <= 0 {
        return;
    }
    let fc = face_decode(f);
    let vg = f32(atomicLoad(&face_acc[gas_acc(f)])) / f32(wg);
    var h = 0.0;
    if atomicLoad(&face_acc[FACE_ACC * f + 1u]) > 0 {
        h = face_liquid_fraction(fc);
    }
    var v = h * face_vel[f] + (1.0 - h) * vg;
    if on_closed_wall(u32(fc.w), fc.xyz) {
        v = 0.0;
    }
    face_vel[f] = v;
    face_old[f] = v;
    face_valid[f] = 1u;
}

// Liquid fraction between the two cells a face separates (1 on the domain's boundary faces,
// which take the inner cell's share).
fn face_liquid_fraction(fc: vec4<i32>) -> f32 {
    let axis = u32(fc.w);
    let n = dims();
    let hi = min(fc.xyz, n - vec3<i32>(1));
    let lo = max(fc.xyz - unit(axis), vec3<i32>(0));
    return liquid_fraction(cell_index(lo), cell_index(hi));
}

// Stage 3: a cell holding a static-ice particle is solid, else one holding any particle is
// liquid, else air; a cell holding dynamic ice and nothing else is settled by
// `classify_exposed` and `classify_resolve`.
var<workgroup> wg_air: atomic<u32>;
var<workgroup> wg_pin: atomic<u32>;

@compute @workgroup_size(64)
fn classify(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    if lid == 0u {
        atomicStore(&wg_air, 0u);
        atomicStore(&wg_pin, 0xffffffffu);
    }
    workgroupBarrier();
    let c = grid_coord(wg.x, nwg.x, lid);
    if c.x >= 0 {
        classify_cell(cell_index(c));
    }
    // one global atomic per workgroup: is there free air, and the reference cell's key
    workgroupBarrier();
    if lid == 0u {
        if atomicLoad(&wg_air) != 0u {
            atomicAdd(&counters[C_AIR_CELLS], 1u);
        }
        let pin = atomicLoad(&wg_pin);
        if pin != 0xffffffffu {
            atomicMin(&counters[C_PIN_CELL], pin);
        }
    }
}

fn classify_cell(c: u32) {
    var gas = 0u;
    if gas_on() {
        gas = atomicLoad(&cell_count[cell_total() + c]);
    }
    let n = atomicLoad(&cell_count[c]) - gas;
    let solid = atomicLoad(&cell_solid[c]);
    var flag = select(CELL_AIR, CELL_LIQUID, n > 0u);
    if (solid & (DYNAMIC_ICE_UNIT - 1u)) > 0u {
        flag = CELL_SOLID;
    } else if n > 0u && solid / DYNAMIC_ICE_UNIT == n {
        flag = CELL_ICE_ONLY;
    } else if n == 0u && gas > 0u {
        flag = CELL_GAS;
    }
    cell_flag[c] = flag;
    if flag == CELL_AIR {
        atomicStore(&wg_air, 1u);
    } else if flag == CELL_LIQUID || flag == CELL_GAS {
        atomicMin(&wg_pin, pin_key(c, flag == CELL_GAS));
    }
}

// A cell of dynamic ice alone with an air neighbour is the body's surface above the water:
// it is air for the pressure solve (p = 0 on the ice's dry side), so the liquid at the
// waterline beside the body meets the free surface rather than a lid of ice cells whose
// pressure would be free. Ice-only cells inside the body, or below the water, stay liquid
// cells: the hydrostatic pressure carries on through them to the body's wet faces (Batty et
// al. 2007). The marks are written as new values so that no cell reads another's result.
@compute @workgroup_size(64)
fn classify_exposed(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let c = grid_coord(wg.x, nwg.x, lid);
    if c.x < 0 || cell_flag[cell_index(c)] != CELL_ICE_ONLY {
        return;
    }
    let i = cell_index(c);
    var exposed = false;
    for (var a = 0u; a < 3u; a++) {
        exposed = exposed || flag_at(c - unit(a)) == CELL_AIR || flag_at(c + unit(a)) == CELL_AIR;
    }
    cell_flag[i] = select(CELL_ICE_INNER, CELL_ICE_EXPOSED, exposed);
}

@compute @workgroup_size(64)
fn classify_resolve(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let c = grid_coord(wg.x, nwg.x, lid);
    if c.x < 0 {
        return;
    }
    let i = cell_index(c);
    let f = cell_flag[i];
    if f == CELL_ICE_EXPOSED {
        cell_flag[i] = CELL_AIR;
        atomicAdd(&counters[C_AIR_CELLS], 1u);
    } else if f >= CELL_ICE_ONLY && f <= CELL_ICE_INNER {
        cell_flag[i] = CELL_LIQUID;
        atomicMin(&counters[C_PIN_CELL], pin_key(i, false));
    }
}
