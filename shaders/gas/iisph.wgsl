// The pressure between sub-grid bubbles (paper §5.3, the paper's IISPH; Ihmsen et al. 2014),
// and the bubbles' move (the model is written down in src/gas/subgrid.rs). Per substep, after
// `subgrid_move` (gas/subgrid.wgsl) has given each bubble its velocity under buoyancy and
// drag: `iisph_link` (every particle slot), `iisph_args`, then over the bubbles alone
// `iisph_order`, `iisph_density`, `iisph_sum` and `iisph_pressure` per iteration and
// `iisph_force`; last `subgrid_advance` (every slot), which moves them. With no iterations
// only `subgrid_advance` runs.
//
// The parcels are SPH particles of volume V / rho_0 (V a liquid particle's volume, rho_0 =
// `lattice_density` in src/gas/subgrid.rs: the liquid's rest lattice, so the pressure holds
// the parcels no closer than the liquid's own particles), with the cubic spline of support
// h (one cell). The density is the bubbles' alone, and the pressure is clamped at zero: it
// pushes crowded parcels apart and never pulls. Relaxed Jacobi, omega = 1/2, from p = 0
// each substep (`mode.y` iterations). Each substep the bubbles are chained by cell, in
// descending index order so that every sum over neighbours adds in one order and a run
// repeats bit for bit: `iisph_link` chains them in any order (`sub_head` word 2c, bubble
// index + 1, 0 empty; successors in sub_b's .w) and keeps the largest
// index + 1 (word 2c + 1); `iisph_order` gives each bubble the next smaller index of its cell
// (sub_c's .w). `subgrid_advance` clears the heads its bubbles used, so all are
// empty between substeps. Scratch per bubble, one vec4 in each of three buffers (each the
// size of a particle buffer, so the binding limit that holds for those holds for these):
//   sub_a: d_ii (xyz), a_ii
//   sub_b: sum_j d_ij p_j (xyz), the last iterate's pressure (iisph_sum copies it); until
//          `iisph_density`, the any-order successor
//   sub_c: density, advected density, pressure, ordered successor and held axes (bits)
#import phasefluid::common::{
    params, state_u, counters, p_pos, p_vel, p_phase, dims, particle_count, cell_size,
    PHASE_BUBBLE, PHASE_OUTFLOW, C_MAX_SPEED,
}
#import phasefluid::lattice::{to_grid, cell_index, clamp_to_walls}
#import phasefluid::subgrid_shared::{subgrid, idle, solid_at}
#import phasefluid::iisph_neighbours::{
    sub_head, sub_a, sub_b, sub_c, list_word, NOT_LISTED, listed, CHAIN_MAX, bubble_cell,
    CHAIN_BITS, free_axes, kernel_w, grad_w, walk_around, next_neighbour,
}

@group(3) @binding(0) var<storage, read_write> args: array<u32>;

// The passes over the bubbles alone (ARGS_BUBBLES in src/sim/gpu/buffers.rs): `iisph_link`
// lists them after the chain heads (`list_word`: the count, then the indices, in any order;
// each pass's result depends on its own bubble only), `iisph_args` sizes the dispatch, and
// `subgrid_advance` zeroes the count.
const ARGS_BUBBLES: u32 = 63u;

const OMEGA: f32 = 0.5;

fn iisph_iterations() -> u32 {
    return u32(subgrid.mode.y);
}

// The parcel's SPH volume: its volume over the rest density.
fn sph_volume() -> f32 {
    return params.material.y / params.material.x * subgrid.mode.z;
}

fn iisph_bubble(i: u32) -> bool {
    return i < particle_count() && p_phase[i] == PHASE_BUBBLE && !idle() && iisph_iterations() > 0u;
}

// A bubble's move this substep, in grid units, from x (`start`) at velocity v: to `to`
// (`gn` is where v alone would take it), within the closed walls (clamp_to_walls) and
// around ice: where the move would enter ice it is taken one axis at a time, and each part
// that enters ice is dropped, with that part of the velocity (`v`), so a bubble under ice
// slides along it.
struct Move {
    start: vec3<f32>,
    gn: vec3<f32>,
    to: vec3<f32>,
    v: vec3<f32>,
}

fn bubble_move(x: vec3<f32>, v: vec3<f32>) -> Move {
    let g = to_grid(x);
    let gn = to_grid(x + state_u.dt * v);
    let gc = clamp_to_walls(gn);
    var m = Move(g, gn, gc, v);
    let inside = all(gc >= vec3<f32>(0.0)) && all(gc <= vec3<f32>(dims()));
    // (outside: through an open wall, where the bubble leaves)
    if inside && solid_at(gc) {
        m.to = g;
        for (var a = 0u; a < 3u; a++) {
            var t = m.to;
            t[a] = gc[a];
            if solid_at(t) {
                m.v[a] = 0.0;
            } else {
                m.to = t;
            }
        }
    }
    return m;
}

// The velocity v of a bubble at x less what a closed wall or ice will stop this substep:
// along a closed wall's normal it reaches the wall's clamp and no further; along each axis
// whose move enters ice, nothing (the move `subgrid_advance` makes).
fn unblocked_velocity(x: vec3<f32>, v: vec3<f32>) -> vec3<f32> {
    let m = bubble_move(x, v);
    var w = m.v;
    for (var a = 0u; a < 3u; a++) {
        if m.to[a] != m.gn[a] && m.v[a] != 0.0 {
            w[a] = (m.to[a] - m.start[a]) * cell_size() / state_u.dt;
        }
    }
    return w;
}

// Chain each bubble into its cell, and take from its velocity what walls and ice will stop,
// so that the pressure sees the moves the bubbles can make (a bubble held at the lid does
// not make room for one rising under it).
@compute @workgroup_size(64)
fn iisph_link(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if !iisph_bubble(i) {
        return;
    }
    let v = p_vel[i].xyz;
    let w = unblocked_velocity(p_pos[i].xyz, v);
    var held = 0u;
    for (var a = 0u; a < 3u; a++) {
        if w[a] != v[a] {
            held |= 1u << a;
        }
    }
    p_vel[i] = vec4<f32>(w, p_vel[i].w);
    let c = cell_index(bubble_cell(p_pos[i].xyz));
    let prev = atomicExchange(&sub_head[2u * c], i + 1u);
    atomicMax(&sub_head[2u * c + 1u], i + 1u);
    let k = atomicAdd(&sub_head[list_word()], 1u);
    atomicStore(&sub_head[list_word() + 1u + k], i);
    sub_b[i] = vec4<f32>(0.0, 0.0, 0.0, bitcast<f32>(prev));
    sub_c[i] = vec4<f32>(0.0, 0.0, 0.0, bitcast<f32>(held << 29u));
}

// One thread per listed bubble for the passes that follow.
@compute @workgroup_size(1)
fn iisph_args() {
    args[ARGS_BUBBLES] = (atomicLoad(&sub_head[list_word()]) + 63u) / 64u;
    args[ARGS_BUBBLES + 1u] = 1u;
    args[ARGS_BUBBLES + 2u] = 1u;
}

// Each bubble's successor in its cell's ordered chain: the largest index below its own.
@compute @workgroup_size(64)
fn iisph_order(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = listed(id.x);
    if !iisph_bubble(i) {
        return;
    }
    let c = cell_index(bubble_cell(p_pos[i].xyz));
    var link = atomicLoad(&sub_head[2u * c]);
    var below = 0u;
    var guard = 0u;
    loop {
        if link == 0u || guard >= CHAIN_MAX {
            break;
        }
        let j = link - 1u;
        link = bitcast<u32>(sub_b[j].w);
        guard++;
        if j < i {
            below = max(below, j + 1u);
        }
    }
    let held = bitcast<u32>(sub_c[i].w) & ~CHAIN_BITS;
    sub_c[i].w = bitcast<f32>(held | below);
}

// Density, its advected value under the velocities from the drag, d_ii and a_ii.
@compute @workgroup_size(64)
fn iisph_density(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = listed(id.x);
    if !iisph_bubble(i) {
        return;
    }
    let dt = state_u.dt;
    let vp = sph_volume();
    let vi = p_vel[i].xyz;
    var rho = vp * kernel_w(0.0);
    var s = vec3<f32>(0.0);
    var g2 = 0.0;
    var g2_free = 0.0;
    var div = 0.0;
    var w = walk_around(i);
    loop {
        let n = next_neighbour(&w);
        if n.j == NOT_LISTED {
            break;
        }
        let j = n.j;
        let d = n.d;
        let gw = grad_w(d);
        rho += vp * kernel_w(length(d));
        s += vp * gw;
        g2 += dot(free_axes(j) * gw, gw);
        g2_free += dot(gw, gw);
        div += vp * dot(vi - p_vel[j].xyz, gw);
    }
    let dii = -dt * dt * free_axes(i) * s / (rho * rho);
    var aii = dot(dii, s) - dt * dt * vp * vp / (rho * rho) * g2;
    // held by walls or ice along the axes its neighbours' pushes lie on, a bubble's diagonal
    // nearly vanishes and its pressure would grow without bound: below a hundredth of the
    // diagonal it would have if nothing held it and its neighbours, it takes no pressure
    if aii > 0.01 * (-dt * dt / (rho * rho) * (dot(s, s) + vp * vp * g2_free)) {
        aii = 0.0;
    }
    sub_a[i] = vec4<f32>(dii, aii);
    sub_b[i] = vec4<f32>(0.0);
    let next = sub_c[i].w;
    sub_c[i] = vec4<f32>(rho, rho + dt * div, 0.0, next);
}

// sum_j d_ij p_j, d_ij = -dt^2 V / rho_j^2 grad W_ij, from the last iterate; and a copy of
// this bubble's pressure for the update to read.
@compute @workgroup_size(64)
fn iisph_sum(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = listed(id.x);
    if !iisph_bubble(i) {
        return;
    }
    let dt = state_u.dt;
    let vp = sph_volume();
    var s = vec3<f32>(0.0);
    var w = walk_around(i);
    loop {
        let n = next_neighbour(&w);
        if n.j == NOT_LISTED {
            break;
        }
        let j = n.j;
        let d = n.d;
        let cj = sub_c[j];
        s -= dt * dt * vp * cj.z / (cj.x * cj.x) * grad_w(d);
    }
    sub_b[i] = vec4<f32>(free_axes(i) * s, sub_c[i].z);
}

// The relaxed Jacobi update of the pressure, clamped at zero:
// p_i = (1 - w) p_i + w / a_ii (rho_0 - rho_adv_i - sum_j V (sum_k d_ik p_k - d_jj p_j
//        - sum_{k != i} d_jk p_k) . grad W_ij), rho_0 = 1.
@compute @workgroup_size(64)
fn iisph_pressure(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = listed(id.x);
    if !iisph_bubble(i) {
        return;
    }
    let dt = state_u.dt;
    let vp = sph_volume();
    let ai = sub_a[i];
    let bi = sub_b[i];
    let ri = sub_c[i];
    var sum = 0.0;
    var w = walk_around(i);
    loop {
        let n = next_neighbour(&w);
        if n.j == NOT_LISTED {
            break;
        }
        let j = n.j;
        let d = n.d;
        let gw = grad_w(d);
        let aj = sub_a[j];
        let bj = sub_b[j];
        // d_ji = -dt^2 V / rho_i^2 grad W_ji = dt^2 V / rho_i^2 grad W_ij
        let dji = dt * dt * vp / (ri.x * ri.x) * free_axes(j) * gw;
        sum += vp * dot(bi.xyz - aj.xyz * bj.w - (bj.xyz - dji * bi.w), gw);
    }
    var p = 0.0;
    if ai.w < -1e-30 {
        p = max(0.0, (1.0 - OMEGA) * bi.w + OMEGA / ai.w * (1.0 - ri.y - sum));
    }
    sub_c[i].z = p;
}

// The pressure's acceleration, -sum_j V (p_i / rho_i^2 + p_j / rho_j^2) grad W_ij, joins
// the velocity (the pair forces cancel: the bubbles' momentum is unchanged).
@compute @workgroup_size(64)
fn iisph_force(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = listed(id.x);
    if !iisph_bubble(i) {
        return;
    }
    let dt = state_u.dt;
    let vp = sph_volume();
    let ri = sub_c[i];
    let pi = ri.z / (ri.x * ri.x);
    var acc = vec3<f32>(0.0);
    var w = walk_around(i);
    loop {
        let n = next_neighbour(&w);
        if n.j == NOT_LISTED {
            break;
        }
        let j = n.j;
        let d = n.d;
        let rj = sub_c[j];
        acc -= vp * (pi + rj.z / (rj.x * rj.x)) * grad_w(d);
    }
    if pi > 0.0 || any(acc != vec3<f32>(0.0)) {
        // a guard: the pressure moves a bubble at most a quarter of a cell in a substep
        var dv = dt * free_axes(i) * acc;
        let cap = 0.25 * cell_size() / dt;
        if dot(dv, dv) > cap * cap {
            dv *= cap / length(dv);
        }
        p_vel[i] = vec4<f32>(p_vel[i].xyz + dv, p_vel[i].w);
    }
}


// x += dt v, within the closed walls; through an open wall the bubble leaves. Ice (static or
// a body) in the way stops the velocity along each axis that would enter it, so a bubble
// under ice slides along it. Each bubble first clears its cell's chain head.
@compute @workgroup_size(64)
fn subgrid_advance(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i == 0u && iisph_iterations() > 0u {
        atomicStore(&sub_head[list_word()], 0u);
    }
    if i >= particle_count() || p_phase[i] != PHASE_BUBBLE || idle() {
        return;
    }
    let x = p_pos[i].xyz;
    if iisph_iterations() > 0u {
        let c = cell_index(bubble_cell(x));
        atomicStore(&sub_head[2u * c], 0u);
        atomicStore(&sub_head[2u * c + 1u], 0u);
    }
    let m = bubble_move(x, p_vel[i].xyz);
    let nd = vec3<f32>(dims());
    if any(m.to < vec3<f32>(0.0)) || any(m.to > nd) {
        // through an open wall
        p_phase[i] = PHASE_OUTFLOW;
        return;
    }
    let vn = m.v;
    p_pos[i] = vec4<f32>(params.origin_h.xyz + m.to * cell_size(), p_pos[i].w);
    p_vel[i] = vec4<f32>(vn, p_vel[i].w);
    atomicMax(&counters[C_MAX_SPEED], bitcast<u32>(length(vn)));
}

