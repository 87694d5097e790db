//! The floating-ice case (REFERENCE.md §4).

use super::{CaseReport, Metric, Size, Timing, count_metric, parse, start};

const ICE_FLOAT: &str = "(
    domain: (size: (0.2, 0.2, 0.2), resolution: (32, 32, 32), capacity: 200000),
    solver: (frame_dt: 0.016666668),
    bodies: [
        LiquidBox(min: (0.0, 0.0, 0.0), max: (0.2, 0.1, 0.2), temperature: 273.15),
        IceBox(min: (0.06, 0.1, 0.06), max: (0.14, 0.18, 0.14), temperature: 273.15, dynamic: true),
    ],
)";

/// Water level (m) and the submerged fraction of the ice from a particle dump: the level is
/// the median, over liquid columns at least a cell clear of the ice, of the highest particle
/// plus half a spacing; the fraction is the share of ice particles below it (Archimedes:
/// submerged volume over volume, which for an upright cube is the draft over the height and
/// stays right when the body tilts).
fn float_geometry(dump: &crate::stats::ParticleDump, h: f32, s_liquid: f32) -> Option<(f64, f64)> {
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
    let mut columns = std::collections::HashMap::<(i32, i32), f32>::new();
    for p in dump.particles.iter().filter(|p| p[0] == 0.0) {
        if p[1] > min_x - h && p[1] < max_x + h && p[3] > min_z - h && p[3] < max_z + h {
            continue;
        }
        let key = ((p[1] / h) as i32, (p[3] / h) as i32);
        let e = columns.entry(key).or_insert(f32::MIN);
        *e = e.max(p[2]);
    }
    let mut tops: Vec<f32> = columns.values().copied().collect();
    if tops.is_empty() {
        return None;
    }
    tops.sort_by(f32::total_cmp);
    let level = tops[tops.len() / 2] + 0.5 * s_liquid;
    let below = ice.iter().filter(|p| p[2] < level).count();
    Some((level as f64, below as f64 / ice.len() as f64))
}

/// ice-float: a dynamic ice cube dropped onto a tank of water settles with the submerged
/// fraction ρ_ice/ρ_water of its height (REFERENCE.md §4: 0.917), within issue #3's ± 0.03.
/// Buoyancy is not added: it comes from the pressure solve with the ice as a lighter part of
/// the flow. The table reports how the body bobs on the way.
pub fn ice_float(size: Size) -> Result<CaseReport, String> {
    let mut scene = parse(ICE_FLOAT, "ice-float")?;
    let seconds = match size {
        Size::Full | Size::Sweep(_) => 4.0,
        Size::Small => {
            scene.domain.resolution = Some([16, 16, 16]);
            scene.domain.capacity = 40_000;
            3.0
        }
    };
    let steps = (seconds / scene.solver.frame_dt).round() as u32;
    // dump the particles over the last quarter second to average the level and draft
    let tail = (0.25 / scene.solver.frame_dt).round() as u32;
    scene.solver.dump_every = (tail / 3).max(1);
    let domain = scene.fluid_domain()?;
    let h = domain.cell_size();
    let s_liquid = domain.particle_spacing(crate::domain::SpawnPhase::Liquid);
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
        if let Some((level, fraction)) = float_geometry(d, h, s_liquid) {
            fractions.push(fraction);
            table.push(format!(
                "step {}: level {:.4} m, centre y {:.4} m, tilt {:.1} deg, submerged {:.3}",
                d.step,
                level,
                body.center.y,
                2.0 * body.rotation.w.abs().min(1.0).acos().to_degrees(),
                fraction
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
