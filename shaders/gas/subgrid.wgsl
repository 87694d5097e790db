// Sub-grid bubbles (paper §5.3, eq. 13 and 16; the model is written down in src/gas/subgrid.rs).
// A gas particle alone in the liquid is a sub-grid bubble (PHASE_BUBBLE): the grid's flow
// does not carry it (it is not sorted, not splatted as momentum, not moved by the position
// correction), but its volume is splatted with the grid gas, so the level set and the joint
// density keep it; it moves by its own velocity under gravity, buoyancy and the liquid's
// drag, and the drag's reaction goes to the liquid's faces before the pressure solve, so
// momentum is exchanged both ways.
//
// A bubble particle stands for a parcel of N equal spherical bubbles of radius R that hold
// its gas volume V (a liquid particle's volume): buoyancy (eq. 13) and weight act on all of V,
// and the drag on each bubble is the sphere's, C_D by Schiller and Naumann (1933), so the
// parcel slips through the liquid at the terminal velocity of one bubble of radius R. The
// stiff drag of so light a particle is integrated implicitly.
//
// Per substep (stage `subgrid`, before the pressure): `subgrid_clear`, `subgrid_move`,
// `subgrid_push`, the IISPH pressure between the bubbles (`iisph_link`, `iisph_density`,
// `iisph_sum` and `iisph_pressure` per iteration, `iisph_force`), `subgrid_advance`. Per frame (in the `burst` stage, after the bubbles are counted):
// `subgrid_mode` (which also counts the bubbles for the statistics).
#import phasefluid::common::{
    params, state_u, counters, p_pos, p_vel, p_phase, face_vel, face_old, face_acc, cell_weight,
    cell_solid, gas_acc, face_index, face_stencil, face_dims, corner, interp_face, to_grid, dims,
    cell_index, cell_coord, cell_total, in_grid, particle_count, cell_size, clamp_to_walls, face_decode, flag_at, unit,
    is_fluid, burst_gas, hash, FIXED_SCALE, CELL_SOLID, CELL_AIR, PHASE_GAS, PHASE_BUBBLE, PHASE_OUTFLOW,
    C_MAX_SPEED, C_STAGES_RUN, C_SUBGRID, C_SUBGRID_SLIP, C_SUBGRID_RISE, grid_faces,
    NO_FACE,
}

// Mirrors `GpuSubgrid` in src/gas/subgrid.rs.
struct Subgrid {
    // smallest and largest bubble radius (m), liquid dynamic viscosity (Pa s), -
    bubble: vec4<f32>,
    // liquid share of a cell above which a gas particle there becomes sub-grid; -, -, -
    mode: vec4<f32>,
}

@group(3) @binding(12) var<uniform> subgrid: Subgrid;

// Fixed point of the drag's reaction on the faces (m/s): 2^20.
const PUSH_SCALE: f32 = 1048576.0;
const PI: f32 = 3.14159265;

// Radius of the bubbles of particle i, fixed by its slot (the paper draws it at random).
fn radius_of(i: u32) -> f32 {
    let u = f32(hash(i) >> 8u) / 16777216.0;
    return mix(subgrid.bubble.x, subgrid.bubble.y, u);
}

// Up: against gravity (+y without it).
fn up_dir() -> vec3<f32> {
    let g = params.gravity_dt.xyz;
    if dot(g, g) <= 0.0 {
        return vec3<f32>(0.0, 1.0, 0.0);
    }
    return -normalize(g);
}

fn rho_liquid() -> f32 {
    return params.material.x;
}

fn rho_gas() -> f32 {
    return params.material.x * params.rigid.z;
}

// Drag per unit slip of one bubble of radius r at slip speed s, N s/m: the sphere's
// (1/2) rho C_D pi r^2 s with Schiller-Naumann C_D = 24/Re (1 + 0.15 Re^0.687) up to
// Re = 1000 and 0.44 beyond; at s = 0 it is Stokes's 6 pi mu r.
fn drag_per_slip(r: f32, s: f32) -> f32 {
    let mu = subgrid.bubble.z;
    let re = rho_liquid() * s * 2.0 * r / mu;
    if re > 1000.0 {
        return 0.5 * rho_liquid() * 0.44 * PI * r * r * s;
    }
    if re <= 0.0 {
        return 6.0 * PI * mu * r;
    }
    return 6.0 * PI * mu * r * (1.0 + 0.15 * pow(re, 0.687));
}

// Terminal slip speed of one bubble of radius r: drag = buoyancy - weight, by bisection
// (the drag grows with the slip; C_D >= 0.44 bounds the bracket).
fn terminal_slip(r: f32) -> f32 {
    let g = length(params.gravity_dt.xyz);
    let f = (rho_liquid() - rho_gas()) * 4.0 / 3.0 * PI * r * r * r * g;
    if f <= 0.0 {
        return 0.0;
    }
    var lo = 0.0;
    var hi = sqrt(f / (0.5 * rho_liquid() * 0.44 * PI * r * r)) * 1.01;
    for (var k = 0u; k < 40u; k++) {
        let s = 0.5 * (lo + hi);
        if drag_per_slip(r, s) * s < f {
            lo = s;
        } else {
            hi = s;
        }
    }
    return 0.5 * (lo + hi);
}

// Every frame records its most substeps; those past the frame's time are idle (the control
// kernels zero the indirect arguments and `is_active`), and these direct dispatches return.
fn idle() -> bool {
    return state_u.is_active == 0u;
}

// Both face passes run on the substep's grid tiles (grid_tile in common.wgsl): the parcels
// are particles, so their faces lie in them.
@compute @workgroup_size(64)
fn subgrid_clear(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    if idle() {
        return;
    }
    if wg.x == 0u && lid == 0u {
        atomicOr(&counters[C_STAGES_RUN], 1u << #{STAGE_SUBGRID}u);
    }
    let fs = grid_faces(wg.x, nwg.x, lid);
    for (var k = 0u; k < 6u; k++) {
        if fs[k] != NO_FACE {
            atomicStore(&face_acc[gas_acc(fs[k])], 0);
        }
    }
}

// One substep of a bubble parcel: m dv/dt = (rho_g - rho_l) V g + K (u - v), with u the
// liquid's velocity at the parcel (this substep's transfer, before gravity) and K the
// parcel's drag per unit slip at its terminal slip, implicit in v. The drag's impulse, taken
// from the liquid, is splatted to the faces around the parcel. The parcel moves later, in
// `subgrid_advance`, after the IISPH pressure between the bubbles.
@compute @workgroup_size(64)
fn subgrid_move(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= particle_count() || p_phase[i] != PHASE_BUBBLE || idle() {
        return;
    }
    let dt = state_u.dt;
    let h = cell_size();
    let x = p_pos[i].xyz;
    let g = to_grid(x);
    let u = interp_face(g, true);
    let vol = params.material.y / params.material.x;
    let r = radius_of(i);
    let n = vol / (4.0 / 3.0 * PI * r * r * r);
    let m = rho_gas() * vol;
    let k = n * drag_per_slip(r, terminal_slip(r));
    let fe = (rho_gas() - rho_liquid()) * vol * params.gravity_dt.xyz;
    let v = (m * p_vel[i].xyz + dt * (fe + k * u)) / (m + dt * k);
    // the liquid loses what the drag gave the parcel
    let dv = -dt * k * (u - v) / (rho_liquid() * h * h * h);
    for (var a = 0u; a < 3u; a++) {
        let st = face_stencil(g, a);
        let d = face_dims(a);
        for (var c = 0u; c < 8u; c++) {
            let cw = corner(st, c, d);
            if cw.w > 0.0 {
                let f = gas_acc(face_index(a, vec3<i32>(cw.xyz)));
                atomicAdd(&face_acc[f], i32(round(cw.w * dv[a] * PUSH_SCALE)));
            }
        }
    }
    // a bubble keeps the slip its drag saw in p_pos.w (no body holds gas; subgrid_mode
    // zeroes it when the particle leaves the sub-grid)
    p_pos[i].w = dot(v - u, up_dir());
    p_vel[i] = vec4<f32>(v, p_vel[i].w);
}

// ---- The IISPH pressure between the bubbles (paper §5.3; Ihmsen et al. 2014) ----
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
@group(3) @binding(14) var<storage, read_write> sub_head: array<atomic<u32>>;
@group(3) @binding(15) var<storage, read_write> sub_a: array<vec4<f32>>;
@group(3) @binding(16) var<storage, read_write> sub_b: array<vec4<f32>>;
@group(3) @binding(17) var<storage, read_write> sub_c: array<vec4<f32>>;
@group(3) @binding(0) var<storage, read_write> args: array<u32>;

// The passes over the bubbles alone (ARGS_BUBBLES in src/sim/gpu/buffers.rs): `iisph_link`
// lists them after the chain heads (`list_word`: the count, then the indices, in any order;
// each pass's result depends on its own bubble only), `iisph_args` sizes the dispatch, and
// `subgrid_advance` zeroes the count.
const ARGS_BUBBLES: u32 = 63u;

fn list_word() -> u32 {
    return 2u * cell_total();
}

// The bubble of thread k of a list pass (NOT_LISTED past the list).
const NOT_LISTED: u32 = 0xffffffffu;

fn listed(k: u32) -> u32 {
    if k >= atomicLoad(&sub_head[list_word()]) {
        return NOT_LISTED;
    }
    return atomicLoad(&sub_head[list_word() + 1u + k]);
}

const OMEGA: f32 = 0.5;
// A chain longer than this is cut (it cannot happen while the heads are cleared; a guard
// against a loop if they were not)
const CHAIN_MAX: u32 = 512u;

fn iisph_iterations() -> u32 {
    return u32(subgrid.mode.y);
}

// The parcel's SPH volume: its volume over the rest density.
fn sph_volume() -> f32 {
    return params.material.y / params.material.x * subgrid.mode.z;
}

fn bubble_cell(x: vec3<f32>) -> vec3<i32> {
    return clamp(vec3<i32>(floor(to_grid(x))), vec3<i32>(0), dims() - vec3<i32>(1));
}

// The chain word (sub_c's .w): the successor + 1 in the low 29 bits, and above
// them the axes along which walls or ice hold the bubble this substep (`free_axes`).
const CHAIN_BITS: u32 = 0x1fffffffu;

fn chain_next(j: u32) -> u32 {
    return bitcast<u32>(sub_c[j].w) & CHAIN_BITS;
}

// 1 along the axes bubble j can move along this substep, 0 where a wall or ice holds it: the
// pressure does not move it there, so its neighbours must make the room.
fn free_axes(j: u32) -> vec3<f32> {
    let held = bitcast<u32>(sub_c[j].w) >> 29u;
    return select(vec3<f32>(1.0), vec3<f32>(0.0), (vec3<u32>(held) & vec3<u32>(1u, 2u, 4u)) != vec3<u32>(0u));
}

fn neighbour_cell(c: vec3<i32>, k: u32) -> vec3<i32> {
    return c + vec3<i32>(i32(k % 3u), i32((k / 3u) % 3u), i32(k / 9u)) - vec3<i32>(1);
}

// Cubic spline of support h (`kernel` in src/gas/subgrid.rs).
fn kernel_w(r: f32) -> f32 {
    let h = cell_size();
    let q = r / h;
    let sigma = 8.0 / (PI * h * h * h);
    if q >= 1.0 {
        return 0.0;
    }
    if q <= 0.5 {
        return sigma * (6.0 * q * q * q - 6.0 * q * q + 1.0);
    }
    let t = 1.0 - q;
    return 2.0 * sigma * t * t * t;
}

// The gradient at x_i of W(|x_i - x_j|), d = x_i - x_j (zero for parcels at one point).
fn grad_w(d: vec3<f32>) -> vec3<f32> {
    let h = cell_size();
    let r = length(d);
    let q = r / h;
    if q >= 1.0 {
        return vec3<f32>(0.0);
    }
    let sigma = 8.0 / (PI * h * h * h);
    var mag = sigma / h * (12.0 * q - 18.0 * q * q);
    if q > 0.5 {
        let t = 1.0 - q;
        mag = 6.0 * sigma / h * t * t;
    } else if q > 1.0 / 3.0 {
        mag = sigma / h * (12.0 * q - 18.0 * q * q);
    }
    if r <= 1e-6 * h {
        return vec3<f32>(0.0);
    }
    return -mag * d / r;
}

fn iisph_bubble(i: u32) -> bool {
    return i < particle_count() && p_phase[i] == PHASE_BUBBLE && !idle() && iisph_iterations() > 0u;
}

// The velocity v of a bubble at x less what a closed wall or ice would stop this substep:
// along a closed wall's normal it reaches the wall's clamp (clamp_to_walls) and no further;
// along each axis whose move enters ice, nothing (as `subgrid_advance` moves it).
fn unblocked_velocity(x: vec3<f32>, v: vec3<f32>) -> vec3<f32> {
    let dt = state_u.dt;
    let h = cell_size();
    let g = to_grid(x);
    let gn = to_grid(x + dt * v);
    let gc = clamp_to_walls(gn);
    var w = v;
    for (var a = 0u; a < 3u; a++) {
        if gc[a] != gn[a] {
            w[a] = (gc[a] - g[a]) * h / dt;
        }
    }
    if solid_at(gc) {
        var at = g;
        for (var a = 0u; a < 3u; a++) {
            var t = at;
            t[a] = gc[a];
            if solid_at(t) {
                w[a] = 0.0;
            } else {
                at = t;
            }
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
    let xi = p_pos[i].xyz;
    let vi = p_vel[i].xyz;
    let ci = bubble_cell(xi);
    var rho = vp * kernel_w(0.0);
    var s = vec3<f32>(0.0);
    var g2 = 0.0;
    var g2_free = 0.0;
    var div = 0.0;
    for (var k = 0u; k < 27u; k++) {
        let c = neighbour_cell(ci, k);
        if !in_grid(c) {
            continue;
        }
        var link = atomicLoad(&sub_head[2u * cell_index(c) + 1u]);
        var guard = 0u;
        loop {
            if link == 0u || guard >= CHAIN_MAX {
                break;
            }
            let j = link - 1u;
            link = chain_next(j);
            guard++;
            let d = xi - p_pos[j].xyz;
            if j == i || dot(d, d) >= cell_size() * cell_size() {
                continue;
            }
            let gw = grad_w(d);
            rho += vp * kernel_w(length(d));
            s += vp * gw;
            g2 += dot(free_axes(j) * gw, gw);
            g2_free += dot(gw, gw);
            div += vp * dot(vi - p_vel[j].xyz, gw);
        }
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
    let xi = p_pos[i].xyz;
    let ci = bubble_cell(xi);
    var s = vec3<f32>(0.0);
    for (var k = 0u; k < 27u; k++) {
        let c = neighbour_cell(ci, k);
        if !in_grid(c) {
            continue;
        }
        var link = atomicLoad(&sub_head[2u * cell_index(c) + 1u]);
        var guard = 0u;
        loop {
            if link == 0u || guard >= CHAIN_MAX {
                break;
            }
            let j = link - 1u;
            link = chain_next(j);
            guard++;
            let d = xi - p_pos[j].xyz;
            if j == i || dot(d, d) >= cell_size() * cell_size() {
                continue;
            }
            let cj = sub_c[j];
            s -= dt * dt * vp * cj.z / (cj.x * cj.x) * grad_w(d);
        }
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
    let xi = p_pos[i].xyz;
    let ci = bubble_cell(xi);
    let ai = sub_a[i];
    let bi = sub_b[i];
    let ri = sub_c[i];
    var sum = 0.0;
    for (var k = 0u; k < 27u; k++) {
        let c = neighbour_cell(ci, k);
        if !in_grid(c) {
            continue;
        }
        var link = atomicLoad(&sub_head[2u * cell_index(c) + 1u]);
        var guard = 0u;
        loop {
            if link == 0u || guard >= CHAIN_MAX {
                break;
            }
            let j = link - 1u;
            link = chain_next(j);
            guard++;
            let d = xi - p_pos[j].xyz;
            if j == i || dot(d, d) >= cell_size() * cell_size() {
                continue;
            }
            let gw = grad_w(d);
            let aj = sub_a[j];
            let bj = sub_b[j];
            // d_ji = -dt^2 V / rho_i^2 grad W_ji = dt^2 V / rho_i^2 grad W_ij
            let dji = dt * dt * vp / (ri.x * ri.x) * free_axes(j) * gw;
            sum += vp * dot(bi.xyz - aj.xyz * bj.w - (bj.xyz - dji * bi.w), gw);
        }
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
    let xi = p_pos[i].xyz;
    let ci = bubble_cell(xi);
    let ri = sub_c[i];
    let pi = ri.z / (ri.x * ri.x);
    var acc = vec3<f32>(0.0);
    for (var k = 0u; k < 27u; k++) {
        let c = neighbour_cell(ci, k);
        if !in_grid(c) {
            continue;
        }
        var link = atomicLoad(&sub_head[2u * cell_index(c) + 1u]);
        var guard = 0u;
        loop {
            if link == 0u || guard >= CHAIN_MAX {
                break;
            }
            let j = link - 1u;
            link = chain_next(j);
            guard++;
            let d = xi - p_pos[j].xyz;
            if j == i || dot(d, d) >= cell_size() * cell_size() {
                continue;
            }
            let rj = sub_c[j];
            acc -= vp * (pi + rj.z / (rj.x * rj.x)) * grad_w(d);
        }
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

fn solid_at(gc: vec3<f32>) -> bool {
    let nd = vec3<f32>(dims());
    return atomicLoad(&cell_solid[cell_index(vec3<i32>(floor(min(gc, nd - vec3<f32>(1e-3)))))]) > 0u;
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
    let dt = state_u.dt;
    let h = cell_size();
    let v = p_vel[i].xyz;
    let g = to_grid(x);
    let gn = to_grid(x + dt * v);
    let nd = vec3<f32>(dims());
    let gc = clamp_to_walls(gn);
    if any(gc < vec3<f32>(0.0)) || any(gc > nd) {
        // through an open wall
        p_phase[i] = PHASE_OUTFLOW;
        return;
    }
    var vn = v;
    var at = gc;
    if solid_at(gc) {
        // slide: take the move one axis at a time, dropping each part that enters ice
        at = g;
        for (var a = 0u; a < 3u; a++) {
            var t = at;
            t[a] = gc[a];
            if solid_at(t) {
                vn[a] = 0.0;
            } else {
                at = t;
            }
        }
    }
    p_pos[i] = vec4<f32>(params.origin_h.xyz + at * h, p_pos[i].w);
    p_vel[i] = vec4<f32>(vn, p_vel[i].w);
    atomicMax(&counters[C_MAX_SPEED], bitcast<u32>(length(vn)));
}

// The drag's reaction joins the liquid's velocity before the pressure solve (walls and
// static ice stay at rest; faces away from any fluid take nothing).
@compute @workgroup_size(64)
fn subgrid_push(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    if idle() {
        return;
    }
    let fs = grid_faces(wg.x, nwg.x, lid);
    for (var k = 0u; k < 6u; k++) {
        if fs[k] != NO_FACE {
            push_face(fs[k]);
        }
    }
}

fn push_face(f: u32) {
    let acc = atomicLoad(&face_acc[gas_acc(f)]);
    if acc == 0 {
        return;
    }
    let fc = face_decode(f);
    let hi = fc.xyz;
    let lo = hi - unit(u32(fc.w));
    let fl = flag_at(lo);
    let fh = flag_at(hi);
    if fl == CELL_SOLID || fh == CELL_SOLID || !(is_fluid(fl) || is_fluid(fh)) {
        return;
    }
    face_vel[f] += f32(acc) / PUSH_SCALE;
}

fn cell_at(x: vec3<f32>) -> u32 {
    let c = clamp(vec3<i32>(floor(to_grid(x))), vec3<i32>(0), dims() - vec3<i32>(1));
    return cell_index(c);
}

// Is the gas in cell c a small bubble's (its own cell at least `mode.x` liquid)? No cell of
// the 3x3x3 block around it is on the gas side of the level set (more gas than liquid): gas
// at the edge of a large bubble stays grid gas, or the bubble would lose its particles to
// the sub-grid where they cross the interface.
fn alone(c: u32) -> bool {
    let cc = vec3<i32>(cell_coord(c));
    for (var k = 0u; k < 27u; k++) {
        let n = cc + vec3<i32>(i32(k % 3u), i32((k / 3u) % 3u), i32(k / 9u)) - vec3<i32>(1);
        if any(n < vec3<i32>(0)) || any(n >= dims()) {
            continue;
        }
        let j = cell_index(n);
        let wl = f32(max(atomicLoad(&cell_weight[j]), 0));
        let wg = f32(max(atomicLoad(&cell_weight[cell_total() + j]), 0));
        if wg > wl {
            return false;
        }
    }
    return true;
}

// Once per frame, from the frame's last splat of the liquid and grid gas (cell centres):
// - a gas particle in a cell at least half full of liquid and at least `mode.x` liquid, with
//   no cell on the gas side of the level set around it, becomes a sub-grid bubble;
// - a sub-grid bubble in a cell less than half full of liquid, next to free air, has reached
//   the surface and bursts ("we directly delete it"), booked as the large bubbles' gas is;
// - elsewhere, a sub-grid bubble in a cell whose gas (grid gas and sub-grid bubbles,
//   splatted alike) is at least as much as its liquid joins the grid's gas: it met a large
//   bubble, or bubbles gathered there (paper §5.3: the level set at its position decides).
@compute @workgroup_size(64)
fn subgrid_mode(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= particle_count() {
        return;
    }
    let ph = p_phase[i];
    if ph != PHASE_GAS && ph != PHASE_BUBBLE {
        return;
    }
    let c = cell_at(p_pos[i].xyz);
    let rest = params.material.z * FIXED_SCALE;
    let wl = f32(max(atomicLoad(&cell_weight[c]), 0)) / rest;
    let wg = f32(max(atomicLoad(&cell_weight[cell_total() + c]), 0)) / rest;
    if ph == PHASE_GAS {
        if wl >= 0.5 && wl >= subgrid.mode.x * (wl + wg) && alone(c) {
            p_phase[i] = PHASE_BUBBLE;
        }
        return;
    }
    count_bubble(i);
    // at the surface first: there the liquid thins out, and a bubble that joined the grid's
    // gas in a cell that still holds liquid would float there (the flood fill opens gas
    // cells only)
    if wl < 0.5 && near_free_air(c) {
        p_pos[i].w = 0.0;
        burst_gas(i);
        return;
    }
    // the splat counts the bubbles' volume with the grid gas
    if wg >= wl {
        p_phase[i] = PHASE_GAS;
        p_pos[i].w = 0.0;
    }
}

// Is cell c, or one of its six neighbours, free air (the frame's last classification; an
// open wall counts)? A bubble bursts only there: thin liquid in a sealed tank is no surface.
fn near_free_air(c: u32) -> bool {
    let cc = cell_coord(c);
    var open = flag_at(cc) == CELL_AIR;
    for (var a = 0u; a < 3u; a++) {
        open = open || flag_at(cc - unit(a)) == CELL_AIR || flag_at(cc + unit(a)) == CELL_AIR;
    }
    return open;
}

// The statistics of a bubble that moved this frame (counted before it may switch or burst):
// the count, and sums of its slip against the liquid and rise velocity along -g. The slip
// is the last substep's drag's, against the liquid's velocity it saw (the transfer's,
// before gravity and the bubbles' push).
fn count_bubble(i: u32) {
    atomicAdd(&counters[C_SUBGRID], 1u);
    // signed, in units of 0.1 mm/s (two's complement sums wrap back: exact while the total
    // stays within an i32, half a million bubbles at 0.4 m/s)
    atomicAdd(&counters[C_SUBGRID_SLIP], signed_units(p_pos[i].w));
    atomicAdd(&counters[C_SUBGRID_RISE], signed_units(dot(p_vel[i].xyz, up_dir())));
}

fn signed_units(v: f32) -> u32 {
    return bitcast<u32>(i32(round(clamp(v, -100.0, 100.0) * 1e4)));
}
