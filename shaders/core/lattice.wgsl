// The grid's lattice: cell and face indices, the domain walls, trilinear stencils and
// face interpolation, and the counting sort's slots.
#define_import_path phasefluid::lattice

#import phasefluid::common::{
    CELL_AIR, CELL_SOLID, params, sorting, face_vel, face_old, cell_flag, dims, cell_total,
    cell_size,
}

fn cell_index(c: vec3<i32>) -> u32 {
    let n = dims();
    return u32(c.x + n.x * (c.y + n.y * c.z));
}

fn cell_coord(i: u32) -> vec3<i32> {
    let n = vec3<u32>(params.dims.xyz);
    return vec3<i32>(vec3<u32>(i % n.x, (i / n.x) % n.y, i / (n.x * n.y)));
}

// Is row a of a 7-point operator (cg_a) the identity of a cell without an unknown?
fn identity_row(a: vec4<f32>) -> bool {
    return a.x == 1.0 && a.y == 0.0 && a.z == 0.0 && a.w == 0.0;
}

fn in_grid(c: vec3<i32>) -> bool {
    let n = dims();
    return all(c >= vec3<i32>(0)) && all(c < n);
}

// Sample counts of the face grid of `axis` (0 = u, 1 = v, 2 = w).
fn face_dims(axis: u32) -> vec3<i32> {
    var d = dims();
    d[axis] = d[axis] + 1;
    return d;
}

fn face_offset(axis: u32) -> u32 {
    let n = dims();
    let nu = u32((n.x + 1) * n.y * n.z);
    let nv = u32(n.x * (n.y + 1) * n.z);
    if axis == 0u {
        return 0u;
    }
    if axis == 1u {
        return nu;
    }
    return nu + nv;
}

fn face_index(axis: u32, c: vec3<i32>) -> u32 {
    let d = face_dims(axis);
    return face_offset(axis) + u32(c.x + d.x * (c.y + d.y * c.z));
}

// Axis and lattice coordinate of a flat face index.
fn face_decode(f: u32) -> vec4<i32> {
    var axis = 0u;
    if f >= face_offset(2u) {
        axis = 2u;
    } else if f >= face_offset(1u) {
        axis = 1u;
    }
    let d = vec3<u32>(face_dims(axis));
    let l = f - face_offset(axis);
    return vec4<i32>(i32(l % d.x), i32((l / d.x) % d.y), i32(l / (d.x * d.y)), i32(axis));
}

fn unit(axis: u32) -> vec3<i32> {
    var e = vec3<i32>(0);
    e[axis] = 1;
    return e;
}

// Position in grid units (cell (0,0,0) spans [0,1)^3).
fn to_grid(x: vec3<f32>) -> vec3<f32> {
    return (x - params.origin_h.xyz) / cell_size();
}

// Is the domain wall on side `side` (0..5 = -x,+x,-y,+y,-z,+z) open?
fn wall_open(side: u32) -> bool {
    return (params.walls.x & (1u << side)) != 0u;
}

// Cell flag with the domain walls: outside cells are SOLID for closed walls, AIR for open ones.
fn flag_at(c: vec3<i32>) -> u32 {
    let n = dims();
    for (var a = 0u; a < 3u; a++) {
        if c[a] < 0 {
            return select(CELL_SOLID, CELL_AIR, wall_open(2u * a));
        }
        if c[a] >= n[a] {
            return select(CELL_SOLID, CELL_AIR, wall_open(2u * a + 1u));
        }
    }
    return cell_flag[cell_index(c)];
}

// The two cells face f separates (lo below it along its axis, hi above) and their flags.
struct FaceCells {
    axis: u32,
    lo: vec3<i32>,
    hi: vec3<i32>,
    fl: u32,
    fh: u32,
}

fn face_cells(f: u32) -> FaceCells {
    let fc = face_decode(f);
    let axis = u32(fc.w);
    let hi = fc.xyz;
    let lo = hi - unit(axis);
    return FaceCells(axis, lo, hi, flag_at(lo), flag_at(hi));
}

// Trilinear stencil of a sample lattice: lower corner and fractional weights, for a lattice
// whose samples sit at integer coordinates `s` (already shifted).
struct Stencil {
    base: vec3<i32>,
    frac: vec3<f32>,
}

fn stencil(s: vec3<f32>) -> Stencil {
    let b = floor(s);
    return Stencil(vec3<i32>(b), s - b);
}

// Weight and clamped index of corner `k` (0..7) of a stencil on a lattice of size `d`.
// Indices outside the lattice are clamped, which mirrors ghost samples onto the boundary.
fn corner(st: Stencil, k: u32, d: vec3<i32>) -> vec4<f32> {
    let o = vec3<i32>(i32(k & 1u), i32((k >> 1u) & 1u), i32((k >> 2u) & 1u));
    let c = clamp(st.base + o, vec3<i32>(0), d - vec3<i32>(1));
    let w3 = select(vec3<f32>(1.0) - st.frac, st.frac, o == vec3<i32>(1));
    return vec4<f32>(vec3<f32>(c), w3.x * w3.y * w3.z);
}

// Stencil of face grid `axis` for a point in grid units.
fn face_stencil(g: vec3<f32>, axis: u32) -> Stencil {
    var s = g - vec3<f32>(0.5);
    s[axis] = g[axis];
    return stencil(s);
}

// Interpolate a face field (face_vel or face_old chosen by `old`) at grid point g.
fn interp_face(g: vec3<f32>, old: bool) -> vec3<f32> {
    var v = vec3<f32>(0.0);
    for (var a = 0u; a < 3u; a++) {
        let st = face_stencil(g, a);
        let d = face_dims(a);
        var acc = 0.0;
        for (var k = 0u; k < 8u; k++) {
            let cw = corner(st, k, d);
            let f = face_index(a, vec3<i32>(cw.xyz));
            let val = select(face_vel[f], face_old[f], old);
            acc += cw.w * val;
        }
        v[a] = acc;
    }
    return v;
}

// Keep a point inside the closed walls; returns the clamped position (grid units).
fn clamp_to_walls(g: vec3<f32>) -> vec3<f32> {
    let n = vec3<f32>(dims());
    let eps = 0.1;
    var r = g;
    for (var a = 0u; a < 3u; a++) {
        if !wall_open(2u * a) {
            r[a] = max(r[a], eps);
        }
        if !wall_open(2u * a + 1u) {
            r[a] = min(r[a], n[a] - eps);
        }
    }
    return r;
}

// First sorted slot of cell c (c = cell_total(): the number of sorted particles).
fn cell_start(c: u32) -> u32 {
    return sorting[c];
}

// Index of the particle in sorted slot t.
fn sorted_particle(t: u32) -> u32 {
    return sorting[cell_total() + 1u + t];
}
