//! Headless Bevy app tests on the software adapter (lavapipe): they drive the real GPU
//! stages through `PhaseFluidPlugin` and check physical and contractual facts. The liquid,
//! the heat, culling and bad input here; the ice bodies in ice.rs, the gas in gas.rs.
//!
//! The tests share one GPU and run one at a time.

mod common;

use bevy::prelude::*;
use common::{assert_all_pass, gpu, scene};
use phasefluid::{
    domain::{FluidDomain, FluidSpawner},
    headless::HeadlessSim,
    validate::{self, Size},
};

/// A tank at rest stays at rest: max|u| <= 0.01 sqrt(gH) and volume drift <= 2 %
/// (issue #2; the exact answer is u = 0, REFERENCE.md §4), with a constant particle count.
#[test]
fn tank_at_rest_stays_at_rest() {
    let _g = gpu();
    let rep = validate::tank_at_rest(Size::Small).unwrap_or_else(|e| panic!("{e}"));
    assert_all_pass(&rep);
}

/// The tank from a jittered lattice (a quarter of the spacing) with its level between two
/// cell faces: no discrete equilibrium to start from, so the solver must bring it to rest.
/// Over the second half of 5 s, max|u| <= 1e-3 sqrt(gH) and the volume within 0.5 % of the
/// box's (issue #17; REFERENCE.md §4: u = 0); no particle is lost.
#[test]
fn jittered_tank_comes_to_rest_and_keeps_its_volume() {
    let _g = gpu();
    let rep = validate::tank_jittered(Size::Small).unwrap_or_else(|e| panic!("{e}"));
    assert_all_pass(&rep);
}

/// A released column flows and spreads; particles are conserved exactly at every step and
/// never leave the closed domain.
#[test]
fn dam_break_flows_conserves_particles_and_stays_inside() {
    let _g = gpu();
    let s = scene(
        "(domain: (size: (1.0, 0.5, 0.125), resolution: (32, 16, 4), capacity: 20000),
          solver: (dump_every: 15),
          bodies: [LiquidBox(min: (0.0, 0.0, 0.0), max: (0.25, 0.375, 0.125))])",
    );
    let mut sim = HeadlessSim::new(&s, None).unwrap_or_else(|e| panic!("{e}"));
    sim.advance(30, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let n0 = sim.rows[0].particles;
    assert_eq!(n0, 16 * 24 * 8, "lattice of 8 particles per cell");
    for r in &sim.rows {
        assert_eq!(r.particles, n0, "step {}: particle count changed", r.step);
        assert_eq!(r.liquid, n0, "step {}: liquid count changed", r.step);
        assert_eq!(r.outflow, 0);
        assert!(r.max_speed.is_finite() && r.kinetic_energy.is_finite());
    }
    // free fall of the column's top: the front must have advanced well beyond a = 0.25 m
    let last = sim.rows.last().expect("rows");
    assert!(
        last.front_x > 0.4,
        "front at {} m after 0.5 s",
        last.front_x
    );
    // energy enters from gravity: kinetic energy grows from rest
    assert!(last.kinetic_energy > 10.0 * sim.rows[0].kinetic_energy);
    assert_eq!(sim.dumps.len(), 2, "dumps at steps 15 and 30");
    for d in &sim.dumps {
        assert_eq!(d.particles.len() as u32, n0);
        for p in &d.particles {
            assert_eq!(p[0], 0.0, "phase liquid");
            assert!(
                p[1] >= 0.0
                    && p[1] <= 1.0
                    && p[2] >= 0.0
                    && p[2] <= 0.5
                    && p[3] >= 0.0
                    && p[3] <= 0.125,
                "particle outside the domain: {p:?}"
            );
            assert_eq!(p[7], 293.15, "temperature carried unchanged");
        }
    }
}

/// Largest relative departure of the 3-cell-scale volume from M/rho0 over a run, and the
/// largest total mechanical energy over the first frame's.
fn volume_and_energy(rows: &[phasefluid::stats::FluidStatsRow]) -> (f64, f64) {
    let e0 = (rows[0].kinetic_energy + rows[0].potential_energy) as f64;
    let mut drift: f64 = 0.0;
    let mut energy: f64 = 0.0;
    for r in rows {
        let m = r.liquid_mass() as f64 / 1000.0;
        drift = drift.max((r.volume_3h as f64 / m - 1.0).abs());
        energy = energy.max((r.kinetic_energy + r.potential_energy) as f64 / e0);
    }
    (drift, energy)
}

/// The peer benchmark's dam break (a column a × 2a × a, a = 0.146 m, in the corner of a
/// closed 4a × 4a × a tank) at a/`per_a` cells, with these frames and solver settings.
fn column(per_a: u32, frame_dt: f32, solver: &str) -> HeadlessSim {
    let (n, m) = (4 * per_a, per_a);
    let text = format!(
        "(domain: (size: (0.584, 0.584, 0.146), resolution: ({n}, {n}, {m}),
                   capacity: {cap}, materials: (liquid_density: 1000.0)),
          solver: (frame_dt: {frame_dt}, max_substeps: 4, {solver}),
          bodies: [LiquidBox(min: (0.0, 0.0, 0.0), max: (0.146, 0.292, 0.146))])",
        cap = 16 * per_a.pow(3) + 1000,
    );
    HeadlessSim::new(&scene(&text), None).unwrap_or_else(|e| panic!("{e}"))
}

/// The default position correction (after every substep, in two over-relaxed passes) holds a
/// breaking dam's volume (issue #15 item 4: within 0.5 % through the run, at the 3-cell
/// scale) where the former once-a-frame correction loses several times that; the volume
/// source in the pressure solve lessens that one's loss; and over-relaxation corrects more in
/// one pass than relaxation 1, since a pass's shift moves the particles' splatted density by
/// less than the grid's Laplacian predicts. None adds energy: the total mechanical energy
/// never rises above its start (no work is done on a closed tank). The peer benchmark's
/// column (a/12, 27,648 particles) over 0.3 s, the front's impact on the far wall included,
/// where the loss is largest (docs/benchmarks/volume-experiments.md).
#[test]
fn dam_break_keeps_its_volume_without_gaining_energy() {
    let _g = gpu();
    let run = |solver: &str| {
        let mut sim = column(12, 1.0 / 60.0, solver);
        sim.advance(18, |_| {}).unwrap_or_else(|e| panic!("{e}"));
        assert!(
            sim.rows.iter().all(|r| r.liquid == 27648),
            "particles conserved"
        );
        volume_and_energy(&sim.rows)
    };
    // the correction before stop 36: once a frame, one pass, half the shift
    let frame = "correct_every_substep: false, density_passes: 1, density_iterations: 10, \
                 density_relaxation: 0.5";
    let (drift_frame, _) = run(frame);
    assert!(
        drift_frame > 0.01,
        "with the once-a-frame correction the drift is {drift_frame}: the case must tell \
         the variants apart"
    );
    // the volume source in the pressure solve, with that correction
    let (drift, energy) = run(&format!("{frame}, volume_source: 2.0"));
    assert!(energy <= 1.0 + 1e-4, "energy rose to {energy} of its start");
    assert!(
        drift < 0.75 * drift_frame,
        "the source: {drift} against {drift_frame}"
    );
    // the default
    let (drift, energy) = run("");
    assert!(drift <= 0.005, "volume drift {drift} with the default");
    assert!(energy <= 1.0 + 1e-4, "energy rose to {energy} of its start");
    assert!(
        drift_frame > 4.0 * drift,
        "the default: {drift} against {drift_frame}"
    );
    // one pass after every substep: shifted in full, and over-relaxed
    let one = "density_passes: 1, density_iterations: 2";
    let (drift_full, _) = run(&format!("{one}, density_relaxation: 1.0"));
    let (drift_over, energy) = run(&format!("{one}, density_relaxation: 1.5"));
    assert!(energy <= 1.0 + 1e-4, "energy rose to {energy} of its start");
    assert!(
        drift_over < 0.8 * drift_full,
        "one pass over-relaxed: {drift_over} against {drift_full} at relaxation 1"
    );
}

/// A substep that a frame does not need corrects nothing: with frames of one substep each
/// (1/240 s, max_substeps 4), the correction after every substep is the frame's correction,
/// and every statistic of the particles (positions, velocities, density) is the same bit
/// for bit. Three idle substeps that corrected again, as they once did, read less volume
/// loss at four times the cost.
#[test]
fn idle_substeps_do_not_correct() {
    let _g = gpu();
    let run = |solver: &str| {
        let solver = format!("density_relaxation: 1.0, density_passes: 2, {solver}");
        let mut sim = column(6, 1.0 / 240.0, &solver);
        sim.advance(12, |_| {}).unwrap_or_else(|e| panic!("{e}"));
        sim.rows
    };
    let frame = run("correct_every_substep: false");
    let substep = run("correct_every_substep: true");
    assert!(frame.iter().all(|r| r.substeps == 1), "one substep a frame");
    let key = |r: &phasefluid::stats::FluidStatsRow| {
        [
            r.front_x,
            r.volume,
            r.volume_3h,
            r.kinetic_energy,
            r.potential_energy,
            r.max_speed,
        ]
        .map(f32::to_bits)
    };
    for (a, b) in frame.iter().zip(&substep) {
        assert_eq!(key(a), key(b), "step {}", a.step);
    }
    // and the case moves: the correction has something to do
    assert!(frame.last().expect("rows").kinetic_energy > 0.0);
}

/// A spawn beyond capacity is clamped to the capacity and reported, naming the fix.
#[test]
fn spawn_beyond_capacity_clamps_and_reports() {
    let _g = gpu();
    let s = scene(
        "(domain: (size: (0.5, 0.5, 0.5), resolution: (8, 8, 8), capacity: 1000),
          bodies: [LiquidBox(min: (0.0, 0.0, 0.0), max: (0.5, 0.25, 0.5))])",
    );
    let mut sim = HeadlessSim::new(&s, None).unwrap_or_else(|e| panic!("{e}"));
    sim.advance(2, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let d = sim.diagnostics();
    assert!(
        d.warnings
            .iter()
            .any(|w| w.contains("capacity") && w.contains("1000")),
        "warnings: {:?}",
        d.warnings
    );
    let last = sim.rows.last().expect("rows");
    assert_eq!(last.particles, 1000);
    assert_eq!(last.liquid, 1000);
    // requested 8*4*8 cells * 8 = 2048; the GPU counted the refused slots too
    assert_eq!(last.rejected, 2048 - 1000);
}

/// Particles that leave through an open wall are flagged as outflow and counted, never lost.
#[test]
fn open_wall_outflow_is_counted_not_lost() {
    let _g = gpu();
    let s = scene(
        "(domain: (size: (0.5, 0.5, 0.125), resolution: (16, 16, 4), capacity: 20000,
                   walls: (y_min: Open)),
          bodies: [LiquidBox(min: (0.125, 0.25, 0.0), max: (0.375, 0.5, 0.125))])",
    );
    let mut sim = HeadlessSim::new(&s, None).unwrap_or_else(|e| panic!("{e}"));
    sim.advance(30, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let n0 = sim.rows[0].particles;
    for r in &sim.rows {
        assert_eq!(r.liquid + r.outflow, n0, "step {}", r.step);
    }
    assert!(
        sim.rows.last().expect("rows").outflow > 0,
        "water fell through the open floor"
    );
}

/// A non-physical spawner added at run time is refused with an error naming the field;
/// nothing panics and the simulation keeps running.
#[test]
fn nan_spawner_is_refused_with_a_clear_error() {
    let _g = gpu();
    let s = scene(
        "(domain: (size: (0.5, 0.5, 0.5), resolution: (8, 8, 8), capacity: 5000),
          bodies: [LiquidBox(min: (0.0, 0.0, 0.0), max: (0.5, 0.125, 0.5))])",
    );
    let mut sim = HeadlessSim::new(&s, None).unwrap_or_else(|e| panic!("{e}"));
    let mut bad = FluidSpawner::liquid_box(Vec3::splat(0.1));
    bad.temperature = f32::NAN;
    sim.app
        .world_mut()
        .spawn((bad, Transform::from_xyz(0.25, 0.35, 0.25)));
    // advancing would stop on the error: step the app by hand instead
    for _ in 0..5 {
        sim.app.update();
    }
    let d = sim.diagnostics();
    assert!(
        d.errors.iter().any(|e| e.contains("temperature")),
        "errors: {:?}",
        d.errors
    );
    let _ = FluidDomain::new(Vec3::ONE, 0.1, 10);
}

/// Heat diffusion from a wall into a water slab with an insulated far wall matches the
/// finite-slab series solution (Carslaw & Jaeger §3.3, REFERENCE.md §2), here at 32 cells and
/// 300 s: within issue #17's 0.3 % (stated at 64 cells) scaled by second order to 32 cells,
/// 1.2 % (measured 0.80 %; 0.23 % at 64 cells by `phasefluid validate heat-erf`).
#[test]
fn heat_erf_matches_the_analytic_solution() {
    let _g = gpu();
    let rep = validate::heat_erf(Size::Small).unwrap_or_else(|e| panic!("{e}"));
    assert_all_pass(&rep);
}

/// Ice beside warm water in an insulated box: enthalpy is conserved within 0.5 % and ice +
/// water particles one for one (REFERENCE.md §2, energy bookkeeping).
#[test]
fn insulated_box_conserves_enthalpy_and_mass() {
    let _g = gpu();
    let rep = validate::enthalpy_insulated(Size::Small).unwrap_or_else(|e| panic!("{e}"));
    assert_all_pass(&rep);
}

/// Ice at −5 °C in 60 °C water, closed and insulated (issue #17): the block melts to the
/// last particle, the water ends at the adiabatic mixing temperature, and enthalpy holds
/// within 0.5 %. Without sub-cell relaxation 34 % of the block is left at this size.
#[test]
fn ice_melts_completely_and_the_heat_adds_up() {
    let _g = gpu();
    let rep = validate::ice_melt(Size::Small).unwrap_or_else(|e| panic!("{e}"));
    assert_all_pass(&rep);
}

/// A 1000 °C emitter against −20 °C ice (REFERENCE.md §5 hard case): no NaN, no particle
/// lost, and the ice melts (latent heat absorbs the stiff input).
#[test]
fn hot_emitter_against_cold_ice_stays_finite() {
    let _g = gpu();
    let s = scene(
        "(domain: (size: (0.02, 0.02, 0.0025), resolution: (16, 16, 2), capacity: 5000),
          solver: (frame_dt: 0.05, thermal_time_scale: 1000.0),
          bodies: [
            IceBox(min: (0.0, 0.0, 0.0), max: (0.02, 0.01, 0.0025), temperature: 253.15),
            HeatEmitter(region: Box(min: (0.0, 0.0, 0.0), max: (0.0025, 0.02, 0.0025)), output: Temperature(1273.15)),
          ])",
    );
    let mut sim = HeadlessSim::new(&s, None).unwrap_or_else(|e| panic!("{e}"));
    // 80 frames (4,000 s of heat): the 2,000-step run is the hard case `hot-emitter-ice`
    sim.advance(80, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let n0 = sim.rows[0].particles;
    for r in &sim.rows {
        assert_eq!(r.liquid + r.solid, n0, "step {}", r.step);
        assert!(r.enthalpy.is_finite() && r.max_speed.is_finite() && r.mean_temp_solid.is_finite());
    }
    let last = sim.rows.last().expect("rows");
    assert!(
        last.liquid > 0,
        "some ice melted next to the 1000 °C emitter"
    );
    assert!(
        last.mean_temp_solid <= 273.16,
        "ice stays at or below its melting point"
    );
}

/// The one-phase Stefan front (ice at 0 °C, wall at 10 °C) stays within issue #3's 5 % of
/// the Neumann solution, here at 32 cells and 30 min (REFERENCE.md §2).
#[test]
fn stefan_melt_front_tracks_the_neumann_solution() {
    let _g = gpu();
    let rep = validate::stefan_melt(Size::Small).unwrap_or_else(|e| panic!("{e}"));
    assert_all_pass(&rep);
}

/// The two-phase Stefan problem (ice at −10 °C melted from a 10 °C wall) and freezing
/// (water at 0 °C frozen from a −10 °C wall): the front within issue #3's 5 % of the
/// Neumann solutions (REFERENCE.md §2), ice + water conserved particle for particle.
#[test]
fn stefan_two_phase_and_freeze_fronts_track_the_neumann_solutions() {
    let _g = gpu();
    for run in [validate::stefan_two_phase, validate::stefan_freeze] {
        let rep = run(Size::Small).unwrap_or_else(|e| panic!("{e}"));
        assert_all_pass(&rep);
    }
}

/// A frame far beyond the CFL bound with one substep allowed (REFERENCE.md §5 hard case):
/// the frame advances only a CFL step, says so, and the tank stays at rest
/// (max|u| <= 0.01 sqrt(gH), volume within 2 %, particles conserved).
#[test]
fn over_cfl_frames_slow_down_and_stay_at_rest() {
    let _g = gpu();
    let s = scene(
        "(domain: (size: (0.02, 0.02, 0.02), resolution: (12, 12, 12), capacity: 8000),
          solver: (frame_dt: 0.05, max_substeps: 1),
          bodies: [LiquidBox(min: (0.0, 0.0, 0.0), max: (0.02, 0.01, 0.02))])",
    );
    let mut sim = HeadlessSim::new(&s, None).unwrap_or_else(|e| panic!("{e}"));
    sim.advance(150, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let h = 0.02f32 / 12.0;
    let g = 9.81f32;
    // Bridson's bound at rest: dt_cfl = h / sqrt(5 h g)
    let dt_cfl = h / (5.0 * h * g).sqrt();
    let first = &sim.rows[0];
    let scale = (g * 0.01f32).sqrt();
    for r in &sim.rows {
        assert!(
            r.cfl_clamped,
            "step {}: the frame needed more substeps",
            r.step
        );
        assert!(
            r.dt < 1.01 * dt_cfl && r.dt > 0.5 * dt_cfl,
            "step {}: advanced {} s, CFL step {dt_cfl} s",
            r.step,
            r.dt
        );
        assert_eq!(r.particles, first.particles);
        assert!(
            r.max_speed < 0.01 * scale,
            "step {}: max speed {} m/s",
            r.step,
            r.max_speed
        );
    }
    let last = sim.rows.last().expect("rows");
    assert!(((last.volume - first.volume) / first.volume).abs() < 0.02);
}

/// Every hard case for numerical stability (issue #5), reduced: no NaN or Inf, no particle
/// lost or outside the domain, mass closed exactly, energy not created, speeds within the
/// energy bound, and each case's own checks.
#[test]
fn hard_cases_stay_finite_closed_and_inside() {
    let _g = gpu();
    for name in validate::case_names(validate::Group::Hard) {
        let rep = validate::run_case(name, Size::Small).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(
            rep.metrics.len() >= 6,
            "{name} reports the stability metrics"
        );
        for m in &rep.metrics {
            assert!(
                m.pass,
                "{name}: {} = {} exceeds {:?} ({})",
                m.metric, m.value, m.tolerance, m.source
            );
        }
    }
}

/// The GPU-side finite check names the first stage that produced a NaN/Inf: an emitter of
/// 3e38 W overflows f32 in the heat stage, and every stage before it is clean.
#[test]
fn finite_check_names_the_stage_that_made_a_nan() {
    let _g = gpu();
    let s = scene(
        "(domain: (size: (0.08, 0.08, 0.08), resolution: (8, 8, 8), capacity: 8000),
          solver: (frame_dt: 0.0166666667, check_finite: true),
          bodies: [
            LiquidBox(min: (0.0, 0.0, 0.0), max: (0.08, 0.04, 0.08)),
            HeatEmitter(region: Box(min: (0.0, 0.0, 0.0), max: (0.02, 0.02, 0.02)),
                        output: Power(3.0e38)),
          ])",
    );
    let mut sim = HeadlessSim::new(&s, None).unwrap_or_else(|e| panic!("{e}"));
    sim.advance(3, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let first = &sim.rows[0];
    assert!(first.finite_checks > 0, "the check ran");
    assert_eq!(first.nonfinite_stage, Some("heat"));
    // and without the overflow the check stays silent
    let calm = scene(
        "(domain: (size: (0.08, 0.08, 0.08), resolution: (8, 8, 8), capacity: 8000),
          solver: (frame_dt: 0.0166666667, check_finite: true),
          bodies: [LiquidBox(min: (0.0, 0.0, 0.0), max: (0.08, 0.04, 0.08))])",
    );
    let mut sim = HeadlessSim::new(&calm, None).unwrap_or_else(|e| panic!("{e}"));
    sim.advance(3, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        sim.rows
            .iter()
            .all(|r| r.nonfinite_stage.is_none() && r.finite_checks > 0)
    );
}

/// Culling idle stages (issue #5): at one uniform temperature with no emitter and no dynamic
/// ice, the heat and rigid stages are skipped; forcing them on changes no particle's
/// position or temperature by a single bit.
#[test]
fn culled_stages_change_nothing() {
    let _g = gpu();
    let s = scene(
        "(domain: (size: (0.5, 0.25, 0.125), resolution: (16, 8, 4), capacity: 6000),
          solver: (frame_dt: 0.0166666667),
          bodies: [LiquidBox(min: (0.0, 0.0, 0.0), max: (0.2, 0.2, 0.125))])",
    );
    let run = |cull: bool| {
        let mut settings = s.solver.clone();
        settings.cull_idle_stages = cull;
        settings.dump_every = 12;
        let mut sim = HeadlessSim::new(&s, Some(settings)).unwrap_or_else(|e| panic!("{e}"));
        sim.advance(12, |_| {}).unwrap_or_else(|e| panic!("{e}"));
        let heat_ran = sim.rows.iter().any(|r| r.ran("heat"));
        let rigid_ran = sim.rows.iter().any(|r| r.ran("rigid"));
        let burst_ran = sim.rows.iter().any(|r| r.ran("burst"));
        assert_eq!(
            heat_ran, rigid_ran,
            "both optional stages follow the switch"
        );
        assert_eq!(heat_ran, burst_ran, "so does the gas's");
        (heat_ran, sim.dumps.last().expect("dump").particles.clone())
    };
    let (heat_culled, a) = run(true);
    let (heat_forced, b) = run(false);
    assert!(
        !heat_culled,
        "uniform temperature, no emitter: the heat solve is skipped"
    );
    assert!(heat_forced, "cull_idle_stages = false runs it");
    assert_eq!(a.len(), b.len());
    for (p, q) in a.iter().zip(&b) {
        assert_eq!(p, q, "culling changed a particle");
    }
}

/// The substeps' grid passes work only on the tiles near particles (issue #15 item 3), and
/// that changes no particle, bit for bit: a dam of warm water breaks at one end of a long
/// box, with a dynamic ice cube melting in it, run with culling and without. With culling
/// the passes cover a part of the grid that follows the water as it spreads (all of it in
/// the first frame); without, all of it. The heat stage runs in both, and its accumulators
/// share a buffer with the faces', which the sort clears on the tiles only.
#[test]
fn grid_passes_on_tiles_change_nothing() {
    let _g = gpu();
    let s = scene(
        "(domain: (size: (1.5, 0.25, 0.25), resolution: (48, 8, 8), capacity: 6000),
          solver: (frame_dt: 0.0166666667),
          bodies: [LiquidBox(min: (0.0, 0.0, 0.0), max: (0.25, 0.2, 0.25), temperature: 323.15),
                   IceBox(min: (0.08, 0.15, 0.08), max: (0.17, 0.24, 0.17), temperature: 263.15,
                          dynamic: true)])",
    );
    let run = |cull: bool| {
        let mut settings = s.solver.clone();
        settings.cull_idle_stages = cull;
        settings.dump_every = 14;
        let mut sim = HeadlessSim::new(&s, Some(settings)).unwrap_or_else(|e| panic!("{e}"));
        sim.advance(14, |_| {}).unwrap_or_else(|e| panic!("{e}"));
        let n0 = sim.rows[0].particles;
        assert!(
            sim.rows
                .iter()
                .all(|r| r.liquid + r.solid == n0 && r.ran("heat"))
        );
        let fractions: Vec<f32> = sim.rows.iter().map(|r| r.grid_fraction()).collect();
        (fractions, sim.dumps.last().expect("dump").particles.clone())
    };
    let (culled, a) = run(true);
    let (all, b) = run(false);
    assert!(all.iter().all(|&f| f == 1.0), "without culling: {all:?}");
    assert_eq!(culled[0], 1.0, "the first frame works on every tile");
    // 12 x 2 x 2 tiles, water in the first 2 along x, listed 2 tiles out: 1/3 at first
    assert!(
        culled[1] <= 0.5 && culled[13] > culled[1] && culled[1..].iter().all(|&f| f < 1.0),
        "the listed share follows the spreading water: {culled:?}"
    );
    assert_eq!(a.len(), b.len());
    for (p, q) in a.iter().zip(&b) {
        assert_eq!(p, q, "working on tiles changed a particle");
    }
}

/// The once-a-frame stages (position correction, heat, statistics) work on the last
/// substep's grid tiles too, and the heat resets the cells of a tile that has left them
/// (`heat_reset` in heat_splat.wgsl): the thermal buoyancy of the next frame reads
/// `heat_cell` on its own tiles, and where a tile last held matter frames ago it must read
/// what the whole grid would hold there now (an empty cell), not that old temperature. Two
/// warm blobs fall down a narrow column, 0.8 m apart, with the tiles' reach at its smallest
/// (CFL 2 with one extrapolation layer: 2 tiles): the lower one leaves a tile's reach within
/// a frame, and the upper one falls into that tile frames later. With culling and without,
/// the particles are the same, bit for bit. Measured at this commit: with `heat_reset` left
/// out, they first differ at frame 34.
#[test]
fn once_a_frame_stages_on_tiles_change_nothing() {
    let _g = gpu();
    let s = scene(
        "(domain: (size: (0.025, 1.7, 0.025), resolution: (4, 272, 4), capacity: 4000,
                   materials: (thermal_buoyancy: Some(Water))),
          solver: (frame_dt: 0.0166666667, cfl: 2.0, max_substeps: 8, extrapolation_layers: 1),
          bodies: [LiquidBox(min: (0.0, 0.80, 0.0), max: (0.025, 0.85, 0.025), temperature: 333.15),
                   LiquidBox(min: (0.0, 1.60, 0.0), max: (0.025, 1.65, 0.025), temperature: 313.15)])",
    );
    let frames = 36;
    let run = |cull: bool| {
        let mut settings = s.solver.clone();
        settings.cull_idle_stages = cull;
        settings.dump_every = frames;
        let mut sim = HeadlessSim::new(&s, Some(settings)).unwrap_or_else(|e| panic!("{e}"));
        sim.advance(frames, |_| {})
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(
            sim.rows.iter().all(|r| r.ran("heat")),
            "the heat runs every frame"
        );
        let fastest = sim.rows.iter().map(|r| r.max_speed).fold(0.0, f32::max);
        (
            fastest,
            sim.rows.clone(),
            sim.dumps.last().expect("dump").particles.clone(),
        )
    };
    let (fastest, culled, a) = run(true);
    let (_, _, b) = run(false);
    // 2 tiles (8 cells of 6.25 mm) a frame: the lower blob outruns the tiles' reach
    assert!(
        fastest * (1.0 / 60.0) > 8.0 * 0.00625,
        "the blobs fall fast enough to leave a tile's reach within a frame: {fastest} m/s"
    );
    assert!(
        culled[1..].iter().all(|r| r.grid_fraction() < 0.5),
        "the tiles follow the two blobs"
    );
    assert_eq!(a.len(), b.len());
    for (p, q) in a.iter().zip(&b) {
        assert_eq!(p, q, "working on tiles changed a particle");
    }
}

/// Natural convection (`materials.thermal_buoyancy`): water at 90 °C beside water at 10 °C,
/// released from a lock, runs as two gravity currents, the warm over the cold, at one speed
/// (a Boussinesq exchange is symmetric), no faster than the energy-conserving ½√(g'H), and a
/// release at 50 °C keeps the Froude number (U ∝ √g', through water's non-linear density
/// law): `validate lock-exchange` at its small size.
#[test]
fn warm_and_cold_water_exchange_as_gravity_currents() {
    let _g = gpu();
    let rep = validate::lock_exchange(Size::Small).unwrap_or_else(|e| panic!("{e}"));
    assert_all_pass(&rep);
    let fr = |name: &str| {
        rep.metrics
            .iter()
            .find(|m| m.metric == name)
            .map_or(0.0, |m| m.value)
    };
    // both currents move: at least half the energy-conserving speed's Froude number at 8
    // cells of depth (measured 0.30-0.38)
    for name in [
        "warm_froude",
        "cold_froude",
        "warm_froude_50c",
        "cold_froude_50c",
    ] {
        assert!(fr(name) > 0.25, "{name} = {}", fr(name));
    }
}
