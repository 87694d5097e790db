//! The sub-grid bubbles' case (paper §5.3, Fig. 5): `subgrid-bubbles`.

use super::{CaseReport, Metric, Size, Timing, gas::nonfinite_metric, parse, start};
use crate::gas::{GasInjector, subgrid::terminal_velocity};
use crate::headless::HeadlessSim;
use crate::stats::FluidStatsRow;

/// Bubble radius of the case, m (one radius, so that every bubble has one terminal velocity).
const RADIUS: f32 = 1.0e-3;

fn tank(n: u32, lid: bool) -> String {
    let side = 0.16f32;
    let h = side / n as f32;
    // the walls are closed: with air above the water its surface is free. Under a closed lid
    // a gas layer fills the space above the water, and the box is full, so gas cannot be
    // injected; single gas particles (half a cell wide boxes, one lattice site each) in
    // cells along the floor stand for it.
    let gas = if lid {
        let mut b = format!("GasBox(min: (0.0, 0.12, 0.0), max: ({side}, {side}, {side})),");
        for k in 1..n - 1 {
            let (x, z) = (k as f32 * h, (n / 2) as f32 * h);
            b.push_str(&format!(
                "\n        GasBox(min: ({x}, 0.0, {z}), max: ({}, {}, {})),",
                x + 0.5 * h,
                0.5 * h,
                z + 0.5 * h
            ));
        }
        b
    } else {
        // 1e-4 m³/s at 8³, the same particles per frame at finer grids: dilute enough that
        // the gas is sub-grid (where it crowds, it is grid gas)
        format!(
            "GasInjector(center: (0.08, 0.02, 0.08), size: (0.04, 0.02, 0.04), rate: {:e},
                    velocity: (0.0, 0.0, 0.0)),",
            1e-4 * (8.0 / n as f32).powi(3)
        )
    };
    format!(
        "(
    domain: (size: ({side}, {side}, {side}), resolution: ({n}, {n}, {n}), capacity: {cap},
             materials: (subgrid_bubbles: Some((radius_min: {RADIUS:e}, radius_max: {RADIUS:e})))),
    solver: (frame_dt: 0.016666668, check_finite: true),
    bodies: [
        LiquidBox(min: (0.0, 0.0, 0.0), max: ({side}, 0.12, {side})),
        {gas}
    ],
)",
        cap = n * n * n * 9,
    )
}

fn switch_injectors(sim: &mut HeadlessSim, on: bool) {
    let world = sim.app.world_mut();
    for mut inj in world.query::<&mut GasInjector>().iter_mut(world) {
        inj.enabled = on;
    }
}

/// Every particle in one phase, every frame, and the gas count (grid, sub-grid and burst)
/// unchanged once the injector stopped: 0, else the largest departure in particles.
fn books(rows: &[FluidStatsRow], stop: usize) -> f64 {
    let gas_at_stop = rows.get(stop).map_or(0, |r| r.gas + r.burst);
    rows.iter()
        .enumerate()
        .map(|(k, r)| {
            let phases = (r.liquid + r.solid + r.gas + r.burst + r.outflow) as i64;
            let mut d = (r.particles as i64 - phases).abs();
            if k >= stop {
                d += (r.gas as i64 + r.burst as i64 - gas_at_stop as i64).abs();
            }
            d as f64
        })
        .fold(0.0, f64::max)
}

/// subgrid-bubbles: air injected at the bottom of a 16 cm tank of still water, 12 cm deep,
/// for 0.25 s (1e-4 m³/s at 8³, 100 particles a second at any size), as sub-grid bubbles of
/// one radius (1 mm). Two runs:
/// - an open top: the bubbles rise and burst at the surface. Their slip against the liquid
///   (the drag's, mean over the bubbles, every frame they are at least three) is held to the
///   Schiller–Naumann terminal velocity of a 1 mm bubble, 0.208 m/s (REFERENCE.md §4); the
///   bubbles rise faster than they slip, as the drag's reaction lifts the water (two-way
///   coupling); all have burst by the end.
/// - a closed lid with a trapped gas layer: single gas particles on the floor (one a cell
///   along a row; gas cannot be injected into the full box) rise and join the layer (paper
///   §5.3: "absorbed naturally when they encounter large bubbles"); none is left sub-grid and
///   none burst.
///
/// In both, every particle is in one phase every frame, and the gas count is unchanged after
/// the injector stops (the books; nothing is lost).
pub fn subgrid_bubbles(size: Size) -> Result<CaseReport, String> {
    let (n, seconds) = match size {
        Size::Full => (16u32, 1.0f32),
        Size::Small => (8, 0.75),
        Size::Sweep(s) => (s.cells, 1.0),
    };
    let case = "subgrid-bubbles";
    let mut metrics = Vec::new();
    let mut table =
        vec!["run | t (s) | sub-grid bubbles | slip (m/s) | rise (m/s) | grid gas | burst".into()];
    let mut adapter = String::new();
    let mut all_rows = Vec::new();
    for lid in [false, true] {
        let run = if lid { "lid" } else { "open" };
        let scene = parse(&tank(n, lid), case)?;
        let dt = scene.solver.frame_dt as f64;
        let on = (0.25 / dt).round() as u32;
        let steps = (seconds as f64 / dt).round() as u32;
        let mut sim = start(&scene, size)?;
        sim.advance(on, |_| {})?;
        switch_injectors(&mut sim, false);
        sim.advance(steps - on, |_| {})?;
        let rows = &sim.rows;
        let last = rows.last().ok_or("no statistics")?;
        let g = scene.solver.gravity.length() as f64;
        let materials = scene.domain.materials;
        let mu = materials
            .subgrid_bubbles
            .map_or(1.0016e-3, |s| s.liquid_viscosity as f64);
        let u_t = terminal_velocity(
            RADIUS as f64,
            materials.liquid_density as f64,
            materials.gas_density as f64,
            mu,
            g,
        );
        for r in rows.iter().step_by(6) {
            table.push(format!(
                "{run} | {:.3} | {} | {:.4} | {:.4} | {} | {}",
                r.time,
                r.subgrid_bubbles,
                r.subgrid_slip,
                r.subgrid_rise,
                r.gas.saturating_sub(r.subgrid_bubbles),
                r.burst
            ));
        }
        let settled: Vec<&FluidStatsRow> = rows.iter().filter(|r| r.subgrid_bubbles >= 3).collect();
        let weight: f64 = settled.iter().map(|r| r.subgrid_bubbles as f64).sum();
        let mean = |f: &dyn Fn(&FluidStatsRow) -> f32| {
            settled
                .iter()
                .map(|r| f(r) as f64 * r.subgrid_bubbles as f64)
                .sum::<f64>()
                / weight.max(1.0)
        };
        let slip = mean(&|r| r.subgrid_slip);
        let rise = mean(&|r| r.subgrid_rise);
        let src = "Schiller & Naumann 1933 terminal velocity (REFERENCE.md §4)";
        let m = |name: &str, v: f64, tol: Option<f64>, src: &str| {
            Metric::new(case, &format!("{run}_{name}"), v, tol, src)
        };
        metrics.push(m(
            "bubble_frames",
            if settled.is_empty() { 1.0 } else { 0.0 },
            Some(0.0),
            "frames with three or more sub-grid bubbles exist",
        ));
        metrics.push(m("slip_error", ((slip - u_t) / u_t).abs(), Some(0.02), src));
        metrics.push(m("slip_m_s", slip, None, src));
        metrics.push(m("terminal_m_s", u_t, None, src));
        metrics.push(m(
            "books",
            books(rows, on as usize),
            Some(0.0),
            "every particle in one phase; no gas made or lost after the injector stops",
        ));
        metrics.push(nonfinite_metric(case, rows, "no NaN"));
        if lid {
            metrics.push(m(
                "subgrid_left",
                last.subgrid_bubbles as f64,
                Some(0.0),
                "paper §5.3: sub-grid bubbles join the large bubble they meet",
            ));
            metrics.push(m(
                "burst",
                last.burst as f64,
                Some(0.0),
                "a closed tank: nothing bursts",
            ));
        } else {
            // rise > slip: the water moves up with the bubbles
            metrics.push(m(
                "slip_over_rise",
                slip / rise.max(f64::MIN_POSITIVE),
                Some(0.98),
                "two-way coupling: the drag's reaction lifts the liquid",
            ));
            metrics.push(m("rise_m_s", rise, None, "mean rise velocity"));
            metrics.push(m(
                "gas_left",
                last.gas as f64,
                Some(0.0),
                "paper §5.3: bubbles that reach the surface are deleted (counted as burst)",
            ));
        }
        adapter = sim.adapter();
        all_rows.extend(sim.rows.iter().cloned());
    }
    Ok(CaseReport {
        metrics,
        table,
        adapter,
        timing: Timing::of(&all_rows),
    })
}

/// A column of sub-grid bubbles under the closed lid of a box full of water: `n` cells a
/// side, 1 cm cells, four gas particles one above the other (two cells up from the floor,
/// one lattice site each) on one vertical line, with the given IISPH iterations.
fn crowd_scene(n: u32, iterations: u32) -> String {
    let h = 0.01f32;
    let side = n as f32 * h;
    let (x, z) = ((n / 2) as f32 * h, (n / 2) as f32 * h);
    let gas: String = (0..4)
        .map(|k| {
            let y = k as f32 * 0.5 * h;
            format!(
                "\n        GasBox(min: ({x}, {y}, {z}), max: ({}, {}, {})),",
                x + 0.5 * h,
                y + 0.5 * h,
                z + 0.5 * h
            )
        })
        .collect();
    format!(
        "(
    domain: (size: ({side}, {side}, {side}), resolution: ({n}, {n}, {n}), capacity: {cap},
             materials: (subgrid_bubbles: Some((radius_min: {RADIUS:e}, radius_max: {RADIUS:e},
                                                pressure_iterations: {iterations})))),
    solver: (frame_dt: 0.016666668, check_finite: true, dump_every: 1),
    bodies: [
        LiquidBox(min: (0.0, 0.0, 0.0), max: ({side}, {side}, {side})),{gas}
    ],
)",
        cap = n * n * n * 9,
    )
}

/// The largest SPH density of any sub-grid bubble among the others (the kernel and rest
/// density of the GPU's pressure, [`crate::gas::subgrid::kernel`]), in units of the rest
/// density, and the number of bubbles, of one particle dump.
fn bubble_density(dump: &crate::stats::ParticleDump, h: f64) -> (f64, usize) {
    let bubbles: Vec<[f64; 3]> = dump
        .particles
        .iter()
        .filter(|p| p[0] as u32 == 3)
        .map(|p| [p[1] as f64, p[2] as f64, p[3] as f64])
        .collect();
    let rest = crate::gas::subgrid::lattice_density();
    let max = bubbles
        .iter()
        .map(|a| {
            bubbles
                .iter()
                .map(|b| {
                    let r = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2))
                        .sqrt();
                    crate::gas::subgrid::kernel(r / h) / 8.0
                })
                .sum::<f64>()
                / rest
        })
        .fold(0.0, f64::max);
    (max, bubbles.len())
}

/// subgrid-crowd: the IISPH pressure between sub-grid bubbles (paper §5.3). Four bubbles rise
/// in single file to the closed lid of a box full of water (no free air: they cannot burst),
/// where the lid stops them at one point. Without a pressure they pile onto one another
/// there, four parcels in the room of one: SPH density 1.27 of the rest density (that of a
/// parcel among the liquid's own particles). With the shipped iterations the pressure must
/// hold every bubble within 1 % of the rest density (IISPH's usual target, Ihmsen et al.
/// 2014) in every frame while two or more are sub-grid; one and two iterations are reported
/// beside it. The run without the pressure must crowd past 1.2, or the case could not tell.
/// The gas count never changes (none is made or lost), and nothing is NaN.
pub fn subgrid_crowd(size: Size) -> Result<CaseReport, String> {
    let (n, seconds) = match size {
        Size::Full => (12u32, 1.0f32),
        Size::Small => (8, 0.6),
        Size::Sweep(s) => (s.cells, 1.0),
    };
    let case = "subgrid-crowd";
    let h = 0.01f64;
    let mut metrics = Vec::new();
    let mut table = vec!["run | t (s) | sub-grid bubbles | grid gas | max density / rest".into()];
    let mut adapter = String::new();
    let mut all_rows = Vec::new();
    let shipped = crate::gas::subgrid::SubgridBubbles::default().pressure_iterations;
    // no pressure, one and two iterations (reported), and the default (held to the bound)
    for iterations in [0u32, 1, 2, shipped] {
        let run = if iterations == 0 {
            "no_pressure".to_string()
        } else {
            format!("iisph_{iterations}")
        };
        let scene = parse(&crowd_scene(n, iterations), case)?;
        let steps = (seconds / scene.solver.frame_dt).round() as u32;
        let mut sim = start(&scene, size)?;
        sim.advance(steps, |_| {})?;
        let rows = &sim.rows;
        let mut worst = 0.0f64;
        let mut crowded_frames = 0usize;
        for d in &sim.dumps {
            let (rho, count) = bubble_density(d, h);
            if count >= 2 {
                crowded_frames += 1;
                worst = worst.max(rho);
            }
            if d.step % 6 == 0 {
                let r = rows.iter().find(|r| r.step == d.step);
                table.push(format!(
                    "{run} | {:.3} | {count} | {} | {rho:.4}",
                    r.map_or(f32::NAN, |r| r.time),
                    r.map_or(0, |r| r.gas.saturating_sub(r.subgrid_bubbles)),
                ));
            }
        }
        let m = |name: &str, v: f64, tol: Option<f64>, src: &str| {
            Metric::new(case, &format!("{run}_{name}"), v, tol, src)
        };
        metrics.push(m(
            "books",
            books(rows, 0),
            Some(0.0),
            "every particle in one phase; a sealed box: no gas made or lost",
        ));
        metrics.push(nonfinite_metric(case, rows, "no NaN"));
        metrics.push(m(
            "bubble_frames",
            crowded_frames as f64,
            None,
            "frames with two or more sub-grid bubbles",
        ));
        if iterations == 0 {
            metrics.push(m(
                "max_density",
                worst,
                None,
                "without a pressure the parcels pile up at the lid",
            ));
            metrics.push(m(
                "did_not_crowd",
                if worst > 1.2 { 0.0 } else { 1.0 },
                Some(0.0),
                "the case can fail: without the pressure the bubbles crowd past 1.2 of the rest density",
            ));
        } else {
            metrics.push(m(
                "max_density_excess",
                worst - 1.0,
                (iterations == shipped).then_some(0.01),
                "IISPH holds the bubbles at the rest density (1 %, Ihmsen et al. 2014)",
            ));
            metrics.push(m(
                "no_bubble_frames",
                if crowded_frames == 0 { 1.0 } else { 0.0 },
                Some(0.0),
                "two or more bubbles were sub-grid in some frame",
            ));
        }
        adapter = sim.adapter();
        all_rows.extend(sim.rows.iter().cloned());
    }
    Ok(CaseReport {
        metrics,
        table,
        adapter,
        timing: Timing::of(&all_rows),
    })
}
