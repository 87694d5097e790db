//! The gas cases (issue #16): `two-phase-rest` (water under a trapped layer of gas at the
//! water–air density ratio) and `bubble-rise` (one large bubble rising through still water
//! and bursting at the surface).

use super::{CaseReport, Metric, Size, Timing, parse, start};
use crate::stats::{FluidStatsRow, ParticleDump};

/// Mass bookkeeping of the gas feature at one step: liquid + gas + burst particles are all
/// the particles (nothing is created or lost), and gas + burst is the gas spawned.
fn gas_balance(rows: &[FluidStatsRow], gas0: u32) -> f64 {
    rows.iter()
        .map(|r| {
            let total = r.particles as f64;
            let accounted = (r.liquid + r.solid + r.gas + r.burst + r.outflow) as f64;
            let gas = (r.gas + r.burst) as f64 - gas0 as f64;
            let m_g = r.gas_particle_mass as f64;
            let m_l = r.particle_mass as f64;
            let whole = (r.liquid + r.solid) as f64 * m_l + gas0 as f64 * m_g;
            (((total - accounted) * m_l).abs() + (gas * m_g).abs()) / whole.max(f64::MIN_POSITIVE)
        })
        .fold(0.0, f64::max)
}

/// No stage made a NaN or Inf, and every speed is finite.
fn all_finite(rows: &[FluidStatsRow]) -> bool {
    rows.iter()
        .all(|r| r.nonfinite_stage.is_none() && r.max_speed.is_finite())
}

/// The `nonfinite` metric of a case: 1 if any stage made a NaN or Inf or a speed is not
/// finite, else 0 (tolerance 0).
pub(super) fn nonfinite_metric(case: &str, rows: &[FluidStatsRow], source: &str) -> Metric {
    let bad = if all_finite(rows) { 0.0 } else { 1.0 };
    Metric::new(case, "nonfinite", bad, Some(0.0), source)
}

/// The water level of `two_phase_rest_scene`, in metres (half its 0.4 m box).
pub const TWO_PHASE_REST_LEVEL: f32 = 0.2;

/// The sealed tank of `two-phase-rest` at n³ cells: a 0.4 m box, water below 0.2 m and gas
/// above at 1000:1, both on lattices jittered by a quarter of their spacing, no free air.
pub fn two_phase_rest_scene(n: u32) -> Result<crate::scene::FluidScene, String> {
    let side = 2.0 * TWO_PHASE_REST_LEVEL;
    let level = TWO_PHASE_REST_LEVEL;
    let text = format!(
        "(
    domain: (size: ({side}, {side}, {side}), resolution: ({n}, {n}, {n}), capacity: {cap},
             materials: (liquid_density: 1000.0, gas_density: 1.0)),
    solver: (frame_dt: 0.016666668, check_finite: true),
    bodies: [
        LiquidBox(min: (0.0, 0.0, 0.0), max: ({side}, {level}, {side}), temperature: 293.15, jitter: 0.25),
        GasBox(min: (0.0, {level}, 0.0), max: ({side}, {side}, {side}), jitter: 0.25),
    ],
)",
        cap = n * n * n * 8 + 64,
    );
    parse(&text, "two-phase-rest")
}

/// two-phase-rest: a closed tank, the lower half water and the upper half gas (1.204 kg/m³
/// against 998.2: 829:1, and the case sets 1000:1 exactly), both on a jittered lattice so
/// that the start is no discrete equilibrium. The exact answer is u = 0 with hydrostatic
/// pressure in each phase. There is no free air anywhere, so the pressure problem is pure
/// Neumann and the solve holds its reference cell, the lowest gas cell, at p = 0. Reports
/// the largest particle speed (gas included) over the last second against √(gH) (issue
/// #16: ≤ 0.05 after 5 s), and whether anything burst or went non-finite.
pub fn two_phase_rest(size: Size) -> Result<CaseReport, String> {
    let (n, seconds) = match size {
        Size::Full => (32u32, 5.0f32),
        Size::Small => (12, 0.5),
        Size::Sweep(s) => (s.cells, 5.0),
    };
    let scene = two_phase_rest_scene(n)?;
    let level = TWO_PHASE_REST_LEVEL;
    let steps = (seconds / scene.solver.frame_dt).round() as u32;
    let g = scene.solver.gravity.length() as f64;
    let scale = (g * level as f64).sqrt();
    let mut sim = start(&scene, size)?;
    sim.advance(steps, |_| {})?;
    let rows = &sim.rows;
    let first = rows.first().ok_or("no statistics")?;
    let last = rows.last().ok_or("no statistics")?;
    // the last second (the last quarter of a shorter run)
    let late = |r: &&FluidStatsRow| r.time > seconds - 1.0f32.min(0.25 * seconds);
    let v_late = rows
        .iter()
        .filter(late)
        .map(|r| r.max_speed as f64)
        .fold(0.0, f64::max);
    let v_all = rows.iter().map(|r| r.max_speed as f64).fold(0.0, f64::max);
    let case = "two-phase-rest";
    let src = "issue #16: max|u| <= 0.05 sqrt(gH) after 5 s, no NaN; REFERENCE.md §4 (u = 0)";
    // each frame's most iterations in a substep, the median over the run
    let mut iterations: Vec<u32> = rows.iter().map(|r| r.pressure_iterations).collect();
    iterations.sort_unstable();
    let pressure_median = iterations.get(iterations.len() / 2).copied().unwrap_or(0) as f64;
    let gas0 = first.gas + first.burst;
    Ok(CaseReport {
        metrics: vec![
            Metric::new(
                case,
                "late_speed_over_sqrt_gH",
                v_late / scale,
                Some(0.05),
                src,
            ),
            Metric::new(case, "max_speed_over_sqrt_gH", v_all / scale, None, src),
            nonfinite_metric(case, rows, src),
            Metric::new(
                case,
                "gas_burst_fraction",
                last.burst as f64 / gas0.max(1) as f64,
                Some(0.0),
                "the gas is closed in by the lid: nothing may burst",
            ),
            Metric::new(
                case,
                "gas_balance",
                gas_balance(rows, gas0),
                Some(1e-6),
                "issue #16: every kilogram accounted for",
            ),
            Metric::new(
                case,
                "pressure_cg_iterations_median",
                pressure_median,
                // the multigrid's bound of issue #15
                Some(20.0),
                "issue #15: <= 20 multigrid CG iterations; across 1000:1 the V-cycle \
                 aggregates (shaders/solver/multigrid.wgsl) and the reference cell is gas \
                 (docs/GAS.md: median 2 at 12^3 and 24^3; 13 and 39 with a liquid one)",
            ),
        ],
        table: vec![format!(
            "{n}^3, {} s, {} liquid + {} gas particles; max speed {:.3e} m/s (late {:.3e}); \
             pressure CG {} it (res {:.1e}); liquid volume {:.5} -> {:.5} m^3",
            last.time,
            last.liquid,
            last.gas,
            v_all,
            v_late,
            last.pressure_iterations,
            last.pressure_residual,
            first.volume,
            last.volume
        )],
        adapter: sim.adapter(),
        timing: Timing::of(&sim.rows),
    })
}

/// The bubble in one dump: the gas centroid (m), and the connected groups of gas cells
/// (cells holding gas and no liquid particle, 6-connected).
struct Bubble {
    centroid: [f64; 3],
    groups: usize,
    gas: usize,
}

fn bubble_of(d: &ParticleDump, h: f32, n: [usize; 3]) -> Bubble {
    let mut sum = [0.0f64; 3];
    let mut count = 0usize;
    let idx = |p: &[f32; 8]| {
        let c = |a: usize| ((p[1 + a] / h).floor().max(0.0) as usize).min(n[a] - 1);
        c(0) + n[0] * (c(1) + n[1] * c(2))
    };
    let mut cell = vec![0u8; n[0] * n[1] * n[2]];
    for p in &d.particles {
        if p[0] == 2.0 {
            for a in 0..3 {
                sum[a] += p[1 + a] as f64;
            }
            count += 1;
            let i = idx(p);
            if cell[i] == 0 {
                cell[i] = 1;
            }
        }
    }
    for p in &d.particles {
        if p[0] == 0.0 {
            cell[idx(p)] = 2;
        }
    }
    // 6-connected groups of gas-only cells
    let mut groups = 0;
    let mut stack = Vec::new();
    for start in 0..cell.len() {
        if cell[start] != 1 {
            continue;
        }
        groups += 1;
        cell[start] = 3;
        stack.push(start);
        while let Some(i) = stack.pop() {
            let (x, y, z) = (i % n[0], (i / n[0]) % n[1], i / (n[0] * n[1]));
            let mut visit = |j: usize| {
                if cell[j] == 1 {
                    cell[j] = 3;
                    stack.push(j);
                }
            };
            if x > 0 {
                visit(i - 1);
            }
            if x + 1 < n[0] {
                visit(i + 1);
            }
            if y > 0 {
                visit(i - n[0]);
            }
            if y + 1 < n[1] {
                visit(i + n[0]);
            }
            if z > 0 {
                visit(i - n[0] * n[1]);
            }
            if z + 1 < n[2] {
                visit(i + n[0] * n[1]);
            }
        }
    }
    let c = |a: usize| sum[a] / count.max(1) as f64;
    Bubble {
        centroid: [c(0), c(1), c(2)],
        groups,
        gas: count,
    }
}

/// Terminal rise velocity of a spherical-cap bubble, U = 0.711 √(g d_e) (Davies and Taylor
/// 1950; Clift, Grace and Weber, *Bubbles, Drops and Particles*, 1978, eq. 8-9): the
/// inertial regime, independent of viscosity and surface tension, neither of which this
/// model has. Reported, not asserted: the bubble here is at most 8 cells across and
/// confined by walls 4 diameters apart, which slows it (Collins 1967).
pub fn davies_taylor(g: f64, d_e: f64) -> f64 {
    0.711 * (g * d_e).sqrt()
}

/// bubble-rise: a spherical bubble (D = 5 cm: 8 cells at the full size, 4 at `--small`)
/// starts at rest 1.2 D above the floor of a tank of still water 5 D deep and 4 D wide. It
/// must rise, stay one connected bubble until it reaches the surface, and burst there (all
/// of its gas removed within the run), with every kilogram accounted for. Reports the rise
/// velocity against time, and Davies and Taylor's terminal velocity for comparison.
pub fn bubble_rise(size: Size) -> Result<CaseReport, String> {
    let (cells_d, seconds) = match size {
        Size::Full => (8u32, 1.0f32),
        Size::Small => (4, 0.8),
        Size::Sweep(s) => (s.cells, 1.0),
    };
    let d = 0.05f32;
    let h = d / cells_d as f32;
    let (w, height, depth) = (4.0 * d, 6.0 * d, 5.0 * d);
    let n = [
        (w / h).round() as usize,
        (height / h).round() as usize,
        (w / h).round() as usize,
    ];
    let centre = [0.5 * w, 1.2 * d, 0.5 * w];
    let text = format!(
        "(
    domain: (size: ({w}, {height}, {w}), resolution: ({}, {}, {}), capacity: {cap}),
    solver: (frame_dt: 0.016666668, check_finite: true, dump_every: 3),
    bodies: [
        LiquidBox(min: (0.0, 0.0, 0.0), max: ({w}, {depth}, {w}), temperature: 293.15),
        GasSphere(center: ({}, {}, {}), radius: {r}),
    ],
)",
        n[0],
        n[1],
        n[2],
        centre[0],
        centre[1],
        centre[2],
        cap = n[0] * n[1] * n[2] * 8,
        r = 0.5 * d,
    );
    let scene = parse(&text, "bubble-rise")?;
    let steps = (seconds / scene.solver.frame_dt).round() as u32;
    let g = scene.solver.gravity.length() as f64;
    let mut sim = start(&scene, size)?;
    sim.advance(steps, |_| {})?;
    let rows = &sim.rows;
    let first = rows.first().ok_or("no statistics")?;
    let last = rows.last().ok_or("no statistics")?;
    let gas0 = first.gas + first.burst;
    let dt = scene.solver.frame_dt as f64;
    // the bubble while it is whole: before its gas starts to burst
    let mut table = vec![format!(
        "D = {cells_d} cells ({n:?} grid), {gas0} gas particles; Davies-Taylor U = {:.3} m/s",
        davies_taylor(g, d as f64)
    )];
    table.push("t (s) | centroid y (m) | rise velocity (m/s) | gas groups | gas particles".into());
    let mut prev: Option<(f64, f64)> = None;
    let mut split = 0usize;
    let mut whole_until = 0.0f64;
    let mut top_speed = 0.0f64;
    for dmp in &sim.dumps {
        let b = bubble_of(dmp, h, n);
        let t = dmp.step as f64 * dt;
        if b.gas == 0 {
            break;
        }
        let intact = b.gas == gas0 as usize;
        if intact {
            whole_until = t;
            if b.groups > 1 {
                split = split.max(b.groups);
            }
        }
        let v = prev.map(|(t0, y0)| (b.centroid[1] - y0) / (t - t0));
        if let Some(v) = v
            && intact
        {
            top_speed = top_speed.max(v);
        }
        table.push(format!(
            "{t:.3} | {:.4} | {} | {} | {}",
            b.centroid[1],
            v.map_or("-".into(), |v| format!("{v:.3}")),
            b.groups,
            b.gas
        ));
        prev = Some((t, b.centroid[1]));
    }
    let case = "bubble-rise";
    let src = "issue #16: one connected bubble until the surface, burst there";
    Ok(CaseReport {
        metrics: vec![
            Metric::new(
                case,
                "split_while_rising",
                if split > 1 { split as f64 } else { 0.0 },
                Some(0.0),
                src,
            ),
            Metric::new(
                case,
                "gas_left_at_end",
                last.gas as f64 / gas0.max(1) as f64,
                Some(0.0),
                src,
            ),
            nonfinite_metric(case, rows, "no NaN"),
            Metric::new(
                case,
                "gas_balance",
                gas_balance(rows, gas0),
                Some(1e-6),
                "issue #16: every kilogram accounted for",
            ),
            Metric::new(
                case,
                "rise_speed_over_davies_taylor",
                top_speed / davies_taylor(g, d as f64),
                None,
                "Davies & Taylor 1950: U = 0.711 sqrt(g d_e) (reported)",
            ),
            Metric::new(
                case,
                "time_whole_s",
                whole_until,
                None,
                "last dump before any gas burst",
            ),
        ],
        table,
        adapter: sim.adapter(),
        timing: Timing::of(&sim.rows),
    })
}
