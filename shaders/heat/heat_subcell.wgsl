// Sub-cell heat relaxation (`heat_subcell_rate`), before each heat substep's splat: the
// particles whose position lies in one cell form a group (heat_group_splat sums the groups),
// and every particle moves 1 - exp(-rate dt) of the way to its group's linear reconstruction
// (heat_relax), conserving heat group by group. See heat_splat.wgsl and heat_transfer.wgsl for
// the rest of the heat stage.
#import phasefluid::common::{
    thermal, p_pos, p_vel, p_temp, p_phase, face_acc, particle_count, dims, PHASE_SOLID,
    removed, is_gas,
}
#import phasefluid::lattice::{cell_coord, cell_index, to_grid, in_grid, unit}
#import phasefluid::heat_shared::{
    T_SCALE, W_SCALE, D_SCALE, group_slot, capacity, split_enthalpy, heat_dt,
}

// The particle's relaxation group: the cell its position lies in (clamped into the grid),
// and its offset from that cell's centre, in cells.
struct Group {
    cell: u32,
    d: vec3<f32>,
}

fn group_of(i: u32) -> Group {
    let g = to_grid(p_pos[i].xyz);
    let c = clamp(vec3<i32>(floor(g)), vec3<i32>(0), dims() - vec3<i32>(1));
    return Group(cell_index(c), g - (vec3<f32>(c) + vec3<f32>(0.5)));
}

// Sub-cell relaxation, first pass: each group's capacity-weighted sums.
@compute @workgroup_size(64)
fn heat_group_splat(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= particle_count() || removed(i) || is_gas(i) {
        return;
    }
    let gr = group_of(i);
    let cap = capacity(i);
    atomicAdd(&face_acc[group_slot(gr.cell, 0u)], i32(round(cap * W_SCALE)));
    atomicAdd(&face_acc[group_slot(gr.cell, 1u)], i32(round(cap * (p_temp[i] - thermal.misc.x) * T_SCALE)));
    for (var a = 0u; a < 3u; a++) {
        atomicAdd(&face_acc[group_slot(gr.cell, 2u + a)], i32(round(cap * gr.d[a] * D_SCALE)));
    }
}

// A group's capacity, mean temperature and mean offset (in cells from its centre).
struct GroupMean {
    cap: f32,
    t: f32,
    d: vec3<f32>,
}

fn group_mean(ci: u32) -> GroupMean {
    let cap = f32(atomicLoad(&face_acc[group_slot(ci, 0u)])) / W_SCALE;
    if cap <= 0.0 {
        return GroupMean(0.0, 0.0, vec3<f32>(0.0));
    }
    var d = vec3<f32>(0.0);
    for (var a = 0u; a < 3u; a++) {
        d[a] = f32(atomicLoad(&face_acc[group_slot(ci, 2u + a)])) / D_SCALE / cap;
    }
    let t = thermal.misc.x + f32(atomicLoad(&face_acc[group_slot(ci, 1u)])) / T_SCALE / cap;
    return GroupMean(cap, t, d);
}

// Sub-cell relaxation, second pass (before this substep's splat): every particle moves
// 1 - exp(-rate dt) of the way to its group's linear reconstruction, the group's mean
// temperature plus the gradient between the neighbouring groups' means times the particle's
// offset from its group's mean position. Summed over a group with each particle's capacity
// the change is zero, so heat is conserved cell by cell, and a linear field is left as it
// is. The change is in enthalpy; a particle it carries across the melting point
// changes phase in this substep's update, which reads the same enthalpy.
@compute @workgroup_size(64)
fn heat_relax(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= particle_count() || removed(i) || is_gas(i) {
        return;
    }
    let gr = group_of(i);
    let me = group_mean(gr.cell);
    if me.cap <= 0.0 {
        return;
    }
    let c = cell_coord(gr.cell);
    var grad = vec3<f32>(0.0);
    var lo_t = me.t;
    var hi_t = me.t;
    for (var a = 0u; a < 3u; a++) {
        var lo = GroupMean(0.0, 0.0, vec3<f32>(0.0));
        var hi = lo;
        if in_grid(c - unit(a)) {
            lo = group_mean(cell_index(c - unit(a)));
        }
        if in_grid(c + unit(a)) {
            hi = group_mean(cell_index(c + unit(a)));
        }
        // slopes between the groups' mean positions (in cells along the axis), limited
        // (monotonised central)
        let xm = me.d[a];
        let dl = max(xm - (-1.0 + lo.d[a]), 0.5);
        let dr = max((1.0 + hi.d[a]) - xm, 0.5);
        let sl = (me.t - lo.t) / dl;
        let sr = (hi.t - me.t) / dr;
        if lo.cap > 0.0 && hi.cap > 0.0 {
            if sl * sr > 0.0 {
                let sc = (hi.t - lo.t) / (dl + dr);
                grad[a] = sign(sc) * min(abs(sc), 2.0 * min(abs(sl), abs(sr)));
            }
        } else if hi.cap > 0.0 {
            grad[a] = sr;
        } else if lo.cap > 0.0 {
            grad[a] = sl;
        }
        if lo.cap > 0.0 {
            lo_t = min(lo_t, lo.t);
            hi_t = max(hi_t, lo.t);
        }
        if hi.cap > 0.0 {
            lo_t = min(lo_t, hi.t);
            hi_t = max(hi_t, hi.t);
        }
    }
    // one factor for the whole group (so the change still sums to zero): no particle's
    // target leaves the range of the means it was built from, whatever its offset
    // (|d - d_mean| <= 1/2 + |d_mean| per axis), so no new extreme appears
    let reach = dot(abs(grad), vec3<f32>(0.5) + abs(me.d));
    var phi = 1.0;
    if reach > 0.0 {
        phi = clamp(min(hi_t - me.t, me.t - lo_t) / reach, 0.0, 1.0);
    }
    let target_t = me.t + phi * dot(grad, gr.d - me.d);
    let f = 1.0 - exp(-thermal.subcell.x * heat_dt());
    let t0 = p_temp[i];
    let solid = p_phase[i] == PHASE_SOLID;
    let cs = thermal.solid.z;
    let cl = thermal.liquid.z;
    var e = p_vel[i].w + select(cs, cl, t0 > thermal.phase.x) * (t0 - thermal.phase.x);
    e += select(cl, cs, solid) * f * (target_t - t0);
    let tl = split_enthalpy(e);
    p_temp[i] = tl.x;
    p_vel[i].w = tl.y;
}
