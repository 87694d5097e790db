//! The floating-ice case (REFERENCE.md §4).

use super::{CaseReport, Metric, Size, Timing, count_metric, parse, start};

// The cube (8 cm, 0.917 of water's density) is released 8 mm above its equilibrium, in a
// tank whose water is shaped around its submerged part (a slab under it and four boxes
// around it, all on the one particle lattice), so that it bobs, settles and keeps clear of
// the floor: the test is the hydrostatic balance, not a landing.
const ICE_FLOAT: &str = "(
    domain: (size: (0.2, 0.2, 0.2), resolution: (32, 32, 32), capacity: 200000),
    solver: (frame_dt: 0.016666668),
    bodies: [
        LiquidBox(min: (0.0, 0.0, 0.0), max: (0.2, 0.036, 0.2), temperature: 273.15),
        LiquidBox(min: (0.0, 0.036, 0.0), max: (0.06, 0.1, 0.2), temperature: 273.15),
        LiquidBox(min: (0.14, 0.036, 0.0), max: (0.2, 0.1, 0.2), temperature: 273.15),
        LiquidBox(min: (0.06, 0.036, 0.0), max: (0.14, 0.1, 0.06), temperature: 273.15),
        LiquidBox(min: (0.06, 0.036, 0.14), max: (0.14, 0.1, 0.2), temperature: 273.15),
        IceBox(min: (0.06, 0.036, 0.06), max: (0.14, 0.116, 0.14), temperature: 273.15, dynamic: true),
    ],
)";

/// Where the water stands and how much of the ice is below it, from one particle dump.
struct Float {
    /// The free surface the pressure solve sees (m): the interquartile mean, over liquid columns at
    /// least a cell clear of the ice, of the height where the column's liquid volume fraction
    /// crosses 1/2 (the level set of pressure_project.wgsl), interpolated between cell centres.
    level: f64,
    /// The highest particle plus half a spacing (m), over the same columns: FLIP's
    /// loose top particles put it above the surface, so it is reported, not used.
    top: f64,
    /// Submerged volume over volume: each ice particle is a cube of its lattice spacing, cut
    /// by the level (Archimedes; right for a tilted body too).
    fraction: f64,
}

fn float_geometry(
    dump: &crate::stats::ParticleDump,
    h: f32,
    s_liquid: f32,
    s_ice: f32,
) -> Option<Float> {
    let ice: Vec<&[f32; 8]> = dump.particles.iter().filter(|p| p[0] == 1.0).collect();
    if ice.is_empty() {
        return None;
    }
    let (mut min_x, mut max_x, mut min_z, mut max_z) = (f32::MAX, f32::MIN, f32::MAX, f32::MIN);
    for p in &ice {
        min_x = min_x.min(p[1]);
        max_x = max_x.max(p[1]);
        min_z = min_z.min(p[3]);
        max_z = max_z.max(p[3]);
    }
    // per column: particles per cell layer, and the highest particle
    let mut columns = std::collections::HashMap::<(i32, i32), (Vec<u32>, f32)>::new();
    for p in dump.particles.iter().filter(|p| p[0] == 0.0) {
        if p[1] > min_x - h && p[1] < max_x + h && p[3] > min_z - h && p[3] < max_z + h {
            continue;
        }
        let key = ((p[1] / h) as i32, (p[3] / h) as i32);
        let e = columns.entry(key).or_insert((Vec::new(), f32::MIN));
        let k = (p[2] / h).max(0.0) as usize;
        if e.0.len() <= k {
            e.0.resize(k + 1, 0);
        }
        e.0[k] += 1;
        e.1 = e.1.max(p[2]);
    }
    if columns.is_empty() {
        return None;
    }
    let cell_fraction = (s_liquid / h).powi(3);
    let mut levels = Vec::new();
    let mut tops = Vec::new();
    for (layers, top) in columns.values() {
        tops.push((top + 0.5 * s_liquid) as f64);
        let rho = |k: usize| layers.get(k).map_or(0.0, |&n| n as f32 * cell_fraction);
        // the highest layer at least half full, and the crossing above its centre
        if let Some(k) = (0..layers.len()).rev().find(|&k| rho(k) >= 0.5) {
            let (a, b) = (rho(k), rho(k + 1));
            levels.push(((k as f32 + 0.5 + (a - 0.5) / (a - b)) * h) as f64);
        }
    }
    // the mean of the middle half: robust to wall columns and splashes, and not quantised
    // to whole particles per cell as a median of single columns would be
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        let mid = &v[v.len() / 4..(3 * v.len()).div_ceil(4)];
        mid.iter().sum::<f64>() / mid.len() as f64
    };
    if levels.is_empty() {
        return None;
    }
    let level = median(&mut levels);
    let top = median(&mut tops);
    let s = s_ice as f64;
    let submerged: f64 = ice
        .iter()
        .map(|p| ((level - (p[2] as f64 - 0.5 * s)) / s).clamp(0.0, 1.0))
        .sum();
    Some(Float {
        level,
        top,
        fraction: submerged / ice.len() as f64,
    })
}

/// ice-float: a dynamic ice cube released in a tank of water settles with the submerged
/// fraction ρ_ice/ρ_water of its volume (REFERENCE.md §4: 0.917), within issue #3's ± 0.03.
/// Buoyancy is not added: it comes from the coupled pressure solve (coupling.wgsl). The
/// fraction is averaged over the last 2 s; the table reports how the body bobs on the way.
pub fn ice_float(size: Size) -> Result<CaseReport, String> {
    let mut scene = parse(ICE_FLOAT, "ice-float")?;
    let seconds = match size {
        Size::Full | Size::Sweep(_) => 5.0,
        Size::Small => {
            scene.domain.resolution = Some([16, 16, 16]);
            scene.domain.capacity = 40_000;
            4.0
        }
    };
    let steps = (seconds / scene.solver.frame_dt).round() as u32;
    // dump the particles over the last quarter second to average the level and draft
    let tail = (2.0 / scene.solver.frame_dt).round() as u32;
    scene.solver.dump_every = (tail / 20).max(1);
    let domain = scene.fluid_domain()?;
    let h = domain.cell_size();
    let s_liquid = domain.particle_spacing(crate::domain::SpawnPhase::Liquid);
    let s_ice = domain.particle_spacing(crate::domain::SpawnPhase::Solid);
    let ratio = (domain.materials.solid_density / domain.materials.liquid_density) as f64;
    let mut sim = start(&scene, size)?;
    sim.advance(steps, |_| {})?;
    let mut fractions = Vec::new();
    let mut table = vec!["   t (s)   centre y (m)   vy (m/s)   tilt (deg)".to_string()];
    for r in sim.rows.iter().step_by(6) {
        if let Some(b) = r.bodies.first() {
            table.push(format!(
                "{:8.3} {:14.5} {:10.4} {:12.2}",
                r.time,
                b.center.y,
                b.linear_velocity.y,
                2.0 * b.rotation.w.clamp(-1.0, 1.0).acos().to_degrees()
            ));
        }
    }
    for d in sim.dumps.iter().filter(|d| d.step + tail > steps) {
        let row = sim
            .rows
            .iter()
            .find(|r| r.step == d.step)
            .ok_or("no statistics for a dump")?;
        let body = row.bodies.first().ok_or("no ice body in the statistics")?;
        if let Some(g) = float_geometry(d, h, s_liquid, s_ice) {
            fractions.push(g.fraction);
            table.push(format!(
                "step {}: level {:.4} m (top particle {:.4} m), centre y {:.4} m, tilt {:.1} deg, submerged {:.3}",
                d.step,
                g.level,
                g.top,
                body.center.y,
                2.0 * body.rotation.w.abs().min(1.0).acos().to_degrees(),
                g.fraction
            ));
        }
    }
    if fractions.is_empty() {
        return Err("ice-float: no particle dump to measure the draft from".into());
    }
    let frac = fractions.iter().sum::<f64>() / fractions.len() as f64;
    let ys: Vec<f64> = sim
        .rows
        .iter()
        .filter_map(|r| r.bodies.first().map(|b| b.center.y as f64))
        .collect();
    let late = &ys[ys.len() * 3 / 4..];
    let swing = late.iter().cloned().fold(f64::MIN, f64::max)
        - late.iter().cloned().fold(f64::MAX, f64::min);
    let first = sim.rows.first().ok_or("no statistics")?;
    let counts_constant = sim
        .rows
        .iter()
        .all(|r| r.liquid + r.solid == first.particles);
    let inside = sim.rows.iter().all(|r| {
        r.bodies.first().is_some_and(|b| {
            b.center.y > 0.0 && b.center.y < domain.size.y && b.particles == first.solid
        })
    });
    Ok(CaseReport {
        metrics: vec![
            Metric::new(
                "ice-float",
                "submerged_fraction_error",
                (frac - ratio).abs(),
                Some(0.03),
                "issue #3: draft = rho_ice/rho_water of the height +- 0.03; REFERENCE.md §4 (0.917)",
            ),
            Metric::new(
                "ice-float",
                "late_bob_amplitude_over_height",
                swing / (first.bodies.first().map(|_| 0.08).unwrap_or(1.0)),
                None,
                "reported: peak-to-peak centre motion over the last quarter of the run / cube side",
            ),
            count_metric("ice-float", "ice_plus_water_count_changes", counts_constant),
            Metric::new(
                "ice-float",
                "body_left_domain_or_lost_particles",
                if inside { 0.0 } else { 1.0 },
                Some(0.0),
                "the body neither sinks through the floor nor leaves the box; no ice particle melts at 0 C",
            ),
        ],
        table: {
            table.insert(
                0,
                format!("measured submerged fraction {frac:.4} (expected {ratio:.4})"),
            );
            table
        },
        adapter: sim.adapter(),
        timing: Timing::of(&sim.rows),
    })
}

/// The ice-drop tank: 0.4 × 0.45 × 0.4 m, water 0.2 m deep (two cube sides), a cube of side
/// 0.1 m (an eighth of the tank's width: 8 cells at 32 cells across, 4 at 16) released flat
/// `gap` above the still surface, centred.
const DROP_SIDE: f32 = 0.1;
const DROP_DEPTH: f32 = 0.2;
const DROP_TANK: [f32; 3] = [0.4, 0.45, 0.4];

fn ice_drop_scene(cells: u32, gap: f32) -> String {
    let [x, y, z] = DROP_TANK;
    let ny = (cells as f32 * y / x).round() as u32;
    // 8 liquid particles per water cell, the ice, and a quarter to spare
    let capacity = (cells * cells * cells / 2 * 8) * 5 / 4 + 20_000;
    let (lo, hi) = (0.5 * (x - DROP_SIDE), 0.5 * (x + DROP_SIDE));
    let bottom = DROP_DEPTH + gap;
    format!(
        "(
    domain: (size: ({x}, {y}, {z}), resolution: ({cells}, {ny}, {cells}), capacity: {capacity}),
    solver: (frame_dt: 0.016666668),
    bodies: [
        LiquidBox(min: (0.0, 0.0, 0.0), max: ({x}, {DROP_DEPTH}, {z}), temperature: 273.15),
        IceBox(min: ({lo}, {bottom}, {lo}), max: ({hi}, {top}, {hi}), temperature: 273.15, dynamic: true),
    ],
)",
        top = bottom + DROP_SIDE,
    )
}

/// One drop's measurements.
struct Drop {
    /// Time the cube's lowest point first reaches the undisturbed surface, s.
    entry: f64,
    /// Deepest centre position below the floating equilibrium, over the side.
    plunge: f64,
    /// Lowest point of the cube over the run, m (the floor is at 0).
    lowest: f64,
    /// Half a cell, m: a body whose lowest point comes closer to the floor than this rests
    /// on it as far as the grid can tell (the walls stop the body's particles, half an ice
    /// spacing inside its faces, at the floor).
    contact: f64,
    /// Submerged fraction, averaged over the quarter second before entry + 2 s.
    draft: Option<f64>,
    /// Largest tilt over the whole run, and over the last second, degrees.
    tilt_max: f64,
    tilt_late: f64,
    /// Heave period (s) from the first bob's turning points, and the ratio of successive
    /// excursions from the settled level (how the bob decays).
    period: Option<f64>,
    decay: Option<f64>,
    counts_constant: bool,
    table: Vec<String>,
}

fn tilt_deg(q: bevy::math::Quat) -> f64 {
    2.0 * (q.w.abs().min(1.0) as f64).acos().to_degrees()
}

/// The floating centre height: the cube sinks to the density ratio of its side, and the
/// water it displaces raises the tank's level by ratio · side³ / area.
fn drop_equilibrium(ratio: f64) -> f64 {
    let s = DROP_SIDE as f64;
    let level = DROP_DEPTH as f64 + ratio * s * s * s / (DROP_TANK[0] * DROP_TANK[2]) as f64;
    level - ratio * s + 0.5 * s
}

fn run_drop(cells: u32, gap: f32, size: Size) -> Result<(Drop, String), String> {
    let name = format!("ice-drop {cells}^3 from {:.0} mm", gap * 1000.0);
    let mut scene = parse(&ice_drop_scene(cells, gap), &name)?;
    let g = 9.81_f64;
    let entry_estimate = (2.0 * gap as f64 / g).sqrt();
    let seconds = entry_estimate + 2.05;
    let dt = scene.solver.frame_dt as f64;
    let steps = (seconds / dt).ceil() as u32;
    scene.solver.dump_every = 3;
    let domain = scene.fluid_domain()?;
    let h = domain.cell_size();
    let s_liquid = domain.particle_spacing(crate::domain::SpawnPhase::Liquid);
    let s_ice = domain.particle_spacing(crate::domain::SpawnPhase::Solid);
    let ratio = (domain.materials.solid_density / domain.materials.liquid_density) as f64;
    let y_eq = drop_equilibrium(ratio);
    let side = DROP_SIDE as f64;
    let mut sim = start(&scene, size)?;
    sim.advance(steps, |_| {})?;
    let first = sim.rows.first().ok_or("no statistics")?;
    let counts_constant = sim
        .rows
        .iter()
        .all(|r| r.liquid + r.solid == first.particles);
    // (time, centre y, vy, lowest point, tilt)
    let mut track = Vec::new();
    for r in &sim.rows {
        let b = r.bodies.first().ok_or("no ice body in the statistics")?;
        let q = b.rotation;
        let reach: f32 = [
            bevy::math::Vec3::X,
            bevy::math::Vec3::Y,
            bevy::math::Vec3::Z,
        ]
        .iter()
        .map(|&a| (q * a).y.abs())
        .sum();
        let lowest = (b.center.y - 0.5 * DROP_SIDE * reach) as f64;
        track.push((
            r.time as f64,
            b.center.y as f64,
            b.linear_velocity.y as f64,
            lowest,
            tilt_deg(q),
        ));
    }
    let entry = track
        .iter()
        .find(|t| t.3 <= DROP_DEPTH as f64)
        .map(|t| t.0)
        .ok_or_else(|| format!("{name}: the cube never reached the water"))?;
    let end = track.last().map(|t| t.0).unwrap_or(0.0);
    let plunge = track
        .iter()
        .map(|t| (y_eq - t.1) / side)
        .fold(f64::MIN, f64::max);
    let lowest = track.iter().map(|t| t.3).fold(f64::MAX, f64::min);
    let tilt_max = track.iter().map(|t| t.4).fold(0.0, f64::max);
    let tilt_late = track
        .iter()
        .filter(|t| t.0 >= end - 1.0)
        .map(|t| t.4)
        .fold(0.0, f64::max);
    // the draft from the particles over the quarter second before entry + 2 s
    let mut drafts = Vec::new();
    for d in &sim.dumps {
        let Some(row) = sim.rows.iter().find(|r| r.step == d.step) else {
            continue;
        };
        let t = row.time as f64;
        if t >= entry + 1.75 && t <= entry + 2.0 + 1e-6 {
            if let Some(f) = float_geometry(d, h, s_liquid, s_ice) {
                drafts.push(f.fraction);
            }
        }
    }
    let draft = (!drafts.is_empty()).then(|| drafts.iter().sum::<f64>() / drafts.len() as f64);
    // turning points of the heave after entry (vy changes sign, past a 1 % of side excursion
    // from the settled level, the mean centre height over the last half second)
    let late: Vec<f64> = track
        .iter()
        .filter(|t| t.0 >= end - 0.5)
        .map(|t| t.1)
        .collect();
    let settled = late.iter().sum::<f64>() / late.len().max(1) as f64;
    let mut turns: Vec<(f64, f64)> = Vec::new();
    for w in track.windows(2) {
        if w[0].0 < entry || w[0].2.signum() == w[1].2.signum() {
            continue;
        }
        let e = w[1].1 - settled;
        if e.abs() < 0.01 * side {
            continue;
        }
        // keep one turning point per excursion side
        match turns.last() {
            Some(&(_, le)) if le.signum() == e.signum() => {
                if e.abs() > le.abs() {
                    turns.pop();
                    turns.push((w[1].0, e));
                }
            }
            _ => turns.push((w[1].0, e)),
        }
    }
    let period = (turns.len() >= 3).then(|| {
        let k = turns.len().min(5);
        2.0 * (turns[k - 1].0 - turns[0].0) / (k - 1) as f64
    });
    let decay = (turns.len() >= 2).then(|| {
        let rs: Vec<f64> = turns.windows(2).map(|w| (w[1].1 / w[0].1).abs()).collect();
        rs.iter().sum::<f64>() / rs.len() as f64
    });
    let mut table = vec![format!(
        "{name}: entry {entry:.3} s, floating centre {y_eq:.4} m (analytic), settled {settled:.4} m"
    )];
    table.push("   t (s)   centre y (m)   vy (m/s)   lowest (m)   tilt (deg)".to_string());
    for t in track.iter().step_by(6) {
        table.push(format!(
            "{:8.3} {:14.5} {:10.4} {:12.5} {:12.2}",
            t.0, t.1, t.2, t.3, t.4
        ));
    }
    let turns_text: Vec<String> = turns
        .iter()
        .map(|(t, e)| format!("{t:.3} s {:+.4}", e / side))
        .collect();
    table.push(format!(
        "turning points (excursion / side): {}",
        turns_text.join(", ")
    ));
    Ok((
        Drop {
            entry,
            plunge,
            lowest,
            contact: 0.5 * h as f64,
            draft,
            tilt_max,
            tilt_late,
            period,
            decay,
            counts_constant,
            table,
        },
        sim.adapter(),
    ))
}

/// ice-drop (issue #17 item 8): an ice cube released flat from 5 mm and from one side above
/// still water two sides deep, at 16³ (a cube of 4 cells) and, at full size, 32³ (8 cells).
/// It must never reach the floor; from 5 mm its centre plunges less than a quarter side
/// below the floating height; 2 s after entry its draft is ρ_ice/ρ_water ± 0.02 (REFERENCE.md
/// §4) and it has never tilted past 5°. The heave period (against 2π√(draft/g), the period
/// without added mass) and the decay of the bob are reported.
pub fn ice_drop(size: Size) -> Result<CaseReport, String> {
    let resolutions: &[u32] = match size {
        Size::Small => &[16],
        Size::Full => &[16, 32],
        Size::Sweep(s) => &[s.cells],
    };
    let ratio = {
        let m = crate::domain::Materials::default();
        (m.solid_density / m.liquid_density) as f64
    };
    let t0 = 2.0 * std::f64::consts::PI * (ratio * DROP_SIDE as f64 / 9.81).sqrt();
    let mut metrics = Vec::new();
    let mut table = vec![format!(
        "heave period without added mass 2π√(draft/g) = {t0:.3} s"
    )];
    let mut adapter = String::new();
    for &n in resolutions {
        for gap in [0.005_f32, DROP_SIDE] {
            let (d, a) = run_drop(n, gap, size)?;
            adapter = a;
            let tag = format!("{n}^3_from_{:.0}mm", gap * 1000.0);
            let m = |metric: &str, v: f64, tol: Option<f64>, src: &str| {
                Metric::new("ice-drop", &format!("{tag}/{metric}"), v, tol, src)
            };
            metrics.push(m(
                "floor_contact",
                if d.lowest > d.contact { 0.0 } else { 1.0 },
                Some(0.0),
                "issue #17: the cube never touches the floor (its lowest corner stays over half a cell above it)",
            ));
            metrics.push(m(
                "plunge_below_floating_over_side",
                d.plunge,
                (gap < 0.01).then_some(0.25),
                "issue #17: from 5 mm the centre dips less than a quarter side below its floating height (reported for the high drop)",
            ));
            metrics.push(m(
                "draft_error_2s_after_entry",
                d.draft.map_or(f64::NAN, |f| (f - ratio).abs()),
                Some(0.02),
                "issue #17: submerged fraction rho_ice/rho_water +- 0.02 (REFERENCE.md §4) 2 s after entry",
            ));
            metrics.push(m(
                "max_tilt_deg",
                d.tilt_max,
                Some(5.0),
                "issue #17: a flat drop stays within 5 degrees of flat, over the whole run",
            ));
            metrics.push(m(
                "late_tilt_deg",
                d.tilt_late,
                None,
                "reported: largest tilt over the last second",
            ));
            metrics.push(m(
                "heave_period_s",
                d.period.unwrap_or(f64::NAN),
                None,
                "reported: twice the mean time between the bob's turning points",
            ));
            metrics.push(m(
                "bob_decay_ratio",
                d.decay.unwrap_or(f64::NAN),
                None,
                "reported: mean ratio of successive excursions from the settled height",
            ));
            metrics.push(count_metric(
                "ice-drop",
                &format!("{tag}/ice_plus_water_count_changes"),
                d.counts_constant,
            ));
            table.push(format!(
                "{tag}: entry {:.3} s, plunge {:.3} side, lowest {:.4} m, draft {}, tilt max {:.1}°",
                d.entry,
                d.plunge,
                d.lowest,
                d.draft.map_or("-".into(), |f| format!("{f:.4}")),
                d.tilt_max
            ));
            table.extend(d.table);
        }
    }
    Ok(CaseReport {
        metrics,
        table,
        adapter,
        timing: Timing::default(),
    })
}
