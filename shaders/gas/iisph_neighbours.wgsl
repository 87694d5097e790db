// The sub-grid bubbles' neighbour search for the IISPH pressure (gas/iisph.wgsl, which
// describes the chains and the scratch buffers): the per-substep bubble list, the cell
// chains and the walk over the 27 cells around a bubble, and the SPH kernel and its
// gradient.
#define_import_path phasefluid::iisph_neighbours
#import phasefluid::common::{p_pos, dims, cell_total, cell_size}
#import phasefluid::lattice::{to_grid, cell_index, in_grid}
#import phasefluid::subgrid_shared::{PI}

@group(3) @binding(14) var<storage, read_write> sub_head: array<atomic<u32>>;
@group(3) @binding(15) var<storage, read_write> sub_a: array<vec4<f32>>;
@group(3) @binding(16) var<storage, read_write> sub_b: array<vec4<f32>>;
@group(3) @binding(17) var<storage, read_write> sub_c: array<vec4<f32>>;

fn list_word() -> u32 {
    return 2u * cell_total();
}

// The bubble of thread k of a list pass (NOT_LISTED past the list).
const NOT_LISTED: u32 = 0xffffffffu;

fn listed(k: u32) -> u32 {
    if k >= atomicLoad(&sub_head[list_word()]) {
        return NOT_LISTED;
    }
    return atomicLoad(&sub_head[list_word() + 1u + k]);
}

// A chain longer than this is cut (it cannot happen while the heads are cleared; a guard
// against a loop if they were not)
const CHAIN_MAX: u32 = 512u;

fn bubble_cell(x: vec3<f32>) -> vec3<i32> {
    return clamp(vec3<i32>(floor(to_grid(x))), vec3<i32>(0), dims() - vec3<i32>(1));
}

// The chain word (sub_c's .w): the successor + 1 in the low 29 bits, and above
// them the axes along which walls or ice hold the bubble this substep (`free_axes`).
const CHAIN_BITS: u32 = 0x1fffffffu;

fn chain_next(j: u32) -> u32 {
    return bitcast<u32>(sub_c[j].w) & CHAIN_BITS;
}

// 1 along the axes bubble j can move along this substep, 0 where a wall or ice holds it: the
// pressure does not move it there, so its neighbours must make the room.
fn free_axes(j: u32) -> vec3<f32> {
    let held = bitcast<u32>(sub_c[j].w) >> 29u;
    let axis_held = (vec3<u32>(held) & vec3<u32>(1u, 2u, 4u)) != vec3<u32>(0u);
    return select(vec3<f32>(1.0), vec3<f32>(0.0), axis_held);
}

fn neighbour_cell(c: vec3<i32>, k: u32) -> vec3<i32> {
    return c + vec3<i32>(i32(k % 3u), i32((k / 3u) % 3u), i32(k / 9u)) - vec3<i32>(1);
}

// Cubic spline of support h (`kernel` in src/gas/subgrid.rs).
fn kernel_w(r: f32) -> f32 {
    let h = cell_size();
    let q = r / h;
    let sigma = 8.0 / (PI * h * h * h);
    if q >= 1.0 {
        return 0.0;
    }
    if q <= 0.5 {
        return sigma * (6.0 * q * q * q - 6.0 * q * q + 1.0);
    }
    let t = 1.0 - q;
    return 2.0 * sigma * t * t * t;
}

// The gradient at x_i of W(|x_i - x_j|), d = x_i - x_j (zero for parcels at one point).
fn grad_w(d: vec3<f32>) -> vec3<f32> {
    let h = cell_size();
    let r = length(d);
    let q = r / h;
    if q >= 1.0 || r <= 1e-6 * h {
        return vec3<f32>(0.0);
    }
    let sigma = 8.0 / (PI * h * h * h);
    var mag = sigma / h * (12.0 * q - 18.0 * q * q);
    if q > 0.5 {
        let t = 1.0 - q;
        mag = 6.0 * sigma / h * t * t;
    }
    return -mag * d / r;
}

// The bubbles within a cell's width of a point, found cell by cell over the 27 cells around
// its own (in a fixed order) and down each cell's ordered chain.
struct Walk {
    x: vec3<f32>,
    skip: u32,
    centre: vec3<i32>,
    k: u32,
    link: u32,
    guard: u32,
}

fn walk_around(i: u32) -> Walk {
    let x = p_pos[i].xyz;
    return Walk(x, i, bubble_cell(x), 0u, 0u, 0u);
}

// A neighbour of the walk's bubble: its index (NOT_LISTED once the walk is over) and its
// offset d = x_i - x_j.
struct Neighbour {
    j: u32,
    d: vec3<f32>,
}

fn next_neighbour(w: ptr<function, Walk>) -> Neighbour {
    let h2 = cell_size() * cell_size();
    var found = Neighbour(NOT_LISTED, vec3<f32>(0.0));
    loop {
        if (*w).link != 0u && (*w).guard < CHAIN_MAX {
            let j = (*w).link - 1u;
            (*w).link = chain_next(j);
            (*w).guard += 1u;
            let d = (*w).x - p_pos[j].xyz;
            if j != (*w).skip && dot(d, d) < h2 {
                found = Neighbour(j, d);
                break;
            }
            continue;
        }
        if (*w).k >= 27u {
            break;
        }
        let c = neighbour_cell((*w).centre, (*w).k);
        (*w).k += 1u;
        (*w).guard = 0u;
        (*w).link = 0u;
        if in_grid(c) {
            (*w).link = atomicLoad(&sub_head[2u * cell_index(c) + 1u]);
        }
    }
    return found;
}
