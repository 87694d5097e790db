// Stage 7: grid-to-particle transfer, v = alpha v_FLIP + (1 - alpha) v_PIC (paper eq. 3).
// Particles are visited in cell order (from the counting sort) for memory coherence.
#import phasefluid::common::{params, p_pos, p_vel, p_phase, cell_total, PHASE_SOLID}
#import phasefluid::lattice::{sorted_particle, cell_start, interp_face, to_grid}

@compute @workgroup_size(64)
fn g2p(@builtin(global_invocation_id) id: vec3<u32>) {
    let t = id.x;
    if t >= cell_start(cell_total()) {
        return;
    }
    let i = sorted_particle(t);
    let g = to_grid(p_pos[i].xyz);
    if p_phase[i] == PHASE_SOLID {
        // ice moves with its body (rigid_bodies.wgsl: the pressure solve gave it its velocity)
        return;
    }
    let v_new = interp_face(g, false);
    let v_old = interp_face(g, true);
    let v_p = p_vel[i].xyz;
    let alpha = params.solver.x;
    let v = alpha * (v_p + v_new - v_old) + (1.0 - alpha) * v_new;
    p_vel[i] = vec4<f32>(v, p_vel[i].w);
}
