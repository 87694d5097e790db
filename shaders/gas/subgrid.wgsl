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
// Per substep (stage `subgrid`, before the pressure): `subgrid_clear`, `subgrid_move` and
// `subgrid_push` here, then the pressure between the bubbles and `subgrid_advance`
// (gas/iisph.wgsl). Per frame (in the `burst` stage, after the bubbles are counted):
// `subgrid_mode` (which also counts the bubbles for the statistics).
#import phasefluid::common::{
    params, state_u, counters, p_pos, p_vel, p_phase, face_vel, face_acc, cell_weight, gas_acc,
    dims, cell_total, particle_count, cell_size, is_fluid, burst_gas, hash, FIXED_SCALE,
    CELL_SOLID, CELL_AIR, PHASE_GAS, PHASE_BUBBLE, C_STAGES_RUN, C_SUBGRID, C_SUBGRID_SLIP,
    C_SUBGRID_RISE,
}
#import phasefluid::lattice::{
    face_index, face_stencil, face_dims, corner, interp_face, to_grid, cell_index, cell_coord,
    face_decode, flag_at, unit,
}
#import phasefluid::tiles::{grid_faces, NO_FACE}
#import phasefluid::subgrid_shared::{subgrid, idle, PI}

// Fixed point of the drag's reaction on the faces (m/s): 2^20.
const PUSH_SCALE: f32 = 1048576.0;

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

// Both face passes run on the substep's grid tiles (grid_tile in tiles.wgsl): the parcels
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
