//! The dissolved-gas and boiling cases (issue #16): `henry-release` (the air that water warmed
//! from 20 °C towards 100 °C gives up, against the law the code implements) and
//! `gas-balance` (every kilogram of air and vapour booked at every step, through release,
//! seeding, a full seed pool and bursting).

use super::{CaseReport, Metric, Size, Timing, gas::nonfinite_metric, parse, start};
use crate::gas::boiling::{SEED_UNITS, air_solubility};
use crate::stats::{FluidStatsRow, GasBooks};

/// A 12 cm cube of cells `n` across, water 11/12 of its depth at `t0` (K), air above, with
/// dissolved air and boiling on; `heat` is the scene text of its heat emitters.
fn tank(n: u32, t0: f32, heat: &str, pool: u32) -> String {
    let side = 0.12f32;
    let depth = side * 11.0 / 12.0;
    format!(
        "(
    domain: (size: ({side}, {side}, {side}), resolution: ({n}, {n}, {n}), capacity: {cap},
             materials: (boiling: Some((seed_pool: {pool})))),
    solver: (frame_dt: 0.016666668, check_finite: true),
    bodies: [
        LiquidBox(min: (0.0, 0.0, 0.0), max: ({side}, {depth}, {side}), temperature: {t0}),
        {heat}
    ],
)",
        cap = n * n * n * 8 + pool + 64,
    )
}

/// Run the case's scene for `seconds`.
fn run(
    text: &str,
    case: &str,
    size: Size,
    seconds: f32,
) -> Result<crate::headless::HeadlessSim, String> {
    let scene = parse(text, case)?;
    let steps = (seconds / scene.solver.frame_dt).round() as u32;
    let mut sim = start(&scene, size)?;
    sim.advance(steps, |_| {})?;
    Ok(sim)
}

/// The rows that carry the release stage's books, with them.
fn booked(rows: &[FluidStatsRow]) -> Vec<(&FluidStatsRow, &GasBooks)> {
    rows.iter()
        .filter_map(|r| r.gas_books.as_ref().map(|b| (r, b)))
        .collect()
}

/// henry-release: the tank heated evenly (a power spread over the water's cells, 80 K per
/// second) from 20 °C. Every particle then has the mean temperature, so the air released by
/// time t is, by the law the code implements (Henry's law with van 't Hoff dependence, O₂ and
/// N₂ at the moist air's partial pressure: `air_solubility`), N m/ρ (s(T₀) − s(T̄(t))). The
/// case compares the released total (in the cells, in gas particles, and burst) with it at
/// every step where it is over a tenth of the start's dissolved air; the tolerance
/// is 1 %. It also checks the start is saturated by the same law, on the GPU.
pub fn henry_release(size: Size) -> Result<CaseReport, String> {
    let (n, seconds) = match size {
        Size::Full => (24u32, 1.0f32),
        Size::Small => (12, 0.7),
        Size::Sweep(s) => (s.cells, 1.0),
    };
    let t0 = 293.15f32;
    let side = 0.12f32;
    let depth = side * 11.0 / 12.0;
    let rho_c = 998.2f32 * 4182.0;
    let power = rho_c * 80.0 * side * side * depth;
    let heat = format!(
        "HeatEmitter(region: Box(min: (0.0, 0.0, 0.0), max: ({side}, {depth}, {side})), output: Power({power})),"
    );
    let text = tank(n, t0, &heat, n * n * n);
    let sim = run(&text, "henry-release", size, seconds)?;
    let rows = &sim.rows;
    let books = booked(rows);
    let (first, b0) = *books.first().ok_or("the release stage did not run")?;
    let (last, bl) = *books.last().ok_or("no statistics")?;
    let m = first.particle_mass as f64;
    let water = first.liquid as f64 * m / 998.2;
    let pressure = 101_325.0;
    let d0 = b0.dissolved + b0.released_air();
    let law0 = water * air_solubility(t0 as f64, pressure);
    let mut worst = 0.0f64;
    let mut table = vec![
        "t (s) | mean T (°C) | released (mg) | law (mg) | pending (mg) | gas particles | burst"
            .into(),
    ];
    for (k, (r, b)) in books.iter().enumerate() {
        let t = r.mean_temp_liquid as f64;
        let law = water * (air_solubility(t0 as f64, pressure) - air_solubility(t, pressure));
        let released = b.released_air();
        if law > 0.1 * d0 {
            worst = worst.max(((released - law) / law).abs());
        }
        if k % 6 == 5 || k + 1 == books.len() {
            table.push(format!(
                "{:.3} | {:.2} | {:.4} | {:.4} | {:.4} | {} | {}",
                r.time,
                t - 273.15,
                released * 1e6,
                law * 1e6,
                b.pending().0 * 1e6,
                r.gas,
                r.burst
            ));
        }
    }
    let case = "henry-release";
    let src =
        "issue #16: the released total matches the integral of the implemented law within 1 %";
    table.insert(
        0,
        format!(
            "{n}^3, {} liquid particles; dissolved at start {:.4} mg (law {:.4} mg); released by {:.2} s: \
             {:.4} mg in {} seeded particles ({} burst)",
            first.liquid,
            d0 * 1e6,
            law0 * 1e6,
            last.time,
            bl.released_air() * 1e6,
            bl.seeds,
            bl.gone
        ),
    );
    Ok(CaseReport {
        metrics: vec![
            Metric::new(case, "released_vs_law", worst, Some(0.01), src),
            Metric::new(
                case,
                "start_vs_law",
                ((d0 - law0) / law0).abs(),
                Some(1e-3),
                "the start is saturated at 20 °C by the same law (f32 on the GPU)",
            ),
            Metric::new(
                case,
                "released_share",
                bl.released_air() / d0,
                None,
                "share of the start's air released (reported)",
            ),
            nonfinite_metric(case, rows, "no NaN"),
        ],
        table,
        adapter: sim.adapter(),
        timing: Timing::of(&sim.rows),
    })
}

/// The worst of the books' errors at one step, relative to the total mass, and whether the
/// exact (integer) parts closed: released = pending + seeded in units, a seeded particle is
/// exactly one gas particle's mass, the seeded gas is in gas particles or booked as burst (its
/// slot returned), every slot holds one phase or is free in the pool.
fn books_error(r: &FluidStatsRow, b: &GasBooks, d0: f64, total: f64) -> (f64, bool) {
    let air = (b.dissolved + b.released_air() - d0).abs();
    let vapour = (b.vapour_taken - b.released_vapour()).abs();
    // what was seeded is in gas particles, or burst (booked in units as it did)
    let live = (b.seeded_units.0 + b.seeded_units.1 - b.gone_units.0 - b.gone_units.1) as f64;
    let in_particles =
        (b.gas_air + b.gas_vapour + b.burst_air + b.burst_vapour - live * b.unit_kg).abs();
    let free = (b.pool - b.seeded + b.free_returned) as u64;
    let exact = b.released_units.0 == b.pending_units.0 + b.seeded_units.0
        && b.released_units.1 == b.pending_units.1 + b.seeded_units.1
        && b.seeded_units.0 + b.seeded_units.1 == b.seeds as u64 * SEED_UNITS as u64
        && b.gone_units.0 + b.gone_units.1 == b.gone as u64 * SEED_UNITS as u64
        && r.gas + b.gone == b.seeds
        && b.seeds - b.gone + b.free_returned == b.seeded
        && (r.liquid + r.solid + r.gas + (r.burst - b.gone) + r.outflow + b.evaporated) as u64
            + free
            == r.particles as u64;
    (air.max(vapour).max(in_particles) / total, exact)
}

/// gas-balance: water at 96 °C holding its dissolved air, heated hard in its two bottom
/// layers (2·10⁸ W/m³): it releases its air, reaches the boiling point and boils, and the
/// vapour fills the small seed pool within frames, so most of it waits in its cells. At every
/// step the books must close: air dissolved + released = the start's; vapour made = the
/// liquid's mass taken; released = pending + seeded; the gas particles hold what was seeded,
/// each exactly one gas particle's mass; every particle is in one phase or a free slot
/// (issue #16: to 1e-6 of the total mass at every step).
pub fn gas_balance(size: Size) -> Result<CaseReport, String> {
    let (n, seconds, pool) = match size {
        Size::Full => (24u32, 1.0f32, 20_000u32),
        Size::Small => (12, 0.35, 1500),
        Size::Sweep(s) => (s.cells, 1.0, 20 * s.cells * s.cells),
    };
    let side = 0.12f32;
    let layer = 2.0 * side / n as f32;
    let power = 2e8 * side * side * layer;
    let heat = format!(
        "HeatEmitter(region: Box(min: (0.0, 0.0, 0.0), max: ({side}, {layer}, {side})), output: Power({power})),"
    );
    let text = tank(n, 369.15, &heat, pool);
    let sim = run(&text, "gas-balance", size, seconds)?;
    let rows = &sim.rows;
    let books = booked(rows);
    let (first, b0) = *books.first().ok_or("the release stage did not run")?;
    let (last, bl) = *books.last().ok_or("no statistics")?;
    let d0 = b0.dissolved + b0.released_air();
    let total = (first.liquid + first.solid) as f64 * first.particle_mass as f64 + d0;
    let mut worst = 0.0f64;
    let mut exact = true;
    let mut boiling_from = None;
    for (r, b) in &books {
        let (e, x) = books_error(r, b, d0, total);
        worst = worst.max(e);
        exact &= x;
        if boiling_from.is_none() && b.boiling > 0 {
            boiling_from = Some(r.time);
        }
    }
    let missed = rows.len() - books.len();
    let case = "gas-balance";
    let src = "issue #16: the books close to 1e-6 of the total mass at every step";
    let (pa, pv) = bl.pending();
    Ok(CaseReport {
        metrics: vec![
            Metric::new(case, "books_error", worst, Some(1e-6), src),
            Metric::new(
                case,
                "books_exact",
                if exact { 0.0 } else { 1.0 },
                Some(0.0),
                "released = pending + seeded, seeded = whole gas particles, every slot in a phase (integers)",
            ),
            Metric::new(
                case,
                "steps_without_books",
                missed as f64,
                Some(0.0),
                "the release stage books every step",
            ),
            Metric::new(
                case,
                "vapour_made_kg",
                bl.released_vapour(),
                None,
                "reported: the heat turned into vapour",
            ),
            nonfinite_metric(case, rows, "no NaN"),
        ],
        table: vec![format!(
            "{n}^3, {} s, total {:.6} kg; boiling from {}; air released {:.4} mg (pending {:.4}), vapour \
             {:.4} g (pending {:.4} g); {} of {} pool slots used, {} seeded, {} gas, {} burst (slots \
             returned), {} evaporated; worst books error {:.2e} of the total",
            last.time,
            total,
            boiling_from.map_or("never".into(), |t| format!("{t:.3} s")),
            bl.released_air() * 1e6,
            pa * 1e6,
            bl.released_vapour() * 1e3,
            pv * 1e3,
            bl.seeded,
            bl.pool,
            bl.seeds,
            last.gas,
            bl.gone,
            bl.evaporated,
            worst
        )],
        adapter: sim.adapter(),
        timing: Timing::of(&sim.rows),
    })
}
