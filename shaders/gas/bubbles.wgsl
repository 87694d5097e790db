// The gas's once-per-frame stage: bubbles that reach free air burst (paper §5.1). Cells
// were classified by the frame's last sort (cell_flag: AIR holds no particle, GAS holds gas
// and nothing else). A flood fill from the free air through gas cells marks every bubble
// that touches it; the gas particles in marked cells are removed: their phase becomes
// PHASE_BURST, so they stay in their slots and the statistics count their mass, which is
// never lost.
//
// The fill runs on the GPU and repeats until nothing changes, with no readback: each round
// is three sweeps, one per axis, in which a thread walks a whole grid line forward and back
// and opens every run of gas cells that meets an open cell (so a convex bubble opens in one
// round); `burst_check` then zeroes the sweeps' indirect arguments when a round opened
// nothing, and the rounds left are empty dispatches. Marks only ever go from shut to open, so
// lines that race with one another can only open more, never undo.
#import phasefluid::common::{
    params, counters, p_pos, p_phase, cell_flag, cell_total, particle_count, dims, CELL_AIR,
    CELL_GAS, PHASE_GAS, PHASE_BURST, C_BURST_CHANGED, C_STAGES_RUN, PHASE_LIQUID, cell_weight,
    cell_size, gas_on, burst_gas, C_BUBBLES, C_BUBBLE_CELLS,
}
#import phasefluid::lattice::{
    cell_index, flag_at, to_grid, wall_open, unit, stencil, corner, clamp_to_walls,
}

@group(3) @binding(0) var<storage, read_write> args: array<u32>;
// 1: this gas cell is connected to free air (this frame's fill); after the burst, the bubble
// labels (bubble_*)
@group(3) @binding(8) var<storage, read_write> gas_open: array<u32>;

// The fill's indirect slot (ARGS_BURST in src/sim/gpu/buffers.rs).
const ARGS_BURST: u32 = 48u;

// Axis of this sweep (LAYER 1, 2, 3: x, y, z).
const AXIS: u32 = #{LAYER}u - 1u;

fn groups(n: u32) -> u32 {
    return (n + 63u) / 64u;
}

// Most lines of any axis: the sweeps' thread count.
fn max_lines() -> u32 {
    let n = params.dims.xyz;
    return max(n.y * n.z, max(n.x * n.z, n.x * n.y));
}

@compute @workgroup_size(64)
fn burst_clear(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x < cell_total() {
        gas_open[id.x] = 0u;
    }
}

@compute @workgroup_size(1)
fn burst_start() {
    atomicOr(&counters[C_STAGES_RUN], 1u << #{STAGE_BURST}u);
    atomicStore(&counters[C_BURST_CHANGED], 0u);
    args[ARGS_BURST] = groups(max_lines());
    args[ARGS_BURST + 1u] = 1u;
    args[ARGS_BURST + 2u] = 1u;
}

// Open: free air (an AIR cell, or outside an open wall) or a gas cell already marked.
fn is_open(c: vec3<i32>) -> bool {
    let f = flag_at(c);
    if f == CELL_AIR {
        return true;
    }
    return f == CELL_GAS && gas_open[cell_index(c)] != 0u;
}

// Grid lines along this sweep's axis, and the first cell (coordinate 0 on the axis) of line l.
fn line_count() -> u32 {
    let n = dims();
    return u32(n[(AXIS + 1u) % 3u] * n[(AXIS + 2u) % 3u]);
}

fn line_origin(l: u32) -> vec3<i32> {
    let n = dims();
    let b = (AXIS + 1u) % 3u;
    var c = vec3<i32>(0);
    c[b] = i32(l % u32(n[b]));
    c[(AXIS + 2u) % 3u] = i32(l / u32(n[b]));
    return c;
}

@compute @workgroup_size(64)
fn burst_sweep(@builtin(global_invocation_id) id: vec3<u32>) {
    let n = dims();
    let a = AXIS;
    if id.x >= line_count() {
        return;
    }
    let c = line_origin(id.x);
    var opened = 0u;
    for (var dir = 0; dir < 2; dir++) {
        let step = select(-1, 1, dir == 0);
        var k = select(n[a] - 1, 0, dir == 0);
        // the cell before the line's first: outside the domain
        var prev = c;
        prev[a] = k - step;
        var run = is_open(prev);
        for (var s = 0; s < n[a]; s++) {
            var x = c;
            x[a] = k;
            let f = cell_flag[cell_index(x)];
            if f == CELL_GAS {
                let i = cell_index(x);
                if run && gas_open[i] == 0u {
                    gas_open[i] = 1u;
                    opened += 1u;
                }
                run = run || gas_open[i] != 0u;
            } else {
                run = f == CELL_AIR;
            }
            k += step;
        }
    }
    if opened > 0u {
        atomicAdd(&counters[C_BURST_CHANGED], opened);
    }
}

// After each round: stop the fill when the round opened nothing.
@compute @workgroup_size(1)
fn burst_check() {
    if atomicLoad(&counters[C_BURST_CHANGED]) == 0u {
        args[ARGS_BURST] = 0u;
    }
    atomicStore(&counters[C_BURST_CHANGED], 0u);
}

// Gas particles in open cells burst; so does gas that ended in free air.
@compute @workgroup_size(64)
fn burst_remove(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= particle_count() || p_phase[i] != PHASE_GAS {
        return;
    }
    let g = to_grid(p_pos[i].xyz);
    let c = clamp(vec3<i32>(floor(g)), vec3<i32>(0), dims() - vec3<i32>(1));
    if !is_open(c) {
        return;
    }
    burst_gas(i);
}

// Largest move of one separation pass, in cells.
const SEPARATE_STEP: f32 = 0.25;

// Phase separation (MultiFLIP keeps "a smooth interface between different materials" by
// correcting positions each step, paper §3.1 after Boyd and Bridson 2012): a gas particle
// where the liquid's volume weight exceeds the gas's, or a liquid particle where the gas's
// exceeds the liquid's, is on the wrong side of the liquid-gas level set; it moves up the
// gradient of (own weight - other weight), by up to SEPARATE_STEP cells (less as it nears
// the interface), so that a bubble keeps its gas together instead of shedding it into the
// liquid it rises through. Weights are the frame's last splat (cell centres, trilinear).
// Particles on their own side, and every particle where only one phase is, do not move.
@compute @workgroup_size(64)
fn separate(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    // without gas the gas weights are not kept (FLAG_GAS), so nothing is to be separated
    if i >= particle_count() || !gas_on() {
        return;
    }
    let ph = p_phase[i];
    if ph != PHASE_GAS && ph != PHASE_LIQUID {
        return;
    }
    let gas = ph == PHASE_GAS;
    let g = to_grid(p_pos[i].xyz);
    let st = stencil(g - vec3<f32>(0.5));
    var own = 0.0;
    var other = 0.0;
    var grad = vec3<f32>(0.0);
    for (var k = 0u; k < 8u; k++) {
        let cw = corner(st, k, dims());
        let c = cell_index(vec3<i32>(cw.xyz));
        let wl = f32(max(atomicLoad(&cell_weight[c]), 0));
        let wg = f32(max(atomicLoad(&cell_weight[cell_total() + c]), 0));
        let d = select(wl - wg, wg - wl, gas);
        own += cw.w * select(wl, wg, gas);
        other += cw.w * select(wg, wl, gas);
        // derivative of the corner's trilinear weight along each axis
        let o = vec3<f32>(f32(k & 1u), f32((k >> 1u) & 1u), f32((k >> 2u) & 1u));
        let w1 = select(vec3<f32>(1.0) - st.frac, st.frac, o == vec3<f32>(1.0));
        let s = 2.0 * o - vec3<f32>(1.0);
        grad += d * vec3<f32>(s.x * w1.y * w1.z, w1.x * s.y * w1.z, w1.x * w1.y * s.z);
    }
    if own >= other || dot(grad, grad) <= 0.0 {
        return;
    }
    let step = SEPARATE_STEP * min(1.0, (other - own) / max(other + own, 1e-6));
    let gc = clamp_to_walls(g + step * normalize(grad));
    p_pos[i] = vec4<f32>(params.origin_h.xyz + gc * cell_size(), p_pos[i].w);
}

// The large bubbles that stay (the statistics' bubble count): after the burst, the closed gas
// cells are labelled by connected component (6-neighbours), each with the smallest index + 1
// of its cells, by the same line sweeps as the fill. A label only ever decreases, each sweep
// thread owns its grid line, so the labels converge to the same values whatever the order;
// burst_check stops the rounds when one changed nothing. A component that needs more rounds
// than are recorded (BURST_ROUNDS) is counted more than once.
@compute @workgroup_size(64)
fn bubble_init(@builtin(global_invocation_id) id: vec3<u32>) {
    let c = id.x;
    if c >= cell_total() {
        return;
    }
    let closed = cell_flag[c] == CELL_GAS && gas_open[c] == 0u;
    gas_open[c] = select(0u, c + 1u, closed);
    if c == 0u {
        atomicStore(&counters[C_BURST_CHANGED], 0u);
        args[ARGS_BURST] = groups(max_lines());
    }
}

@compute @workgroup_size(64)
fn bubble_sweep(@builtin(global_invocation_id) id: vec3<u32>) {
    let n = dims();
    let a = AXIS;
    if id.x >= line_count() {
        return;
    }
    let c = line_origin(id.x);
    var changed = 0u;
    for (var dir = 0; dir < 2; dir++) {
        let step = select(-1, 1, dir == 0);
        var k = select(n[a] - 1, 0, dir == 0);
        // the smallest label of the run of bubble cells so far along the line (0: none)
        var run = 0u;
        for (var s = 0; s < n[a]; s++) {
            var x = c;
            x[a] = k;
            let i = cell_index(x);
            let l = gas_open[i];
            if l == 0u {
                run = 0u;
            } else if run != 0u && run < l {
                gas_open[i] = run;
                changed += 1u;
            } else {
                run = l;
            }
            k += step;
        }
    }
    if changed > 0u {
        atomicAdd(&counters[C_BURST_CHANGED], changed);
    }
}

// A bubble is counted at the cell whose index gives its label.
@compute @workgroup_size(64)
fn bubble_count(@builtin(global_invocation_id) id: vec3<u32>) {
    let c = id.x;
    if c >= cell_total() || gas_open[c] == 0u {
        return;
    }
    atomicAdd(&counters[C_BUBBLE_CELLS], 1u);
    if gas_open[c] == c + 1u {
        atomicAdd(&counters[C_BUBBLES], 1u);
    }
}
