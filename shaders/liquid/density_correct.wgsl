// Stage 10: position correction by implicit density projection (after Kugelstadt, Longva,
// Thuerey, Bender, "Implicit density projection for volume conserving liquids", TVCG 2021).
// Over-dense liquid cells get a source term e = rho/rho0 - 1; solving Lap(psi) = e with the
// shared CG and moving particles by grad(psi) spreads them back to rest density, so FLIP
// neither clumps nor loses volume. With gas, the liquid and the gas are corrected together:
// a cell's density is that of both phases, and bubble cells are unknowns, so a bubble keeps
// its volume as the liquid does.
#import phasefluid::common::{
    params, cg_a, cg_b, cg_x, face_old, cell_flag, cell_weight, cell_total, face_beta, p_pos,
    p_phase, particle_count, cell_size, FIXED_SCALE, CELL_SOLID, CELL_AIR, PHASE_SOLID,
    is_fluid, off_grid, gas_on,
}
#import phasefluid::lattice::{
    cell_coord, cell_index, face_index, flag_at, in_grid, unit, interp_face, to_grid,
    clamp_to_walls, face_cells,
}
#import phasefluid::tiles::{grid_coord, grid_faces, NO_FACE}

// On the frame's grid tiles (ARGS_END; cg_solve.wgsl says why the cells outside them need
// nothing written).
@compute @workgroup_size(64)
fn assemble(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let c = grid_coord(wg.x, nwg.x, lid);
    if c.x >= 0 {
        assemble_cell(cell_index(c));
    }
}

fn assemble_cell(i: u32) {
    var a = vec4<f32>(1.0, 0.0, 0.0, 0.0);
    var b = 0.0;
    if is_fluid(cell_flag[i]) {
        let op = correction_operator(cell_coord(i));
        if op.x > 0.0 {
            a = op;
            var w = atomicLoad(&cell_weight[i]);
            if gas_on() {
                w += atomicLoad(&cell_weight[cell_total() + i]);
            }
            let rho = f32(w) / FIXED_SCALE / params.material.z;
            // over-dense cells push particles apart; under-dense cells pull them together
            // only away from the free surface (where a partly filled cell is the surface),
            // so FLIP neither clumps nor opens holes that would raise the liquid's level
            var lo = 0.0;
            if interior(cell_coord(i)) {
                lo = -0.5;
            }
            b = -clamp(rho - 1.0, lo, 1.0);
            if touches_ice(cell_coord(i)) {
                b = 0.0;
            }
        }
    }
    cg_a[i] = a;
    cg_b[i] = b;
}

// Dynamic ice covers most of face f: the ice keeps its shape (its particles move rigidly),
// so the correction treats it as a wall, as it does static ice, and cells that ice reaches
// are no source (touches_ice). Without this the ice's own volume, counted in the cells'
// density, pushes the liquid away from it and opens a gap that the coupled pressure solve
// reads as extra displaced volume: in `validate ice-float` at 16^3 the cube floated with
// 0.845 of its volume submerged instead of 0.918, 0.876 with this (0.909 with no
// correction at all; at 32^3 the change is within the run's scatter, 0.887 and 0.882).
fn ice_wall(f: u32) -> bool {
    return face_beta[f] < 0.5;
}

// The 7-point operator over the faces that are neither static solid nor dynamic ice (air
// neighbours are the surface, psi = 0).
fn correction_operator(c: vec3<i32>) -> vec4<f32> {
    var a = vec4<f32>(0.0);
    for (var ax = 0u; ax < 3u; ax++) {
        let e = unit(ax);
        if flag_at(c - e) != CELL_SOLID && !ice_wall(face_index(ax, c)) {
            a.x += 1.0;
        }
        let fp = flag_at(c + e);
        if fp != CELL_SOLID && !ice_wall(face_index(ax, c + e)) {
            a.x += 1.0;
            if is_fluid(fp) {
                a[ax + 1u] = -1.0;
            }
        }
    }
    return a;
}

// Some dynamic ice reaches one of cell c's faces.
fn touches_ice(c: vec3<i32>) -> bool {
    for (var ax = 0u; ax < 3u; ax++) {
        if face_beta[face_index(ax, c)] < 1.0 || face_beta[face_index(ax, c + unit(ax))] < 1.0 {
            return true;
        }
    }
    return false;
}

// No air among the cell's 18 face and edge neighbours.
fn interior(c: vec3<i32>) -> bool {
    for (var k = 0; k < 27; k++) {
        let o = vec3<i32>(k % 3 - 1, (k / 3) % 3 - 1, k / 9 - 1);
        if abs(o.x) + abs(o.y) + abs(o.z) <= 2 && flag_at(c + o) == CELL_AIR {
            return false;
        }
    }
    return true;
}

fn psi_at(c: vec3<i32>) -> f32 {
    if !in_grid(c) {
        return 0.0;
    }
    return cg_x[cell_index(c)];
}

// Displacement (in cells) on faces, stored in face_old, which G2P no longer needs; on the
// frame's grid tiles, whose faces every shift reads (a particle lies 3 cells inside them).
@compute @workgroup_size(64)
fn gradient(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let fs = grid_faces(wg.x, nwg.x, lid);
    for (var k = 0u; k < 6u; k++) {
        if fs[k] != NO_FACE {
            gradient_face(fs[k]);
        }
    }
}

fn gradient_face(f: u32) {
    let fs = face_cells(f);
    var d = 0.0;
    if fs.fl != CELL_SOLID && fs.fh != CELL_SOLID && (is_fluid(fs.fl) || is_fluid(fs.fh))
        && !ice_wall(f) {
        d = psi_at(fs.hi) - psi_at(fs.lo);
    }
    face_old[f] = d;
}

@compute @workgroup_size(64)
fn shift(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= particle_count() || off_grid(i) || p_phase[i] == PHASE_SOLID {
        return;
    }
    let g = to_grid(p_pos[i].xyz);
    var d = params.solver.w * interp_face(g, true);
    let len = length(d);
    if len > 0.5 {
        d = d * (0.5 / len);
    }
    let gc = clamp_to_walls(g + d);
    p_pos[i] = vec4<f32>(params.origin_h.xyz + gc * cell_size(), p_pos[i].w);
}
