// Stage 8 (before advection): rigid ice bodies, the paper's §5.1 ("we sum up solid
// particles' velocities to obtain the global linear and angular velocities for rigid
// constraint"). Dynamic ice takes part in the pressure solve as a lighter fluid (face
// densities from the particle mix, see transfer_p2g / pressure_project), so buoyancy and the
// push of the liquid emerge from the projection. After G2P gave every ice particle the grid
// velocity, `solve` reduces each body's mass, centre of mass, momentum, angular momentum and
// inertia tensor, and `apply` moves the particles rigidly: v = V + w x r.
//
// Closed domain walls are a virtual boundary for the body as a whole (paper §5.2): the body
// keeps its shape, and the velocity that would carry its bounding box through a wall is
// removed (an inelastic contact), with any penetration pushed back.
#import phasefluid::common::{
    params, state, counters, bodies, p_pos, p_vel, p_phase, particle_count, cell_size, dims,
    wall_open, body_of, body_slots, BODY_DYNAMIC, PHASE_SOLID, C_MAX_SPEED, C_STAGES_RUN,
}

const THREADS: u32 = 128u;
// Coulomb friction coefficient of ice against the domain walls.
const WALL_FRICTION: f32 = 0.1;
// per-thread sums: n, sum r (3), sum r r^T (6: xx yy zz xy xz yz), sum v (3), sum r x v (3),
// bounding box min (3) and max (3) of r
const SUMS: u32 = 22u;

var<workgroup> red: array<array<f32, 22>, 128>;

fn cross3(a: vec3<f32>, b: vec3<f32>) -> vec3<f32> {
    return cross(a, b);
}

// Inverse of the symmetric matrix [[a.x, b.x, b.y], [b.x, a.y, b.z], [b.y, b.z, a.z]] times v.
fn solve_sym(a: vec3<f32>, b: vec3<f32>, v: vec3<f32>) -> vec3<f32> {
    let m = mat3x3<f32>(
        vec3<f32>(a.x, b.x, b.y),
        vec3<f32>(b.x, a.y, b.z),
        vec3<f32>(b.y, b.z, a.z),
    );
    let det = determinant(m);
    if abs(det) < 1e-30 {
        return vec3<f32>(0.0);
    }
    // adjugate / det (m is symmetric, so the cofactor matrix is its own transpose)
    let c0 = cross(m[1], m[2]);
    let c1 = cross(m[2], m[0]);
    let c2 = cross(m[0], m[1]);
    return vec3<f32>(dot(c0, v), dot(c1, v), dot(c2, v)) / det;
}

fn quat_mul(a: vec4<f32>, b: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(
        a.w * b.xyz + b.w * a.xyz + cross(a.xyz, b.xyz),
        a.w * b.w - dot(a.xyz, b.xyz),
    );
}

// Rotation of r by the rotation vector `phi` (Rodrigues).
fn rotate(phi: vec3<f32>, r: vec3<f32>) -> vec3<f32> {
    let th = length(phi);
    if th < 1e-12 {
        return r + cross(phi, r);
    }
    let n = phi / th;
    let c = cos(th);
    let s = sin(th);
    return r * c + cross(n, r) * s + n * dot(n, r) * (1.0 - c);
}

@compute @workgroup_size(128)
fn solve(@builtin(local_invocation_index) lid: u32) {
    if lid == 0u {
        atomicOr(&counters[C_STAGES_RUN], 1u << 8u);
    }
    let n = particle_count();
    let h = cell_size();
    // half the particle spacing: each particle is a small cube of side h/2
    let s = 0.5 * h;
    let dt = state.dt;
    for (var b = 0u; b < body_slots(); b++) {
        let ref_c = bodies[b].com.xyz;
        var acc: array<f32, 22>;
        for (var k = 0u; k < 16u; k++) {
            acc[k] = 0.0;
        }
        for (var k = 16u; k < 19u; k++) {
            acc[k] = 1e30;
            acc[k + 3u] = -1e30;
        }
        for (var i = lid; i < n; i += THREADS) {
            if p_phase[i] != PHASE_SOLID || body_of(i) != i32(b) {
                continue;
            }
            let r = p_pos[i].xyz - ref_c;
            let v = p_vel[i].xyz;
            let l = cross3(r, v);
            acc[0] += 1.0;
            acc[1] += r.x;
            acc[2] += r.y;
            acc[3] += r.z;
            acc[4] += r.x * r.x;
            acc[5] += r.y * r.y;
            acc[6] += r.z * r.z;
            acc[7] += r.x * r.y;
            acc[8] += r.x * r.z;
            acc[9] += r.y * r.z;
            acc[10] += v.x;
            acc[11] += v.y;
            acc[12] += v.z;
            acc[13] += l.x;
            acc[14] += l.y;
            acc[15] += l.z;
            acc[16] = min(acc[16], r.x);
            acc[17] = min(acc[17], r.y);
            acc[18] = min(acc[18], r.z);
            acc[19] = max(acc[19], r.x);
            acc[20] = max(acc[20], r.y);
            acc[21] = max(acc[21], r.z);
        }
        red[lid] = acc;
        workgroupBarrier();
        for (var stride = THREADS / 2u; stride > 0u; stride = stride / 2u) {
            if lid < stride {
                for (var k = 0u; k < 16u; k++) {
                    red[lid][k] += red[lid + stride][k];
                }
                for (var k = 16u; k < 19u; k++) {
                    red[lid][k] = min(red[lid][k], red[lid + stride][k]);
                    red[lid][k + 3u] = max(red[lid][k + 3u], red[lid + stride][k + 3u]);
                }
            }
            workgroupBarrier();
        }
        if lid == 0u {
            let t = red[0];
            let cnt = t[0];
            var body = bodies[b];
            body.omega.w = cnt;
            if cnt < 0.5 {
                // every particle melted: the body is gone
                body.com.w = 0.0;
                body.vel = vec4<f32>(0.0, 0.0, 0.0, body.vel.w);
                body.omega = vec4<f32>(0.0);
                bodies[b] = body;
            } else {
                // every particle has the same mass (ice is spawned on a wider lattice)
                let m_p = params.material.y;
                let d = vec3<f32>(t[1], t[2], t[3]) / cnt;
                let com = ref_c + d;
                // second moments about the centre of mass, per unit particle mass
                let cxx = t[4] - cnt * d.x * d.x;
                let cyy = t[5] - cnt * d.y * d.y;
                let czz = t[6] - cnt * d.z * d.z;
                let cxy = t[7] - cnt * d.x * d.y;
                let cxz = t[8] - cnt * d.x * d.z;
                let cyz = t[9] - cnt * d.y * d.z;
                let own = cnt * s * s / 6.0;
                let ia = vec3<f32>(cyy + czz + own, cxx + czz + own, cxx + cyy + own);
                let ib = vec3<f32>(-cxy, -cxz, -cyz);
                let p = vec3<f32>(t[10], t[11], t[12]);
                var vel = p / cnt;
                let lmom = vec3<f32>(t[13], t[14], t[15]) - cross(d, p);
                var omega = vec3<f32>(0.0);
                if body.vel.w == BODY_DYNAMIC {
                    omega = solve_sym(ia, ib, lmom);
                } else {
                    vel = vec3<f32>(0.0);
                }
                // virtual boundary: the bounding box (relative to the centre) against the
                // closed walls after this step's translation
                let lo = vec3<f32>(t[16], t[17], t[18]) - d;
                let hi = vec3<f32>(t[19], t[20], t[21]) - d;
                let wall_lo = params.origin_h.xyz + vec3<f32>(0.25 * h);
                let wall_hi = params.origin_h.xyz + vec3<f32>(dims()) * h - vec3<f32>(0.25 * h);
                var shift = vec3<f32>(0.0);
                let v_free = vel;
                var normal = vec3<f32>(0.0);
                // (a fixed body is where its particles are: only its state is reported)
                for (var a = 0u; a < 3u && body.vel.w == BODY_DYNAMIC; a++) {
                    let next_lo = com[a] + lo[a] + dt * vel[a];
                    let next_hi = com[a] + hi[a] + dt * vel[a];
                    if !wall_open(2u * a) && next_lo < wall_lo[a] {
                        normal[a] = 1.0;
                        vel[a] = max(vel[a], 0.0);
                        shift[a] = max(0.0, wall_lo[a] - (com[a] + lo[a]));
                    }
                    if !wall_open(2u * a + 1u) && next_hi > wall_hi[a] {
                        normal[a] = 1.0;
                        vel[a] = min(vel[a], 0.0);
                        shift[a] = min(0.0, wall_hi[a] - (com[a] + hi[a]));
                    }
                }
                // Coulomb friction at the contact: the tangential velocity loses at most
                // mu times the normal velocity the wall took away (ice on a wall, mu = 0.1)
                let dvn = length((v_free - vel) * normal);
                if dvn > 0.0 {
                    let vt = vel * (vec3<f32>(1.0) - normal);
                    let speed_t = length(vt);
                    let keep = select(0.0, max(0.0, 1.0 - WALL_FRICTION * dvn / speed_t), speed_t > 1e-12);
                    vel = vel * normal + vt * keep;
                    omega *= keep;
                }
                let q = body.rot;
                let phi = omega * dt;
                let th = length(phi);
                var dq = vec4<f32>(0.0, 0.0, 0.0, 1.0);
                if th > 1e-12 {
                    dq = vec4<f32>(sin(0.5 * th) * phi / th, cos(0.5 * th));
                }
                body.rot = normalize(quat_mul(dq, q));
                // the centre after this step, and its shift for the particles (in vel's w)
                body.com = vec4<f32>(com + dt * vel + shift, cnt * m_p);
                body.vel = vec4<f32>(vel, body.vel.w);
                body.omega = vec4<f32>(omega, cnt);
                body.shift = vec4<f32>(shift, 0.0);
                bodies[b] = body;
                atomicMax(&counters[C_MAX_SPEED], bitcast<u32>(length(vel) + length(omega) * length(max(abs(lo), abs(hi)))));
            }
        }
        workgroupBarrier();
    }
}

// Move every particle of a body rigidly: x' = c' + R(w dt)(x - c), v = V + w x r.
@compute @workgroup_size(64)
fn apply(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= particle_count() || p_phase[i] != PHASE_SOLID {
        return;
    }
    let b = body_of(i);
    if b < 0 {
        return;
    }
    let body = bodies[u32(b)];
    if body.vel.w != BODY_DYNAMIC {
        return;
    }
    let dt = state.dt;
    let v_c = body.vel.xyz;
    let w = body.omega.xyz;
    let c_new = body.com.xyz;
    let c_old = c_new - dt * v_c - body.shift.xyz;
    let r = p_pos[i].xyz - c_old;
    let r_new = rotate(w * dt, r);
    p_pos[i] = vec4<f32>(c_new + r_new, p_pos[i].w);
    p_vel[i] = vec4<f32>(v_c + cross(w, r_new), p_vel[i].w);
}
