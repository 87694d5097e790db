//! The dam break against experiment (issue #17 item 5): a column a × 2a × a collapsing in a
//! closed tank 4a long, the geometry of Koshizuka & Oka's experiment (a = L = 0.146 m), and of
//! the peer benchmark (`peers/salva/dam_break_peer.ron`). The surge front is compared with
//! two published experiments, in their own variables Z = x/a against T = t √(2g/a).
//!
//! The data are digitised from the papers' figures, as tabulated in PySPH's
//! `pysph/examples/db_exp_data.py` (github.com/pypr/pysph, BSD-3-Clause):
//! - J. C. Martin and W. J. Moyce, "An experimental study of the collapse of liquid columns on
//!   a rigid horizontal plane", Phil. Trans. R. Soc. Lond. A 244, 312–324 (1952), Fig. 3,
//!   n² = 2 (height twice the width), a = 2.25 in. Only the points with Z < 4 are used: the
//!   tank here ends at 4a, theirs did not.
//! - S. Koshizuka and Y. Oka, "Moving-particle semi-implicit method for fragmentation of
//!   incompressible fluid", Nucl. Sci. Eng. 123, 421–434 (1996): the experiment (not their MPS
//!   results), L = 0.146 m in a 4L tank, as here.
//!
//! The same table holds Koshizuka & Oka's MPS simulation of their experiment, which is
//! reported alongside as a peer method's result. The residual column height, which the issue
//! also asks for, is not in that table and is not compared yet.

use super::{CaseReport, Metric, Size, Timing, count_metric, parse, start};

/// Martin & Moyce (1952), n² = 2, a = 2.25 in: (T, Z) with Z < 4.
pub const MARTIN_MOYCE_1952: [(f64, f64); 4] = [
    (0.832, 1.217),
    (1.219, 1.474),
    (1.997, 2.292),
    (2.547, 2.995),
];

/// Koshizuka & Oka (1996), experiment, L = 0.146 m: (T, Z).
pub const KOSHIZUKA_OKA_1996: [(f64, f64); 9] = [
    (0.0, 1.000),
    (0.381, 1.111),
    (0.769, 1.252),
    (1.153, 1.505),
    (1.537, 1.892),
    (1.935, 2.241),
    (2.323, 2.615),
    (2.719, 3.003),
    (3.096, 3.624),
];

/// Koshizuka & Oka (1996), their MPS simulation of that experiment (inviscid, 2D): (T, Z). A
/// peer's numerical result, not an experiment: it tells how far an inviscid particle method
/// of the same flow sits from the measurement.
pub const KOSHIZUKA_OKA_1996_MPS: [(f64, f64); 17] = [
    (0.227, 1.019),
    (0.416, 1.091),
    (0.591, 1.205),
    (0.778, 1.351),
    (0.958, 1.512),
    (1.095, 1.637),
    (1.226, 1.771),
    (1.381, 1.931),
    (1.536, 2.100),
    (1.684, 2.268),
    (1.858, 2.480),
    (2.043, 2.707),
    (2.278, 3.004),
    (2.451, 3.251),
    (2.604, 3.481),
    (2.752, 3.700),
    (2.943, 3.997),
];

const A: f32 = 0.146;

/// The column a × 2a × a in the x = 0 corner of a 4a × 4a × a tank, `per_a` cells per a
/// (2 × 2 × 2 particles per cell), 1/60 s frames at CFL 1 with up to 4 substeps (the
/// settings of `dam_break.ron`).
fn scene_text(per_a: u32) -> String {
    let n = 4 * per_a;
    let capacity = per_a * per_a * per_a * 2 * 8 + 1000;
    format!(
        "(
    domain: (size: ({x}, {x}, {A}), resolution: ({n}, {n}, {per_a}), capacity: {capacity},
             materials: (liquid_density: 1000.0)),
    solver: (frame_dt: 0.0166666667, cfl: 1.0, max_substeps: 4, gravity: (0.0, -9.81, 0.0)),
    bodies: [LiquidBox(min: (0.0, 0.0, 0.0), max: ({A}, {h2}, {A}), temperature: 293.15)],
)",
        x = 4.0 * A,
        h2 = 2.0 * A,
    )
}

/// Z at T from the rows' (T, Z), linear between rows; None past the last row.
fn z_at(track: &[(f64, f64)], t: f64) -> Option<f64> {
    if t <= track.first()?.0 {
        return Some(track[0].1);
    }
    let k = track.iter().position(|p| p.0 >= t)?;
    let (a, b) = (track[k - 1], track[k]);
    Some(a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0))
}

/// Root-mean-square relative error of Z over the data points after the release (T > 0: at
/// T = 0 both are 1 by construction), and the mean signed one (positive: the simulated front
/// is ahead).
fn front_error(track: &[(f64, f64)], data: &[(f64, f64)]) -> Option<(f64, f64)> {
    let data: Vec<(f64, f64)> = data.iter().copied().filter(|p| p.0 > 0.0).collect();
    let mut sq = 0.0;
    let mut signed = 0.0;
    for &(t, z) in &data {
        let e = (z_at(track, t)? - z) / z;
        sq += e * e;
        signed += e;
    }
    let n = data.len() as f64;
    Some(((sq / n).sqrt(), signed / n))
}

/// dam-break-experiment: the front against Koshizuka & Oka (1996) and Martin & Moyce (1952)
/// at a/6 and a/12 (Small: a/6), each within issue #17's 5 % RMS; the volume drift over the
/// run within its 0.5 %.
pub fn dam_break_experiment(size: Size) -> Result<CaseReport, String> {
    let resolutions: Vec<u32> = match size {
        Size::Small => vec![6],
        Size::Full => vec![6, 12],
        Size::Sweep(s) => vec![s.cells],
    };
    let g = 9.81_f64;
    let t_scale = (2.0 * g / A as f64).sqrt();
    let t_end = KOSHIZUKA_OKA_1996[KOSHIZUKA_OKA_1996.len() - 1].0 / t_scale;
    let mut metrics = Vec::new();
    let mut tracks = Vec::new();
    let mut adapter = String::new();
    let mut timing = Timing::default();
    let case = "dam-break-experiment";
    for &per_a in &resolutions {
        let scene = parse(&scene_text(per_a), case)?;
        let dt = scene.solver.frame_dt as f64;
        let steps = (t_end / dt).ceil() as u32 + 1;
        let domain = scene.fluid_domain()?;
        // the leading edge: the foremost particle centre and half a spacing
        let half = 0.5 * domain.particle_spacing(crate::domain::SpawnPhase::Liquid) as f64;
        let mut sim = start(&scene, size)?;
        sim.advance(steps, |_| {})?;
        let first = sim.rows.first().ok_or("no statistics")?;
        // T = 0 is the release: the column edge at Z = 1
        let mut track = vec![(0.0, 1.0)];
        track.extend(sim.rows.iter().map(|r| {
            (
                r.time as f64 * t_scale,
                (r.front_x as f64 + half) / A as f64,
            )
        }));
        let rho0 = domain.materials.liquid_density;
        let drift = super::worst_volume_drift(&sim.rows, rho0, |r| r.volume_3h);
        let drift_cells = super::worst_volume_drift(&sim.rows, rho0, |r| r.volume);
        let tag = format!("a_over_{per_a}");
        let src = "issue #17: within 5 % RMS of the experiment's front Z(T) over its range";
        let ko = front_error(&track, &KOSHIZUKA_OKA_1996).ok_or("run too short")?;
        let mm = front_error(&track, &MARTIN_MOYCE_1952).ok_or("run too short")?;
        metrics.push(Metric::new(
            case,
            &format!("{tag}/front_rms_rel_error_koshizuka_oka_1996"),
            ko.0,
            Some(0.05),
            src,
        ));
        metrics.push(Metric::new(
            case,
            &format!("{tag}/front_mean_rel_error_koshizuka_oka_1996"),
            ko.1,
            None,
            "reported: mean signed error (positive: the simulated front is ahead)",
        ));
        metrics.push(Metric::new(
            case,
            &format!("{tag}/front_rms_rel_error_martin_moyce_1952"),
            mm.0,
            Some(0.05),
            src,
        ));
        metrics.push(Metric::new(
            case,
            &format!("{tag}/front_mean_rel_error_martin_moyce_1952"),
            mm.1,
            None,
            "reported: mean signed error (positive: the simulated front is ahead)",
        ));
        let mps = front_error(&track, &KOSHIZUKA_OKA_1996_MPS).ok_or("run too short")?;
        metrics.push(Metric::new(
            case,
            &format!("{tag}/front_rms_rel_difference_koshizuka_oka_1996_mps"),
            mps.0,
            None,
            "reported: against the same paper's MPS simulation of the experiment (a peer method, not data)",
        ));
        metrics.push(Metric::new(
            case,
            &format!("{tag}/volume_drift"),
            drift,
            Some(0.005),
            "issue #15/#17: volume at the 3-cell scale within 0.5 % of M/rho0 through the whole run",
        ));
        metrics.push(Metric::new(
            case,
            &format!("{tag}/volume_drift_cell_scale"),
            drift_cells,
            None,
            "reported: sum of min(rho/rho0, 1) h^3 (the particles' sampling noise reads as loss)",
        ));
        metrics.push(count_metric(
            case,
            &format!("{tag}/particle_count_changes"),
            sim.rows.iter().all(|r| r.liquid == first.liquid),
        ));
        adapter = sim.adapter();
        timing = Timing::of(&sim.rows);
        tracks.push((per_a, track));
    }
    let mut table = vec![format!(
        "  T = t sqrt(2g/a)   Z = x/a: experiment {}",
        tracks
            .iter()
            .map(|(n, _)| format!("  a/{n}"))
            .collect::<String>()
    )];
    for (name, data) in [
        ("Koshizuka & Oka 1996", &KOSHIZUKA_OKA_1996[..]),
        ("Martin & Moyce 1952", &MARTIN_MOYCE_1952[..]),
        (
            "Koshizuka & Oka 1996, their MPS simulation",
            &KOSHIZUKA_OKA_1996_MPS[..],
        ),
    ] {
        table.push(name.to_string());
        for &(t, z) in data {
            let sims: String = tracks
                .iter()
                .map(|(_, tr)| format!(" {:6.3}", z_at(tr, t).unwrap_or(f64::NAN)))
                .collect();
            table.push(format!("{t:18.3} {z:12.3} {sims}"));
        }
    }
    Ok(CaseReport {
        metrics,
        table,
        adapter,
        timing,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn front_error_is_zero_on_the_data_and_signed() {
        let track: Vec<(f64, f64)> = KOSHIZUKA_OKA_1996.to_vec();
        let (rms, mean) = front_error(&track, &KOSHIZUKA_OKA_1996).unwrap();
        assert!(rms < 1e-12 && mean.abs() < 1e-12);
        let ahead: Vec<(f64, f64)> = track.iter().map(|&(t, z)| (t, 1.1 * z)).collect();
        let (rms, mean) = front_error(&ahead, &KOSHIZUKA_OKA_1996).unwrap();
        assert!((rms - 0.1).abs() < 1e-9 && (mean - 0.1).abs() < 1e-9);
        // a track that ends before the data is refused, not extrapolated
        assert!(front_error(&track[..4], &KOSHIZUKA_OKA_1996).is_none());
    }
}
