// Stage 4: gravity and external forces on faces next to liquid or gas.
#import phasefluid::common::{
    params, state, face_vel, face_decode, flag_at, unit, dims, wall_open, CELL_LIQUID, CELL_SOLID, is_fluid,
}

@compute @workgroup_size(64)
fn gravity(@builtin(global_invocation_id) id: vec3<u32>) {
    let f = id.x;
    if f >= params.counts.z {
        return;
    }
    let fc = face_decode(f);
    let axis = u32(fc.w);
    let hi = fc.xyz;
    let lo = hi - unit(axis);
    let fl = flag_at(lo);
    let fh = flag_at(hi);
    if fl == CELL_SOLID || fh == CELL_SOLID {
        // walls and static ice do not move
        face_vel[f] = 0.0;
        return;
    }
    if is_fluid(fl) || is_fluid(fh) {
        face_vel[f] += params.gravity_dt[axis] * state.dt;
    }
}
