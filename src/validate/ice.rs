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
            6.0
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
