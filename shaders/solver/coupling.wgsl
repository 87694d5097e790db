// Two-way coupling of dynamic ice bodies with the pressure solve (Batty, Bertails & Bridson
// 2007, "A fast variational framework for accurate solid-fluid coupling", §4-5). Each MAC
// face f has an ice share phi_f (transfer_p2g). With the scaled pressure s = p dt / (rho h)
// and the face difference g_f(s) = s_hi - s_lo (air cells at 0), the body's velocity after
// the solve is V = V* - y(s), with
//     y(s) = rho h^3 M^-1 J(s),   J(s) = sum_f phi_f g_f(s) (n_f, r_f x n_f),
// M = diag(m, I), and the continuity of the mixture (1 - phi) u_liquid + phi u_body in each
// cell gives the symmetric system
//     [G^T (1 - phi) G + G^T phi J^T rho h^3 M^-1 J phi G] s = -div(u*).
// The second term is of rank 6 per body: the CG applies it as a reduction over the body's
// faces (rigid_coupling.wgsl) followed by a gather per cell (cell_row).
#define_import_path phasefluid::coupling

#import phasefluid::common::{params, cell_size, CELL_SOLID}
#import phasefluid::lattice::{face_index, flag_at, unit}
#import phasefluid::bodies::{
    bodies, face_phi, face_body, face_position, inv_inertia,
}

// rho_liquid h^3: turns sums of scaled-pressure differences into velocity times mass.
fn couple_scale() -> f32 {
    let h = cell_size();
    return params.material.x * h * h * h;
}

// The generalised normal (n, r x n) of face f (axis `axis`) for body b.
struct FaceDir {
    lin: vec3<f32>,
    ang: vec3<f32>,
}

fn face_dir(b: u32, f: u32, axis: u32) -> FaceDir {
    var n = vec3<f32>(0.0);
    n[axis] = 1.0;
    let r = face_position(f) - bodies[b].com.xyz;
    return FaceDir(n, cross(r, n));
}

// Cell c's row of the coupling term: (sum over its faces of dg_f/ds_c phi_f J_f) . y of the
// face's body, and the part of that sum that belongs to the first body met (for the
// diagonal: a face of a second body in the same cell, rare, is left out of the diagonal, the
// same way in assemble and apply, so the operator stays exact).
struct CellRow {
    body: i32,
    lin: vec3<f32>,
    ang: vec3<f32>,
    ydot: f32,
}

fn cell_row(c: vec3<i32>) -> CellRow {
    var row = CellRow(-1, vec3<f32>(0.0), vec3<f32>(0.0), 0.0);
    for (var ax = 0u; ax < 3u; ax++) {
        let e = unit(ax);
        for (var side = 0u; side < 2u; side++) {
            // side 0: the lower face (c is its high cell, dg/ds_c = +1); side 1: the upper
            let up = side == 1u;
            let f = face_index(ax, select(c, c + e, up));
            if flag_at(select(c - e, c + e, up)) == CELL_SOLID {
                continue;
            }
            let b = face_body(f);
            if b < 0 {
                continue;
            }
            let phi = face_phi(f);
            let coef = select(phi, -phi, up);
            let d = face_dir(u32(b), f, ax);
            let body = bodies[u32(b)];
            row.ydot += coef * (dot(d.lin, body.y_lin.xyz) + dot(d.ang, body.y_ang.xyz));
            if row.body < 0 {
                row.body = b;
            }
            if b == row.body {
                row.lin += coef * d.lin;
                row.ang += coef * d.ang;
            }
        }
    }
    return row;
}

// Diagonal of the coupling term in cell c's row.
fn row_diag(row: CellRow) -> f32 {
    if row.body < 0 {
        return 0.0;
    }
    let b = u32(row.body);
    let lin = dot(row.lin, row.lin) * bodies[b].inv_a.w;
    let ang = dot(row.ang, inv_inertia(b, row.ang));
    return couple_scale() * (lin + ang);
}
