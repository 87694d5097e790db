//! GPU mirrors of the WGSL structs, and the render-world buffers of one domain.

use bevy::{
    prelude::*,
    render::{render_resource::*, renderer::RenderDevice},
};
use bytemuck::{Pod, Zeroable};
use wgpu::{QuerySet, QuerySetDescriptor, QueryType};

/// Mirrors `Params` in `shaders/core/common.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct GpuParams {
    /// nx, ny, nz, cells
    pub dims: [u32; 4],
    /// origin, h
    pub origin_h: [f32; 4],
    /// gravity, frame dt
    pub gravity_dt: [f32; 4],
    /// particles, capacity, faces, spawn commands
    pub counts: [u32; 4],
    /// flip alpha, cfl, cg tolerance, density relaxation
    pub solver: [f32; 4],
    /// open walls, max substeps, extrapolation layers, flags
    pub walls: [u32; 4],
    /// liquid density, particle mass, rest weight, air temperature
    pub material: [f32; 4],
    /// ice density / liquid density, FrozenIce slot + 1, gas density / liquid density, -
    pub rigid: [f32; 4],
    /// relative residual at which each solve stops: pressure, density, heat, -
    pub tolerances: [f32; 4],
}

/// Mirrors `Body` in `shaders/core/bodies.wgsl`: one ice body's state.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct GpuBody {
    /// centre of mass (m), mass (kg)
    pub com: [f32; 4],
    /// linear velocity (m/s), kind (0 free, 1 fixed, 2 dynamic)
    pub vel: [f32; 4],
    /// angular velocity (rad/s), particle count
    pub omega: [f32; 4],
    /// orientation quaternion (x, y, z, w)
    pub rot: [f32; 4],
    /// wall push-back of the last step, -
    pub shift: [f32; 4],
    /// inverse inertia (xx, yy, zz), inverse mass: written by the GPU
    pub inv_a: [f32; 4],
    /// inverse inertia (xy, xz, yz), -
    pub inv_b: [f32; 4],
    /// the coupling's response to the CG direction, linear part
    pub y_lin: [f32; 4],
    /// the coupling's response to the CG direction, angular part
    pub y_ang: [f32; 4],
    /// particle bounding box minimum, relative to the centre of mass (m)
    pub lo: [f32; 4],
    /// particle bounding box maximum, relative to the centre of mass (m)
    pub hi: [f32; 4],
    /// the coupling's workgroups: first, count, tile box min and extent (10 bits per axis)
    pub tiles: [u32; 4],
}

impl GpuBody {
    /// A new body at rest, unrotated, centred at `center`: fixed or dynamic.
    pub fn at_rest(center: bevy::math::Vec3, dynamic: bool) -> Self {
        Self {
            com: [center.x, center.y, center.z, 0.0],
            vel: [0.0, 0.0, 0.0, if dynamic { 2.0 } else { 1.0 }],
            rot: [0.0, 0.0, 0.0, 1.0],
            ..Self::default()
        }
    }
}

/// Most ice bodies per domain.
pub const MAX_BODIES: usize = 16;

/// Mirrors `Spawn` in `shaders/core/spawn_particles.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct GpuSpawn {
    /// first lattice point or box min; temperature
    pub a: [f32; 4],
    /// random box max, or sphere centre (lattice units or world) and radius² / radius
    pub b: [f32; 4],
    /// velocity; spacing
    pub vel: [f32; 4],
    /// shape, base slot, max count, dispatch offset
    pub info: [u32; 4],
    /// lattice dims, seed
    pub lat: [u32; 4],
    /// phase (0 liquid, 1 solid, 2 gas), ice body slot + 1 (0: none), first mask word, lattice
    /// jitter (f32 bits)
    pub extra: [u32; 4],
}

/// Mirrors `Thermal` in `shaders/core/common.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct GpuThermal {
    /// liquid k, ρc, c, ρ
    pub liquid: [f32; 4],
    /// solid k, ρc, c, ρ
    pub solid: [f32; 4],
    /// melting point, latent heat, air k, heat time step
    pub phase: [f32; 4],
    /// splat reference temperature, emitter count, kernel radius, heat PIC/FLIP α
    pub misc: [f32; 4],
    /// sub-cell relaxation rate (1/s: `heat_subcell_rate` · a_liquid / h²), sharpening
    /// (1 on, 0 off), thermal buoyancy's law and coefficient (`ThermalBuoyancy::gpu`)
    pub subcell: [f32; 4],
}

/// Mirrors `Emitter` in `shaders/heat/heat_shared.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct GpuEmitter {
    /// box min or sphere centre; temperature (K) or power density (W/m³)
    pub a: [f32; 4],
    /// box max or (radius, ..)
    pub b: [f32; 4],
    /// shape (0 box, 1 sphere, 2 wall), mode (0 temperature, 1 power), wall side, enabled
    pub info: [u32; 4],
}

/// Most heat emitters per domain.
pub const MAX_EMITTERS: usize = 16;

impl GpuSpawn {
    /// Threads the spawn dispatch needs for this command.
    pub fn threads(&self) -> u32 {
        self.lat[0] * self.lat[1] * self.lat[2]
    }
    /// Particles this command writes.
    pub fn count(&self) -> u32 {
        self.info[2]
    }
}

/// Most spawn commands per frame (one spawn cursor each).
pub const MAX_SPAWNS_PER_FRAME: usize = 8;

/// Words of mesh bit masks one frame's spawns may carry: each mask word, then the number of
/// set bits before it (so a point's particle slot is its rank, the same on every run). They
/// follow the commands in the spawn buffer, 12 per record (in a record's `info`, `lat` and `extra`, which are u32, so
/// no bit pattern passes through a float); see `mask_word` in `spawn_particles.wgsl`.
pub const MAX_MASK_WORDS: u32 = 1 << 16;

/// Mask words per spawn record.
pub const MASK_WORDS_PER_RECORD: u32 = 12;

/// A spawn command and, for a mesh, its lattice bit mask (x fastest, then y, then z).
#[derive(Clone, Debug)]
pub struct SpawnCmd {
    /// The command as the GPU reads it.
    pub gpu: GpuSpawn,
    /// Lattice points to fill (`SHAPE_MASK`), one bit each.
    pub mask: Option<std::sync::Arc<[u32]>>,
}

impl From<GpuSpawn> for SpawnCmd {
    fn from(gpu: GpuSpawn) -> Self {
        Self { gpu, mask: None }
    }
}

/// The spawn buffer's image of `masks` laid end to end from record `MAX_SPAWNS_PER_FRAME`:
/// 12 mask words in the u32 fields of each record.
pub fn mask_records(words: &[u32]) -> Vec<GpuSpawn> {
    words
        .chunks(MASK_WORDS_PER_RECORD as usize)
        .map(|w| {
            let mut u = [0u32; 12];
            u[..w.len()].copy_from_slice(w);
            GpuSpawn {
                a: [0.0; 4],
                b: [0.0; 4],
                vel: [0.0; 4],
                info: [u[0], u[1], u[2], u[3]],
                lat: [u[4], u[5], u[6], u[7]],
                extra: [u[8], u[9], u[10], u[11]],
            }
        })
        .collect()
}

/// Slots of the indirect-argument buffer (u32 offsets, 3 per slot); see `control.wgsl`.
pub const ARGS_PARTICLES: u64 = 0;
/// Cell-sized dispatches.
pub const ARGS_CELLS: u64 = 3;
/// Face-sized dispatches.
pub const ARGS_FACES: u64 = 6;
/// Single-workgroup dispatches.
pub const ARGS_ONE: u64 = 9;
/// Cell-sized CG dispatches, zeroed on convergence.
pub const ARGS_CG: u64 = 12;
/// Slot of the rigid-fluid coupling's reduction (one workgroup per body and tile).
pub const ARGS_BODY: u64 = 15;
/// Slot of the bursting flood fill's sweeps (`ARGS_BURST` in gas/bubbles.wgsl), zeroed once
/// a round opens nothing.
pub const ARGS_BURST: u64 = crate::solver::multigrid::ARGS_MG_TAIL + 3;
/// One thread per 4×4×4 tile (the grid tiles' marking and listing).
pub const ARGS_TILES: u64 = ARGS_BURST + 3;
/// One workgroup per grid tile this substep lists (`grid_tile` in tiles.wgsl): the per-cell
/// and per-face passes of the substep.
pub const ARGS_GRID: u64 = ARGS_TILES + 3;
/// The last substep's grid tiles (the sort clears them).
pub const ARGS_CLEAR: u64 = ARGS_GRID + 3;
/// The once-a-frame stages' grid tiles: the last active substep's (`end_args` in
/// control.wgsl; an idle substep zeroes `ARGS_GRID` but leaves the list).
pub const ARGS_END: u64 = ARGS_CLEAR + 3;
/// One thread per sub-grid bubble this substep (`ARGS_BUBBLES` in gas/iisph.wgsl): the
/// IISPH passes.
pub const ARGS_BUBBLES: u64 = ARGS_END + 3;
const ARGS_WORDS: u64 = ARGS_BUBBLES + 3;

/// Byte offset of an indirect slot.
pub fn args_offset(slot: u64) -> u64 {
    slot * 4
}

/// Buffers of one domain in the render world.
pub struct FluidBuffers {
    /// Uniform parameters.
    pub params: Buffer,
    /// Indirect dispatch arguments.
    pub args: Buffer,
    /// Spawn commands of the current frame.
    pub spawns: Buffer,
    /// Thermal constants (uniform).
    pub thermal: Buffer,
    /// Heat emitters.
    pub emitters: Buffer,
    /// Dissolved-gas and boiling constants (uniform; the gas feature writes it).
    pub boiling: Buffer,
    /// Sub-grid bubble constants (uniform; the gas feature writes it).
    pub subgrid: Buffer,
    /// Timestamp queries, their resolve target, and how many there are.
    pub timestamps: Option<(QuerySet, Buffer, u32)>,
    /// Every buffer by the name of the WGSL variable it binds to (the two read-back buffers,
    /// `stats_out` and `dump_out`, belong to the main world and are not here).
    pub slots: Vec<(&'static str, Buffer)>,
    /// Particle capacity.
    pub capacity: u32,
    /// Cells.
    pub cells: u32,
    /// 4x4x4 tiles of the CG.
    pub tiles: u32,
    /// Particle positions (for renderers).
    pub pos: Buffer,
    /// Particle velocities (for renderers).
    pub vel: Buffer,
    /// Particle phases (for renderers).
    pub phase: Buffer,
    /// Particle temperatures, K (for renderers).
    pub temp: Buffer,
    /// MAC faces.
    pub faces: u32,
    /// Ice body states.
    pub bodies: Buffer,
}

/// Words of the GPU counters buffer (`counters`, `C_*` in common.wgsl; its uniform view
/// `counters_u` holds as many, as `COUNTER_VEC4S` vec4s).
/// Then 4 words for the grid passes' tile count (`C_GRID_TILES`), and the last 12 for the
/// multigrid's live tiles per level (`C_MG_LIVE`).
pub const COUNTER_WORDS: u64 = 64 + 6 * MAX_BODIES as u64 + 4 + 12;

/// A storage buffer that some kernels read through a uniform view.
fn viewed(device: &RenderDevice, label: &str, size: u64) -> Buffer {
    device.create_buffer(&BufferDescriptor {
        label: Some(label),
        size: size.max(16),
        usage: BufferUsages::STORAGE
            | BufferUsages::UNIFORM
            | BufferUsages::COPY_DST
            | BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    })
}

fn storage(device: &RenderDevice, label: &str, size: u64) -> Buffer {
    device.create_buffer(&BufferDescriptor {
        label: Some(label),
        size: size.max(16),
        usage: BufferUsages::STORAGE | BufferUsages::COPY_DST | BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    })
}

impl FluidBuffers {
    /// Allocate every buffer for `params` (which fixes the grid and the capacity).
    /// `timestamps`: the number of timestamp queries of a frame (`None`: not timed).
    pub fn new(device: &RenderDevice, params: &GpuParams, timestamps: Option<u32>) -> Self {
        let cells = params.dims[3] as u64;
        let faces = params.counts[2] as u64;
        let cap = params.counts[1] as u64;
        let groups_p = cap.div_ceil(64);
        let groups_c = cells.div_ceil(64);
        let has_subgrid = params.walls[3] & crate::sim::FLAG_SUBGRID != 0;
        // the CG's 4x4x4 tiles (tile_count in tiles.wgsl)
        let tiles = params.dims[..3]
            .iter()
            .map(|&n| (n as u64).div_ceil(4))
            .product::<u64>();
        let coarse = crate::solver::multigrid::coarse_cells([
            params.dims[0],
            params.dims[1],
            params.dims[2],
        ]);
        let uniform = device.create_buffer(&BufferDescriptor {
            label: Some("phasefluid/params"),
            size: std::mem::size_of::<GpuParams>() as u64,
            usage: BufferUsages::UNIFORM | BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        // both also read through uniform views (`state_u`, `counters_u` in common.wgsl)
        let state = viewed(device, "phasefluid/state", 128);
        let counters = viewed(device, "phasefluid/counters", 4 * COUNTER_WORDS);
        let pos = storage(device, "phasefluid/p_pos", 16 * cap);
        let vel = storage(device, "phasefluid/p_vel", 16 * cap);
        let temp = storage(device, "phasefluid/p_temp", 4 * cap);
        let phase = storage(device, "phasefluid/p_phase", 4 * cap);
        // dissolved air, vapour taken, stored boiling heat, seen (liquid); air, vapour (gas)
        let p_gas = storage(device, "phasefluid/p_gas", 16 * cap);
        let boiling = device.create_buffer(&BufferDescriptor {
            label: Some("phasefluid/boiling"),
            size: std::mem::size_of::<crate::gas::boiling::GpuBoiling>() as u64,
            usage: BufferUsages::UNIFORM | BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let subgrid = device.create_buffer(&BufferDescriptor {
            label: Some("phasefluid/subgrid"),
            size: std::mem::size_of::<crate::gas::subgrid::GpuSubgrid>() as u64,
            usage: BufferUsages::UNIFORM | BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        // the counting sort: cell starts (cells + 1), then the particles in cell order
        let sorting = storage(device, "phasefluid/sorting", 4 * (cells + 1 + cap));
        let grid: Vec<(&str, Buffer)> = [
            ("face_vel", 4 * faces),
            ("face_old", 4 * faces),
            // 4 accumulators per face (FACE_ACC in common.wgsl), then 2 per face for the gas,
            // then the heat stage's 11 per cell (heat_slot in heat_shared.wgsl), then a copy
            // of the grid tiles' list (grid_tile_acc in tiles.wgsl), then a word of flags
            // per tile (tile_flags_word in tiles.wgsl)
            ("face_acc", 24 * faces + 44 * cells + 8 * tiles),
            ("face_valid", 4 * faces),
            // all particles, then gas particles, per cell
            ("cell_count", 8 * cells),
            ("cell_flag", 4 * cells),
            // liquid and ice volume weight, then gas volume weight, per cell
            ("cell_weight", 8 * cells),
            ("cg_a", 16 * cells),
            ("cg_b", 4 * cells),
            ("cg_x", 4 * cells),
            ("cg_r", 4 * cells),
            ("cg_z", 4 * cells),
            ("cg_p", 4 * cells),
            ("cg_q", 4 * cells),
            // the last pressure solution over its dt (the next substep's first guess)
            ("p_last", 4 * cells),
            // reduction partials, then the CG's active-block list (see cg_block_slot in tiles.wgsl)
            (
                "partials",
                16 * (2 * groups_p + 2 * tiles.max(groups_c) + 16 + 2 * MAX_BODIES as u64 * tiles),
            ),
            ("cell_solid", 4 * cells),
            ("heat_cell", 16 * cells),
            ("face_beta", 4 * faces),
            // the multigrid's coarse levels (always allocated: a setting may switch it on)
            ("mg_a", 16 * coarse),
            ("mg_b", 4 * coarse),
            ("mg_x", 4 * coarse),
            ("mg_r", 4 * coarse),
            // the gas's: the bursting flood fill's marks
            ("gas_open", 4 * cells),
            // released air, then vapour, per cell, in units of a gas particle / 65536; then
            // six runs of the condensation's scratch (phasefluid::boiling)
            ("cell_release", 32 * cells),
            // the seed pool's free slots in index order (the seeding's scratch)
            ("seed_free", 4 * cap),
            // the gas books' reduction partials, two per particle workgroup
            ("gas_partials", 32 * groups_p),
            // the sub-grid bubbles' IISPH (shaders/gas/iisph.wgsl), only in a domain that
            // has them: two chain heads per cell, the bubble count and list; a vec4 per
            // particle in each of three, each the size of a particle buffer (so the binding
            // limit the capacity is checked against holds for them too)
            (
                "sub_head",
                if has_subgrid {
                    4 * (2 * cells + 1 + cap)
                } else {
                    0
                },
            ),
            ("sub_a", if has_subgrid { 16 * cap } else { 0 }),
            ("sub_b", if has_subgrid { 16 * cap } else { 0 }),
            ("sub_c", if has_subgrid { 16 * cap } else { 0 }),
        ]
        .into_iter()
        .map(|(name, s)| (name, storage(device, &format!("phasefluid/{name}"), s)))
        .collect();
        let bodies = storage(
            device,
            "phasefluid/bodies",
            (std::mem::size_of::<GpuBody>() * MAX_BODIES) as u64,
        );
        let args = device.create_buffer(&BufferDescriptor {
            label: Some("phasefluid/args"),
            size: 4 * ARGS_WORDS,
            usage: BufferUsages::STORAGE | BufferUsages::INDIRECT | BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let spawns = storage(
            device,
            "phasefluid/spawns",
            (std::mem::size_of::<GpuSpawn>()
                * (MAX_SPAWNS_PER_FRAME + MAX_MASK_WORDS.div_ceil(MASK_WORDS_PER_RECORD) as usize))
                as u64,
        );
        let thermal = device.create_buffer(&BufferDescriptor {
            label: Some("phasefluid/thermal"),
            size: std::mem::size_of::<GpuThermal>() as u64,
            usage: BufferUsages::UNIFORM | BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let emitters = device.create_buffer(&BufferDescriptor {
            label: Some("phasefluid/emitters"),
            size: (std::mem::size_of::<GpuEmitter>() * MAX_EMITTERS) as u64,
            usage: BufferUsages::UNIFORM | BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let timestamps = timestamps.map(|count| {
            let set = device.wgpu_device().create_query_set(&QuerySetDescriptor {
                label: Some("phasefluid/timestamps"),
                ty: QueryType::Timestamp,
                count,
            });
            let resolve = device.create_buffer(&BufferDescriptor {
                label: Some("phasefluid/timestamps_resolve"),
                size: 8 * count as u64,
                usage: BufferUsages::QUERY_RESOLVE | BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            });
            (set, resolve, count)
        });
        let slots = [
            ("params", uniform.clone()),
            ("state", state),
            ("counters", counters),
            ("p_pos", pos.clone()),
            ("p_vel", vel.clone()),
            ("p_temp", temp.clone()),
            ("p_phase", phase.clone()),
            ("p_gas", p_gas),
            ("boiling", boiling.clone()),
            ("subgrid", subgrid.clone()),
            ("sorting", sorting),
            ("bodies", bodies.clone()),
            ("args", args.clone()),
            ("spawns", spawns.clone()),
            ("thermal", thermal.clone()),
            ("emitters", emitters.clone()),
        ]
        .into_iter()
        .chain(grid.iter().cloned())
        .collect();
        Self {
            params: uniform,
            args,
            spawns,
            thermal,
            emitters,
            boiling,
            subgrid,
            timestamps,
            slots,
            capacity: cap as u32,
            cells: cells as u32,
            tiles: tiles as u32,
            pos: pos.clone(),
            vel: vel.clone(),
            phase: phase.clone(),
            temp: temp.clone(),
            faces: faces as u32,
            bodies,
        }
    }
}
