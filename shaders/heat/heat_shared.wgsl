// What the heat's kernels share (heat_splat.wgsl, heat_transfer.wgsl and heat_subcell.wgsl):
// the fixed-point scales, the heat's words in face_acc, a particle's heat capacity, the
// enthalpy split and the heat step; the emitters, the cell kinds and the splat's kernel.
#define_import_path phasefluid::heat_shared
#import phasefluid::common::{
    params, thermal, p_phase, FACE_ACC, cell_total, frame_advanced, is_gas, gas_ratio,
    PHASE_SOLID,
}

const T_SCALE: f32 = 1024.0;
const W_SCALE: f32 = 65536.0;

// The heat's words in face_acc come after the faces' (FACE_ACC per face, then the gas's two
// per face), so that they share none with the faces': the sort clears those on the grid
// tiles only (sort_particles.wgsl), and heat_clear clears these. The splat's five per cell
// come first.
fn heat_slot(c: u32) -> u32 {
    return (FACE_ACC + 2u) * params.counts.z + 5u * c;
}

// The sharpening's accumulator and, after heat_cells, each cell's sharpened temperature (f32
// bits): one word per cell after the five of the splat.
fn sharp_slot(c: u32) -> u32 {
    return heat_slot(cell_total()) + c;
}

// The sub-cell relaxation's groups: the particles whose position lies in cell c, their
// capacity-weighted sums [C], [C (T - Tref)], [C dx], [C dy], [C dz] (d: the offset from the
// cell's centre, in cells), fixed point; five words per cell after the sharpening's.
fn group_slot(c: u32, k: u32) -> u32 {
    return heat_slot(cell_total()) + cell_total() + 5u * c + k;
}
const D_SCALE: f32 = 65536.0;

// Heat capacity of a particle relative to a liquid particle's (m c_l). A gas particle holds
// its own mass (the liquid's times gas_ratio), counted at c_l: so a bubble takes the heat its
// gas can hold, about a thousandth of the water it displaces, and follows the water around
// it. (At a liquid particle's capacity, the gas's share of every cell's heat change was lost,
// since gas takes no update: a boiling pot made or lost that much energy.)
fn capacity(i: u32) -> f32 {
    if is_gas(i) {
        return gas_ratio();
    }
    return select(1.0, thermal.solid.z / thermal.liquid.z, p_phase[i] == PHASE_SOLID);
}

// Split a specific enthalpy e = l + c (T - T_m) into (temperature, latent heat).
fn split_enthalpy(e: f32) -> vec2<f32> {
    let tm = thermal.phase.x;
    let lf = thermal.phase.y;
    if e < 0.0 {
        return vec2<f32>(tm + e / thermal.solid.z, 0.0);
    }
    if e > lf {
        return vec2<f32>(tm + (e - lf) / thermal.liquid.z, lf);
    }
    return vec2<f32>(tm, e);
}

// The heat step: the time the flow advanced (less than the frame if it ran out of
// substeps), times the thermal time scale.
fn heat_dt() -> f32 {
    return thermal.phase.w * frame_advanced() / params.gravity_dt.w;
}

// Mirrors `GpuEmitter`: a region or a wall held at a temperature or heating with a power.
struct Emitter {
    // box min or sphere centre; temperature (K) or power density (W/m^3)
    a: vec4<f32>,
    // box max or (radius, -, -); -
    b: vec4<f32>,
    // shape (0 box, 1 sphere, 2 wall), mode (0 temperature, 1 power), wall side, enabled
    info: vec4<u32>,
}

// Uniform: the CPU writes the enabled emitters every frame.
@group(3) @binding(5) var<uniform> emitters: array<Emitter, #{MAX_EMITTERS}>;

const HEAT_NONE: f32 = 0.0;
const HEAT_MATTER: f32 = 1.0;
const HEAT_FIXED: f32 = 2.0;
// at the melting point: a phase front, held at T_m while its latent heat absorbs the flux
const HEAT_FRONT: f32 = 3.0;

// eq. 5 kernel with radius r (in cells, thermal.misc.z); d2 in cells^2
fn kernel(d2: f32) -> f32 {
    let r = thermal.misc.z;
    return max(0.0, 1.0 - d2 / (r * r));
}

fn world_center(c: vec3<i32>) -> vec3<f32> {
    return params.origin_h.xyz + (vec3<f32>(c) + vec3<f32>(0.5)) * params.origin_h.w;
}

fn in_region(e: Emitter, x: vec3<f32>) -> bool {
    if e.info.x == 0u {
        return all(x >= e.a.xyz) && all(x <= e.b.xyz);
    }
    if e.info.x == 1u {
        return distance(x, e.a.xyz) <= e.b.x;
    }
    return false;
}

fn emitter_count() -> u32 {
    return min(u32(thermal.misc.y), #{MAX_EMITTERS}u);
}
