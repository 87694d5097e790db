// Stages 8-9: RK2 (midpoint) advection through the divergence-free grid velocity, then the
// domain walls: closed walls clamp the particle and remove the velocity into the wall, open
// walls let it leave (it is then counted as outflow, never silently dropped).
#import phasefluid::common::{
    params, state, counters, p_pos, p_vel, p_phase, p_sorted, cell_start, cell_total, interp_face,
    to_grid, dims, clamp_to_walls, cell_size, PHASE_OUTFLOW, PHASE_SOLID, C_MAX_SPEED,
}

@compute @workgroup_size(64)
fn advect(@builtin(global_invocation_id) id: vec3<u32>) {
    let t = id.x;
    if t >= cell_start[cell_total()] {
        return;
    }
    let i = p_sorted[t];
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
    if t >= cell_start[cell_total()] {
        return;
    }
    let i = p_sorted[t];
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
    p_pos[i] = vec4<f32>(params.origin_h.xyz + gc * h, p_pos[i].w);
    p_vel[i] = vec4<f32>(v, p_vel[i].w);
    atomicMax(&counters[C_MAX_SPEED], bitcast<u32>(length(v)));
}
