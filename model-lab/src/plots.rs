//! The lab's PNG plots: time series, scatter of residual against a
//! variable, and binned residual with its confidence band.

use std::path::Path;

use plotters::prelude::*;

use crate::regions::BinnedFeature;

const SIZE: (u32, u32) = (1100, 380);
const PALETTE: [RGBColor; 4] = [BLUE, RED, RGBColor(0, 140, 0), BLACK];

/// A plotting failure, with the file.
#[derive(Debug, thiserror::Error)]
#[error("{file}: cannot draw the plot: {reason}")]
pub struct PlotError {
    /// The PNG.
    pub file: String,
    /// What went wrong.
    pub reason: String,
}

fn err(file: &Path) -> impl Fn(String) -> PlotError + '_ {
    move |reason| PlotError { file: file.display().to_string(), reason }
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) =
        values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-9);
    (lo - pad, hi + pad)
}

type Chart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// A white chart over `x` and `y` with a caption and axis labels.
fn chart<'a, 'b: 'a>(
    root: &'a DrawingArea<BitMapBackend<'b>, plotters::coord::Shift>,
    file: &Path,
    title: &str,
    labels: (&str, &str),
    (x, y): ((f64, f64), (f64, f64)),
) -> Result<Chart<'a, 'b>, PlotError> {
    let e = err(file);
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(70)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
        .map_err(|x| e(x.to_string()))?;
    chart.configure_mesh().x_desc(labels.0).y_desc(labels.1).draw().map_err(|x| e(x.to_string()))?;
    Ok(chart)
}

/// Lines of (x, y) points, one per label, thinned to at most 4000 points each.
pub fn lines(
    file: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(&str, Vec<(f64, f64)>)],
) -> Result<(), PlotError> {
    let e = err(file);
    let root = BitMapBackend::new(file, SIZE).into_drawing_area();
    let x = range(series.iter().flat_map(|(_, p)| p.iter().map(|q| q.0)));
    let y = range(series.iter().flat_map(|(_, p)| p.iter().map(|q| q.1)));
    let mut chart = chart(&root, file, title, (x_label, y_label), (x, y))?;
    for (i, (label, points)) in series.iter().enumerate() {
        let colour = PALETTE[i % PALETTE.len()];
        let stride = (points.len() / 4000).max(1);
        chart
            .draw_series(LineSeries::new(points.iter().step_by(stride).copied(), colour.stroke_width(1)))
            .map_err(|x| e(x.to_string()))?
            .label(*label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(|x| e(x.to_string()))?;
    root.present().map_err(|x| e(x.to_string()))
}

/// Residual against a variable: a thinned scatter.
pub fn scatter(file: &Path, title: &str, x_label: &str, points: &[(f64, f64)]) -> Result<(), PlotError> {
    let e = err(file);
    let root = BitMapBackend::new(file, SIZE).into_drawing_area();
    let ranges = (range(points.iter().map(|p| p.0)), range(points.iter().map(|p| p.1)));
    let mut chart = chart(&root, file, title, (x_label, "residual (N)"), ranges)?;
    let stride = (points.len() / 5000).max(1);
    chart
        .draw_series(points.iter().step_by(stride).map(|&(x, y)| Circle::new((x, y), 1, BLUE.mix(0.5).filled())))
        .map_err(|x| e(x.to_string()))?;
    root.present().map_err(|x| e(x.to_string()))
}

/// Binned mean residual with its 95 % band, against the feature.
pub fn binned(file: &Path, feature: &BinnedFeature) -> Result<(), PlotError> {
    let e = err(file);
    let root = BitMapBackend::new(file, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let centre = |b: &crate::regions::Bin| 0.5 * (b.from + b.to);
    let (x0, x1) = range(feature.bins.iter().flat_map(|b| [b.from, b.to]));
    let (y0, y1) = range(feature.bins.iter().flat_map(|b| [b.mean_n - b.ci95_n, b.mean_n + b.ci95_n, 0.0]));
    let title = format!(
        "{} residual against {} ({})",
        feature.component.name(),
        feature.feature.name(),
        feature.feature.unit()
    );
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|x| e(x.to_string()))?;
    chart
        .configure_mesh()
        .x_desc(feature.feature.unit())
        .y_desc("mean residual (N)")
        .draw()
        .map_err(|x| e(x.to_string()))?;
    let upper: Vec<(f64, f64)> = feature.bins.iter().map(|b| (centre(b), b.mean_n + b.ci95_n)).collect();
    let lower: Vec<(f64, f64)> = feature.bins.iter().rev().map(|b| (centre(b), b.mean_n - b.ci95_n)).collect();
    let band: Vec<(f64, f64)> = upper.into_iter().chain(lower).collect();
    chart.draw_series(std::iter::once(Polygon::new(band, BLUE.mix(0.2).filled()))).map_err(|x| e(x.to_string()))?;
    chart
        .draw_series(LineSeries::new(feature.bins.iter().map(|b| (centre(b), b.mean_n)), BLUE.stroke_width(2)))
        .map_err(|x| e(x.to_string()))?;
    chart.draw_series(LineSeries::new([(x0, 0.0), (x1, 0.0)], BLACK.stroke_width(1))).map_err(|x| e(x.to_string()))?;
    root.present().map_err(|x| e(x.to_string()))
}
