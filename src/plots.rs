//! Small PNG figures for reports (plotters, pure Rust, the DejaVu font embedded so
//! that no system font is needed). Every figure is drawn to a temporary file and
//! renamed, so a crash never leaves half a PNG.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

/// Registers the embedded font under the family name every figure uses. Safe to
/// call more than once.
pub fn register_font() -> Result<(), String> {
    plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
        .map_err(|_| "cannot register the plot font".to_string())
}

/// Draws with `draw` on a `size` canvas at a temporary path, then renames it to `out`.
pub fn draw_png(
    out: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend, plotters::coord::Shift>) -> Result<(), String>,
) -> Result<(), String> {
    register_font()?;
    let tmp: PathBuf = out.with_extension("partial.png");
    {
        let root = BitMapBackend::new(&tmp, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        draw(&root)?;
        root.present().map_err(|e| e.to_string())?;
    }
    std::fs::rename(&tmp, out).map_err(|e| format!("cannot write {}: {e}", out.display()))
}

/// A histogram of `values` (40 bins from 0 to the 99th percentile, the rest
/// folded into the last bin), with an optional reference line (e.g. the paper's mean).
pub fn histogram(
    out: &Path,
    title: &str,
    x_label: &str,
    values: &[f64],
    reference: Option<f64>,
) -> Result<(), String> {
    let mut sorted: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let top = sorted
        .get((sorted.len() as f64 * 0.99) as usize)
        .or(sorted.last())
        .copied()
        .unwrap_or(1.0)
        .max(reference.unwrap_or(0.0) * 1.2)
        .max(1e-6);
    const BINS: usize = 40;
    let width = top / BINS as f64;
    let mut counts = [0usize; BINS];
    for v in &sorted {
        counts[((v / width) as usize).min(BINS - 1)] += 1;
    }
    let y_max = counts.iter().copied().max().unwrap_or(1).max(1) as f64 * 1.1;
    draw_png(out, (800, 500), |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(0.0..top, 0.0..y_max)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc("episodes")
            .draw()
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(counts.iter().enumerate().map(|(i, c)| {
                let x0 = i as f64 * width;
                Rectangle::new([(x0, 0.0), (x0 + width, *c as f64)], BLUE.mix(0.6).filled())
            }))
            .map_err(|e| e.to_string())?;
        if let Some(r) = reference {
            chart
                .draw_series(LineSeries::new([(r, 0.0), (r, y_max)], RED.stroke_width(2)))
                .map_err(|e| e.to_string())?
                .label(format!("paper mean {r}"))
                .legend(|(x, y)| PathElement::new([(x, y), (x + 15, y)], RED.stroke_width(2)));
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .draw()
                .map_err(|e| e.to_string())?;
        }
        Ok(())
    })
}

/// A scatter plot of (x, y) points.
pub fn scatter(
    out: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    x: &[f64],
    y: &[f64],
) -> Result<(), String> {
    let max = |v: &[f64]| {
        v.iter()
            .copied()
            .filter(|v| v.is_finite())
            .fold(1e-6, f64::max)
            * 1.05
    };
    let (x_max, y_max) = (max(x), max(y));
    draw_png(out, (800, 500), |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(0.0..x_max, 0.0..y_max)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .draw()
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(
                x.iter()
                    .zip(y)
                    .map(|(a, b)| Circle::new((*a, *b), 2, BLUE.mix(0.4).filled())),
            )
            .map_err(|e| e.to_string())?;
        Ok(())
    })
}

/// Horizontal bars, one per `(label, value, highlighted)`; highlighted bars are red.
pub fn bars(
    out: &Path,
    title: &str,
    x_label: &str,
    bars: &[(String, f64, bool)],
) -> Result<(), String> {
    let x_max = bars.iter().map(|b| b.1).fold(1e-3, f64::max) * 1.15;
    let n = bars.len();
    draw_png(out, (800, 60 + 32 * n as u32), |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(130)
            .build_cartesian_2d(0.0..x_max, (0..n).into_segmented())
            .map_err(|e| e.to_string())?;
        let labels: Vec<String> = bars.iter().map(|b| b.0.clone()).collect();
        chart
            .configure_mesh()
            .disable_y_mesh()
            .x_desc(x_label)
            .y_labels(n)
            .y_label_formatter(&|v| match v {
                SegmentValue::CenterOf(i) => labels.get(*i).cloned().unwrap_or_default(),
                _ => String::new(),
            })
            .draw()
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(bars.iter().enumerate().map(|(i, (_, v, hot))| {
                let color = if *hot { RED } else { BLUE };
                let mut r = Rectangle::new(
                    [
                        (0.0, SegmentValue::Exact(i)),
                        (*v, SegmentValue::Exact(i + 1)),
                    ],
                    color.mix(0.6).filled(),
                );
                r.set_margin(4, 4, 0, 0);
                r
            }))
            .map_err(|e| e.to_string())?;
        Ok(())
    })
}
