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
