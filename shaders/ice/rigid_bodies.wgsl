// Ice bodies, the paper's §5.1-5.2. `measure` (before the pressure solve, stage 5) reduces
// each body's particles to its mass, centre of mass, inertia tensor and bounding box, adds
// gravity to a dynamic body's velocity, and lays out the coupling's tiles (coupling.wgsl):
// the pressure solve then gives the body its new linear and angular velocity, so buoyancy
// and the push of the liquid come from the same pressure that moves the liquid (Batty et
// al. 2007). `solve` (stage 8) applies the walls and integrates each body; `apply` moves
// its particles rigidly: v = V + w x r.
//
// Closed domain walls are a virtual boundary for the body as a whole (paper §5.2): the body
// keeps its shape, and the velocity that would carry its bounding box through a wall is
// removed (an inelastic contact), with any penetration pushed back.
#import phasefluid::common::{
    params, state, counters, p_pos, p_vel, p_phase, particle_count, cell_size, dims,
    PHASE_SOLID, C_MAX_SPEED, C_STAGES_RUN, C_ICE_PUSH, ICE_PUSH_SCALE, CELL_SOLID,
}
#import phasefluid::lattice::{wall_open, to_grid, unit, flag_at}
#import phasefluid::tiles::{tile_dims}
#import phasefluid::bodies::{bodies, body_of, body_slots, BODY_DYNAMIC}

// The liquid's push on body b since the last measure (advect_particles keep_out_of_ice), in
// particle masses times m/s (linear, then its moment); zeroed as it is read.
fn take_push(b: u32) -> array<vec3<f32>, 2> {
    var w = array<vec3<f32>, 2>(vec3<f32>(0.0), vec3<f32>(0.0));
    for (var k = 0u; k < 6u; k++) {
        let v = f32(bitcast<i32>(atomicExchange(&counters[C_ICE_PUSH + 6u * b + k], 0u))) / ICE_PUSH_SCALE;
        w[k / 3u][k % 3u] = v;
    }
    return w;
}

const THREADS: u32 = 128u;
// Coulomb friction coefficient of ice against the domain walls.
const WALL_FRICTION: f32 = 0.1;
// per-thread sums: n, sum r (3), sum r r^T (6: xx yy zz xy xz yz), bounding box min (3) and
// max (3) of r, then the wall weight w (3) and its moment r x w (3) (`wall_weight`)
const SUMS: u32 = 22u;
var<workgroup> red: array<array<f32, SUMS>, 128>;

// The part of an ice particle's splat that falls on faces next to a closed wall or a solid,
// per axis, times gravity along it. The pressure gradient acts on interior faces only, so
// the body's volume that those faces hold (their ice share) is missing from its buoyancy:
// for a body lying on a floor, the half-cell layer under its lowest cell centres, an eighth
// of a 4-cell cube. Summed over the body, -rho_liquid h^3 / (rest weight) times this is the
// hydrostatic force on that volume. It assumes liquid around that volume: a body in air
// within a cell of a floor or lid gets the same lift (an eighth of its volume's water weight
// for a 4-cell cube lying on a dry floor), which the wall's contact then takes up.
fn wall_weight(x: vec3<f32>, vol: f32) -> vec3<f32> {
    let g = to_grid(x);
    let c = vec3<i32>(floor(g));
    var w = vec3<f32>(0.0);
    for (var a = 0u; a < 3u; a++) {
        let e = unit(a);
        let t = g[a] - f32(c[a]);
        var k = 0.0;
        if flag_at(c - e) == CELL_SOLID {
            k += 1.0 - t;
        }
        if flag_at(c + e) == CELL_SOLID {
            k += t;
        }
        w[a] = k * vol * params.gravity_dt[a];
    }
    return w;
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

// Inverse of the symmetric matrix [[a.x, b.x, b.y], [b.x, a.y, b.z], [b.y, b.z, a.z]], as
// (diagonal, off-diagonal); zero when singular.
fn inverse_sym(a: vec3<f32>, b: vec3<f32>) -> array<vec3<f32>, 2> {
    let m0 = vec3<f32>(a.x, b.x, b.y);
    let m1 = vec3<f32>(b.x, a.y, b.z);
    let m2 = vec3<f32>(b.y, b.z, a.z);
    let c0 = cross(m1, m2);
    let c1 = cross(m2, m0);
    let c2 = cross(m0, m1);
    let det = dot(m0, c0);
    if abs(det) < 1e-30 {
        return array<vec3<f32>, 2>(vec3<f32>(0.0), vec3<f32>(0.0));
    }
    return array<vec3<f32>, 2>(vec3<f32>(c0.x, c1.y, c2.z) / det, vec3<f32>(c0.y, c0.z, c1.z) / det);
}

// The inverse inertia (inverse_sym's diagonal and off-diagonal parts) times w.
fn inv_inertia_of(inv: array<vec3<f32>, 2>, w: vec3<f32>) -> vec3<f32> {
    let a = inv[0];
    let o = inv[1];
    return vec3<f32>(
        a.x * w.x + o.x * w.y + o.y * w.z,
        o.x * w.x + a.y * w.y + o.z * w.z,
        o.y * w.x + o.z * w.y + a.z * w.z,
    );
}

fn pack10(v: vec3<u32>) -> u32 {
    return v.x | (v.y << 10u) | (v.z << 20u);
}

@compute @workgroup_size(128)
fn measure(@builtin(local_invocation_index) lid: u32) {
    if lid == 0u {
        atomicOr(&counters[C_STAGES_RUN], 1u << #{STAGE_RIGID}u);
    }
    let n = particle_count();
    let h = cell_size();
    // half the particle spacing: each particle is a small cube of side h/2
    let s = 0.5 * h;
    let dt = state.dt;
    // the coupling's next free workgroup (kept by thread 0)
    var groups = 0u;
    for (var b = 0u; b < body_slots(); b++) {
        let ref_c = bodies[b].com.xyz;
        var acc: array<f32, SUMS>;
        for (var k = 0u; k < SUMS; k++) {
            acc[k] = 0.0;
        }
        for (var k = 10u; k < 13u; k++) {
            acc[k] = 1e30;
            acc[k + 3u] = -1e30;
        }
        for (var i = lid; i < n; i += THREADS) {
            if p_phase[i] != PHASE_SOLID || body_of(i) != i32(b) {
                continue;
            }
            let r = p_pos[i].xyz - ref_c;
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
            acc[10] = min(acc[10], r.x);
            acc[11] = min(acc[11], r.y);
            acc[12] = min(acc[12], r.z);
            acc[13] = max(acc[13], r.x);
            acc[14] = max(acc[14], r.y);
            acc[15] = max(acc[15], r.z);
            let w = wall_weight(p_pos[i].xyz, 1.0 / params.rigid.x);
            let rw = cross(r, w);
            for (var k = 0u; k < 3u; k++) {
                acc[16u + k] += w[k];
                acc[19u + k] += rw[k];
            }
        }
        red[lid] = acc;
        workgroupBarrier();
        for (var stride = THREADS / 2u; stride > 0u; stride = stride / 2u) {
            if lid < stride {
                for (var k = 0u; k < 10u; k++) {
                    red[lid][k] += red[lid + stride][k];
                }
                for (var k = 16u; k < SUMS; k++) {
                    red[lid][k] += red[lid + stride][k];
                }
                for (var k = 10u; k < 13u; k++) {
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
            // (taken every substep, so a static or melted body's is dropped)
            let push = take_push(b);
            body.omega.w = cnt;
            body.tiles = vec4<u32>(groups, 0u, 0u, 0u);
            if cnt < 0.5 {
                // every particle melted: the body is gone
                body.com.w = 0.0;
                body.vel = vec4<f32>(0.0, 0.0, 0.0, body.vel.w);
                body.omega = vec4<f32>(0.0);
                body.inv_a = vec4<f32>(0.0);
                body.inv_b = vec4<f32>(0.0);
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
                let ia = m_p * vec3<f32>(cyy + czz + own, cxx + czz + own, cxx + cyy + own);
                let ib = -m_p * vec3<f32>(cxy, cxz, cyz);
                let inv = inverse_sym(ia, ib);
                body.com = vec4<f32>(com, cnt * m_p);
                body.inv_a = vec4<f32>(inv[0], 1.0 / (cnt * m_p));
                body.inv_b = vec4<f32>(inv[1], 0.0);
                body.lo = vec4<f32>(vec3<f32>(t[10], t[11], t[12]) - d, 0.0);
                body.hi = vec4<f32>(vec3<f32>(t[13], t[14], t[15]) - d, 0.0);
                if body.vel.w == BODY_DYNAMIC {
                    // gravity, the reaction of the liquid the body pushed out of its way last
                    // substep, then the pressure solve's push (coupling.wgsl)
                    // and the buoyancy of the volume that only wall faces hold (wall_weight)
                    let wall_w = vec3<f32>(t[16], t[17], t[18]);
                    let k_wall = params.material.x * h * h * h / params.material.z * dt;
                    let wall_f = -k_wall * wall_w;
                    let wall_t = -k_wall * (vec3<f32>(t[19], t[20], t[21]) - cross(d, wall_w));
                    body.vel = vec4<f32>(body.vel.xyz + params.gravity_dt.xyz * dt - push[0] / cnt + wall_f / (cnt * m_p), body.vel.w);
                    body.omega = vec4<f32>(body.omega.xyz - inv_inertia_of(inv, push[1] * m_p - wall_t), body.omega.w);
                    // tiles that hold a face the body's ice reaches: its box and 2 cells more
                    let g_lo = (com + body.lo.xyz - params.origin_h.xyz) / h - vec3<f32>(2.0);
                    let g_hi = (com + body.hi.xyz - params.origin_h.xyz) / h + vec3<f32>(2.0);
                    let top = vec3<i32>(tile_dims()) - vec3<i32>(1);
                    let t_lo = clamp(vec3<i32>(floor(g_lo / 4.0)), vec3<i32>(0), top);
                    let t_hi = clamp(vec3<i32>(floor(g_hi / 4.0)), vec3<i32>(0), top);
                    let ext = vec3<u32>(t_hi - t_lo + vec3<i32>(1));
                    let count = ext.x * ext.y * ext.z;
                    body.tiles = vec4<u32>(groups, count, pack10(vec3<u32>(t_lo)), pack10(ext));
                    groups += count;
                } else {
                    body.vel = vec4<f32>(0.0, 0.0, 0.0, body.vel.w);
                    body.omega = vec4<f32>(0.0, 0.0, 0.0, cnt);
                }
            }
            bodies[b] = body;
        }
        workgroupBarrier();
    }
    if lid == 0u {
        state.couple_groups = groups;
    }
}

// After the pressure solve gave each dynamic body its velocity: the walls, then the step.
@compute @workgroup_size(1)
fn solve() {
    let h = cell_size();
    let dt = state.dt;
    for (var b = 0u; b < body_slots(); b++) {
        var body = bodies[b];
        if body.omega.w < 0.5 {
            continue;
        }
        let com = body.com.xyz;
        var vel = body.vel.xyz;
        var omega = body.omega.xyz;
        let lo = body.lo.xyz;
        let hi = body.hi.xyz;
        // virtual boundary: the bounding box (relative to the centre) against the closed
        // walls after this step's translation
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
        // the centre after this step, and its shift for the particles
        body.com = vec4<f32>(com + dt * vel + shift, body.com.w);
        body.vel = vec4<f32>(vel, body.vel.w);
        body.omega = vec4<f32>(omega, body.omega.w);
        body.shift = vec4<f32>(shift, 0.0);
        bodies[b] = body;
        atomicMax(&counters[C_MAX_SPEED], bitcast<u32>(length(vel) + length(omega) * length(max(abs(lo), abs(hi)))));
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
