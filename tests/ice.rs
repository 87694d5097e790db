//! Headless GPU tests of the ice bodies (lavapipe): meshes, melting and freezing bodies,
//! dynamic ice that floats, rises and leaves a floor, and the `IceBody` component's contract.
//!
//! The tests share one GPU and run one at a time.

mod common;

use bevy::prelude::*;
use common::{gpu, scene};
use phasefluid::{
    headless::HeadlessSim,
    scene::FluidScene,
    validate::{self, Size},
};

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
