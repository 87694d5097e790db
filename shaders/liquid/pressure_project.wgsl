// Stage 5: pressure projection. `assemble` writes the 7-point Poisson operator and the
// divergence right-hand side for the shared CG solver; `gradient` subtracts the pressure
// gradient from the face velocities. Pressure is scaled: s = p dt / (rho_liquid h). Dynamic
// ice bodies are coupled in (coupling.wgsl, Batty et al. 2007): each face weighs the liquid
// by its liquid share 1 - phi, the divergence is that of the mixture of liquid and rigid
// body velocity, and the body's row term J^T M^-1 J is applied inside the CG, so buoyancy
// and the liquid's push on the ice come out of the same pressure.
// The free surface is a ghost-fluid Dirichlet condition (Gibou et al. 2002; Enright et al.
// 2003): p = 0 where the level set phi = 1/2 - rho/rho0 (from the particle density) crosses
// zero between a liquid cell and an air cell, not at the air cell's centre, so a thin or
// half-filled surface cell does not shift the hydrostatic pressure by a cell.
// Gas (MultiFLIP, Boyd and Bridson 2012): cells of bubbles are unknowns too, and each face
// weighs 1 / rho by its blended density (`face_weight`), so the one solve holds the liquid
// and the gas at their densities (1000:1 for water and air). Free air stays p = 0. A closed
// domain with no free air at all (a sealed tank of water and gas) has no Dirichlet cell: one
// reference cell (C_PIN_CELL: the lowest gas cell, else the lowest liquid one; `pin_key`) is
// held at p = 0, which fixes the free constant of the Neumann problem and changes no gradient.
#import phasefluid::common::{
    params, state_u, face_vel, face_valid, face_beta, face_acc, cg_a, cg_b, cg_x, cg_r,
    cell_total, cell_flag, cell_weight, FIXED_SCALE, CELL_LIQUID, CELL_SOLID, CELL_AIR,
    CELL_GAS, is_fluid, counter_u, C_AIR_CELLS, C_PIN_CELL, gas_on, gas_acc, pin_of_key,
}
#import phasefluid::lattice::{
    cell_coord, face_index, flag_at, in_grid, cell_index, unit, face_cells, identity_row,
}
#import phasefluid::tiles::{
    tile_count, tile_cell, grid_tile, grid_tile_acc, tile_cell_coord, cell_faces, NO_FACE,
}
#import phasefluid::bodies::{
    face_body, face_phi, rigid_face_velocity,
}
#import phasefluid::two_phase::{liquid_fraction, density_weight}
#import phasefluid::coupling::{cell_row, row_diag}

// The last substep's solution over its Δt, per cell: s / Δt = p / (ρ h), the pressure up to a
// constant. The next solve starts from it (`pressure_warm_start`): between substeps the
// pressure changes little, and most of it (the hydrostatic part) not at all.
@group(3) @binding(13) var<storage, read_write> p_last: array<f32>;

// Smallest interface fraction: keeps the operator's diagonal bounded.
const THETA_MIN: f32 = 0.1;

// Level set from the particle density at cell centres (negative inside the liquid).
fn phi(c: vec3<i32>) -> f32 {
    if !in_grid(c) {
        return 0.5;
    }
    let rho = f32(atomicLoad(&cell_weight[cell_index(c)])) / FIXED_SCALE / params.material.z;
    return 0.5 - min(rho, 1.0);
}

// Fraction of the way from liquid cell `l` to air cell `a` at which the surface lies.
fn theta(l: vec3<i32>, a: vec3<i32>) -> f32 {
    let pl = phi(l);
    let pa = phi(a);
    if pl >= 0.0 {
        return THETA_MIN;
    }
    if pa <= 0.0 {
        return 1.0;
    }
    return clamp(pl / (pl - pa), THETA_MIN, 1.0);
}

// Normal velocity through face f: the liquid's, mixed with the rigid motion of the dynamic
// body whose ice covers the share phi of the face (the body's velocity before the solve).
fn face_flux(f: u32) -> f32 {
    let b = face_body(f);
    if b < 0 {
        return face_vel[f];
    }
    return liquid_share(f) * face_vel[f] + face_phi(f) * rigid_face_velocity(u32(b), f);
}

// Liquid share of a face that dynamic ice pressed against a wall leaves to the unresolved
// film between them (see `liquid_share`).
const FILM_SHARE: f32 = 0.25;

// The liquid's share of face f: 1 - phi, except in the layer of cells along a wall or solid,
// where a face parallel to it that ice covers keeps FILM_SHARE for the liquid. Ice lying on
// a floor fills the cells next to it, and a rigid body can leave a wall only if liquid flows
// in beneath it: with every face of those cells all ice their continuity held the body to the
// wall, at any buoyancy (a suction cup). A real body on a floor rests on a film of liquid
// thinner than a cell. The film adds to the face's liquid; the ice's share phi, and so the
// body's buoyancy and the pressure's push on it, are unchanged.
fn liquid_share(f: u32) -> f32 {
    let beta = face_beta[f];
    if beta >= FILM_SHARE || face_body(f) < 0 {
        return beta;
    }
    let fs = face_cells(f);
    for (var b = 0u; b < 3u; b++) {
        if b == fs.axis {
            continue;
        }
        let e = unit(b);
        if (flag_at(fs.lo - e) == CELL_SOLID && flag_at(fs.hi - e) == CELL_SOLID)
            || (flag_at(fs.lo + e) == CELL_SOLID && flag_at(fs.hi + e) == CELL_SOLID) {
            return FILM_SHARE;
        }
    }
    return beta;
}

fn divergence(c: vec3<i32>) -> f32 {
    var d = 0.0;
    for (var a = 0u; a < 3u; a++) {
        let e = unit(a);
        let f_hi = face_index(a, c + e);
        let f_lo = face_index(a, c);
        // faces on solids keep their own (zero) velocity
        d += select(face_flux(f_hi), face_vel[f_hi], flag_at(c + e) == CELL_SOLID);
        d -= select(face_flux(f_lo), face_vel[f_lo], flag_at(c - e) == CELL_SOLID);
    }
    return d;
}

// On the substep's grid tiles (the list's copy in face_acc: partials would be a 9th storage
// binding). Outside them every cell is empty, and every solve's assembly (this one, the
// position correction's, the heat's) gives an empty cell this same identity row and b = 0,
// so it holds them already.
@compute @workgroup_size(64)
fn assemble(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let c = tile_cell_coord(grid_tile_acc(wg.x, nwg.x), lid);
    if c.x < 0 {
        return;
    }
    let i = cell_index(c);
    var a = vec4<f32>(1.0, 0.0, 0.0, 0.0);
    var b = 0.0;
    let pin = pin_cell();
    if is_fluid(cell_flag[i]) && i != pin {
        var op = beta_operator(c, pin);
        if state_u.couple_groups != 0u {
            op.x += row_diag(cell_row(c));
        }
        if op.x > 0.0 {
            a = op;
            b = volume_source(c) - divergence(c);
        }
    }
    cg_a[i] = a;
    cg_b[i] = b;
}

// The largest block over-density of a lattice jittered by a quarter of its spacing (the
// `tank-jittered` start) is 2.2 %; its standard deviation is 0.6 %.
const DEADBAND: f32 = 0.02;

// Volume source (`volume_source` setting): a cell whose 3x3x3 block is over-dense on
// average by more than DEADBAND is given the divergence that takes the excess away, times
// the gain, over this substep, so the velocity spreads compressed liquid out before FLIP's
// drift piles more on (the position correction moves particles only once a frame). The
// block mean and the dead band leave out the particles' sampling noise, which is not
// compression: driven by it, the source keeps a tank at rest stirring, and turns the noise
// into kinetic energy. Cells that dynamic ice reaches get none, as in the correction: the
// ice's own volume is in their density. Only liquid cells of a domain with free air get it.
fn volume_source(c: vec3<i32>) -> f32 {
    let k = params.tolerances.w;
    // a closed domain with no free air (its reference cell pinned) has nowhere to expand
    // into: the net source would all drain through the pinned cell
    if k <= 0.0 || state_u.dt <= 0.0 || pin_cell() != 0xffffffffu {
        return 0.0;
    }
    if cell_flag[cell_index(c)] != CELL_LIQUID {
        return 0.0;
    }
    let rho = liquid_block_density(c) - DEADBAND;
    if rho <= 1.0 {
        return 0.0;
    }
    for (var ax = 0u; ax < 3u; ax++) {
        if face_beta[face_index(ax, c)] < 1.0 || face_beta[face_index(ax, c + unit(ax))] < 1.0 {
            return 0.0;
        }
    }
    // at most a tenth of a cell's volume per substep and unit gain, so no substep's source
    // can outrun the CFL limit
    return k * min(rho - 1.0, 0.1) * params.origin_h.w / state_u.dt;
}

// Mean particle density (relative to rest) of the liquid cells of the 3x3x3 block around c
// (c itself is one). Gas is not compressed liquid, and a solid's cells hold its own
// particles' weight, not the liquid's.
fn liquid_block_density(c: vec3<i32>) -> f32 {
    var sum = 0.0;
    var n = 0.0;
    for (var k = 0; k < 27; k++) {
        let o = c + vec3<i32>(k % 3 - 1, (k / 3) % 3 - 1, k / 9 - 1);
        if flag_at(o) == CELL_LIQUID {
            sum += f32(atomicLoad(&cell_weight[cell_index(o)]));
            n += 1.0;
        } else if flag_at(o) == CELL_AIR {
            n += 1.0;
        }
    }
    return sum / n / FIXED_SCALE / params.material.z;
}

// The 7-point Laplacian (diag, +x, +y, +z; air neighbours Dirichlet at the ghost-fluid
// surface, walls and solids Neumann), each face weighted by its liquid share and, where gas
// is, by its inverse density.
fn beta_operator(c: vec3<i32>, pin: u32) -> vec4<f32> {
    var a = vec4<f32>(0.0);
    for (var ax = 0u; ax < 3u; ax++) {
        let e = unit(ax);
        let fm = flag_at(c - e);
        let bm = liquid_share(face_index(ax, c)) * face_weight(face_index(ax, c), c - e, c);
        if fm == CELL_AIR || (is_fluid(fm) && cell_index(c - e) == pin) {
            a.x += bm / air_theta(c, c - e);
        } else if fm != CELL_SOLID {
            a.x += bm;
        }
        let fp = flag_at(c + e);
        let bp = liquid_share(face_index(ax, c + e)) * face_weight(face_index(ax, c + e), c, c + e);
        let p_pinned = is_fluid(fp) && cell_index(c + e) == pin;
        if fp == CELL_AIR || p_pinned {
            a.x += bp / air_theta(c, c + e);
        } else if fp != CELL_SOLID {
            a.x += bp;
        }
        if is_fluid(fp) && !p_pinned {
            a[ax + 1u] = -bp;
        }
    }
    return a;
}

// The reference cell of a domain without free air (see the header), held at p = 0;
// 0xffffffff (no cell) where there is free air.
fn pin_cell() -> u32 {
    if counter_u(C_AIR_CELLS) == 0u {
        return pin_of_key(counter_u(C_PIN_CELL));
    }
    return 0xffffffffu;
}

// theta toward a Dirichlet neighbour: the free surface's for a liquid cell, the air cell's
// centre (1) for gas and for the reference cell.
fn air_theta(c: vec3<i32>, a: vec3<i32>) -> f32 {
    if flag_at(c) == CELL_GAS || flag_at(a) != CELL_AIR {
        return 1.0;
    }
    return theta(c, a);
}

// 1 / rho of face f between cells lo and hi, relative to the liquid: exactly 1 where no gas
// reached the face and neither cell is gas, so a scene without gas solves what it did.
fn face_weight(f: u32, lo: vec3<i32>, hi: vec3<i32>) -> f32 {
    if !gas_on() {
        return 1.0;
    }
    let fl = flag_at(lo);
    let fh = flag_at(hi);
    if atomicLoad(&face_acc[gas_acc(f) + 1u]) <= 0 && fl != CELL_GAS && fh != CELL_GAS {
        return 1.0;
    }
    return density_weight(face_fraction(lo, hi));
}

// Liquid fraction of a face between two cells; an air cell takes its fluid neighbour's
// phase (the segment is the fluid's up to the surface).
fn face_fraction(lo: vec3<i32>, hi: vec3<i32>) -> f32 {
    let fl = flag_at(lo);
    let fh = flag_at(hi);
    if fl == CELL_AIR || fl == CELL_SOLID {
        return select(0.0, 1.0, fh == CELL_LIQUID);
    }
    if fh == CELL_AIR || fh == CELL_SOLID {
        return select(0.0, 1.0, fl == CELL_LIQUID);
    }
    return liquid_fraction(cell_index(lo), cell_index(hi));
}

fn solution_at(c: vec3<i32>) -> f32 {
    if !in_grid(c) {
        return 0.0;
    }
    return cg_x[cell_index(c)];
}

// On the grid tiles, like `assemble` (through the list's copy in face_acc).
@compute @workgroup_size(64)
fn gradient(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let fs = cell_faces(tile_cell_coord(grid_tile_acc(wg.x, nwg.x), lid));
    for (var k = 0u; k < 6u; k++) {
        if fs[k] != NO_FACE {
            gradient_face(fs[k]);
        }
    }
}

fn gradient_face(f: u32) {
    let fs = face_cells(f);
    if fs.fl == CELL_SOLID || fs.fh == CELL_SOLID {
        face_valid[f] = 0u;
        return;
    }
    if is_fluid(fs.fl) || is_fluid(fs.fh) {
        var s_hi = solution_at(fs.hi);
        var s_lo = solution_at(fs.lo);
        // ghost pressure of the air side: zero at the interface, linear from the liquid
        if fs.fh == CELL_AIR {
            s_hi = s_lo * (1.0 - 1.0 / air_theta(fs.lo, fs.hi));
        } else if fs.fl == CELL_AIR {
            s_lo = s_hi * (1.0 - 1.0 / air_theta(fs.hi, fs.lo));
        }
        let b = face_body(f);
        if b >= 0 && liquid_share(f) <= 0.0 {
            // all ice: the face moves with its body (couple_velocity set its velocity)
            face_vel[f] = rigid_face_velocity(u32(b), f);
        } else {
            face_vel[f] -= face_weight(f, fs.lo, fs.hi) * (s_hi - s_lo);
        }
        face_valid[f] = 0u;
    } else {
        face_valid[f] = 0xffffu;
    }
}

// The first guess at cell j: the last pressure at this substep's Δt, where j is an unknown.
fn warm_guess(j: u32) -> f32 {
    if identity_row(cg_a[j]) {
        return 0.0;
    }
    return p_last[j] * state_u.dt;
}

// Warm start, after assemble and before the solver's `init_warm_grid`: x0 from the last
// substep's pressure, and r = b - A x0 (the operator's 7 points). While dynamic ice is
// coupled into the solve (its body term J^T M^-1 J x0 would need the coupling's passes
// too), and where no pressure was kept (the first substep), x0 = 0 and r = b exactly: a
// cold start, bit for bit.
// On the substep's grid tiles (grid_tile; see `init_grid` in cg_solve.wgsl for why the rest
// already holds x0 = 0 and r = b = 0).
@compute @workgroup_size(64)
fn warm_start(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    if state_u.is_active == 0u {
        return;
    }
    let i = tile_cell(grid_tile(wg.x, nwg.x), lid);
    if i == 0xffffffffu {
        return;
    }
    let a = cg_a[i];
    if identity_row(a) || state_u.couple_groups != 0u {
        cg_x[i] = 0.0;
        cg_r[i] = cg_b[i];
        return;
    }
    let c = cell_coord(i);
    let x = p_last[i] * state_u.dt;
    var ax = a.x * x;
    for (var k = 0u; k < 3u; k++) {
        let e = unit(k);
        if in_grid(c + e) {
            ax += a[k + 1u] * warm_guess(cell_index(c + e));
        }
        let m = c - e;
        if m[k] >= 0 {
            let j = cell_index(m);
            ax += cg_a[j][k + 1u] * warm_guess(j);
        }
    }
    cg_x[i] = x;
    cg_r[i] = cg_b[i] - ax;
}

// Keep this substep's solution for the next one's warm start (after the solve; an idle
// substep keeps what the last active one left).
// On the grid tiles: a cell outside them is empty, and was empty (so kept 0) when its tile
// was last listed (sort_particles.wgsl, grid_list).
@compute @workgroup_size(64)
fn keep_pressure(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    if state_u.is_active == 0u {
        return;
    }
    let i = tile_cell(grid_tile(wg.x, nwg.x), lid);
    if i != 0xffffffffu {
        p_last[i] = cg_x[i] / state_u.dt;
    }
}
