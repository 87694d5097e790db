//! The plugin's shape, on the software adapter: it runs within WebGPU's default device
//! limits with results bit-identical to an unconstrained device, and a feature left out of
//! `PhaseFluidPlugins` is named when a scene needs it while the rest still runs.

use std::sync::Mutex;

use phasefluid::{
    headless::{HeadlessOptions, HeadlessSim},
    prelude::*,
    scene::FluidScene,
    stats::FluidStatsRow,
};

/// One GPU app at a time (lavapipe on two cores).
static GPU: Mutex<()> = Mutex::new(());

fn gpu() -> std::sync::MutexGuard<'static, ()> {
    GPU.lock().unwrap_or_else(|e| e.into_inner())
}

fn scene(text: &str) -> FluidScene {
    FluidScene::from_ron(text, "test.ron").unwrap_or_else(|e| panic!("{e}"))
}

/// Small versions of the four cases issue #14 names: a tank at rest, a dam break, warm water
/// melting ice under an emitter, and a dynamic ice cube floating in water.
const CASES: [(&str, &str); 4] = [
    (
        "tank",
        "(domain: (size: (0.5, 0.5, 0.25), resolution: (16, 16, 8), capacity: 20000),
          solver: (frame_dt: 0.0166666667),
          bodies: [LiquidBox(min: (0.0, 0.0, 0.0), max: (0.5, 0.25, 0.25))])",
    ),
    (
        "dam break",
        "(domain: (size: (0.5, 0.25, 0.125), resolution: (16, 8, 4), capacity: 6000),
          solver: (frame_dt: 0.0166666667),
          bodies: [LiquidBox(min: (0.0, 0.0, 0.0), max: (0.2, 0.2, 0.125))])",
    ),
    (
        "melting",
        "(domain: (size: (0.32, 0.32, 0.32), resolution: (16, 16, 16), capacity: 40000),
          solver: (frame_dt: 0.0166666667, thermal_time_scale: 20000.0),
          bodies: [
            IceBox(min: (0.1, 0.0, 0.1), max: (0.22, 0.1, 0.22), temperature: 268.15),
            LiquidBox(min: (0.0, 0.0, 0.0), max: (0.1, 0.08, 0.32), temperature: 333.15),
          ])",
    ),
    (
        "ice float",
        "(domain: (size: (0.2, 0.2, 0.2), resolution: (16, 16, 16), capacity: 40000),
          solver: (frame_dt: 0.016666668),
          bodies: [
            LiquidBox(min: (0.0, 0.0, 0.0), max: (0.2, 0.08, 0.2), temperature: 273.15),
            IceBox(min: (0.06, 0.085, 0.06), max: (0.14, 0.165, 0.14), temperature: 273.15,
                   dynamic: true),
          ])",
    ),
];

const STEPS: u32 = 6;

fn run(text: &str, limits: Option<wgpu::Limits>) -> (HeadlessSim, Vec<[f32; 8]>) {
    let s = scene(text);
    let mut settings = s.solver.clone();
    settings.dump_every = STEPS;
    let options = HeadlessOptions {
        settings: Some(settings),
        limits,
        ..Default::default()
    };
    let mut sim = HeadlessSim::with_options(&s, options).unwrap_or_else(|e| panic!("{e}"));
    sim.advance(STEPS, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let dump = sim.dumps.last().expect("a particle dump").particles.clone();
    (sim, dump)
}

/// Which of the on-demand features' kernels (heat, ice, gas) each case compiles: only
/// those its scene uses (`FluidRegistry::add_kernels_on_demand`), and all of the liquid's.
fn compiles_only_what_it_uses(name: &str, sim: &HeadlessSim) {
    let compiled = sim.compiled_kernels();
    let has = |set: &[phasefluid::sim::registry::KernelDef]| {
        let n = set.iter().filter(|k| compiled.contains(k)).count();
        assert!(
            n == 0 || n == set.len(),
            "{name}: {n} of {} of one feature's kernels compiled",
            set.len()
        );
        n > 0
    };
    assert!(
        has(phasefluid::liquid::stages::KERNELS),
        "{name}: the liquid"
    );
    // an IceBox is a rigid body, static or dynamic, and ice needs heat
    let want = match name {
        "melting" | "ice float" => (true, true),
        _ => (false, false),
    };
    let heat = has(phasefluid::heat::stages::KERNELS);
    let ice = has(phasefluid::ice::stages::KERNELS);
    assert_eq!((heat, ice), want, "{name}: (heat, rigid ice) compiled");
    assert!(!has(phasefluid::gas::stages::KERNELS), "{name}: no gas");
}

fn conserved(r: &FluidStatsRow) -> u32 {
    r.liquid + r.solid + r.gas + r.outflow
}

/// WebGPU's default limits (`wgpu::Limits::default()`: 8 storage buffers per shader stage,
/// 4 bind groups, 128 MiB per binding) are enough for every case, and constraining the
/// device to them changes no particle by a single bit: each kernel binds only what it uses.
/// Each case compiles only the features it uses.
#[test]
fn webgpu_default_limits_run_every_case_bit_for_bit() {
    let _g = gpu();
    for (name, text) in CASES {
        let (constrained, a) = run(text, Some(wgpu::Limits::default()));
        let d = constrained.diagnostics();
        assert!(d.errors.is_empty(), "{name}: {:?}", d.errors);
        compiles_only_what_it_uses(name, &constrained);
        let rows = &constrained.rows;
        assert_eq!(rows.len() as u32, STEPS, "{name}: every step ran");
        let first = conserved(&rows[0]);
        assert!(first > 0, "{name}: particles spawned");
        assert!(
            rows.iter()
                .all(|r| conserved(r) == first && r.max_speed.is_finite()),
            "{name}: no particle lost, every speed finite"
        );
        let (_, b) = run(text, None);
        assert_eq!(a.len(), b.len(), "{name}");
        let same = a.iter().zip(&b).filter(|(p, q)| p == q).count();
        assert_eq!(
            same,
            a.len(),
            "{name}: constrained limits changed particles"
        );
    }
}

/// A boiling tank (12³, water at 99 °C over a 2·10⁸ W/m³ bottom layer, a small seed pool):
/// its seeding gathers released gas at nucleation sites and hands out pool slots, work that
/// many threads race for. It repeats bit for bit, and within WebGPU's default limits, once
/// gas has been seeded (issue #16: boiling_pot differed from run to run before the seeding
/// was made deterministic). Its bubbles are sub-grid bubbles, whose drag on the liquid is
/// summed by atomics: that repeats too.
#[test]
fn boiling_repeats_bit_for_bit_within_default_limits() {
    let _g = gpu();
    let text = "(domain: (size: (0.12, 0.12, 0.12), resolution: (12, 12, 12), capacity: 16000,
                  materials: (boiling: Some((seed_pool: 1500)), subgrid_bubbles: Some(()))),
                 solver: (frame_dt: 0.016666668),
                 bodies: [
                   LiquidBox(min: (0.0, 0.0, 0.0), max: (0.12, 0.11, 0.12), temperature: 372.15),
                   HeatEmitter(region: Box(min: (0.0, 0.0, 0.0), max: (0.12, 0.02, 0.12)),
                               output: Power(57600.0)),
                 ])";
    let (constrained, a) = run(text, Some(wgpu::Limits::default()));
    let d = constrained.diagnostics();
    assert!(d.errors.is_empty(), "{:?}", d.errors);
    let books = constrained
        .rows
        .last()
        .and_then(|r| r.gas_books.clone())
        .expect("the release stage ran");
    assert!(books.seeds > 0, "no gas was seeded: {books:?}");
    assert!(
        constrained.rows.iter().any(|r| r.subgrid_bubbles > 0),
        "no sub-grid bubble"
    );
    let (_, b) = run(text, None);
    assert_eq!(a.len(), b.len());
    let differ = a.iter().zip(&b).filter(|(p, q)| p != q).count();
    assert_eq!(differ, 0, "{differ} particles differ between two runs");
}

/// A scene that needs a feature the app left out: the component is named with the plugin
/// to add (the headless runner stops at the first error; a game logs it and goes on), and
/// without those components the remaining features run on their own.
#[test]
fn a_disabled_feature_is_named_and_the_rest_runs() {
    let _g = gpu();
    let without_heat_and_ice = HeadlessOptions {
        features: |g| g.disable::<HeatPlugin>().disable::<IcePlugin>(),
        ..Default::default()
    };
    let domain = "domain: (size: (0.5, 0.25, 0.125), resolution: (16, 8, 4), capacity: 8000),
                  solver: (frame_dt: 0.0166666667)";
    let water = "LiquidBox(min: (0.0, 0.0, 0.0), max: (0.2, 0.2, 0.125), temperature: 333.15)";
    for (body, component, plugin) in [
        (
            "HeatEmitter(region: Wall(YMin), output: Temperature(373.15))",
            "HeatEmitter",
            "HeatPlugin",
        ),
        (
            "IceBox(min: (0.3, 0.0, 0.0), max: (0.4, 0.05, 0.125), temperature: 263.15)",
            "IceBody",
            "IcePlugin",
        ),
    ] {
        let s = scene(&format!("({domain}, bodies: [{water}, {body}])"));
        let options = HeadlessOptions {
            features: without_heat_and_ice.features,
            ..Default::default()
        };
        match HeadlessSim::with_options(&s, options) {
            Ok(_) => panic!("a {component} without {plugin} was accepted silently"),
            Err(e) => assert!(
                e.contains(component) && e.contains(plugin),
                "the error names neither {component} nor {plugin}: {e}"
            ),
        }
    }
    // warm water alone: the liquid runs, no heat or rigid stage is registered or run, and
    // the 60 °C water keeps its temperature to the bit
    let s = scene(&format!("({domain}, bodies: [{water}])"));
    let mut sim =
        HeadlessSim::with_options(&s, without_heat_and_ice).unwrap_or_else(|e| panic!("{e}"));
    sim.advance(10, |_| {}).unwrap_or_else(|e| panic!("{e}"));
    let (first, last) = (&sim.rows[0], sim.rows.last().expect("rows"));
    assert_eq!(conserved(last), conserved(first));
    assert!(last.front_x > first.front_x, "the liquid flows");
    assert!(sim.rows.iter().all(|r| !r.ran("heat") && !r.ran("rigid")));
    assert_eq!(last.mean_temp_liquid, first.mean_temp_liquid);
    let stages = sim.stage_names();
    assert!(
        !stages.contains(&"heat") && !stages.contains(&"rigid"),
        "{stages:?}"
    );
    assert!(stages.contains(&"pressure"), "{stages:?}");
}
