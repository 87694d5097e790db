// What the release and condensation kernels share (gas/release.wgsl, gas/condense.wgsl): the
// boiling uniform, the per-cell books, and the layout of a seeded gas particle's books.
#define_import_path phasefluid::boiling
#import phasefluid::common::{dims}
#import phasefluid::lattice::{to_grid, cell_index}

// Mirrors `GpuBoiling` in src/gas/boiling.rs.
struct Boiling {
    // O2, N2: Henry's constant at 298.15 K (mol/(m^3 Pa)), van 't Hoff C (K), mole fraction,
    // molar mass (kg/mol)
    oxygen: vec4<f32>,
    nitrogen: vec4<f32>,
    // boiling point (K), latent heat of vaporisation (J/kg), vapour threshold (J/kg),
    // ambient pressure (Pa)
    vapour: vec4<f32>,
    // one release unit (kg), nucleation-site share, -, -
    misc: vec4<f32>,
    // seed pool: first slot, length; flags (BOIL_*); site seed
    pool: vec4<u32>,
}

@group(3) @binding(6) var<uniform> boiling: Boiling;
// Per cell c, in units (a gas particle's mass / SEED_UNITS), eight runs of cell_total() words:
// released air at [c] and vapour at [cells + c], waiting to be seeded; then six runs of the
// condensation's scratch (gas/condense.wgsl, R_*).
@group(3) @binding(9) var<storage, read_write> cell_release: array<atomic<u32>>;

const SEED_UNITS: u32 = 65536u;
const BOIL_DISSOLVED: u32 = 1u;
const BOIL_VAPOUR: u32 = 2u;

fn flag(b: u32) -> bool {
    return (boiling.pool.z & b) != 0u;
}

fn cell_of(x: vec3<f32>) -> u32 {
    let c = clamp(vec3<i32>(floor(to_grid(x))), vec3<i32>(0), dims() - vec3<i32>(1));
    return cell_index(c);
}

// Whole units of `kg` (at most 2^31, so they fit the u32 books).
fn units(kg: f32) -> u32 {
    return u32(clamp(floor(kg / boiling.misc.x), 0.0, 2147483648.0));
}

// A seeded gas particle's books (p_gas): (air kg, vapour kg, air units, 2 + vapour units).
// Liquid carries (dissolved air kg, vapour taken kg, stored heat J, 1), and gas that was not
// seeded (a scene's gas body, an injector) has w = 0.
fn is_seeded(g: vec4<f32>) -> bool {
    return g.w >= 2.0;
}

fn vapour_units(g: vec4<f32>) -> u32 {
    return u32(g.w - 2.0);
}

fn seeded_books(ua: u32, uv: u32) -> vec4<f32> {
    return vec4<f32>(f32(ua) * boiling.misc.x, f32(uv) * boiling.misc.x, f32(ua), 2.0 + f32(uv));
}
