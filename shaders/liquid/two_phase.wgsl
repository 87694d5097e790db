// The liquid-gas interface of the two-phase (MultiFLIP) flow, for the liquid's kernels that
// treat gas: the level set from the cells' liquid and gas volume weights, and the face weight
// of the variable-density pressure operator.
#define_import_path phasefluid::two_phase
#import phasefluid::common::{cell_weight, cell_total, gas_on, gas_ratio}

// Liquid share of the particle volume splatted onto cell i's centre (1 where no gas).
fn liquid_share(i: u32) -> f32 {
    if !gas_on() {
        return 1.0;
    }
    let wg = atomicLoad(&cell_weight[cell_total() + i]);
    if wg <= 0 {
        return 1.0;
    }
    let wl = f32(max(atomicLoad(&cell_weight[i]), 0));
    return wl / (wl + f32(wg));
}

// Liquid fraction of the segment between the centres of cells a and b: the liquid-gas level
// set of MultiFLIP (Boyd and Bridson 2012), phi = 1/2 - liquid share, linear between the
// centres, negative on the liquid side.
fn liquid_fraction(a: u32, b: u32) -> f32 {
    let pa = 0.5 - liquid_share(a);
    let pb = 0.5 - liquid_share(b);
    if pa <= 0.0 && pb <= 0.0 {
        return 1.0;
    }
    if pa >= 0.0 && pb >= 0.0 {
        return 0.0;
    }
    let t = pa / (pa - pb);
    return select(1.0 - t, t, pa < 0.0);
}

// Weight of a face in the variable-density pressure operator, rho_liquid / rho_face, with
// the face's density blended by its liquid fraction (the ghost-fluid treatment of a density
// jump without surface tension, Kang, Fedkiw and Liu 2000): 1 in liquid, 1 / gas_ratio in gas.
fn density_weight(fraction: f32) -> f32 {
    return 1.0 / (fraction + (1.0 - fraction) * gas_ratio());
}
