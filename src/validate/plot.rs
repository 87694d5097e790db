//! The report's plots (SVG through `plotters`, no fonts needed): a validation case's error
//! against its GPU cost with the Pareto front, and a hard case's metrics against their limits.

use super::report::{Entry, fmt_opt, pareto_front};

/// Plot a case's error against GPU ms/step (log–log), the Pareto front joined, each point
/// labelled with its cell count. Returns the SVG text.
pub fn plot_svg(case: &str, entries: &[&Entry]) -> Result<String, String> {
    use plotters::prelude::*;
    let pts: Vec<(f64, f64, String)> = entries
        .iter()
        .filter_map(|e| {
            let err = e.error_value()?;
            let ms = e.timing.gpu_ms_per_step;
            (ms.is_finite() && ms > 0.0 && err.is_finite() && err > 0.0).then(|| {
                (
                    ms,
                    err,
                    format!(
                        "{}{}",
                        fmt_opt(e.cells),
                        e.tolerance
                            .map(|t| format!(" tol {t:.0e}"))
                            .unwrap_or_default()
                    ),
                )
            })
        })
        .collect();
    if pts.is_empty() {
        return Err(format!(
            "{case}: no point with a positive error and a GPU time"
        ));
    }
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (x, y, _) in &pts {
        x0 = x0.min(*x);
        x1 = x1.max(*x);
        y0 = y0.min(*y);
        y1 = y1.max(*y);
    }
    let tol = entries
        .iter()
        .find_map(|e| e.metrics.first().and_then(|m| m.tolerance))
        .filter(|t| *t > 0.0);
    if let Some(t) = tol {
        y0 = y0.min(t);
        y1 = y1.max(t);
    }
    let (x0, x1, y0, y1) = (x0 / 1.5, x1 * 1.5, y0 / 2.0, y1 * 2.0);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (640, 420)).into_drawing_area();
        fn e(e: impl std::fmt::Display) -> String {
            e.to_string()
        }
        root.fill(&WHITE).map_err(e)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(format!("{case}: error against cost"), ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(e)?;
        chart
            .configure_mesh()
            .light_line_style(WHITE)
            .bold_line_style(BLACK.mix(0.15))
            .x_desc("GPU ms per step (median)")
            .y_desc(
                entries
                    .iter()
                    .find_map(|e| e.metrics.first().map(|m| m.metric.clone()))
                    .unwrap_or_default(),
            )
            .draw()
            .map_err(e)?;
        if let Some(t) = tol {
            chart
                .draw_series(LineSeries::new(
                    vec![(x0, t), (x1, t)],
                    BLACK.mix(0.5).stroke_width(1),
                ))
                .map_err(e)?
                .label("tolerance")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.5)));
        }
        let front = pareto_front(&pts.iter().map(|p| (p.0, p.1)).collect::<Vec<_>>());
        let mut line: Vec<(f64, f64)> = pts
            .iter()
            .zip(&front)
            .filter(|(_, f)| **f)
            .map(|(p, _)| (p.0, p.1))
            .collect();
        line.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart
            .draw_series(LineSeries::new(line, RED.stroke_width(2)))
            .map_err(e)?
            .label("Pareto front")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
        chart
            .draw_series(pts.iter().zip(&front).map(|(p, f)| {
                Circle::new(
                    (p.0, p.1),
                    if *f { 5 } else { 4 },
                    if *f { RED.filled() } else { BLUE.filled() },
                )
            }))
            .map_err(e)?;
        chart
            .draw_series(
                pts.iter()
                    .map(|p| Text::new(p.2.clone(), (p.0, p.1), ("sans-serif", 11).into_font())),
            )
            .map_err(e)?;
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(e)?;
        root.present().map_err(e)?;
    }
    Ok(svg)
}

/// A hard case's plot: each metric with a tolerance as value / tolerance (log scale; 1 is
/// the limit, zeros are drawn at 1e-6), so the plot shows how far the case is from failing.
pub fn plot_margins_svg(case: &str, entry: &Entry) -> Result<String, String> {
    use plotters::prelude::*;
    let bars: Vec<(String, f64)> = entry
        .metrics
        .iter()
        .filter_map(|m| {
            let t = m.tolerance?;
            let r = if t > 0.0 {
                m.value / t
            } else if m.value == 0.0 {
                0.0
            } else {
                f64::INFINITY
            };
            Some((
                m.metric.clone(),
                if r.is_finite() { r.max(1e-6) } else { 1e3 },
            ))
        })
        .collect();
    if bars.is_empty() {
        return Err(format!("{case}: no metric with a tolerance"));
    }
    let n = bars.len();
    let mut svg = String::new();
    {
        fn e(e: impl std::fmt::Display) -> String {
            e.to_string()
        }
        let root = SVGBackend::with_string(&mut svg, (640, 360)).into_drawing_area();
        root.fill(&WHITE).map_err(e)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!(
                    "{case}: metric / tolerance ({:.1} GPU ms/step)",
                    entry.timing.gpu_ms_per_step
                ),
                ("sans-serif", 16),
            )
            .margin(12)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(-0.5f64..(n as f64 - 0.5), (1e-6f64..1e3).log_scale())
            .map_err(e)?;
        chart
            .configure_mesh()
            .light_line_style(WHITE)
            .bold_line_style(BLACK.mix(0.15))
            .x_labels(0)
            .y_desc("value / tolerance (1 = limit)")
            .draw()
            .map_err(e)?;
        chart
            .draw_series(LineSeries::new(
                vec![(-0.5, 1.0), (n as f64 - 0.5, 1.0)],
                RED.stroke_width(1),
            ))
            .map_err(e)?;
        chart
            .draw_series(bars.iter().enumerate().map(|(i, (_, r))| {
                let x = i as f64;
                Rectangle::new(
                    [(x - 0.3, 1e-6), (x + 0.3, *r)],
                    if *r <= 1.0 {
                        BLUE.mix(0.6).filled()
                    } else {
                        RED.filled()
                    },
                )
            }))
            .map_err(e)?;
        chart
            .draw_series(bars.iter().enumerate().map(|(i, (name, _))| {
                Text::new(
                    name.clone(),
                    (i as f64 - 0.3, 3e2),
                    ("sans-serif", 10).into_font(),
                )
            }))
            .map_err(e)?;
        root.present().map_err(e)?;
    }
    Ok(svg)
}
