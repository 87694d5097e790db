// Stage 1: counting sort of particles by cell. `count` builds per-cell counts, `scan` turns
// them into start offsets (one workgroup), `scatter` writes particle indices in cell order.
#import phasefluid::common::{
    params, counters, p_pos, p_phase, sorting, cell_count, cell_start, cell_weight, cell_flag, face_acc, cell_solid,
    dynamic_ice, off_grid, gas_on, gas_acc,
    to_grid, dims, cell_index, cell_total, particle_count, FACE_ACC, PHASE_SOLID, PHASE_GAS,
    DYNAMIC_ICE_UNIT, C_AIR_CELLS, C_PIN_CELL,
}

fn particle_cell(i: u32) -> u32 {
    let g = to_grid(p_pos[i].xyz);
    let c = clamp(vec3<i32>(floor(g)), vec3<i32>(0), dims() - vec3<i32>(1));
    return cell_index(c);
}

// Zero the per-cell counters and the particle-to-grid accumulators.
@compute @workgroup_size(64)
fn clear(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i < cell_total() {
        atomicStore(&cell_count[i], 0u);
        atomicStore(&cell_weight[i], 0);
        atomicStore(&cell_solid[i], 0u);
        if gas_on() {
            atomicStore(&cell_count[cell_total() + i], 0u);
            atomicStore(&cell_weight[cell_total() + i], 0);
        }
    }
    if i == 0u {
        // the classification that follows counts these afresh
        atomicStore(&counters[C_AIR_CELLS], 0u);
        atomicStore(&counters[C_PIN_CELL], 0xffffffffu);
    }
    if i < params.counts.z {
        for (var k = 0u; k < FACE_ACC; k++) {
            atomicStore(&face_acc[FACE_ACC * i + k], 0);
        }
        if gas_on() {
            atomicStore(&face_acc[gas_acc(i)], 0);
            atomicStore(&face_acc[gas_acc(i) + 1u], 0);
        }
    }
}

@compute @workgroup_size(64)
fn count(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= particle_count() || off_grid(i) {
        return;
    }
    let c = particle_cell(i);
    atomicAdd(&cell_count[c], 1u);
    if p_phase[i] == PHASE_GAS {
        atomicAdd(&cell_count[cell_total() + c], 1u);
    }
    if p_phase[i] == PHASE_SOLID {
        // static ice blocks the flow; dynamic ice is part of it (counted apart, for classify)
        atomicAdd(&cell_solid[c], select(1u, DYNAMIC_ICE_UNIT, dynamic_ice(i)));
    }
}

// The position correction's count: dynamic ice is a wall there too, so over-dense liquid is
// spread away from the ice rather than into it.
@compute @workgroup_size(64)
fn count_frame(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= particle_count() || off_grid(i) {
        return;
    }
    let c = particle_cell(i);
    atomicAdd(&cell_count[c], 1u);
    if p_phase[i] == PHASE_GAS {
        atomicAdd(&cell_count[cell_total() + c], 1u);
    }
    if p_phase[i] == PHASE_SOLID {
        atomicAdd(&cell_solid[c], 1u);
    }
}

const SCAN_WG: u32 = 256u;
var<workgroup> chunk_sums: array<u32, 256>;

// Exclusive prefix sum of cell counts into the cell starts (cells + 1 of them), by one workgroup:
// each thread sums a contiguous chunk, the chunk sums are scanned in shared memory.
@compute @workgroup_size(256)
fn scan(@builtin(local_invocation_id) lid: vec3<u32>) {
    let n = cell_total();
    let per = (n + SCAN_WG - 1u) / SCAN_WG;
    let begin = min(lid.x * per, n);
    let end = min(begin + per, n);
    var s = 0u;
    for (var i = begin; i < end; i++) {
        s += atomicLoad(&cell_count[i]);
    }
    chunk_sums[lid.x] = s;
    workgroupBarrier();
    // Hillis-Steele inclusive scan of the 256 chunk sums
    for (var off = 1u; off < SCAN_WG; off = off << 1u) {
        var v = 0u;
        if lid.x >= off {
            v = chunk_sums[lid.x - off];
        }
        workgroupBarrier();
        chunk_sums[lid.x] += v;
        workgroupBarrier();
    }
    var run = chunk_sums[lid.x] - s;
    for (var i = begin; i < end; i++) {
        sorting[i] = run;
        run += atomicLoad(&cell_count[i]);
    }
    if lid.x == SCAN_WG - 1u {
        sorting[n] = chunk_sums[SCAN_WG - 1u];
    }
}

// Scatter particle indices into cell order; cell_count is reused as the per-cell cursor.
@compute @workgroup_size(64)
fn scatter(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= particle_count() || off_grid(i) {
        return;
    }
    let c = particle_cell(i);
    let slot = atomicSub(&cell_count[c], 1u) - 1u;
    sorting[cell_total() + 1u + cell_start(c) + slot] = i;
}

// After scatter the counters are zero; restore them from the start offsets.
@compute @workgroup_size(64)
fn recount(@builtin(global_invocation_id) id: vec3<u32>) {
    let c = id.x;
    if c >= cell_total() {
        return;
    }
    atomicStore(&cell_count[c], cell_start(c + 1u) - cell_start(c));
}
