//! The dissolved-gas and boiling cases (issue #16): `henry-release` (the air that water warmed
//! from 20 °C towards 100 °C gives up, against the law the code implements) and
//! `gas-balance` (every kilogram of air and vapour booked at every step, through release,
//! seeding, a full seed pool and bursting).

use super::{CaseReport, Metric, Size, Timing, gas::nonfinite_metric, parse, start};
use crate::gas::boiling::{SEED_UNITS, air_solubility};
use crate::stats::{FluidStatsRow, GasBooks};
use bevy::prelude::{Transform, Vec3};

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
/// exact (integer) parts closed: released (and air given back by condensed bubbles) = pending +
/// seeded (and vapour that condensed while it waited) in units, a seeded particle is exactly one gas particle's mass when seeded, the seeded
/// gas is in gas particles, burst, or condensed (its slot returned either way), every slot holds
/// one phase or is free in the pool.
fn books_error(r: &FluidStatsRow, b: &GasBooks, d0: f64, total: f64) -> (f64, bool) {
    let air = (b.dissolved + b.released_air() - d0).abs();
    // the liquid's mass taken is what it made less what condensed back into it
    let vapour = (b.vapour_taken - b.released_vapour() + b.condensed()).abs();
    // what was seeded is in gas particles, burst (booked in units as it did), condensed, or
    // air given back to the cells
    let live = (b.seeded_units.0 + b.seeded_units.1
        - b.gone_units.0
        - b.gone_units.1
        - b.condensed_units
        - b.returned_air_units) as f64;
    let in_particles =
        (b.gas_air + b.gas_vapour + b.burst_air + b.burst_vapour - live * b.unit_kg).abs();
    let free = (b.pool - b.seeded + b.free_returned) as u64;
    let gone = b.gone + b.collapsed;
    let exact = b.released_units.0 + b.returned_air_units == b.pending_units.0 + b.seeded_units.0
        && b.released_units.1 == b.pending_units.1 + b.seeded_units.1 + b.condensed_pending_units
        && b.seeded_units.0 + b.seeded_units.1 == b.seeds as u64 * SEED_UNITS as u64
        && b.gone_units.0 + b.gone_units.1 <= b.gone as u64 * SEED_UNITS as u64
        && r.gas + gone == b.seeds
        && b.seeds - gone + b.free_returned == b.seeded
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
             {:.4} g (pending {:.4} g, condensed {:.4} g); {} of {} pool slots used, {} seeded, {} gas, \
             {} burst and {} condensed (slots returned), {} evaporated; worst books error {:.2e} of the total",
            last.time,
            total,
            boiling_from.map_or("never".into(), |t| format!("{t:.3} s")),
            bl.released_air() * 1e6,
            pa * 1e6,
            bl.released_vapour() * 1e3,
            pv * 1e3,
            bl.condensed() * 1e3,
            bl.seeded,
            bl.pool,
            bl.seeds,
            last.gas,
            bl.gone,
            bl.collapsed,
            bl.evaporated,
            worst
        )],
        adapter: sim.adapter(),
        timing: Timing::of(&sim.rows),
    })
}

/// condensation (issue #16 item 4): vapour made in a superheated bottom layer condenses once
/// the water around it, 20 K below the boiling point, has cooled that layer by conduction, and
/// gives its latent heat back to the water. A 3 cm cube of cells `n` across holds a layer three
/// cells deep at T_b + 20 K under water at T_b − 20 K, no dissolved air, in closed walls with no
/// heat emitter and (almost) no heat exchange with the air (its conductivity 1e-6 W/(m·K), at
/// the water's temperature). Heat runs 1000 times faster (`thermal_time_scale`), so each
/// kilogram of vapour holds 1000 L_v; the layer's floor makes a few dozen gas particles on its
/// nucleation sites (vapour made within a cell of the cold water condenses before it is
/// seeded), and the layer cools in about (3h)²/(1000 a) ≈ 0.4 s. Checks:
/// - energy: the enthalpy, the heat stored above T_b and the vapour's latent heat
///   ((made − condensed) · 1000 L_v) sum to a constant, within 5 % of the latent heat the
///   vapour carried (without the heat condensation gives back, the sum would fall by all the
///   condensed vapour's latent heat);
/// - the vapour condenses within the run (2.5 times the layer's conduction time; the water,
///   15 K below T_b once mixed, can take 25 times the heat the vapour holds), gas particles
///   included;
/// - no liquid particle is hotter than T_b in the particle dumps (condensation stops at the
///   boiling point; gas takes its cell's temperature, so it is left out);
/// - the books close (to 1e-6 of the mass; the integer parts exactly), and no NaN.
pub fn condensation(size: Size) -> Result<CaseReport, String> {
    let (n, seconds) = match size {
        Size::Full => (24u32, 1.0f32),
        Size::Small => (12, 1.0),
        Size::Sweep(s) => (s.cells, 1.0),
    };
    let side = 0.03f32;
    let layer = 3.0 * side / n as f32;
    let depth = side * 11.0 / 12.0;
    let (tb, scale) = (373.15f32, 1000.0f32);
    let (hot, cold) = (tb + 20.0, tb - 20.0);
    let pool = 4 * n * n;
    let text = format!(
        "(
    domain: (size: ({side}, {side}, {side}), resolution: ({n}, {n}, {n}), capacity: {cap},
             materials: (air_conductivity: 1e-6, air_temperature: {cold},
                         boiling: Some((dissolved_air: false, seed_pool: {pool})))),
    solver: (frame_dt: 0.016666668, check_finite: true, thermal_time_scale: {scale}, dump_every: 5),
    bodies: [
        LiquidBox(min: (0.0, 0.0, 0.0), max: ({side}, {layer}, {side}), temperature: {hot}),
        LiquidBox(min: (0.0, {layer}, 0.0), max: ({side}, {depth}, {side}), temperature: {cold}),
    ],
)",
        cap = n * n * n * 8 + pool + 64,
    );
    let scene = parse(&text, "condensation")?;
    let latent = scene
        .domain
        .materials
        .boiling
        .map_or(2256.4e3, |b| b.latent_heat_vaporisation) as f64
        * scale as f64;
    let sim = run(&text, "condensation", size, seconds)?;
    let rows = &sim.rows;
    let books = booked(rows);
    let (first, b0) = *books.first().ok_or("the release stage did not run")?;
    let (last, bl) = *books.last().ok_or("no statistics")?;
    let energy = |r: &FluidStatsRow, b: &GasBooks| {
        r.enthalpy as f64 + b.stored_heat + (b.released_vapour() - b.condensed()) * latent
    };
    let e0 = energy(first, b0);
    let carried = bl.released_vapour() * latent;
    let mut drift = 0.0f64;
    let mut hottest = 0.0f32;
    let mut worst = 0.0f64;
    let mut exact = true;
    let total = (first.liquid + first.solid) as f64 * first.particle_mass as f64;
    for (r, b) in &books {
        drift = drift.max((energy(r, b) - e0).abs());
        let (e, x) = books_error(r, b, 0.0, total);
        worst = worst.max(e);
        exact &= x;
    }
    // the hottest liquid particle in the dumps
    for d in &sim.dumps {
        for p in d.particles.iter().filter(|p| p[0] == 0.0) {
            hottest = hottest.max(p[7]);
        }
    }
    let condensed_share = if bl.released_vapour() > 0.0 {
        bl.condensed() / bl.released_vapour()
    } else {
        0.0
    };
    let case = "condensation";
    let src = "issue #16 item 4: vapour condenses back in liquid below T_boil";
    let mut table = vec![format!(
        "{n}^3, {:.2} s: vapour made {:.4} g in {} gas particles, {:.4} g condensed ({:.1} %; {} \
         particles collapsed), {:.4} g burst at the surface; latent heat carried {:.4e} J, the \
         energy sum {:.6e} J at the start, its largest change {:.3e} J; hottest liquid \
         particle {:.4} K (T_b {tb} K); worst books error {:.2e}",
        last.time,
        bl.released_vapour() * 1e3,
        bl.seeds,
        bl.condensed() * 1e3,
        100.0 * condensed_share,
        bl.collapsed,
        bl.gone_units.1 as f64 * bl.unit_kg * 1e3,
        carried,
        e0,
        drift,
        hottest,
        worst
    )];
    table.push(
        "t (s) | vapour made (mg) | condensed (mg) | gas particles | energy change (J)".into(),
    );
    for (k, (r, b)) in books.iter().enumerate() {
        if k % 4 == 3 || k + 1 == books.len() {
            table.push(format!(
                "{:.3} | {:.4} | {:.4} | {} | {:.4e}",
                r.time,
                b.released_vapour() * 1e6,
                b.condensed() * 1e6,
                r.gas,
                energy(r, b) - e0
            ));
        }
    }
    Ok(CaseReport {
        metrics: vec![
            Metric::new(
                case,
                "energy_drift_of_latent",
                drift / carried.max(1e-30),
                Some(0.05),
                "energy is conserved: enthalpy + stored heat + the vapour's latent heat, within 5 % of the latent heat carried",
            ),
            Metric::new(
                case,
                "uncondensed_share",
                1.0 - condensed_share,
                Some(0.05),
                "water 15 K below T_b (mixed) takes 25 times the vapour's heat: it condenses within the run",
            ),
            Metric::new(
                case,
                "no_gas_particle_condensed",
                if bl.collapsed > 0 { 0.0 } else { 1.0 },
                Some(0.0),
                "gas particles condense too, not only the vapour waiting in the cells",
            ),
            Metric::new(
                case,
                "overheat_k",
                (hottest - tb).max(0.0) as f64,
                Some(1e-3),
                "condensation stops at the boiling point: no liquid particle above T_b in the dumps",
            ),
            Metric::new(case, "books_error", worst, Some(1e-6), src),
            Metric::new(
                case,
                "books_exact",
                if exact { 0.0 } else { 1.0 },
                Some(0.0),
                "released + returned = pending + seeded, every slot in a phase (integers)",
            ),
            nonfinite_metric(case, rows, "no NaN"),
        ],
        table,
        adapter: sim.adapter(),
        timing: Timing::of(&sim.rows),
    })
}

/// The ice-in-boiling-water scene (the example `ice_in_boiling_water`; paper Fig. 9).
const ICE_IN_BOILING: &str = include_str!("../../assets/scenes/ice_in_boiling_water.ron");

/// Vapour reaching the surface (burst), made at the floor, and condensed, kg per second, over
/// the rows `a..b` (cumulative books).
fn vapour_rates(books: &[(&FluidStatsRow, &GasBooks)], a: usize, b: usize) -> [f64; 3] {
    let (ra, ba) = books[a];
    let (rb, bb) = books[b];
    let dt = (rb.time - ra.time).max(1e-6) as f64;
    let burst = |x: &GasBooks| x.gone_units.1 as f64 * x.unit_kg;
    [
        (burst(bb) - burst(ba)) / dt,
        (bb.released_vapour() - ba.released_vapour()) / dt,
        (bb.condensed() - ba.condensed()) / dt,
    ]
}

/// ice-in-boiling (issue #16, paper Fig. 9, at the example's size): the pot of
/// `assets/scenes/ice_in_boiling_water.ron` boils on its 250 °C burner; at `drop` s a 6 cm
/// block of ice at −15 °C is dropped in over the middle (as the example does). The boil is
/// what reaches the surface: the vapour bursting there, per second, over windows of 0.1 s.
/// - before the drop the pot boils (vapour reaches the surface);
/// - after it, the melt water cools the pot below the boiling point, the vapour condenses on
///   its way up and the boil stops: a window with less than a tenth of the rate before;
/// - the burner heats the water back and the boil starts again: a later window with at least
///   half the rate before.
///
/// The case reports when each happens, the vapour made and condensed, the coldest mean water
/// temperature and the ice left. It fails at this size: the burner's heat dwarfs the ice's,
/// even with the bubbles stirring the water, and the water stays above 99 °C (docs/GAS.md).
pub fn ice_in_boiling(size: Size) -> Result<CaseReport, String> {
    // the first vapour reaches the surface at about 0.7 s
    let (drop, seconds) = match size {
        Size::Small => (1.5f32, 4.5f32),
        _ => (1.5, 6.0),
    };
    let side = 0.06f32;
    let scene = parse(ICE_IN_BOILING, "assets/scenes/ice_in_boiling_water.ron")?;
    let dt = scene.solver.frame_dt;
    let mut sim = start(&scene, size)?;
    sim.advance((drop / dt).round() as u32, |_| {})?;
    let d = &scene.domain;
    let at = d.min + Vec3::new(0.5 * d.size.x, d.size.y - 0.6 * side, 0.5 * d.size.z);
    sim.app.world_mut().spawn((
        crate::ice::IceBody {
            temperature: 258.15,
            ..crate::ice::IceBody::ice_box(Vec3::splat(side / 2.0)).dynamic()
        },
        Transform::from_translation(at),
    ));
    sim.advance(((seconds - drop) / dt).round() as u32, |_| {})?;
    let rows = &sim.rows;
    let books = booked(rows);
    if books.len() < 20 {
        return Err("ice-in-boiling: the release stage booked too few steps".into());
    }
    let window = (0.1 / dt).round() as usize;
    let drop_row = books
        .iter()
        .position(|(r, _)| r.time >= drop)
        .ok_or("ice-in-boiling: the run ended before the drop")?;
    let before = vapour_rates(&books, drop_row.saturating_sub(2 * window), drop_row)[0];
    let mut table = vec![
        "t (s) | vapour at the surface (g/s) | made (g/s) | condensed (g/s) | boiling particles | mean water T (°C) | ice particles"
            .to_string(),
    ];
    let mut stop = None;
    let mut restart = None;
    let mut coldest = f32::MAX;
    let mut k = 0;
    while k + window < books.len() {
        let [surface, made, condensed] = vapour_rates(&books, k, k + window);
        let (r, b) = books[k + window];
        table.push(format!(
            "{:.2} | {:.4} | {:.4} | {:.4} | {} | {:.2} | {}",
            r.time,
            surface * 1e3,
            made * 1e3,
            condensed * 1e3,
            b.boiling,
            r.mean_temp_liquid - 273.15,
            r.solid
        ));
        if k >= drop_row {
            coldest = coldest.min(r.mean_temp_liquid);
            if stop.is_none() && surface < 0.1 * before {
                stop = Some(r.time);
            } else if stop.is_some() && restart.is_none() && surface >= 0.5 * before {
                restart = Some(r.time);
            }
        }
        k += window;
    }
    let (last, bl) = *books.last().expect("rows");
    let case = "ice-in-boiling";
    let src = "issue #16 (paper Fig. 9): the boil stops after the ice drops in, and starts again";
    let flag = |b: bool| if b { 0.0 } else { 1.0 };
    table.insert(
        0,
        format!(
            "16^3, ice (6 cm, -15 °C) dropped at {drop} s; before it {:.4} g/s of vapour reached \
             the surface; the boil stopped at {} and started again at {}; coldest mean water \
             {:.2} °C; by {:.2} s {:.3} g of vapour made, {:.3} g condensed back, {} ice particles \
             left",
            before * 1e3,
            stop.map_or("never".into(), |t| format!("{t:.2} s")),
            restart.map_or("never".into(), |t| format!("{t:.2} s")),
            coldest - 273.15,
            last.time,
            bl.released_vapour() * 1e3,
            bl.condensed() * 1e3,
            last.solid
        ),
    );
    Ok(CaseReport {
        metrics: vec![
            Metric::new(case, "boiled_before", flag(before > 0.0), Some(0.0), src),
            Metric::new(case, "stopped", flag(stop.is_some()), Some(0.0), src),
            Metric::new(
                case,
                "boiled_again",
                flag(restart.is_some()),
                Some(0.0),
                src,
            ),
            Metric::new(
                case,
                "stop_after_drop_s",
                stop.map_or(f64::NAN, |t| (t - drop) as f64),
                None,
                "reported",
            ),
            Metric::new(
                case,
                "restart_after_drop_s",
                restart.map_or(f64::NAN, |t| (t - drop) as f64),
                None,
                "reported",
            ),
            nonfinite_metric(case, rows, "no NaN"),
        ],
        table,
        adapter: sim.adapter(),
        timing: Timing::of(&sim.rows),
    })
}
