// Stages 2-3: deterministic particle-to-grid transfer (fixed-point integer atomics, so the
// sum does not depend on the order particles arrive in) and cell classification.
#import phasefluid::common::{
    params, counters, p_pos, p_vel, p_phase, face_vel, face_old, face_acc, face_valid, face_beta,
    dynamic_ice,
    cell_count, cell_flag, cell_weight, cell_solid, to_grid, dims, face_dims, face_index, face_decode,
    face_stencil, stencil, corner, cell_index, cell_total, particle_count, wall_open,
    FIXED_SCALE, PHASE_OUTFLOW, PHASE_SOLID, CELL_AIR, CELL_LIQUID, CELL_SOLID, C_OCCUPIED,
}

fn fixed(x: f32) -> i32 {
    return i32(round(x * FIXED_SCALE));
}

// Splat momentum, mass and weight (per face grid) and a density weight (cell centres) with
// trilinear weights. Liquid particles weigh 1, dynamic ice rho_ice / rho_liquid: face
// velocities are mass-weighted and each face gets the density of its particle mix.
@compute @workgroup_size(64)
fn splat(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= particle_count() || p_phase[i] == PHASE_OUTFLOW {
        return;
    }
    let g = to_grid(p_pos[i].xyz);
    let v = p_vel[i].xyz;
    var r = 1.0;
    if p_phase[i] == PHASE_SOLID {
        if !dynamic_ice(i) {
            // static ice: a boundary for the flow, not a carrier of momentum
            splat_density(g, volume_of(i));
            return;
        }
        r = params.rigid.x;
    }
    for (var a = 0u; a < 3u; a++) {
        let st = face_stencil(g, a);
        let d = face_dims(a);
        for (var k = 0u; k < 8u; k++) {
            let cw = corner(st, k, d);
            if cw.w > 0.0 {
                let f = face_index(a, vec3<i32>(cw.xyz));
                atomicAdd(&face_acc[3u * f], fixed(cw.w * r * v[a]));
                atomicAdd(&face_acc[3u * f + 1u], fixed(cw.w * r));
                atomicAdd(&face_acc[3u * f + 2u], fixed(cw.w));
            }
        }
    }
    splat_density(g, volume_of(i));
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
    if i >= particle_count() || p_phase[i] == PHASE_OUTFLOW {
        return;
    }
    splat_density(to_grid(p_pos[i].xyz), volume_of(i));
}

// Is the face on a closed domain wall?
fn on_closed_wall(axis: u32, c: vec3<i32>) -> bool {
    let n = dims();
    return (c[axis] == 0 && !wall_open(2u * axis)) || (c[axis] == n[axis] && !wall_open(2u * axis + 1u));
}

// Divide accumulated momentum by weight; remember which faces received particles.
@compute @workgroup_size(64)
fn normalize(@builtin(global_invocation_id) id: vec3<u32>) {
    let f = id.x;
    if f >= params.counts.z {
        return;
    }
    let fc = face_decode(f);
    let w = atomicLoad(&face_acc[3u * f + 1u]);
    var v = 0.0;
    var beta = 1.0;
    if w > 0 {
        v = f32(atomicLoad(&face_acc[3u * f])) / f32(w);
        beta = f32(atomicLoad(&face_acc[3u * f + 2u])) / f32(w);
    }
    face_beta[f] = beta;
    if on_closed_wall(u32(fc.w), fc.xyz) {
        v = 0.0;
    }
    face_vel[f] = v;
    face_old[f] = v;
    face_valid[f] = select(0u, 1u, w > 0);
}

// Stage 3: a cell holding a solid particle is solid, else one holding any particle is
// liquid, else air.
@compute @workgroup_size(64)
fn classify(@builtin(global_invocation_id) id: vec3<u32>) {
    let c = id.x;
    if c >= cell_total() {
        return;
    }
    let n = atomicLoad(&cell_count[c]);
    var flag = select(CELL_AIR, CELL_LIQUID, n > 0u);
    if atomicLoad(&cell_solid[c]) > 0u {
        flag = CELL_SOLID;
    }
    cell_flag[c] = flag;
}
