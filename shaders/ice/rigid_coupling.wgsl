// The rigid-fluid coupling's reduction inside the pressure CG (see coupling.wgsl): for each
// dynamic body, J(v) = sum over its faces of phi_f g_f(v) (n_f, r_f x n_f), then
// y = rho h^3 M^-1 J. `couple_reduce` runs one workgroup per (body, 4x4x4 tile of the body's
// box) and stores the tile's sum; `couple_sum` adds them in a fixed order (bitwise
// reproducible) for the CG direction p; `couple_velocity` does the same for the solution x
// and sets the body's velocity V = V* - y(x), the pressure's push on the body.
#import phasefluid::common::{
    params, state, cg_p, cg_x, partials, cell_flag, CELL_LIQUID, CELL_AIR, CELL_SOLID,
}
#import phasefluid::lattice::{cell_index, cell_coord, face_index, flag_at, unit, in_grid}
#import phasefluid::tiles::{tile_cell, tile_dims, couple_slot}
#import phasefluid::bodies::{
    bodies, face_phi, face_body, body_slots, inv_inertia,
}
#import phasefluid::coupling::{couple_scale, face_dir}

var<workgroup> red: array<array<vec3<f32>, 2>, 64>;

// The vector the product acts on: the CG direction while it iterates, the solution after.
fn value(i: u32) -> f32 {
    return select(cg_p[i], cg_x[i], state.done != 0u);
}

fn value_at(c: vec3<i32>) -> f32 {
    if !in_grid(c) {
        return 0.0;
    }
    return value(cell_index(c));
}

// Sum the workgroup's (lin, ang) pairs in a fixed tree order into red[0]; called by every
// invocation of the group.
fn reduce_pair(lid: u32, lin: vec3<f32>, ang: vec3<f32>) {
    red[lid] = array<vec3<f32>, 2>(lin, ang);
    workgroupBarrier();
    for (var off = 32u; off > 0u; off = off >> 1u) {
        if lid < off {
            red[lid][0] += red[lid + off][0];
            red[lid][1] += red[lid + off][1];
        }
        workgroupBarrier();
    }
}

fn unpack10(v: u32) -> vec3<u32> {
    return vec3<u32>(v & 1023u, (v >> 10u) & 1023u, (v >> 20u) & 1023u);
}

@compute @workgroup_size(64)
fn couple_reduce(@builtin(local_invocation_index) lid: u32, @builtin(workgroup_id) wg: vec3<u32>) {
    let k = wg.x;
    var b = 0u;
    for (; b < body_slots(); b++) {
        let t = bodies[b].tiles;
        if k >= t.x && k < t.x + t.y {
            break;
        }
    }
    var lin = vec3<f32>(0.0);
    var ang = vec3<f32>(0.0);
    if b < body_slots() {
        let t = bodies[b].tiles;
        let n = unpack10(t.w);
        let l = k - t.x;
        let tc = unpack10(t.z) + vec3<u32>(l % n.x, (l / n.x) % n.y, l / (n.x * n.y));
        let td = tile_dims();
        let i = tile_cell(tc.x + td.x * (tc.y + td.y * tc.z), lid);
        if i != 0xffffffffu && cell_flag[i] == CELL_LIQUID {
            let c = cell_coord(i);
            let v = value(i);
            for (var ax = 0u; ax < 3u; ax++) {
                let e = unit(ax);
                // the lower face always (a liquid or air neighbour below), the upper face
                // only towards air (a liquid cell above owns it as its lower face)
                let fl = flag_at(c - e);
                let f_lo = face_index(ax, c);
                if fl != CELL_SOLID && face_body(f_lo) == i32(b) {
                    var below = 0.0;
                    if fl == CELL_LIQUID {
                        below = value_at(c - e);
                    }
                    let g = face_phi(f_lo) * (v - below);
                    let d = face_dir(b, f_lo, ax);
                    lin += g * d.lin;
                    ang += g * d.ang;
                }
                let f_hi = face_index(ax, c + e);
                if flag_at(c + e) == CELL_AIR && face_body(f_hi) == i32(b) {
                    let g = -face_phi(f_hi) * v;
                    let d = face_dir(b, f_hi, ax);
                    lin += g * d.lin;
                    ang += g * d.ang;
                }
            }
        }
    }
    reduce_pair(lid, lin, ang);
    if lid == 0u {
        let s = couple_slot(k);
        partials[s] = vec4<f32>(red[0][0], 0.0);
        partials[s + 1u] = vec4<f32>(red[0][1], 0.0);
    }
}

// Sum each body's tiles in a fixed order; y = rho h^3 M^-1 J, or, for the solution, the
// body's new velocity.
fn sum_bodies(lid: u32, velocity: bool) {
    for (var b = 0u; b < body_slots(); b++) {
        let t = bodies[b].tiles;
        var lin = vec3<f32>(0.0);
        var ang = vec3<f32>(0.0);
        for (var k = lid; k < t.y; k += 64u) {
            let s = couple_slot(t.x + k);
            lin += partials[s].xyz;
            ang += partials[s + 1u].xyz;
        }
        reduce_pair(lid, lin, ang);
        if lid == 0u && t.y > 0u {
            let sc = couple_scale();
            let y_lin = sc * bodies[b].inv_a.w * red[0][0];
            let y_ang = sc * inv_inertia(b, red[0][1]);
            if velocity {
                bodies[b].vel = vec4<f32>(bodies[b].vel.xyz - y_lin, bodies[b].vel.w);
                bodies[b].omega = vec4<f32>(bodies[b].omega.xyz - y_ang, bodies[b].omega.w);
            } else {
                bodies[b].y_lin = vec4<f32>(y_lin, 0.0);
                bodies[b].y_ang = vec4<f32>(y_ang, 0.0);
            }
        }
        workgroupBarrier();
    }
}

@compute @workgroup_size(64)
fn couple_sum(@builtin(local_invocation_index) lid: u32) {
    if state.is_active == 0u || state.couple_groups == 0u || state.done != 0u {
        return;
    }
    sum_bodies(lid, false);
}

@compute @workgroup_size(64)
fn couple_velocity(@builtin(local_invocation_index) lid: u32) {
    if state.is_active == 0u || state.couple_groups == 0u {
        return;
    }
    sum_bodies(lid, true);
}
