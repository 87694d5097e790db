// The ice bodies' state on the GPU, and what the stages ask of it: a body's slot, kind and
// rigid motion, the dynamic ice's share of a face, and the nearest ice particle (split from
// common.wgsl).
#define_import_path phasefluid::bodies

#import phasefluid::common::{
    params, p_pos, p_phase, face_beta, face_acc, FACE_ACC, cell_size, PHASE_SOLID,
}
#import phasefluid::lattice::{
    face_decode, to_grid, in_grid, cell_index, cell_start, sorted_particle,
}

// Mirrors `GpuBody` in src/gpu/buffers.rs: one ice body. The CPU writes a slot once when the
// body is created; the GPU owns it after that.
struct Body {
    // centre of mass (world, m), mass (kg)
    com: vec4<f32>,
    // linear velocity (m/s), kind (BODY_*)
    vel: vec4<f32>,
    // angular velocity (rad/s), particle count
    omega: vec4<f32>,
    // orientation quaternion (x, y, z, w) since creation
    rot: vec4<f32>,
    // wall push-back of the last step (m), -
    shift: vec4<f32>,
    // inverse inertia tensor (world frame, diagonal xx yy zz), inverse mass (1/kg)
    inv_a: vec4<f32>,
    // inverse inertia tensor, off-diagonal xy xz yz; -
    inv_b: vec4<f32>,
    // the coupling's body response to the CG direction: rho h^3 M^-1 J p (linear, angular)
    y_lin: vec4<f32>,
    y_ang: vec4<f32>,
    // bounding box of the particles, relative to the centre of mass (m)
    lo: vec4<f32>,
    hi: vec4<f32>,
    // the coupling's tiles: first workgroup, workgroup count, tile box min (packed 10 bits
    // per axis), tile box extent (packed)
    tiles: vec4<u32>,
}

@group(2) @binding(19) var<storage, read_write> bodies: array<Body>;

const BODY_FREE: f32 = 0.0;
const BODY_FIXED: f32 = 1.0;
const BODY_DYNAMIC: f32 = 2.0;

// Body slot of particle i (-1: none); stored as slot + 1 in p_pos.w.
fn body_of(i: u32) -> i32 {
    return i32(round(p_pos[i].w)) - 1;
}

// Dynamic-ice volume share phi of face f (0 where no dynamic ice reaches).
fn face_phi(f: u32) -> f32 {
    return 1.0 - face_beta[f];
}

// Slot of the dynamic body whose ice reaches face f, or -1.
fn face_body(f: u32) -> i32 {
    return atomicLoad(&face_acc[FACE_ACC * f + 3u]) - 1;
}

// World position of the centre of face f.
fn face_position(f: u32) -> vec3<f32> {
    let fc = face_decode(f);
    var g = vec3<f32>(fc.xyz) + vec3<f32>(0.5);
    g[u32(fc.w)] -= 0.5;
    return params.origin_h.xyz + g * cell_size();
}

// Normal velocity of body b's rigid motion at face f.
fn rigid_face_velocity(b: u32, f: u32) -> f32 {
    let body = bodies[b];
    let v = body.vel.xyz + cross(body.omega.xyz, face_position(f) - body.com.xyz);
    return v[u32(face_decode(f).w)];
}

// Inverse inertia of body b times w.
fn inv_inertia(b: u32, w: vec3<f32>) -> vec3<f32> {
    let a = bodies[b].inv_a;
    let o = bodies[b].inv_b;
    return vec3<f32>(
        a.x * w.x + o.x * w.y + o.y * w.z,
        o.x * w.x + a.y * w.y + o.z * w.z,
        o.y * w.x + o.z * w.y + a.z * w.z,
    );
}

// Body slots in use (params.walls.w >> 8).
fn body_slots() -> u32 {
    return min(params.walls.w >> 8u, arrayLength(&bodies));
}

// Is particle i ice of a dynamic body (moves rigidly, takes part in the pressure solve)?
fn dynamic_ice(i: u32) -> bool {
    if p_phase[i] != PHASE_SOLID {
        return false;
    }
    let b = body_of(i);
    return b >= 0 && u32(b) < body_slots() && bodies[u32(b)].vel.w == BODY_DYNAMIC;
}

// The ice particle nearest to x (other than i) within sqrt(r_sq), from the cell lists of the
// last sort: one that belongs to a body, or, with `dynamic_only`, to a dynamic body.
// `index` is 0xffffffff when there is none.
struct NearestIce {
    index: u32,
    dist_sq: f32,
}

fn nearest_ice(i: u32, x: vec3<f32>, r_sq: f32, dynamic_only: bool) -> NearestIce {
    let base = vec3<i32>(floor(to_grid(x)));
    var best = NearestIce(0xffffffffu, r_sq);
    for (var k = 0; k < 27; k++) {
        let c = base + vec3<i32>(k % 3 - 1, (k / 3) % 3 - 1, k / 9 - 1);
        if !in_grid(c) {
            continue;
        }
        let ci = cell_index(c);
        for (var t = cell_start(ci); t < cell_start(ci + 1u); t++) {
            let j = sorted_particle(t);
            if j == i || p_phase[j] != PHASE_SOLID || body_of(j) < 0 || (dynamic_only && !dynamic_ice(j)) {
                continue;
            }
            let d = p_pos[j].xyz - x;
            if dot(d, d) < best.dist_sq {
                best = NearestIce(j, dot(d, d));
            }
        }
    }
    return best;
}
