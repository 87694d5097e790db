// What the sub-grid bubbles' kernels share (gas/subgrid.wgsl, gas/iisph.wgsl): their uniform,
// whether this substep is idle, and ice in a bubble's way.
#define_import_path phasefluid::subgrid_shared
#import phasefluid::common::{state_u, cell_solid, dims}
#import phasefluid::lattice::{cell_index}

// Mirrors `GpuSubgrid` in src/gas/subgrid.rs.
struct Subgrid {
    // smallest and largest bubble radius (m), liquid dynamic viscosity (Pa s), -
    bubble: vec4<f32>,
    // liquid share of a cell above which a gas particle there becomes sub-grid; IISPH
    // iterations; 1 / the bubbles' rest density; -
    mode: vec4<f32>,
}

@group(3) @binding(12) var<uniform> subgrid: Subgrid;

const PI: f32 = 3.14159265;

// Every frame records its most substeps; those past the frame's time are idle (the control
// kernels zero the indirect arguments and `is_active`), and these direct dispatches return.
fn idle() -> bool {
    return state_u.is_active == 0u;
}

// Does the cell at grid point gc hold ice (static or a body)?
fn solid_at(gc: vec3<f32>) -> bool {
    let c = vec3<i32>(floor(min(gc, vec3<f32>(dims()) - vec3<f32>(1e-3))));
    return atomicLoad(&cell_solid[cell_index(c)]) > 0u;
}
