//! Headless GPU tests of the gas (lavapipe): trapped gas at 1000:1, sub-grid and large
//! bubbles, bursting, dissolved air, condensation and the `GasInjector`.
//!
//! The tests share one GPU and run one at a time.

mod common;

use bevy::prelude::*;
use common::{assert_all_pass, gpu, scene};
use phasefluid::{
    headless::HeadlessSim,
    validate::{self, Size},
};

/// Water under a trapped layer of gas at 1000:1, from a jittered start, in a closed box with
/// no free air (the pressure problem is pure Neumann): it stays at rest, max|u| <= 0.05
/// sqrt(gH) over the last quarter of 0.5 s (issue #16's tolerance, for 5 s in `validate`),
/// with no NaN, nothing burst and every kilogram accounted for (REFERENCE.md §4: u = 0).
#[test]
fn trapped_gas_layer_stays_at_rest() {
    let _g = gpu();
    let rep = validate::two_phase_rest(Size::Small).unwrap_or_else(|e| panic!("{e}"));
    assert_all_pass(&rep);
}

/// The sealed tank of `two-phase-rest` at 32³, its first three frames: water under gas at
/// 1000:1 and no free air, so the pressure's only Dirichlet cell is its reference cell. Every
/// substep's pressure meets its tolerance, and the tank stays at rest (max|u| <= 0.05
/// sqrt(gH), issue #16; REFERENCE.md §4: u = 0). With the reference cell in the liquid the
/// operator's condition number was about 1000 times higher, and the f32 CG broke down in the
/// first frame with every preconditioner (relative residual 1.4, 1.5 m/s after one frame and
/// 114 m/s after three; `validate --small` runs 12³, where it held).
#[test]
fn sealed_tank_at_1000_to_1_converges_at_32_cells() {
    let _g = gpu();
    let tank = validate::two_phase_rest_scene(32).unwrap_or_else(|e| panic!("{e}"));
    let mut sim = HeadlessSim::new(&tank, None).unwrap_or_else(|e| panic!("{e}"));
    let tolerance = sim.settings_mut().pressure_tolerance;
    sim.advance(3, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let bound = 0.05 * (9.81 * validate::TWO_PHASE_REST_LEVEL).sqrt();
    for r in &sim.rows {
        assert!(r.nonfinite_stage.is_none(), "step {}: non-finite", r.step);
        assert!(
            r.pressure_residual <= tolerance,
            "step {}: pressure relative residual {} over the tolerance {tolerance} after {} \
             iterations",
            r.step,
            r.pressure_residual,
            r.pressure_iterations
        );
        assert!(
            r.max_speed <= bound,
            "step {}: {} m/s in a tank at rest (bound {bound})",
            r.step,
            r.max_speed
        );
    }
}

/// Sub-grid bubbles (paper §5.3, eq. 13 and 16): bubbles of 1 mm injected into still water
/// slip through it at the Schiller–Naumann terminal velocity (0.208 m/s, within 2 %), rise
/// faster than that because their drag lifts the water (two-way coupling), and burst at the
/// surface; under a closed lid they join the trapped gas layer instead and nothing bursts.
/// Every particle stays in one phase and no gas is made or lost (`validate subgrid-bubbles`).
#[test]
fn subgrid_bubbles_rise_at_terminal_velocity_and_join_large_bubbles() {
    let _g = gpu();
    let rep = validate::subgrid_bubbles(Size::Small).unwrap_or_else(|e| panic!("{e}"));
    assert_all_pass(&rep);
}

/// The IISPH pressure between sub-grid bubbles (paper §5.3): four bubbles that rise in
/// single file to a closed lid would pile onto one another there (1.27 of the rest density
/// without the pressure, which the case also checks); with the shipped iterations none
/// exceeds the rest density by more than 1 % in any frame, and no gas is made or lost
/// (`validate subgrid-crowd`).
#[test]
fn subgrid_bubbles_do_not_pile_up_under_a_lid() {
    let _g = gpu();
    let rep = validate::subgrid_crowd(Size::Small).unwrap_or_else(|e| panic!("{e}"));
    assert_all_pass(&rep);
}

/// The shipped `bubbles.ron` (air poured into a tank under a floating block of ice, sub-grid
/// bubbles with their pressure) stays finite and bounded for 60 frames: no particle moves
/// faster than water falling the tank's height plus the injector's speed and a 1.5 mm bubble's
/// terminal slip, √(2 g 0.16 m) + 0.2 + 0.3 = 2.3 m/s (energy: nothing else drives the flow).
/// The first version of the pressure between bubbles blew this scene up by frame 46 (10¹⁰
/// m/s): bubbles held by the ice along every axis their neighbours pushed on had a vanishing
/// diagonal.
#[test]
fn bubbles_under_floating_ice_stay_bounded() {
    let _g = gpu();
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/scenes/bubbles.ron"
    ))
    .expect("assets/scenes/bubbles.ron");
    let mut s = scene(&text);
    s.solver.check_finite = true;
    let mut sim = HeadlessSim::new(&s, None).unwrap_or_else(|e| panic!("{e}"));
    sim.advance(60, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let bound = (2.0f32 * 9.81 * 0.16).sqrt() + 0.2 + 0.3;
    assert!(
        sim.rows.iter().any(|r| r.subgrid_bubbles > 100),
        "the injector's air became sub-grid bubbles"
    );
    for r in &sim.rows {
        assert!(
            r.nonfinite_stage.is_none(),
            "NaN at step {}: {:?}",
            r.step,
            r.nonfinite_stage
        );
        assert!(
            r.max_speed <= bound,
            "step {}: max speed {} m/s over the {bound} m/s bound",
            r.step,
            r.max_speed
        );
    }
}

/// Gas that touches free air bursts in the same frame, all of it: the flood fill from the
/// air reaches every gas cell of a layer open above, no gas particle is simulated after, and
/// each one is counted as burst (none lost, no liquid touched). A bubble under water does
/// not burst, and rises: after 0.2 s its gas is higher than where it started by more than
/// a bubble radius (buoyancy at 1000:1; it would sink or stay without the variable-density
/// solve), and its gas is still all there.
#[test]
fn gas_bursts_at_free_air_and_bubbles_rise() {
    let _g = gpu();
    let open = scene(
        "(domain: (size: (0.2, 0.2, 0.2), resolution: (8, 8, 8), capacity: 5000),
          bodies: [
            LiquidBox(min: (0.0, 0.0, 0.0), max: (0.2, 0.1, 0.2)),
            GasBox(min: (0.0, 0.1, 0.0), max: (0.2, 0.15, 0.2)),
          ])",
    );
    let mut sim = HeadlessSim::new(&open, None).unwrap_or_else(|e| panic!("{e}"));
    sim.advance(3, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let gas0 = 8 * 8 * 2 * 8;
    for r in &sim.rows {
        assert_eq!(
            r.gas + r.burst,
            gas0,
            "step {}: gas created or lost",
            r.step
        );
        assert_eq!(r.liquid, 8 * 8 * 4 * 8, "step {}: liquid changed", r.step);
        assert!(r.ran("burst"));
    }
    let first = &sim.rows[0];
    assert_eq!(first.gas, 0, "the open layer bursts in its first frame");
    assert_eq!(
        (first.bubbles, first.bubble_cells),
        (0, 0),
        "no bubble stays"
    );
    assert!((first.burst_mass() - gas0 as f32 * first.gas_particle_mass).abs() < 1e-9);
    let expected = 1.204 / 998.2 * first.particle_mass;
    assert!((first.gas_particle_mass / expected - 1.0).abs() < 1e-5);

    let bubble = scene(
        "(domain: (size: (0.16, 0.24, 0.16), resolution: (8, 12, 8), capacity: 20000),
          solver: (dump_every: 12),
          bodies: [
            LiquidBox(min: (0.0, 0.0, 0.0), max: (0.16, 0.2, 0.16)),
            GasSphere(center: (0.08, 0.06, 0.08), radius: 0.04),
          ])",
    );
    let mut sim = HeadlessSim::new(&bubble, None).unwrap_or_else(|e| panic!("{e}"));
    sim.advance(12, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let n_gas = sim.rows[0].gas;
    assert!(n_gas > 0);
    assert_eq!(sim.rows[0].bubbles, 1, "one submerged bubble");
    assert!(sim.rows[0].bubble_cells > 0);
    for r in &sim.rows {
        assert_eq!(
            r.gas, n_gas,
            "step {}: the submerged bubble lost gas",
            r.step
        );
        assert_eq!(r.burst, 0);
        assert!(r.max_speed.is_finite() && r.nonfinite_stage.is_none());
    }
    let d = sim.dumps.last().expect("dump");
    let ys: Vec<f32> = d
        .particles
        .iter()
        .filter(|p| p[0] == 2.0)
        .map(|p| p[2])
        .collect();
    let mean = ys.iter().sum::<f32>() / ys.len() as f32;
    assert!(
        mean > 0.06 + 0.04,
        "gas centroid at y = {mean} m after 0.2 s, started at 0.06 m"
    );
}

/// The adaptive gas budget (`adaptive_gas_budget`, on by default) records fewer pressure
/// iterations than the whole `gas_pressure_iterations` (200), but never fewer than a
/// converging solve takes: a box of gas rising through water for 16 steps (its budget adaptive
/// from step 5) ends in the same particle state, bit for bit, and with the same iteration
/// counts, as with the whole budget recorded every substep.
#[test]
fn adaptive_gas_budget_changes_no_converged_result() {
    let _g = gpu();
    let run = |adaptive: bool| {
        let tank = scene(&format!(
            "(domain: (size: (0.16, 0.24, 0.16), resolution: (8, 12, 8), capacity: 20000),
              solver: (dump_every: 16, adaptive_gas_budget: {adaptive}),
              bodies: [
                LiquidBox(min: (0.0, 0.0, 0.0), max: (0.16, 0.2, 0.16)),
                GasBox(min: (0.04, 0.02, 0.04), max: (0.12, 0.1, 0.12)),
              ])"
        ));
        let mut sim = HeadlessSim::new(&tank, None).unwrap_or_else(|e| panic!("{e}"));
        sim.advance(16, |_| {}).unwrap_or_else(|e| panic!("{e}"));
        let iterations: Vec<u32> = sim.rows.iter().map(|r| r.pressure_iterations).collect();
        let dump = sim.dumps.last().expect("dump at step 16").particles.clone();
        (iterations, dump)
    };
    let (whole, whole_dump) = run(false);
    let (adaptive, adaptive_dump) = run(true);
    assert!(whole.iter().all(|&n| n > 0 && n < 200), "{whole:?}");
    assert_eq!(adaptive, whole, "pressure iterations per step");
    assert!(
        adaptive_dump == whole_dump,
        "the particle state at step 16 differs"
    );
}

/// The statistics' bubble count is the number of closed gas regions: under water, an L of
/// two joined gas boxes and a third box apart are two bubbles, of the cells they fill (2³ +
/// 3·1·1 + 2³ = 19 cells of gas only), and a layer open to the air above is none.
#[test]
fn bubbles_are_counted_by_connected_region() {
    let _g = gpu();
    let s = scene(
        "(domain: (size: (0.16, 0.24, 0.16), resolution: (8, 12, 8), capacity: 20000),
          bodies: [
            LiquidBox(min: (0.0, 0.0, 0.0), max: (0.16, 0.2, 0.16)),
            GasBox(min: (0.02, 0.04, 0.02), max: (0.06, 0.08, 0.06)),
            GasBox(min: (0.06, 0.04, 0.02), max: (0.12, 0.06, 0.04)),
            GasBox(min: (0.02, 0.04, 0.10), max: (0.06, 0.08, 0.14)),
          ])",
    );
    let mut sim = HeadlessSim::new(&s, None).unwrap_or_else(|e| panic!("{e}"));
    sim.advance(1, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let r = &sim.rows[0];
    assert_eq!(r.gas, 19 * 8, "every gas particle spawned");
    assert_eq!(
        r.bubbles, 2,
        "{} bubbles in {} cells",
        r.bubbles, r.bubble_cells
    );
    assert_eq!(r.bubble_cells, 19);
}

/// Dissolved air (issue #16, eq. 10-12 with REFERENCE.md §3's T⊖ = 298.15 K): water heated
/// evenly from 20 °C to 76 °C gives up its air as Henry's law with van 't Hoff dependence
/// says, within the 1 % at every step (the law evaluated in Rust, at the GPU's mean
/// temperature), starting saturated; and a pot boiling hard from 96 °C, whose vapour fills the
/// seed pool within frames, keeps every kilogram of air and vapour booked at every step (to
/// 1e-6 of the total mass; the integer parts exactly).
#[test]
fn dissolved_air_follows_henry_and_the_books_close() {
    let _g = gpu();
    for rep in [
        validate::henry_release(Size::Small),
        validate::gas_balance(Size::Small),
    ] {
        let rep = rep.unwrap_or_else(|e| panic!("{e}"));
        assert_all_pass(&rep);
    }
}

/// Condensation (issue #16 item 4): vapour from a superheated layer condenses in water 20 K
/// below the boiling point; the energy sum (enthalpy, stored heat, the vapour's latent heat)
/// holds within 5 % of the latent heat carried, most of the vapour condenses, no particle is
/// left above T_b, and the books close (validate::condensation).
#[test]
fn vapour_condenses_in_cold_water_and_gives_its_heat_back() {
    let _g = gpu();
    let rep = validate::condensation(Size::Small).unwrap_or_else(|e| panic!("{e}"));
    println!("{}", rep.table.join("\n"));
    assert_all_pass(&rep);
}

/// `GasInjector` (issue #16 item 5): a scene injector releases its rate of gas (3e-4 m³/s in
/// particles of (h/2)³ = 1e-6 m³ at 60 frames per second: 5 a frame), none is lost, switching
/// it off stops it, and a negative rate is refused with an error naming the field.
#[test]
fn gas_injector_releases_its_rate_and_refuses_bad_input() {
    use phasefluid::gas::GasInjector;
    let _g = gpu();
    let text = |rate: f32| {
        format!(
            "(domain: (size: (0.16, 0.16, 0.16), resolution: (8, 8, 8), capacity: 20000),
              bodies: [
                LiquidBox(min: (0.0, 0.0, 0.0), max: (0.16, 0.12, 0.16)),
                GasInjector(center: (0.08, 0.03, 0.08), size: (0.04, 0.02, 0.04), rate: {rate:e},
                            velocity: (0.0, 0.1, 0.0)),
              ])"
        )
    };
    let mut sim = HeadlessSim::new(&scene(&text(3e-4)), None).unwrap_or_else(|e| panic!("{e}"));
    sim.advance(10, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let released: Vec<u32> = sim.rows.iter().map(|r| r.gas + r.burst).collect();
    let last = *released.last().expect("rows");
    assert!(last >= 5 * 8 && last <= 5 * 10, "released {released:?}");
    for w in released.windows(2) {
        assert!(w[1] == w[0] || w[1] == w[0] + 5, "5 a frame: {released:?}");
    }
    for mut inj in sim
        .app
        .world_mut()
        .query::<&mut GasInjector>()
        .iter_mut(sim.app.world_mut())
    {
        inj.enabled = false;
    }
    sim.advance(6, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let after: Vec<u32> = sim
        .rows
        .iter()
        .rev()
        .take(4)
        .map(|r| r.gas + r.burst)
        .collect();
    assert!(
        after.iter().all(|&n| n == after[0]),
        "switched off: {after:?}"
    );

    let err = HeadlessSim::new(&scene(&text(-1.0)), None)
        .and_then(|mut s| s.advance(3, |_| {}))
        .expect_err("a negative rate is refused");
    assert!(err.contains("GasInjector.rate"), "{err}");
}
