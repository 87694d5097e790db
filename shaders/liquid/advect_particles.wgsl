// Stages 8-9: RK2 (midpoint) advection through the divergence-free grid velocity, then the
// domain walls: closed walls clamp the particle and remove the velocity into the wall, open
// walls let it leave (it is then counted as outflow, never silently dropped).
#import phasefluid::common::{
    params, state, counters, p_pos, p_vel, p_phase, cell_total, dims, cell_size, PHASE_OUTFLOW,
    PHASE_SOLID, C_MAX_SPEED, face_beta, C_ICE_PUSH, ICE_PUSH_SCALE,
}
#import phasefluid::lattice::{
    sorted_particle, cell_start, interp_face, to_grid, clamp_to_walls, face_index, unit,
    in_grid,
}
#import phasefluid::bodies::{
    nearest_ice, bodies, body_of,
}

@compute @workgroup_size(64)
fn advect(@builtin(global_invocation_id) id: vec3<u32>) {
    let t = id.x;
    if t >= cell_start(cell_total()) {
        return;
    }
    let i = sorted_particle(t);
    if p_phase[i] == PHASE_SOLID {
        return;
    }
    let h = cell_size();
    let x0 = p_pos[i].xyz;
    let dt = state.dt;
    let g0 = to_grid(x0);
    let k1 = interp_face(g0, false);
    let gm = to_grid(x0 + 0.5 * dt * k1);
    let k2 = interp_face(clamp(gm, vec3<f32>(0.0), vec3<f32>(dims())), false);
    p_pos[i] = vec4<f32>(x0 + dt * k2, p_pos[i].w);
}

@compute @workgroup_size(64)
fn walls(@builtin(global_invocation_id) id: vec3<u32>) {
    let t = id.x;
    if t >= cell_start(cell_total()) {
        return;
    }
    let i = sorted_particle(t);
    if p_phase[i] == PHASE_SOLID {
        return;
    }
    let g = to_grid(p_pos[i].xyz);
    let n = vec3<f32>(dims());
    if any(g < vec3<f32>(0.0)) || any(g > n) {
        // only an open wall lets a particle through; closed walls are clamped below
        let gc = clamp_to_walls(g);
        if any(gc < vec3<f32>(0.0)) || any(gc > n) {
            p_phase[i] = PHASE_OUTFLOW;
            return;
        }
    }
    let gc = clamp_to_walls(g);
    var v = p_vel[i].xyz;
    for (var a = 0u; a < 3u; a++) {
        if gc[a] > g[a] {
            v[a] = max(v[a], 0.0);
        } else if gc[a] < g[a] {
            v[a] = min(v[a], 0.0);
        }
    }
    let h = cell_size();
    var x = params.origin_h.xyz + gc * h;
    if near_dynamic_ice(vec3<i32>(floor(gc))) {
        let kept = keep_out_of_ice(i, x, v);
        x = kept[0];
        v = kept[1];
    }
    p_pos[i] = vec4<f32>(x, p_pos[i].w);
    p_vel[i] = vec4<f32>(v, p_vel[i].w);
    atomicMax(&counters[C_MAX_SPEED], bitcast<u32>(length(v)));
}

// Dynamic ice reaches one of cell c's faces (this substep's splat).
fn near_dynamic_ice(c: vec3<i32>) -> bool {
    if !in_grid(c) {
        return false;
    }
    for (var a = 0u; a < 3u; a++) {
        if face_beta[face_index(a, c)] < 1.0 || face_beta[face_index(a, c + unit(a))] < 1.0 {
            return true;
        }
    }
    return false;
}

// Penetration prevention (paper §5.2, after the phase separation of MultiFLIP, Boyd and
// Bridson 2012): a liquid particle closer to a dynamic-ice particle than the two lattices
// touch, half their spacings apart, is moved out to that distance from the nearest one, and
// loses its velocity into the ice relative to the ice. Without it, liquid seeps into the
// body's particle volume, the ice's share of the faces there shrinks, and the body loses
// buoyancy (docs/ICE_FLOAT_EXPERIMENTS.md). Static ice is a solid for the grid already.
fn keep_out_of_ice(i: u32, x: vec3<f32>, v: vec3<f32>) -> array<vec3<f32>, 2> {
    let h = cell_size();
    let contact = 0.25 * h * (1.0 + pow(params.rigid.x, -1.0 / 3.0));
    let near = nearest_ice(i, x, contact * contact, true);
    if near.index == 0xffffffffu || near.dist_sq <= 0.0 {
        return array<vec3<f32>, 2>(x, v);
    }
    let found = near.index;
    let best = near.dist_sq;
    let xj = p_pos[found].xyz;
    let n = (x - xj) / sqrt(best);
    let vn = dot(v - p_vel[found].xyz, n);
    let x_out = clamp_to_walls_world(xj + contact * n);
    // what the liquid gains, the body loses (Newton's third law): without it a moving body
    // pushed the liquid ahead of it for free, and a dropped cube sank through the water
    // (issue #17 item 8). Summed in fixed point, so the order does not matter.
    let dv = -min(vn, 0.0) * n;
    let b = body_of(found);
    if b >= 0 && vn < 0.0 {
        let lin = vec3<i32>(round(clamp(dv, vec3<f32>(-64.0), vec3<f32>(64.0)) * ICE_PUSH_SCALE));
        let r = xj - bodies[u32(b)].com.xyz;
        let ang = vec3<i32>(round(clamp(cross(r, dv), vec3<f32>(-64.0), vec3<f32>(64.0)) * ICE_PUSH_SCALE));
        let o = C_ICE_PUSH + 6u * u32(b);
        for (var k = 0u; k < 3u; k++) {
            atomicAdd(&counters[o + k], bitcast<u32>(lin[k]));
            atomicAdd(&counters[o + 3u + k], bitcast<u32>(ang[k]));
        }
    }
    return array<vec3<f32>, 2>(x_out, v + dv);
}

fn clamp_to_walls_world(x: vec3<f32>) -> vec3<f32> {
    return params.origin_h.xyz + clamp_to_walls(to_grid(x)) * cell_size();
}
