// Shared declarations for every phasefluid compute stage: parameter structs, the GPU state
// and counters, particle phases and cell flags, and the bind groups of the particle and grid
// buffers. The grid's indexing and stencils are in lattice.wgsl, its tiles in tiles.wgsl.
#define_import_path phasefluid::common

// Mirrors `GpuParams` in src/gpu/buffers.rs (written by the CPU once per frame).
struct Params {
    // nx, ny, nz, number of cells
    dims: vec4<u32>,
    // domain origin (world), cell size h
    origin_h: vec4<f32>,
    // gravity (m/s^2), frame time step (s)
    gravity_dt: vec4<f32>,
    // particle count, capacity, face count, spawn command count
    counts: vec4<u32>,
    // FLIP ratio alpha, CFL number, CG tolerance (relative residual), density-correction relax
    solver: vec4<f32>,
    // open-wall bitmask (-x,+x,-y,+y,-z,+z), max substeps, extrapolation layers, FLAG_ bits
    walls: vec4<u32>,
    // liquid density (kg/m^3), particle mass (kg), rest weight per cell, air temperature (K)
    material: vec4<f32>,
    // ice density / liquid density, FrozenIce slot + 1 (heat_transfer), gas density / liquid
    // density, -
    rigid: vec4<f32>,
    // relative residual at which each solve stops: pressure, density correction, heat, -
    tolerances: vec4<f32>,
}

// params.walls.w bits
const FLAG_KEEP_REAL_TIME: u32 = 1u;
// skip idle work: CG runs only over 64-cell blocks that hold unknowns
const FLAG_CULL: u32 = 2u;
// precondition the CG with the multigrid V-cycle (multigrid.wgsl), not Jacobi
const FLAG_MULTIGRID: u32 = 4u;
// the domain holds gas (src/sim/frame.rs): without it no kernel reads or clears the gas's
// accumulators, so a scene without gas does the work it did before the gas feature
const FLAG_GAS: u32 = 16u;

fn gas_on() -> bool {
    return (params.walls.w & FLAG_GAS) != 0u;
}

// Simulated seconds this frame advanced (less than frame_dt when substeps ran out).
fn frame_advanced() -> f32 {
    return params.gravity_dt.w - state.remaining;
}

// GPU-owned dynamic state; only control kernels write it.
struct State {
    dt: f32,
    remaining: f32,
    time: f32,
    is_active: u32,
    substep: u32,
    step: u32,
    cfl_clamped: u32,
    max_speed: f32,
    // CG scalars of the solve in progress
    rz: f32,
    bb: f32,
    rr: f32,
    alpha: f32,
    beta: f32,
    iters: u32,
    done: u32,
    // workgroups of the rigid-fluid coupling's reduction this substep (0: no dynamic ice in
    // the pressure solve; zeroed by every once-per-frame solve)
    couple_groups: u32,
    // per-frame solver statistics
    p_iters: u32,
    p_residual: f32,
    d_iters: u32,
    d_residual: f32,
    h_iters: u32,
    h_residual: f32,
    // the solve in progress: its tolerance, and the weight its coarse levels give the
    // diagonal's excess over the couplings (0.5 for a surface term, 1 for a volume term)
    tol: f32,
    mg_excess: f32,
}

const WG: u32 = 64u;

// counter slots (array<atomic<u32>>)
const C_MAX_SPEED: u32 = 0u;
const C_OUTFLOW: u32 = 1u;
const C_LIQUID: u32 = 2u;
const C_SOLID: u32 = 3u;
const C_GAS: u32 = 4u;
const C_OCCUPIED: u32 = 5u;
const C_REJECTED: u32 = 6u;
const C_FRONT: u32 = 7u; // largest liquid x - origin.x (float bits)
const C_SPAWN_CURSOR: u32 = 8u; // 8 per-command cursors follow
const C_T_MIN: u32 = 16u; // coldest particle this frame (float bits; T > 0 orders as u32)
const C_T_MAX: u32 = 17u; // hottest particle this frame
const C_OUTSIDE: u32 = 18u; // particles (not outflow) outside the domain box this frame
const C_CHECK_SEQ: u32 = 19u; // finite checks run this frame
const C_NONFINITE: u32 = 20u; // first check (1-based) that saw NaN/Inf; 0xffffffff: none
const C_STAT_T_MIN: u32 = 21u; // coldest particle after the frame (statistics)
const C_STAT_T_MAX: u32 = 22u; // hottest particle after the frame
const C_CG_BLOCKS: u32 = 23u; // active 64-cell blocks of the CG solve being set up
const C_CG_BLOCKS_SEEN: u32 = 24u; // most active blocks of any solve this frame
const C_STAGES_RUN: u32 = 25u; // bit s set: stage s (stats::STAGES) did work this frame
// Free-air cells of this substep's classification, and the pressure's reference cell when a
// closed box holds no free air (the Neumann problem is singular): the lowest gas cell, or the
// lowest liquid cell where there is no gas, stored as its `pin_key`
const C_AIR_CELLS: u32 = 26u;
const C_PIN_CELL: u32 = 27u;
// cells the flood fill of the bursting (gas/bubbles.wgsl) opened in its last sweep
const C_BURST_CHANGED: u32 = 28u;
// burst gas particles (statistics, counted each frame)
const C_BURST: u32 = 29u;
// The gas's release books (gas/release.wgsl), in units of a gas particle's mass / 65536:
// seed-pool slots used; then cumulative (lo, hi) pairs of air and vapour released by the
// liquid, and of air and vapour seeded into gas particles; then this frame's pending air and
// vapour in the cells; evaporated particles and boiling particles this frame.
const C_SEEDED: u32 = 30u;
const C_REL_AIR: u32 = 31u;
const C_REL_VAP: u32 = 33u;
const C_SEED_AIR: u32 = 35u;
const C_SEED_VAP: u32 = 37u;
const C_PEND_AIR: u32 = 39u;
const C_PEND_VAP: u32 = 41u;
const C_EVAPORATED: u32 = 43u;
const C_BOILING: u32 = 44u;
// Seeded gas that burst gives its slot back to the pool (C_FREE_TOP: the free slots below the
// pool's high-water mark C_SEEDED): the burst gas is then booked here, cumulative: particles, air and vapour (units,
// lo/hi pairs); and seeding events in all.
const C_FREE_TOP: u32 = 45u;
const C_GONE: u32 = 46u;
const C_GONE_AIR: u32 = 47u;
const C_GONE_VAP: u32 = 49u;
const C_SEEDS: u32 = 51u;
// Large bubbles after the burst (gas/bubbles.wgsl bubble_*): closed components of gas cells,
// and the gas cells in them; the statistics read them and zero them.
const C_BUBBLES: u32 = 52u;
const C_BUBBLE_CELLS: u32 = 53u;
// Condensation (gas/condense.wgsl), cumulative: vapour of gas particles condensed back into
// the liquid, and air given back to the cells by gas particles whose vapour had all condensed
// (units, lo/hi pairs); those particles (their slots went back to the pool, as burst ones
// do); vapour waiting in the cells (not yet seeded) that condensed (units, lo/hi).
const C_COND_VAP: u32 = 54u;
const C_RET_AIR: u32 = 56u;
const C_COLLAPSED: u32 = 58u;
const C_COND_PEND: u32 = 59u;
// Sub-grid bubbles that moved this frame (gas/subgrid.wgsl subgrid_mode, before they switch
// or burst), the sum of their slip against the liquid along -g, and of their rise velocity
// (i32 sums in units of 0.1 mm/s); the statistics read them and zero them.
const C_SUBGRID: u32 = 61u;
const C_SUBGRID_SLIP: u32 = 62u;
const C_SUBGRID_RISE: u32 = 63u;
// The reaction of the penetration prevention on each dynamic body (advect_particles
// keep_out_of_ice): per body slot b, at C_ICE_PUSH + 6 b, the velocity the liquid it touched
// gained, summed over those particles (linear, then its moment about the body's centre), in
// fixed point (ICE_PUSH_SCALE per m/s and particle mass); the next substep's measure
// (rigid_bodies.wgsl) takes it from the body and zeroes it.
const C_ICE_PUSH: u32 = 64u;
const ICE_PUSH_SCALE: f32 = 4096.0;
// Tiles the grid passes of this substep work on (after the ice bodies' slots; see grid_tile)
const C_GRID_TILES: u32 = #{COUNTER_VEC4S}u * 4u - 16u;
// most tiles any substep of this frame listed (statistics)
const C_GRID_TILES_SEEN: u32 = C_GRID_TILES + 1u;
// the multigrid's live tiles of each level of the solve being set up (multigrid.wgsl
// mark_live), the last 12 words
const C_MG_LIVE: u32 = #{COUNTER_VEC4S}u * 4u - 12u;

// Add x to the 64-bit counter (lo, hi) at counters[c], counters[c + 1].
fn add64(c: u32, x: u32) {
    let old = atomicAdd(&counters[c], x);
    if old + x < old {
        atomicAdd(&counters[c + 1u], 1u);
    }
}

// particle phases
const PHASE_LIQUID: u32 = 0u;
const PHASE_SOLID: u32 = 1u;
const PHASE_GAS: u32 = 2u;
// a sub-grid bubble (gas/subgrid.wgsl, paper §5.3): gas that the grid does not see; it moves
// by its own buoyancy and drag, and gives the drag's reaction to the liquid
const PHASE_BUBBLE: u32 = 3u;
// gas of a bubble that burst at the surface: kept in its slot, counted, never simulated
const PHASE_BURST: u32 = 14u;
const PHASE_OUTFLOW: u32 = 15u;
// liquid whose whole mass became vapour (gas/release.wgsl): kept in its slot, counted
const PHASE_EVAPORATED: u32 = 16u;
// a slot of the seed pool not yet holding a gas particle
const PHASE_FREE: u32 = 17u;

// A particle that left the simulation (through an open wall, as burst gas or as vapour), or
// a free slot.
fn removed(i: u32) -> bool {
    return p_phase[i] >= PHASE_BURST;
}

// Not part of the grid's transfers: removed, or a sub-grid bubble (gas/subgrid.wgsl), which
// the sort, the splats and the position correction leave out.
fn off_grid(i: u32) -> bool {
    let ph = p_phase[i];
    return ph >= PHASE_BURST || ph == PHASE_BUBBLE;
}

// Gas particle i leaves at the surface (gas/bubbles.wgsl, gas/subgrid.wgsl): gas that was
// not seeded stays in its slot as PHASE_BURST, counted; seeded gas (gas/release.wgsl; its
// books as phasefluid::boiling lays them out: air units in z, 2 + vapour units in w) is
// booked and gives its slot back to the seed pool.
fn burst_gas(i: u32) {
    let books = p_gas[i];
    if books.w < 2.0 {
        p_phase[i] = PHASE_BURST;
        return;
    }
    add64(C_GONE_AIR, u32(books.z));
    add64(C_GONE_VAP, u32(books.w - 2.0));
    atomicAdd(&counters[C_GONE], 1u);
    p_phase[i] = PHASE_FREE;
    p_gas[i] = vec4<f32>(0.0);
    atomicAdd(&counters[C_FREE_TOP], 1u);
}

// The PCG hash (O'Neill 2014, as Jarzynski and Olano 2020 give it for GPUs): one u32 to a
// well-mixed u32, for per-particle and per-cell draws that repeat run to run.
fn hash(x: u32) -> u32 {
    var h = x * 747796405u + 2891336453u;
    h = ((h >> ((h >> 28u) + 4u)) ^ h) * 277803737u;
    return (h >> 22u) ^ h;
}

// Gas, on the grid (a large bubble's) or sub-grid.
fn is_gas(i: u32) -> bool {
    let ph = p_phase[i];
    return ph == PHASE_GAS || ph == PHASE_BUBBLE;
}

// cell flags
const CELL_AIR: u32 = 0u;
const CELL_LIQUID: u32 = 1u;
const CELL_SOLID: u32 = 2u;
// transient flags of `classify` (transfer_p2g): a cell holding only dynamic ice, before and
// after the test for an air neighbour; `classify_resolve` turns them into AIR or LIQUID
const CELL_ICE_ONLY: u32 = 3u;
const CELL_ICE_EXPOSED: u32 = 4u;
const CELL_ICE_INNER: u32 = 5u;
// cell_solid counts static ice in its low 16 bits and dynamic ice in its high 16 (sort count)
const DYNAMIC_ICE_UNIT: u32 = 65536u;
// a cell holding gas particles and nothing else: inside a bubble (the gas is a phase of the
// pressure solve, at the gas density; free air is AIR, p = 0)
const CELL_GAS: u32 = 6u;

// Liquid or gas: an unknown of the pressure solve.
fn is_fluid(flag: u32) -> bool {
    return flag == CELL_LIQUID || flag == CELL_GAS;
}

// Gas density over liquid density (MultiFLIP's density ratio).
fn gas_ratio() -> f32 {
    return params.rigid.z;
}

// face_acc holds 4 accumulators per face (see transfer_p2g): water momentum, water weight,
// dynamic-ice volume weight, and the slot + 1 of the dynamic body that touches the face;
// after them, 2 per face for the gas (momentum, weight; `gas_acc`). The heat splat reuses it
// (free after the frame's transfers) as 5 accumulators per cell.
const FACE_ACC: u32 = 4u;

// First of face f's two gas accumulators in face_acc (momentum, then weight).
fn gas_acc(f: u32) -> u32 {
    return FACE_ACC * params.counts.z + 2u * f;
}

// Fixed-point scale of the deterministic particle-to-grid atomics: 2^16. A face receives at
// most ~64 contributions of weight <= 1, so |v| up to 512 m/s fits in an i32.
const FIXED_SCALE: f32 = 65536.0;

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read_write> state: State;
@group(0) @binding(2) var<storage, read_write> counters: array<atomic<u32>>;
// Uniform views of `state` and `counters` (the same buffers, `<name>_u`), for kernels that
// only read them: a view is not a storage binding, so it does not count against WebGPU's 8
// storage buffers per stage. A kernel binds a buffer or its view, never both (a buffer may
// not be writable storage and uniform in one dispatch; the layout reflection refuses it).
@group(0) @binding(3) var<uniform> state_u: State;
@group(0) @binding(4) var<uniform> counters_u: array<vec4<u32>, #{COUNTER_VEC4S}>;

// Counter c, read through the uniform view.
fn counter_u(c: u32) -> u32 {
    return counters_u[c / 4u][c % 4u];
}

@group(1) @binding(0) var<storage, read_write> p_pos: array<vec4<f32>>;
@group(1) @binding(1) var<storage, read_write> p_vel: array<vec4<f32>>;
@group(1) @binding(2) var<storage, read_write> p_temp: array<f32>;
@group(1) @binding(3) var<storage, read_write> p_phase: array<u32>;
// The gas's per-particle books (gas/release.wgsl): for matter, (dissolved air kg, vapour
// taken kg, stored boiling heat J, 1 once seen); for seeded gas, (air kg, vapour kg, 0, 2).
@group(1) @binding(5) var<storage, read_write> p_gas: array<vec4<f32>>;
// The counting sort's output, one buffer: each cell's first slot at [0, cells] (cell c's
// particles at slots start(c) .. start(c + 1)), then the particle indices in cell order.
@group(1) @binding(4) var<storage, read_write> sorting: array<u32>;

// MAC faces: all u faces, then v, then w, in one array.
@group(2) @binding(0) var<storage, read_write> face_vel: array<f32>;
@group(2) @binding(1) var<storage, read_write> face_old: array<f32>;
@group(2) @binding(2) var<storage, read_write> face_acc: array<atomic<i32>>;
@group(2) @binding(3) var<storage, read_write> face_valid: array<u32>;
// particles per cell at [c], gas particles among them at [cells + c]
@group(2) @binding(4) var<storage, read_write> cell_count: array<atomic<u32>>;
@group(2) @binding(6) var<storage, read_write> cell_flag: array<u32>;
// volume weight at cell centres: liquid and ice at [c], gas at [cells + c] (fixed point)
@group(2) @binding(7) var<storage, read_write> cell_weight: array<atomic<i32>>;
// CG vectors, shared by every symmetric 7-point solve (pressure, density correction, heat)
@group(2) @binding(8) var<storage, read_write> cg_a: array<vec4<f32>>;
@group(2) @binding(9) var<storage, read_write> cg_b: array<f32>;
@group(2) @binding(10) var<storage, read_write> cg_x: array<f32>;
@group(2) @binding(11) var<storage, read_write> cg_r: array<f32>;
@group(2) @binding(12) var<storage, read_write> cg_z: array<f32>;
@group(2) @binding(13) var<storage, read_write> cg_p: array<f32>;
@group(2) @binding(14) var<storage, read_write> cg_q: array<f32>;
@group(2) @binding(15) var<storage, read_write> partials: array<vec4<f32>>;
// The multigrid preconditioner's coarse levels 1.. (level 0 is the CG's own cg_a, cg_r as
// right-hand side, cg_z as solution, cg_q as residual), laid end to end (level_offset):
// operator, right-hand side, solution, residual.
@group(2) @binding(20) var<storage, read_write> mg_a: array<vec4<f32>>;
@group(2) @binding(21) var<storage, read_write> mg_b: array<f32>;
@group(2) @binding(22) var<storage, read_write> mg_x: array<f32>;
@group(2) @binding(23) var<storage, read_write> mg_r: array<f32>;
// solid particles per cell (static ice makes a cell SOLID for the flow)
@group(2) @binding(16) var<storage, read_write> cell_solid: array<atomic<u32>>;
// heat solve: (temperature, conductivity, rho*c, kind) per cell
@group(2) @binding(17) var<storage, read_write> heat_cell: array<vec4<f32>>;
// Liquid share of each MAC face, 1 - phi (1 in pure liquid, 0 inside dynamic ice): the
// weight of the face in the pressure operator (Batty et al. 2007). phi is the dynamic ice's
// share of the particle volume splatted onto the face.
@group(2) @binding(18) var<storage, read_write> face_beta: array<f32>;

// Thermal constants, mirrors `GpuThermal` in src/gpu/buffers.rs. Bound (group 3) only by the
// kernels dispatched directly: spawning, heat, statistics.
struct Thermal {
    // liquid: k (W/m/K), rho*c (J/m^3/K), c (J/kg/K), density
    liquid: vec4<f32>,
    // solid (ice): k, rho*c, c, density
    solid: vec4<f32>,
    // melting point (K), latent heat L_f (J/kg), air k, dt * thermal_time_scale
    phase: vec4<f32>,
    // reference temperature of the fixed-point splat, emitter count, kernel radius (cells),
    // PIC/FLIP alpha of the heat update
    misc: vec4<f32>,
    // sub-cell relaxation rate (1/s of heat time: heat_subcell_rate * a_liquid / h^2),
    // sharpening on (1) or off (0), thermal buoyancy's law (0 off, 1 water, 2 linear) and
    // linear expansion (1/K) (heat/buoyancy.wgsl)
    subcell: vec4<f32>,
}

@group(3) @binding(4) var<uniform> thermal: Thermal;

// Latent heat per unit mass (J/kg) rides in the velocity's w component.
fn latent_of(i: u32) -> f32 {
    return p_vel[i].w;
}

fn dims() -> vec3<i32> {
    return vec3<i32>(params.dims.xyz);
}

fn cell_total() -> u32 {
    return params.dims.w;
}

// The pressure's reference cell is held at p = 0, so the operator's smallest eigenvalue is the
// capacity of that one cell: about its faces' weight over the cell count. A gas cell's faces
// weigh 1/rho_gas, a liquid cell's 1/rho_liquid, so pinning gas keeps the sealed tank's
// condition number about 1000 times lower at 1000:1 (in f32, a liquid pin broke the CG down
// at 32^3). Keys order gas cells before liquid ones; the atomicMin of keys picks the cell.
fn pin_key(c: u32, gas: bool) -> u32 {
    return select(cell_total() + c, c, gas);
}

fn pin_of_key(key: u32) -> u32 {
    if key == 0xffffffffu {
        return key;
    }
    return key % cell_total();
}

fn cell_size() -> f32 {
    return params.origin_h.w;
}

fn particle_count() -> u32 {
    return params.counts.x;
}
