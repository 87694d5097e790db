// Heat transfer (paper eq. 4-6) and latent heat (eq. 7-8) on the grid that heat_splat.wgsl
// built, once per heat substep:
//  assemble - backward Euler for the change dT: (rho c h^2/dt) dT - sum_f k_f (dT_j - dT_i)
//             = sum_f k_f (T_j - T_i) + Q h^2, harmonic-mean face conductivities, air cells
//             and emitters Dirichlet, closed walls insulated unless an emitter holds them
//  update   - FLIP: particles add the interpolated dT (heat_flip_alpha, default 1), clamped
//             to the physical range;
//             then the enthalpy e = l + c (T - T_m) is split into temperature and latent heat;
//             a solid melts when l reaches L_f, a liquid freezes when l reaches 0.
#import phasefluid::common::{
    params, thermal, p_pos, p_vel, p_temp, p_phase, heat_cell, cg_a, cg_b, cg_x, particle_count,
    counter_u, C_T_MIN, C_T_MAX, PHASE_LIQUID, PHASE_SOLID, removed, is_gas,
}
#import phasefluid::lattice::{cell_coord, cell_index, to_grid, in_grid, unit}
#import phasefluid::tiles::{grid_coord}
#import phasefluid::bodies::{
    bodies, body_of, nearest_ice, BODY_DYNAMIC,
}
#import phasefluid::heat_shared::{
    heat_dt, emitters, HEAT_MATTER, HEAT_FIXED, HEAT_FRONT, kernel, world_center, in_region,
    emitter_count,
}

fn harmonic(a: f32, b: f32) -> f32 {
    return 2.0 * a * b / max(a + b, 1e-30);
}

// Conductivity of the face between cells a and b: the harmonic mean, except next to a front
// (isothermal at T_m, its own k is meaningless): there the heat reaches the front through
// the other cell's material, so the face takes that cell's k.
fn face_conductivity(a: vec4<f32>, b: vec4<f32>) -> f32 {
    if a.w == HEAT_FRONT && b.w == HEAT_MATTER {
        return b.y;
    }
    if b.w == HEAT_FRONT && a.w == HEAT_MATTER {
        return a.y;
    }
    return harmonic(a.y, b.y);
}

// Conductivity between a cell and a wall held at temperature tw, half a cell away.
fn wall_conductivity(me: vec4<f32>, tw: f32) -> f32 {
    if me.w == HEAT_FRONT {
        // the half cell between the wall and the front is melt (tw > T_m) or ice
        return 2.0 * select(thermal.solid.x, thermal.liquid.x, tw > me.x);
    }
    return 2.0 * me.y;
}

// Dirichlet temperature of closed-wall side `side` when an enabled wall emitter holds it.
fn wall_temperature(side: u32) -> vec2<f32> {
    for (var e = 0u; e < emitter_count(); e++) {
        let em = emitters[e];
        if em.info.w != 0u && em.info.x == 2u && em.info.y == 0u && em.info.z == side {
            return vec2<f32>(em.a.w, 1.0);
        }
    }
    return vec2<f32>(0.0, 0.0);
}

// One face of cell `c` (f = 2 axis + side): its conductivity, the temperature across it
// (the neighbour's before the solve, or a held wall's), and the neighbour's index (-1 for a
// wall). An insulated wall has k = 0.
struct FaceTerm {
    k: f32,
    t: f32,
    j: i32,
}

fn face_term(me: vec4<f32>, c: vec3<i32>, f: u32) -> FaceTerm {
    let ax = f / 2u;
    let n = c + select(-unit(ax), unit(ax), f % 2u == 1u);
    if !in_grid(n) {
        let wt = wall_temperature(f);
        if wt.y > 0.0 {
            return FaceTerm(wall_conductivity(me, wt.x), wt.x, -1);
        }
        return FaceTerm(0.0, me.x, -1);
    }
    let j = cell_index(n);
    let other = heat_cell[j];
    return FaceTerm(face_conductivity(me, other), other.x, i32(j));
}

// Power density of the enabled power emitters at x, W/m^3 (a row gains Q h^2).
fn power_density(x: vec3<f32>) -> f32 {
    var q = 0.0;
    for (var e = 0u; e < emitter_count(); e++) {
        let em = emitters[e];
        if em.info.w != 0u && em.info.y == 1u && in_region(em, x) {
            q += em.a.w;
        }
    }
    return q;
}

@compute @workgroup_size(64)
fn heat_assemble(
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
    let me = heat_cell[i];
    if me.w != HEAT_MATTER {
        cg_a[i] = vec4<f32>(1.0, 0.0, 0.0, 0.0);
        cg_b[i] = select(0.0, cg_x[i], me.w == HEAT_FIXED);
        return;
    }
    let h = params.origin_h.w;
    let c = cell_coord(i);
    var a = vec4<f32>(me.z * h * h / max(heat_dt(), 1e-30), 0.0, 0.0, 0.0);
    var b = power_density(world_center(c)) * h * h;
    for (var f = 0u; f < 6u; f++) {
        let ft = face_term(me, c, f);
        a.x += ft.k;
        b += ft.k * (ft.t - me.x);
        // the upper neighbour's coupling (the operator's +x, +y, +z slots) if it is solved
        if ft.j >= 0 && f % 2u == 1u && heat_cell[u32(ft.j)].w == HEAT_MATTER {
            a[f / 2u + 1u] = -ft.k;
        }
    }
    cg_a[i] = a;
    cg_b[i] = b;
}

// Temperature of a cell after the solve (held cells keep theirs).
fn solved_temperature(j: u32) -> f32 {
    let c = heat_cell[j];
    return c.x + select(0.0, cg_x[j], c.w == HEAT_MATTER);
}

// After the solve: a front cell (held at T_m) takes the heat its neighbours gave it through
// the same faces, as an equivalent temperature change Q / C_m of its particles at T_m
// (capacity C_m), which the particle update below stores as their latent heat. Its
// neighbours lost exactly this, so heat is conserved.
@compute @workgroup_size(64)
fn heat_front(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let c = grid_coord(wg.x, nwg.x, lid);
    if c.x >= 0 {
        front_cell(cell_index(c));
    }
}

fn front_cell(i: u32) {
    let me = heat_cell[i];
    if me.w != HEAT_FRONT {
        return;
    }
    let h = params.origin_h.w;
    let c = cell_coord(i);
    var q = power_density(world_center(c)) * h * h;
    for (var f = 0u; f < 6u; f++) {
        let ft = face_term(me, c, f);
        var t = ft.t;
        if ft.j >= 0 {
            t = solved_temperature(u32(ft.j));
        }
        q += ft.k * (t - me.x);
    }
    cg_x[i] = q * heat_dt() / max(me.z * h * h, 1e-30);
}

// Maximum principle: with no power source, no temperature leaves the range of this frame's
// particles, the held regions and walls, and the air. Returns (lowest, highest).
fn physical_bounds() -> vec2<f32> {
    var lo = min(bitcast<f32>(counter_u(C_T_MIN)), params.material.w);
    var hi = max(bitcast<f32>(counter_u(C_T_MAX)), params.material.w);
    for (var e = 0u; e < emitter_count(); e++) {
        let em = emitters[e];
        if em.info.w == 0u {
            continue;
        }
        if em.info.y == 0u {
            lo = min(lo, em.a.w);
            hi = max(hi, em.a.w);
        } else if em.a.w > 0.0 {
            hi = 1e30;
        } else if em.a.w < 0.0 {
            lo = 0.0;
        }
    }
    return vec2<f32>(lo, hi);
}

// Old and new temperature of cell `ci` in this solve (a held cell's new value is its hold).
fn cell_temperatures(ci: u32) -> vec2<f32> {
    let cell = heat_cell[ci];
    if cell.w == HEAT_FIXED {
        return vec2<f32>(cell.x - cg_x[ci], cell.x);
    }
    return vec2<f32>(cell.x, cell.x + cg_x[ci]);
}

@compute @workgroup_size(64)
fn heat_update(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    // gas splats with its own small capacity (see `capacity`) and takes no update (it must
    // not melt or freeze): the gas's release stage gives it its cell's temperature
    if i >= particle_count() || removed(i) || is_gas(i) {
        return;
    }
    let g = to_grid(p_pos[i].xyz);
    let base = vec3<i32>(floor(g));
    // the splat's test: this particle's capacity counts in the fronts' C_m
    let at_melting_point = abs(p_temp[i] - thermal.phase.x) <= 1e-4;
    var flip = 0.0;
    var pic = 0.0;
    var wsum = 0.0;
    for (var k = 0; k < 27; k++) {
        let c = base + vec3<i32>(k % 3 - 1, (k / 3) % 3 - 1, k / 9 - 1);
        if !in_grid(c) {
            continue;
        }
        let d = g - (vec3<f32>(c) + vec3<f32>(0.5));
        let w = kernel(dot(d, d));
        if w > 0.0 {
            let ci = cell_index(c);
            var tc = cell_temperatures(ci);
            if heat_cell[ci].w == HEAT_FRONT && !at_melting_point {
                // a front's heat is latent, for its particles at T_m only
                tc.y = tc.x;
            }
            flip += w * (tc.y - tc.x);
            pic += w * tc.y;
            wsum += w;
        }
    }
    if wsum <= 0.0 {
        return;
    }
    let tm = thermal.phase.x;
    let lf = thermal.phase.y;
    let cl = thermal.liquid.z;
    let cs = thermal.solid.z;
    let solid = p_phase[i] == PHASE_SOLID;
    let t0 = p_temp[i];
    // The transpose of the splat's normalised weights: both the FLIP part (t0 + dT) and the
    // PIC part (the grid's new T) hand the particles exactly the heat the grid gained. A
    // FLIP particle far from its cell's mean can overshoot a stiff change (a cold particle
    // in a cell that a 1000 °C emitter heats); the clamp to the physical range only acts then.
    let bounds = physical_bounds();
    let target_t = mix(pic / wsum, t0 + flip / wsum, thermal.misc.w);

    // specific enthalpy relative to solid at the melting point
    var e = p_vel[i].w + select(cs, cl, t0 > tm) * (t0 - tm);
    e += select(cl, cs, solid) * (target_t - t0);
    var t = tm;
    var l = e;
    if e < 0.0 {
        t = tm + e / cs;
        l = 0.0;
    } else if e > lf {
        t = tm + (e - lf) / cl;
        l = lf;
    }
    // the clamp acts on the temperature after latent heat took its share
    t = clamp(t, bounds.x, bounds.y);
    var ph = p_phase[i];
    if solid && e >= lf {
        ph = PHASE_LIQUID;
    } else if !solid && e <= 0.0 {
        ph = PHASE_SOLID;
    }
    p_temp[i] = t;
    var v = p_vel[i].xyz;
    var body = p_pos[i].w;
    if solid && ph == PHASE_LIQUID {
        // melted: the particle leaves its body (whose mass, centre and inertia the next
        // rigid solve recomputes from the particles left) and keeps the body's velocity
        body = 0.0;
    } else if !solid && ph == PHASE_SOLID {
        // frozen: it joins the body of the nearest ice within one cell (the ice grows,
        // paper Fig. 8), moving with it; away from any body it joins the domain's fixed
        // FrozenIce body (params.rigid.y = its slot + 1; 0: none, body-less static ice)
        var b = nearest_body(i);
        if b < 0 {
            b = i32(params.rigid.y) - 1;
        }
        body = f32(b + 1);
        v = vec3<f32>(0.0);
        if b >= 0 && bodies[u32(b)].vel.w == BODY_DYNAMIC {
            let bd = bodies[u32(b)];
            v = bd.vel.xyz + cross(bd.omega.xyz, p_pos[i].xyz - bd.com.xyz);
        }
    }
    p_pos[i] = vec4<f32>(p_pos[i].xyz, body);
    p_vel[i] = vec4<f32>(v, l);
    p_phase[i] = ph;
}

// Body of the nearest ice particle within one cell of particle i (-1: none).
fn nearest_body(i: u32) -> i32 {
    let h = params.origin_h.w;
    let near = nearest_ice(i, p_pos[i].xyz, h * h, false);
    if near.index == 0xffffffffu {
        return -1;
    }
    return body_of(near.index);
}
