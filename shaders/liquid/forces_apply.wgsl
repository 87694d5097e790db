// Stage 4: gravity and external forces on faces next to liquid or gas.
#import phasefluid::common::{params, state, face_vel, CELL_SOLID, is_fluid}
#import phasefluid::lattice::{face_cells}
#import phasefluid::tiles::{grid_faces, NO_FACE}

@compute @workgroup_size(64)
fn gravity(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let fs = grid_faces(wg.x, nwg.x, lid);
    for (var k = 0u; k < 6u; k++) {
        if fs[k] != NO_FACE {
            gravity_face(fs[k]);
        }
    }
}

fn gravity_face(f: u32) {
    let fs = face_cells(f);
    if fs.fl == CELL_SOLID || fs.fh == CELL_SOLID {
        // walls and static ice do not move
        face_vel[f] = 0.0;
        return;
    }
    if is_fluid(fs.fl) || is_fluid(fs.fh) {
        face_vel[f] += params.gravity_dt[fs.axis] * state.dt;
    }
}
