// Thermal buoyancy (natural convection; src/heat/buoyancy.rs), each substep after gravity:
// a liquid face's velocity gains g (rho(T) / rho(T_ref) - 1) dt, scaled by its liquid share.
// T is the mean temperature of the liquid cells beside the face, from the last heat step
// (heat_cell.x), clamped to T_m ..= T_m + 100 K; T_ref is the air temperature (thermal.misc.x).
// thermal.subcell.z picks the law (1: water, Tanaka et al. 2001; 2: linear, expansion in
// thermal.subcell.w).
#import phasefluid::common::{
    params, state_u, thermal, face_vel, face_beta, heat_cell, CELL_LIQUID, CELL_AIR,
}
#import phasefluid::lattice::{cell_index, face_cells}
#import phasefluid::tiles::{grid_faces, NO_FACE}

const MODE_WATER: f32 = 1.0;
const LIQUID_RANGE_K: f32 = 100.0;
// a heat_cell with nothing in it (heat_shared's HEAT_NONE)
const HEAT_NONE: f32 = 0.0;

// 1 - rho / rho_max of Tanaka et al. (2001), t in K
fn tanaka_deficit(t_k: f32) -> f32 {
    let t = t_k - 273.15;
    let d = t - 3.983035;
    return d * d * (t + 301.797) / (522528.9 * (t + 69.34881));
}

fn relative_density(t_in: f32) -> f32 {
    let t = clamp(t_in, thermal.phase.x, thermal.phase.x + LIQUID_RANGE_K);
    let tr = thermal.misc.x;
    if thermal.subcell.z == MODE_WATER {
        let dr = tanaka_deficit(tr);
        return (dr - tanaka_deficit(t)) / (1.0 - dr);
    }
    return -thermal.subcell.w * (t - tr);
}

// On the substep's grid tiles (grid_tile in tiles.wgsl): liquid faces lie in them.
@compute @workgroup_size(64)
fn thermal_buoyancy(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    if state_u.dt <= 0.0 {
        return;
    }
    let fs = grid_faces(wg.x, nwg.x, lid);
    for (var k = 0u; k < 6u; k++) {
        if fs[k] != NO_FACE {
            buoyancy_face(fs[k]);
        }
    }
}

fn buoyancy_face(f: u32) {
    let fs = face_cells(f);
    // liquid on one side at least, and the other side liquid or free air (not a wall, static
    // ice or a bubble's gas)
    let ok_lo = fs.fl == CELL_LIQUID || fs.fl == CELL_AIR;
    let ok_hi = fs.fh == CELL_LIQUID || fs.fh == CELL_AIR;
    if !(ok_lo && ok_hi) || (fs.fl != CELL_LIQUID && fs.fh != CELL_LIQUID) {
        return;
    }
    var t = 0.0;
    var n = 0.0;
    if fs.fl == CELL_LIQUID {
        let c = heat_cell[cell_index(fs.lo)];
        if c.w != HEAT_NONE {
            t += c.x;
            n += 1.0;
        }
    }
    if fs.fh == CELL_LIQUID {
        let c = heat_cell[cell_index(fs.hi)];
        if c.w != HEAT_NONE {
            t += c.x;
            n += 1.0;
        }
    }
    if n == 0.0 {
        return;
    }
    face_vel[f] += params.gravity_dt[fs.axis] * relative_density(t / n) * face_beta[f] * state_u.dt;
}
