//! Hard cases for numerical stability (`phasefluid validate --hard`, issue #5): scenes chosen
//! to break a solver (large CFL numbers, a 1000 °C emitter against −20 °C ice, a 200:1
//! diffusivity contrast, overlapping and over-capacity spawns, an ice body pressed against a
//! wall). Every case reports the same stability metrics, from GPU statistics of every step:
//!
//! - `nonfinite`: 1 if a NaN or Inf appeared anywhere in the particle, grid, solver or body
//!   state; the GPU-side check (`PhaseFluidSettings::check_finite`) names the first stage that
//!   produced it, in the table;
//! - `particles_lost`: particles that vanished from the buffers, or whose phase counts do not
//!   add up (tolerance 0: nothing is ever dropped);
//! - `outside_domain`: the most particles found outside the domain box in any step (0);
//! - `mass_drift`: relative change of the mass in the domain (liquid + ice + gas particles);
//! - `energy_drift`: the case's energy balance (mechanical energy may only fall, enthalpy of
//!   an insulated box stays put), or reported only for open systems;
//! - `max_speed`: the largest particle speed, against a bound from energy (free fall from the
//!   highest point of the scene).
//!
//! A new case is one function returning a [`super::CaseReport`] built with [`stability`]; it is
//! listed in [`super::CASES`] and nothing else changes (the runner, the report and the tests
//! iterate over that table).

use super::{CaseReport, Metric, Size, parse};
use crate::{headless::HeadlessSim, scene::FluidScene, stats::FluidStatsRow};

/// How a case's energy should behave.
#[derive(Clone, Copy, Debug)]
pub enum EnergyCheck {
    /// Closed and adiabatic, driven by gravity only: kinetic + potential energy may not grow
    /// by more than this fraction of the initial potential energy.
    Mechanical(f64),
    /// Insulated: total enthalpy stays within this relative drift.
    Enthalpy(f64),
    /// Heat or matter crosses the boundary: the change is reported only.
    Open,
}

/// What [`stability`] checks besides the fixed metrics.
#[derive(Clone, Debug)]
pub struct Expect {
    /// Energy balance.
    pub energy: EnergyCheck,
    /// Height the flow falls from, m: the largest speed is also reported over √(2 g H).
    pub fall_height: f64,
    /// Largest allowed relative mass drift (0 where particles are conserved exactly).
    pub mass_drift: f64,
}

/// The stability metrics of a run, from its statistics rows (see the module docs).
pub fn stability(case: &str, rows: &[FluidStatsRow], expect: &Expect) -> Vec<Metric> {
    let Some(first) = rows.first() else {
        return vec![Metric::new(
            case,
            "statistics",
            1.0,
            Some(0.0),
            "no statistics came back",
        )];
    };
    let last = rows.last().unwrap_or(first);
    let bad = rows
        .iter()
        .find(|r| r.nonfinite_stage.is_some() || !row_finite(r));
    let mut lost = 0u64;
    let mut prev = first.particles;
    for r in rows {
        lost += prev.saturating_sub(r.particles) as u64;
        prev = r.particles;
        let phases = r.liquid + r.solid + r.gas + r.outflow;
        lost += r.particles.abs_diff(phases) as u64;
    }
    let outside = rows.iter().map(|r| r.outside).max().unwrap_or(0);
    let mass = |r: &FluidStatsRow| (r.liquid + r.solid + r.gas) as f64;
    let mass_drift = ((mass(last) - mass(first)) / mass(first).max(1.0)).abs();
    let vmax = rows
        .iter()
        .map(|r| r.max_speed as f64)
        .fold(
            0.0,
            |a: f64, b| if b.is_nan() { f64::INFINITY } else { a.max(b) },
        );
    let mut out = vec![
        Metric::new(
            case,
            "nonfinite",
            if bad.is_some() { 1.0 } else { 0.0 },
            Some(0.0),
            "GPU finite check after every stage (PhaseFluidSettings::check_finite)",
        ),
        Metric::new(
            case,
            "particles_lost",
            lost as f64,
            Some(0.0),
            "no particle silently disappears (brief: bad input, nothing lost)",
        ),
        Metric::new(
            case,
            "outside_domain",
            outside as f64,
            Some(0.0),
            "particles stay inside the domain box",
        ),
        Metric::new(
            case,
            "mass_drift",
            mass_drift,
            Some(expect.mass_drift),
            "mass is carried by particles: conserved particle for particle",
        ),
    ];
    let e_mech = |r: &FluidStatsRow| (r.kinetic_energy + r.potential_energy) as f64;
    out.push(match expect.energy {
        EnergyCheck::Mechanical(tol) => Metric::new(
            case,
            "energy_gain_over_potential",
            rows.iter()
                .map(|r| e_mech(r) - e_mech(first))
                .fold(0.0, f64::max)
                / (first.potential_energy as f64).max(1e-12),
            Some(tol),
            "gravity-driven flow in closed walls only dissipates mechanical energy (largest \
             gain over the run)",
        ),
        EnergyCheck::Enthalpy(tol) => Metric::new(
            case,
            "enthalpy_drift",
            ((last.enthalpy - first.enthalpy) as f64 / (first.enthalpy as f64).abs().max(1e-12))
                .abs(),
            Some(tol),
            "insulated box: enthalpy is conserved (issue #3's 0.5 %)",
        ),
        EnergyCheck::Open => Metric::new(
            case,
            "enthalpy_change_j",
            (last.enthalpy - first.enthalpy) as f64,
            None,
            "open system: heat crosses the boundary (reported)",
        ),
    });
    // No particle can hold more kinetic energy than the whole system had (potential energy
    // is measured from the floor, so it is never negative): ½ m v² <= E0.
    // (heat does not drive the flow: buoyancy from thermal expansion is not modelled)
    let e0 = e_mech(first);
    let m = first.particle_mass as f64;
    let bound = (2.0 * e0 / m.max(1e-30)).sqrt();
    out.push(Metric::new(
        case,
        "max_speed",
        vmax,
        Some(bound),
        "energy bound: one particle never holds more kinetic energy than the system's initial \
         kinetic + potential energy (catches blow-ups)",
    ));
    out.push(Metric::new(
        case,
        "max_speed_over_fall_speed",
        vmax / (2.0 * 9.81 * expect.fall_height).sqrt().max(1e-12),
        None,
        "free fall from the scene's highest liquid, sqrt(2 g H) (reported: impact jets exceed it)",
    ));
    out
}

fn row_finite(r: &FluidStatsRow) -> bool {
    [
        r.kinetic_energy,
        r.potential_energy,
        r.max_speed,
        r.enthalpy,
        r.volume,
    ]
    .iter()
    .all(|v| v.is_finite())
        && r.bodies
            .iter()
            .all(|b| b.center.is_finite() && b.linear_velocity.is_finite())
}

/// Coldest and hottest particle over the run, K.
fn temperature_extremes(rows: &[FluidStatsRow]) -> (f32, f32) {
    rows.iter().fold((f32::MAX, 0.0f32), |(lo, hi), r| {
        (lo.min(r.temperature_range.0), hi.max(r.temperature_range.1))
    })
}

/// Table lines shared by every hard case: where a NaN appeared and the run's extremes.
fn summary(rows: &[FluidStatsRow]) -> Vec<String> {
    let mut t = Vec::new();
    if let Some(r) = rows
        .iter()
        .find(|r| r.nonfinite_stage.is_some() || !row_finite(r))
    {
        t.push(format!(
            "first NaN/Inf at step {} after stage `{}`",
            r.step,
            r.nonfinite_stage.unwrap_or("(seen in the statistics only)")
        ));
    }
    if let (Some(a), Some(b)) = (rows.first(), rows.last()) {
        let checks = rows.iter().map(|r| r.finite_checks).max().unwrap_or(0);
        t.push(format!(
            "steps {}..{} ({:.3} s), particles {} -> {} (liquid {} -> {}, ice {} -> {}), rejected {}, finite checks/step {}",
            a.step, b.step, b.time, a.particles, b.particles, a.liquid, b.liquid, a.solid, b.solid,
            b.rejected, checks
        ));
        let (tmin, tmax) = temperature_extremes(rows);
        if let Some(v) = rows
            .iter()
            .max_by(|a, b| a.max_speed.total_cmp(&b.max_speed))
        {
            t.push(format!(
                "largest speed {:.3} m/s at step {} (t = {:.3} s); kinetic energy then {:.4e} J",
                v.max_speed, v.step, v.time, v.kinetic_energy
            ));
        }
        t.push(format!(
            "temperature {tmin:.2}..{tmax:.2} K, enthalpy {:.4e} -> {:.4e} J, max substeps {}, CFL clamped in {} steps",
            a.enthalpy,
            b.enthalpy,
            rows.iter().map(|r| r.substeps).max().unwrap_or(0),
            rows.iter().filter(|r| r.cfl_clamped).count()
        ));
    }
    t
}

fn run(scene: &FluidScene, steps: u32) -> Result<(HeadlessSim, Vec<FluidStatsRow>), String> {
    let mut s = scene.solver.clone();
    s.check_finite = true;
    let mut sim = HeadlessSim::new(scene, Some(s))?;
    sim.advance(steps, |_| {})?;
    let rows = sim.rows.clone();
    Ok((sim, rows))
}

fn report(case: &str, sim: &HeadlessSim, rows: &[FluidStatsRow], expect: &Expect) -> CaseReport {
    CaseReport {
        metrics: stability(case, rows, expect),
        table: summary(rows),
        adapter: sim.adapter(),
        timing: super::Timing::of(rows),
    }
}

/// Dam break at CFL `cfl` (1, 2 or 5): the substep moves particles up to `cfl` cells.
pub fn dam_break_cfl(size: Size, cfl: f32) -> Result<CaseReport, String> {
    let (res, cap, seconds) = match size {
        Size::Full | Size::Sweep(_) => ("(64, 32, 8)", 60_000, 2.0),
        Size::Small => ("(32, 16, 4)", 12_000, 0.5),
    };
    let text = format!(
        "(domain: (size: (2.0, 1.0, 0.25), resolution: {res}, capacity: {cap}),
          solver: (frame_dt: 0.0166666667, cfl: {cfl}, max_substeps: 8),
          bodies: [LiquidBox(min: (0.0, 0.0, 0.0), max: (0.8, 0.9, 0.25), temperature: 293.15)])"
    );
    let scene = parse(&text, "dam-break-cfl")?;
    let steps = (seconds / scene.solver.frame_dt).round() as u32;
    let (sim, rows) = run(&scene, steps)?;
    let case = format!("dam-break-cfl{cfl}");
    Ok(report(
        &case,
        &sim,
        &rows,
        &Expect {
            energy: EnergyCheck::Mechanical(0.02),
            // free fall from the column top: sqrt(2 g H), H = 0.9 m; twice it leaves room for
            // the jet at the wall (a splash may briefly exceed the fall speed)
            fall_height: 0.9,
            mass_drift: 0.0,
        },
    ))
}

/// A 1000 °C emitter next to −20 °C ice in water (issue #3: 2,000 steps, no NaN, nothing lost).
pub fn hot_emitter_ice(size: Size) -> Result<CaseReport, String> {
    let (res, steps) = match size {
        Size::Full | Size::Sweep(_) => (16, 2000),
        Size::Small => (12, 120),
    };
    let text = format!(
        "(domain: (size: (0.16, 0.16, 0.16), resolution: ({res}, {res}, {res}), capacity: 60000),
          solver: (frame_dt: 0.0166666667, thermal_time_scale: 1000.0),
          bodies: [
            LiquidBox(min: (0.0, 0.0, 0.0), max: (0.16, 0.08, 0.16), temperature: 293.15),
            IceBox(min: (0.05, 0.02, 0.05), max: (0.09, 0.06, 0.09), temperature: 253.15),
            HeatEmitter(region: Box(min: (0.1, 0.0, 0.05), max: (0.13, 0.04, 0.09)),
                        output: Temperature(1273.15)),
          ])"
    );
    let scene = parse(&text, "hot-emitter-ice")?;
    let (sim, rows) = run(&scene, steps)?;
    Ok(report(
        "hot-emitter-ice",
        &sim,
        &rows,
        &Expect {
            energy: EnergyCheck::Open,
            fall_height: 0.08,
            mass_drift: 0.0,
        },
    ))
}

/// Ice of diffusivity 2e-5 m²/s against water of 1e-7 m²/s (a 200:1 contrast), filling a
/// closed box (no air cells, whose fixed temperature would exchange heat), so it is insulated:
/// enthalpy is conserved and no particle leaves the initial temperature range (the maximum
/// principle of the heat equation; latent heat only pulls temperatures towards T_m).
pub fn diffusivity_contrast(size: Size) -> Result<CaseReport, String> {
    let (res, steps) = match size {
        Size::Full | Size::Sweep(_) => (32, 300),
        Size::Small => (12, 60),
    };
    // k = alpha rho c: ice 2e-5 * 916.7 * 2101 = 38.52 W/(m K); water 1e-7 * 998.2 * 4182
    let text = format!(
        "(domain: (size: (0.1, 0.1, 0.1), resolution: ({res}, {res}, {res}), capacity: 300000,
                   materials: (solid_conductivity: 38.52, liquid_conductivity: 0.41745)),
          solver: (frame_dt: 0.0166666667, thermal_time_scale: 500.0),
          bodies: [
            IceBox(min: (0.0, 0.0, 0.0), max: (0.1, 0.05, 0.1), temperature: 253.15),
            LiquidBox(min: (0.0, 0.05, 0.0), max: (0.1, 0.1, 0.1), temperature: 323.15),
          ])"
    );
    let scene = parse(&text, "diffusivity-contrast")?;
    let (sim, rows) = run(&scene, steps)?;
    let case = "diffusivity-contrast";
    let mut rep = report(
        case,
        &sim,
        &rows,
        &Expect {
            energy: EnergyCheck::Enthalpy(0.005),
            fall_height: 0.08,
            mass_drift: 0.0,
        },
    );
    let (tmin, tmax) = temperature_extremes(&rows);
    let overshoot = (tmax as f64 - 323.15).max(253.15 - tmin as f64).max(0.0);
    rep.metrics.push(Metric::new(
        case,
        "temperature_overshoot_k",
        overshoot,
        Some(0.05),
        "maximum principle: no particle leaves the initial 253.15..323.15 K",
    ));
    Ok(rep)
}

/// Two overlapping liquid boxes (the overlap holds twice the rest density) and a third that
/// does not fit in the capacity: the overflow is refused with a warning and counted, never
/// dropped silently; the overlap is pushed apart without blowing up.
pub fn overlapping_spawn(size: Size) -> Result<CaseReport, String> {
    let res = match size {
        Size::Full | Size::Sweep(_) => 32,
        Size::Small => 16,
    };
    let capacity = 8 * res * res * res / 4;
    let text = format!(
        "(domain: (size: (0.5, 0.5, 0.5), resolution: ({res}, {res}, {res}), capacity: {capacity}),
          solver: (frame_dt: 0.0166666667),
          bodies: [
            LiquidBox(min: (0.0, 0.0, 0.0), max: (0.3, 0.2, 0.5)),
            LiquidBox(min: (0.15, 0.0, 0.0), max: (0.45, 0.2, 0.5)),
            LiquidBox(min: (0.0, 0.3, 0.0), max: (0.5, 0.5, 0.5)),
          ])"
    );
    let scene = parse(&text, "overlapping-spawn")?;
    let domain = scene.fluid_domain()?;
    let requested: u64 = scene
        .bodies
        .iter()
        .filter_map(|b| match b {
            crate::scene::SceneBody::LiquidBox { min, max, .. } => Some(
                crate::domain::plan_lattice(
                    bevy::math::Vec3::ZERO,
                    &domain,
                    (*min + *max) * 0.5,
                    crate::domain::SpawnShape::Box {
                        half_extents: (*max - *min) * 0.5,
                    },
                )
                .count as u64,
            ),
            _ => None,
        })
        .sum();
    let steps = match size {
        Size::Full | Size::Sweep(_) => 180,
        Size::Small => 45,
    };
    let (sim, rows) = run(&scene, steps)?;
    let case = "overlapping-spawn";
    let mut rep = report(
        case,
        &sim,
        &rows,
        &Expect {
            energy: EnergyCheck::Open,
            fall_height: 0.5,
            mass_drift: 0.0,
        },
    );
    let last = rows.last().ok_or("no statistics")?;
    let ledger = sim.ledger();
    let accounted = ledger.count as u64 + ledger.rejected;
    rep.metrics.push(Metric::new(
        case,
        "unaccounted_spawns",
        requested.abs_diff(accounted) as f64 + ledger.count.abs_diff(last.particles) as f64,
        Some(0.0),
        "every requested particle is spawned or counted as refused (ParticleLedger), and the \
         GPU holds exactly the spawned ones",
    ));
    let warned = sim
        .diagnostics()
        .warnings
        .iter()
        .any(|w| w.contains("capacity"));
    rep.metrics.push(Metric::new(
        case,
        "capacity_warning_missing",
        if warned || ledger.rejected == 0 {
            0.0
        } else {
            1.0
        },
        Some(0.0),
        "a spawn beyond capacity gets a warning naming the capacity",
    ));
    rep.table.push(format!(
        "requested {requested}, spawned {} (GPU holds {}), refused {}, capacity {capacity}",
        ledger.count, last.particles, ledger.rejected
    ));
    Ok(rep)
}

/// A dynamic ice block in the path of a dam break, slammed into the far wall and held there
/// by the liquid: it must neither pass through the wall nor gain energy.
pub fn ice_against_wall(size: Size) -> Result<CaseReport, String> {
    let (nx, seconds) = match size {
        Size::Full | Size::Sweep(_) => (48u32, 2.0),
        Size::Small => (24, 0.5),
    };
    let (ny, nz) = (nx / 2, nx / 4);
    let text = format!(
        "(domain: (size: (0.8, 0.4, 0.2), resolution: ({nx}, {ny}, {nz}), capacity: 120000),
          solver: (frame_dt: 0.0166666667),
          bodies: [
            LiquidBox(min: (0.0, 0.0, 0.0), max: (0.3, 0.35, 0.2), temperature: 273.15),
            IceBox(min: (0.62, 0.0, 0.05), max: (0.72, 0.1, 0.15), temperature: 273.15,
                   dynamic: true),
          ])"
    );
    let scene = parse(&text, "ice-against-wall")?;
    let steps = (seconds / scene.solver.frame_dt).round() as u32;
    let (sim, rows) = run(&scene, steps)?;
    let case = "ice-against-wall";
    let mut rep = report(
        case,
        &sim,
        &rows,
        &Expect {
            energy: EnergyCheck::Mechanical(0.02),
            fall_height: 0.35,
            mass_drift: 0.0,
        },
    );
    // the body's centre may come no closer to the +x wall than half its width (0.05 m) less
    // one cell of tolerance
    let h = 0.8 / nx as f64;
    let closest = rows
        .iter()
        .filter_map(|r| r.bodies.first())
        .map(|b| 0.8 - b.center.x as f64)
        .fold(f64::INFINITY, f64::min);
    rep.metrics.push(Metric::new(
        case,
        "wall_penetration_m",
        (0.05 - h - closest).max(0.0),
        Some(0.0),
        "the rigid body stays on its side of the wall (centre >= half width - h from it)",
    ));
    rep.table.push(format!(
        "closest approach of the body centre to the +x wall {closest:.4} m (half width 0.05 m, h {h:.4} m)"
    ));
    Ok(rep)
}
