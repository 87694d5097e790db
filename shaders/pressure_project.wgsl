// Stage 5: pressure projection. `assemble` writes the 7-point Poisson operator and the
// divergence right-hand side for the shared CG solver; `gradient` subtracts the pressure
// gradient from the face velocities. Pressure is scaled: s = p dt / (rho h).
#import phasefluid::common::{
    params, face_vel, face_valid, cg_a, cg_b, cg_x, cell_coord, cell_total, cell_flag,
    face_index, face_decode, flag_at, in_grid, cell_index, unit, liquid_operator, CELL_LIQUID, CELL_SOLID,
}

fn divergence(c: vec3<i32>) -> f32 {
    var d = 0.0;
    for (var a = 0u; a < 3u; a++) {
        d += face_vel[face_index(a, c + unit(a))] - face_vel[face_index(a, c)];
    }
    return d;
}

@compute @workgroup_size(64)
fn assemble(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= cell_total() {
        return;
    }
    let c = cell_coord(i);
    var a = vec4<f32>(1.0, 0.0, 0.0, 0.0);
    var b = 0.0;
    if cell_flag[i] == CELL_LIQUID {
        let op = liquid_operator(c);
        if op.x > 0.0 {
            a = op;
            b = -divergence(c);
        }
    }
    cg_a[i] = a;
    cg_b[i] = b;
}

fn solution_at(c: vec3<i32>) -> f32 {
    if !in_grid(c) {
        return 0.0;
    }
    return cg_x[cell_index(c)];
}

@compute @workgroup_size(64)
fn gradient(@builtin(global_invocation_id) id: vec3<u32>) {
    let f = id.x;
    if f >= params.counts.z {
        return;
    }
    let fc = face_decode(f);
    let axis = u32(fc.w);
    let hi = fc.xyz;
    let lo = hi - unit(axis);
    let fl = flag_at(lo);
    let fh = flag_at(hi);
    if fl == CELL_SOLID || fh == CELL_SOLID {
        face_valid[f] = 0u;
        return;
    }
    if fl == CELL_LIQUID || fh == CELL_LIQUID {
        face_vel[f] -= solution_at(hi) - solution_at(lo);
        face_valid[f] = 0u;
    } else {
        face_valid[f] = 0xffffu;
    }
}
