// GPU-side NaN/Inf check (PhaseFluidSettings::check_finite): after every stage `mark` bumps a
// sequence counter and `check` scans the particle state, the MAC velocities, the CG solution
// and the heat cells and the ice bodies; the first non-finite value records the sequence
// number, which the CPU maps back to the stage that produced it (FluidRegistry::pass_layout).
// Bit tests, not `x != x`: WGSL lets compilers assume floats are finite.
#import phasefluid::common::{
    params, counters, p_pos, p_vel, p_temp, p_phase, face_vel, cg_x, heat_cell, particle_count,
    cell_total, C_CHECK_SEQ, C_NONFINITE, removed,
}
#import phasefluid::bodies::{
    bodies, body_slots,
}

fn bad(x: f32) -> bool {
    return (bitcast<u32>(x) & 0x7f800000u) == 0x7f800000u;
}

fn bad4(v: vec4<f32>) -> bool {
    return bad(v.x) || bad(v.y) || bad(v.z) || bad(v.w);
}

@compute @workgroup_size(1)
fn mark() {
    atomicAdd(&counters[C_CHECK_SEQ], 1u);
}

fn report(found: bool) {
    if found {
        // the mark before this check made the counter seq + 1
        atomicMin(&counters[C_NONFINITE], atomicLoad(&counters[C_CHECK_SEQ]));
    }
}

// Two scans (particles; grid and bodies), so each binds at most WebGPU's 8 storage buffers.
@compute @workgroup_size(64)
fn check_particles(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    var found = false;
    if i < particle_count() && !removed(i) {
        found = bad4(p_pos[i]) || bad4(p_vel[i]) || bad(p_temp[i]);
    }
    report(found);
}

@compute @workgroup_size(64)
fn check_grid(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    var found = false;
    if i < params.counts.z {
        found = bad(face_vel[i]);
    }
    if i < cell_total() {
        found = found || bad(cg_x[i]) || bad4(heat_cell[i]);
    }
    if i < body_slots() {
        let b = bodies[i];
        found = found || bad4(b.com) || bad4(b.vel) || bad4(b.omega) || bad4(b.rot);
    }
    report(found);
}
