//! Headless Bevy app tests on the software adapter (lavapipe): they drive the real GPU
//! stages through `PhaseFluidPlugin` and check physical and contractual facts.
//!
//! The tests share one GPU and run one at a time.

use std::sync::Mutex;

use bevy::prelude::*;
use phasefluid::{
    domain::{FluidDomain, FluidSpawner},
    headless::HeadlessSim,
    scene::FluidScene,
    validate::{self, Size},
};

static GPU: Mutex<()> = Mutex::new(());

fn gpu() -> std::sync::MutexGuard<'static, ()> {
    GPU.lock().unwrap_or_else(|e| e.into_inner())
}

/// Every metric of a validation case is within its tolerance.
fn assert_all_pass(rep: &validate::CaseReport) {
    for m in &rep.metrics {
        assert!(
            m.pass,
            "{} = {} exceeds {:?} ({})",
            m.metric, m.value, m.tolerance, m.source
        );
    }
}

fn scene(text: &str) -> FluidScene {
    FluidScene::from_ron(text, "test.ron").unwrap_or_else(|e| panic!("{e}"))
}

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

/// The volume source holds a breaking dam's volume (issue #15 item 4: within 0.5 % through
/// the run, at the 3-cell scale) where the position correction alone loses several times
/// that, and it adds no energy: the total mechanical energy never rises above its start
/// (no work is done on a closed tank). The column of the peer benchmark at a/6 (3,456
/// particles) over 0.28 s, the front's impact on the far wall included.
#[test]
fn dam_break_keeps_its_volume_without_gaining_energy() {
    let _g = gpu();
    let text = |source: f32| {
        format!(
            "(domain: (size: (0.584, 0.584, 0.146), resolution: (24, 24, 6), capacity: 5000,
                       materials: (liquid_density: 1000.0)),
              solver: (frame_dt: 0.0166666667, max_substeps: 4, volume_source: {source}),
              bodies: [LiquidBox(min: (0.0, 0.0, 0.0), max: (0.146, 0.292, 0.146))])"
        )
    };
    let run = |source: f32| {
        let mut sim =
            HeadlessSim::new(&scene(&text(source)), None).unwrap_or_else(|e| panic!("{e}"));
        sim.advance(17, |_| {}).unwrap_or_else(|e| panic!("{e}"));
        assert!(
            sim.rows.iter().all(|r| r.liquid == 3456),
            "particles conserved"
        );
        volume_and_energy(&sim.rows)
    };
    let (drift, energy) = run(2.0);
    let (drift_off, _) = run(0.0);
    assert!(drift <= 0.005, "volume drift {drift} with the source");
    assert!(energy <= 1.0 + 1e-4, "energy rose to {energy} of its start");
    assert!(
        drift_off > 2.0 * drift && drift_off > 0.005,
        "without the source the drift is {drift_off}: the case must tell them apart"
    );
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

/// An `IceMesh` is voxelised on the CPU and filled on the GPU through the spawn kernel's bit
/// mask: a wedge (x + y <= L over a square footprint) spawns exactly the particles the CPU
/// counted, every one of them inside the wedge, about half of its bounding box's lattice;
/// a missing mesh file is an error naming the body's field.
#[test]
fn ice_mesh_fills_exactly_its_voxelised_lattice() {
    let _g = gpu();
    let dir = std::env::temp_dir().join(format!("phasefluid-mesh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let obj = dir.join("wedge.obj");
    std::fs::write(
        &obj,
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 0 1 1\n\
         f 1 3 2\nf 4 5 6\nf 1 2 5\nf 1 5 4\nf 1 4 6\nf 1 6 3\nf 2 3 6\nf 2 6 5\n",
    )
    .expect("write the wedge");
    let text = format!(
        "(domain: (size: (0.4, 0.4, 0.4), resolution: (16, 16, 16), capacity: 20000),
          solver: (gravity: (0.0, 0.0, 0.0), dump_every: 1),
          bodies: [IceMesh(path: \"{}\", min: (0.1, 0.0, 0.1), max: (0.3, 0.2, 0.3),
                           temperature: 263.15)])",
        obj.display()
    );
    let s = scene(&text);
    let mut sim = HeadlessSim::new(&s, None).unwrap_or_else(|e| panic!("{e}"));
    sim.advance(2, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let last = sim.rows.last().expect("rows");
    let planned = sim.ledger().count;
    assert_eq!(
        last.solid, planned,
        "GPU and CPU disagree on the mesh's particles"
    );
    assert_eq!(last.rejected, 0);
    let dump = sim.dumps.last().expect("a particle dump");
    let spacing = s
        .fluid_domain()
        .unwrap()
        .particle_spacing(phasefluid::domain::SpawnPhase::Solid);
    let box_points = (0.2 / spacing).round().powi(3);
    let frac = planned as f32 / box_points;
    assert!((0.4..0.6).contains(&frac), "wedge fills {frac} of its box");
    for p in dump.particles.iter().filter(|p| p[0] == 1.0) {
        let (x, y) = (p[1] - 0.1, p[2]);
        assert!(
            x >= 0.0 && y >= 0.0 && x + y <= 0.2 + 1e-4,
            "ice particle at ({}, {}, {}) is outside the wedge",
            p[1],
            p[2],
            p[3]
        );
    }
    let missing = text.replace("wedge.obj", "no-such-mesh.obj");
    match FluidScene::from_ron(&missing, "test.ron") {
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.contains("bodies[0].path") && msg.contains("no-such-mesh.obj"),
                "{msg}"
            );
        }
        Ok(_) => panic!("a missing mesh file was accepted"),
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Ice bodies keep their books (issue #3): a fixed block melting in warm water loses
/// particles and its `IceBodyState` follows; liquid frozen by a cold wall away from any body
/// joins the domain's `FrozenIce` body; and every solid particle belongs to some body.
#[test]
fn ice_bodies_track_melting_and_freezing() {
    use phasefluid::ice::{FrozenIce, IceBodyState};
    let _g = gpu();
    let melt = scene(
        "(domain: (size: (0.1, 0.1, 0.1), resolution: (8, 8, 8), capacity: 8000),
          solver: (thermal_time_scale: 20000.0),
          bodies: [LiquidBox(min: (0.0, 0.045, 0.0), max: (0.1, 0.09, 0.1), temperature: 333.15),
                   IceBox(min: (0.03, 0.0, 0.03), max: (0.07, 0.04, 0.07), temperature: 268.15)])",
    );
    let mut sim = HeadlessSim::new(&melt, None).unwrap_or_else(|e| panic!("{e}"));
    sim.advance(60, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let first = sim.rows.first().expect("rows").clone();
    let last = sim.rows.last().expect("rows").clone();
    assert!(
        last.solid < first.solid,
        "the block melts: {} -> {}",
        first.solid,
        last.solid
    );
    let in_bodies: u32 = last.bodies.iter().map(|b| b.particles).sum();
    let prev = &sim.rows[sim.rows.len() - 2];
    assert_eq!(in_bodies, prev.solid, "every solid particle is in a body");
    let world = sim.app.world_mut();
    let mut q = world.query_filtered::<&IceBodyState, Without<FrozenIce>>();
    let block: Vec<IceBodyState> = q.iter(world).cloned().collect();
    assert_eq!(block.len(), 1);
    let row = &last.bodies[block[0].slot as usize];
    assert!(block[0].particles <= row.particles + 64 && block[0].particles < first.solid);
    assert!((block[0].mass - block[0].particles as f32 * last.particle_mass).abs() < 1e-6);

    // water at 0 °C frozen from a wall at -20 °C, no ice body at all
    let freeze = scene(
        "(domain: (size: (0.004, 0.002, 0.002), resolution: (8, 4, 4), capacity: 2000),
          solver: (frame_dt: 5.0, gravity: (0.0, 0.0, 0.0), density_correction: false),
          bodies: [LiquidBox(min: (0.0, 0.0, 0.0), max: (0.004, 0.002, 0.002), temperature: 273.15),
                   HeatEmitter(region: Wall(XMin), output: Temperature(253.15))])",
    );
    let mut sim = HeadlessSim::new(&freeze, None).unwrap_or_else(|e| panic!("{e}"));
    sim.advance(12, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let last = sim.rows.last().expect("rows").clone();
    assert!(
        last.solid > 0 && last.liquid > 0,
        "a frozen layer: {} solid",
        last.solid
    );
    let world = sim.app.world_mut();
    let mut q = world.query_filtered::<&IceBodyState, With<FrozenIce>>();
    let frozen: Vec<IceBodyState> = q.iter(world).cloned().collect();
    assert_eq!(frozen.len(), 1, "one FrozenIce body");
    // the rigid stage counts before the frame's heat stage: the bodies lag the frame's
    // phase change by one row
    let prev = &sim.rows[sim.rows.len() - 2];
    assert_eq!(last.bodies[frozen[0].slot as usize].particles, prev.solid);
    assert!(frozen[0].particles > 0 && frozen[0].particles <= last.solid);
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

/// A dynamic ice cube released in water floats (REFERENCE.md §4): it neither sinks through
/// nor leaves, keeps every particle, and settles with ρ_ice/ρ_water = 0.917 of its volume
/// submerged, to issue #3's ±0.03 at 16³ too (the cube is 6.4 cells tall there; measured
/// error 0.006; 0.0075 at 32³ by `phasefluid validate ice-float`).
#[test]
fn dynamic_ice_floats_and_keeps_its_particles() {
    let _g = gpu();
    let rep = validate::ice_float(Size::Small).unwrap_or_else(|e| panic!("{e}"));
    // every metric at its own tolerance: the draft within issue #3's +- 0.03 at 16^3 too
    for m in &rep.metrics {
        assert!(m.pass, "{} = {} ({})", m.metric, m.value, m.source);
    }
}

/// The `IceBody` component: a dynamic body's `Transform` follows the simulation (it falls
/// under gravity onto the floor of an empty box and stops there); a body above the melting
/// point is refused with an error naming `temperature`, and spawns nothing until the game
/// corrects it.
#[test]
fn ice_body_component_writes_back_and_refuses_bad_input() {
    use phasefluid::ice::{IceBody, IceBodyState};
    let _g = gpu();
    let s = scene(
        "(domain: (size: (0.1, 0.1, 0.1), resolution: (8, 8, 8), capacity: 8000),
          bodies: [IceBox(min: (0.03, 0.05, 0.03), max: (0.07, 0.09, 0.07), temperature: 263.15, dynamic: true)])",
    );
    let mut sim = HeadlessSim::new(&s, None).unwrap_or_else(|e| panic!("{e}"));
    sim.advance(40, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let world = sim.app.world_mut();
    let mut q = world
        .query_filtered::<(&IceBody, &IceBodyState, &Transform), Without<phasefluid::ice::FrozenIce>>();
    let states: Vec<(IceBodyState, Transform)> =
        q.iter(world).map(|(_, s, t)| (s.clone(), *t)).collect();
    assert_eq!(states.len(), 1, "only the valid body was created");
    let (state, t) = &states[0];
    let last = sim.rows.last().expect("rows");
    assert_eq!(
        last.solid, state.particles,
        "every solid particle is in the body"
    );
    assert!(state.mass > 0.0);
    // free fall until it lands (0.05 m in 0.1 s): with no liquid, the coupled pressure
    // solve must add no force, so v = -g t to within 1 %
    let falling: Vec<_> = sim.rows.iter().filter(|r| r.time < 0.08).collect();
    assert!(falling.len() >= 3, "rows before landing: {}", falling.len());
    for r in falling {
        let vy = r.bodies[0].linear_velocity.y;
        let expect = -9.81 * r.time;
        assert!(
            (vy - expect).abs() < 0.01 * expect.abs(),
            "t {}: vy {vy}, free fall {expect}",
            r.time
        );
    }
    // fell from a centre at y = 0.07 m to the floor: centre at about half its height
    assert!(
        t.translation.y < 0.035 && t.translation.y > 0.01,
        "transform y {}",
        t.translation.y
    );
    assert!((t.translation.x - 0.05).abs() < 0.005 && (t.translation.z - 0.05).abs() < 0.005);
    // ice above its melting point: refused, naming the field; nothing is spawned
    let before = *sim
        .app
        .world()
        .resource::<phasefluid::sim::ParticleLedger>();
    let mut hot = IceBody::ice_box(Vec3::splat(0.01));
    hot.temperature = 280.0;
    let hot_entity = sim
        .app
        .world_mut()
        .spawn((hot, Transform::from_xyz(0.05, 0.08, 0.05)))
        .id();
    for _ in 0..5 {
        sim.app.update();
    }
    let d = sim.diagnostics();
    assert!(
        d.errors
            .iter()
            .any(|e| e.contains("IceBody") && e.contains("temperature")),
        "errors: {:?}",
        d.errors
    );
    let after = *sim
        .app
        .world()
        .resource::<phasefluid::sim::ParticleLedger>();
    assert_eq!(
        after.count, before.count,
        "the refused body spawned nothing"
    );
    // once the game fixes the field, the body is created
    if let Some(mut b) = sim.app.world_mut().get_mut::<IceBody>(hot_entity) {
        b.temperature = 263.15;
    }
    for _ in 0..3 {
        sim.app.update();
    }
    let fixed = *sim
        .app
        .world()
        .resource::<phasefluid::sim::ParticleLedger>();
    assert!(fixed.count > after.count, "the corrected body spawned");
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
/// (`heat_reset` in heat_transfer.wgsl): the thermal buoyancy of the next frame reads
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

/// A cube of ice released at rest under water, two cells above the floor, rises (issue #17
/// item 8): its net buoyancy (rho_water / rho_ice - 1) g = 0.87 m/s^2 over the ice's mass,
/// less with the water it must carry along. The first 0.2 s give its mean acceleration (a
/// constant acceleration from rest, fitted to the first and last frames), which must lie
/// between 0.3 m/s^2 (an added mass of 1.5 times the water it
/// displaces, more than a cube's 0.6-0.7 in open water) and 0.87 m/s^2 (no added mass).
/// The ice's share of a face was its splatted volume over the weight of the face's ice and
/// water together, which is less than the ice's volume where the two lattices overlap: the
/// faces then held about 0.9 of the cube, less than the 0.918 its weight needs, and it sank
/// (to the floor within 0.3 s).
#[test]
fn submerged_ice_rises_at_its_net_buoyancy() {
    let (a, detail) = mean_rise_acceleration(0.05, 12);
    assert!((0.3..=0.87).contains(&a), "{detail}");
}

/// The same cube released lying on the floor, under water, rises too (issue #17 item 8). Its
/// cells next to the floor held only ice, and the continuity of those cells kept it there
/// at any buoyancy (a suction cup): it could leave only if water flowed in beneath it. The
/// pressure solve gives the liquid a film share of the faces along the floor that the ice
/// covers (pressure_project `liquid_share`), and the body the buoyancy of the volume that
/// only the floor's faces hold (rigid_bodies `wall_weight`); with either one alone it stays.
/// Leaving a wall, it carries more water than in open water, so its mean acceleration over
/// 0.33 s must lie between 0.15 m/s^2 (an added mass of 4.5 times the water it displaces)
/// and the 0.87 m/s^2 of no added mass. It measures about 0.3.
#[test]
fn ice_lying_on_the_floor_under_water_rises() {
    let (a, detail) = mean_rise_acceleration(0.0, 20);
    assert!((0.15..=0.87).contains(&a), "{detail}");
}

/// A 0.1 m cube of dynamic ice released at rest with its lower face `bottom` above the floor
/// of a 0.4 m tank under 0.3 m of water: its mean acceleration 2 dy / t^2 over `frames`
/// frames, and a line that describes the run.
fn mean_rise_acceleration(bottom: f32, frames: u32) -> (f64, String) {
    let _g = gpu();
    let s = scene(&format!(
        "(domain: (size: (0.4, 0.45, 0.4), resolution: (16, 18, 16), capacity: 60000),
          solver: (frame_dt: 0.016666668),
          bodies: [LiquidBox(min: (0.0, 0.0, 0.0), max: (0.4, 0.3, 0.4), temperature: 273.15),
                   IceBox(min: (0.15, {bottom}, 0.15), max: (0.25, {top}, 0.25), temperature: 273.15,
                          dynamic: true)])",
        top = bottom + 0.1
    ));
    let mut sim = HeadlessSim::new(&s, None).unwrap_or_else(|e| panic!("{e}"));
    sim.advance(frames, |_| {})
        .unwrap_or_else(|e| panic!("{e}"));
    let centre = |r: &phasefluid::stats::FluidStatsRow| r.bodies.first().expect("a body").center.y;
    let first = sim.rows.first().expect("rows");
    let last = sim.rows.last().expect("rows");
    let n0 = first.particles;
    assert!(
        sim.rows.iter().all(|r| r.liquid + r.solid == n0),
        "no particle lost"
    );
    // the cube started at rest at t = 0; the first row is after one frame, so with
    // y = y0 + a t^2 / 2 the two rows give a without y0 (the centre of the ice lattice's
    // particles is not quite the box's)
    let (t1, t) = (first.time as f64, last.time as f64);
    let dy = (centre(last) - centre(first)) as f64;
    let a = 2.0 * dy / (t * t - t1 * t1);
    let detail = format!(
        "mean acceleration over {t:.3} s: {a:.3} m/s^2 (centre {:.4} m after one frame, {:.4} m at the end)",
        centre(first),
        centre(last)
    );
    (a, detail)
}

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
