//! HTML reports with their PNG plots, for `compare` and `diagnose`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::compare::{Comparison, ComparisonSeries};
use crate::derivatives::KinematicSample;
use crate::diagnose::Diagnosis;
use crate::features::ALL_FEATURES;
use crate::plots::{binned, lines, scatter, PlotError};

/// A report that could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A file could not be written.
    #[error("{file}: cannot write: {source}")]
    Io {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A plot failed.
    #[error(transparent)]
    Plot(#[from] PlotError),
}

fn write(file: &Path, text: &str) -> Result<(), ReportError> {
    std::fs::write(file, text).map_err(|source| ReportError::Io { file: file.to_path_buf(), source })
}

fn create_dir(dir: &Path) -> Result<(), ReportError> {
    std::fs::create_dir_all(dir).map_err(|source| ReportError::Io { file: dir.to_path_buf(), source })
}

fn page(title: &str, body: &str) -> String {
    format!(
        "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>{title}</title>\
         <style>body{{font-family:sans-serif;max-width:1150px;margin:2em auto}}table{{border-collapse:collapse}}\
         td,th{{border:1px solid #bbb;padding:3px 8px;text-align:right}}img{{max-width:100%}}</style></head>\
         <body><h1>{title}</h1>\n{body}</body></html>\n"
    )
}

/// Writes `index.html` and its plots for a comparison into `dir`; returns the page.
pub fn write_compare_report(
    dir: &Path,
    comparison: &Comparison,
    series: &ComparisonSeries,
    samples: &[KinematicSample],
    floor_z_m: f64,
) -> Result<PathBuf, ReportError> {
    create_dir(dir)?;
    let mut body = String::new();
    let _ = writeln!(
        body,
        "<p>{} samples; force residual RMSE {:.4} N.</p>",
        comparison.samples, comparison.residual_rmse_total_n
    );
    body.push_str("<table><tr><th>axis</th><th>residual RMSE (N)</th><th>mean (N)</th><th>fit % (k-step)</th><th>lag-1 autocorr.</th><th>Ljung-Box p</th></tr>\n");
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        let w = comparison.whiteness[k];
        let _ = writeln!(
            body,
            "<tr><td>{axis}</td><td>{:.4}</td><td>{:+.4}</td><td>{:.1}</td><td>{:.2}</td><td>{:.3}</td></tr>",
            comparison.residual_rmse_n[k],
            comparison.residual_mean_n[k],
            comparison.prediction_fit_pct[k],
            w.lag1,
            w.p_value
        );
    }
    body.push_str("</table>\n<h2>Measured against predicted</h2>\n");
    let axis_names = ["x", "y", "z"];
    for (k, axis) in axis_names.iter().enumerate() {
        let file = format!("prediction-{axis}.png");
        let measured: Vec<(f64, f64)> =
            series.prediction_t_s.iter().zip(&series.measured).map(|(t, p)| (*t, p[k])).collect();
        let predicted: Vec<(f64, f64)> =
            series.prediction_t_s.iter().zip(&series.predicted).map(|(t, p)| (*t, p[k])).collect();
        let title = format!("{axis}: measured and {:.2} s-ahead prediction", comparison.horizon_s);
        lines(&dir.join(&file), &title, "time (s)", "m", &[("measured", measured), ("predicted", predicted)])?;
        let _ = writeln!(body, "<img src=\"{file}\">");
    }
    body.push_str("<h2>Residual over time</h2>\n");
    let over_time: Vec<(&str, Vec<(f64, f64)>)> = axis_names
        .iter()
        .enumerate()
        .map(|(k, axis)| (*axis, series.t_s.iter().zip(&series.residual).map(|(t, r)| (*t, r[k])).collect()))
        .collect();
    lines(&dir.join("residual.png"), "force residual m a - F (world axes)", "time (s)", "N", &over_time)?;
    body.push_str("<img src=\"residual.png\">\n<h2>Vertical residual against each flight variable</h2>\n");
    for feature in ALL_FEATURES {
        let points: Vec<(f64, f64)> = samples
            .iter()
            .zip(&series.residual)
            .filter_map(|(s, r)| Some((feature.value(s, floor_z_m)?, r.z)))
            .collect();
        if points.is_empty() {
            continue;
        }
        let file = format!("residual-vs-{}.png", feature.name());
        scatter(&dir.join(&file), &format!("vertical residual against {}", feature.name()), feature.unit(), &points)?;
        let _ = writeln!(body, "<img src=\"{file}\">");
    }
    let index = dir.join("index.html");
    write(&index, &page("flightstack model compare", &body))?;
    Ok(index)
}

/// Writes `index.html` and its plots for a diagnosis into `dir`; returns the page.
pub fn write_diagnose_report(dir: &Path, diagnosis: &Diagnosis) -> Result<PathBuf, ReportError> {
    create_dir(dir)?;
    let mut body = String::new();
    let _ = writeln!(
        body,
        "<h2>Verdict: {:?}</h2><p>{}</p><p>Held-out force RMSE {:.4} N; noise floor {:.4} N ({}). Validation: {}.</p>",
        diagnosis.verdict,
        diagnosis.explanation,
        diagnosis.heldout_rmse_before,
        diagnosis.noise_floor_rmse_n,
        diagnosis.noise_floor_method,
        diagnosis.validation
    );
    body.push_str("<h2>Where it fails</h2><table><tr><th>feature</th><th>component</th><th>from</th><th>to</th><th>mean residual (N)</th><th>% of weight</th><th>|t| min</th><th>share</th></tr>\n");
    for r in &diagnosis.regions {
        let _ = writeln!(
            body,
            "<tr><td>{}</td><td>{}</td><td>{:.3}</td><td>{:.3} {}</td><td>{:+.4}</td><td>{:+.2}</td><td>{:.1}</td><td>{:.3}</td></tr>",
            r.feature.name(), r.component.name(), r.from, r.to, r.unit, r.mean_residual_n, r.mean_residual_pct_weight, r.significance_t, r.share
        );
    }
    body.push_str("</table>\n<h2>Which effect is missing</h2><table><tr><th>candidate</th><th>parameters</th><th>held-out RMSE before (N)</th><th>after (N)</th><th>reduction %</th><th>z</th><th>significant</th></tr>\n");
    for c in &diagnosis.ranking {
        let name = c.name();
        let _ = writeln!(
            body,
            "<tr><td>{name}</td><td>{}</td><td>{:.4}</td><td>{:.4}</td><td>{:.1}</td><td>{:.1}</td><td>{}</td></tr>",
            serde_json::Value::Object(c.params.clone()),
            c.heldout_rmse_before,
            c.heldout_rmse_after,
            c.reduction_pct,
            c.significance_z,
            c.significant
        );
    }
    body.push_str("</table>\n<ul>\n");
    for s in &diagnosis.skipped {
        let name = s.name();
        let _ = writeln!(body, "<li>skipped {name}: {}</li>", s.reason);
    }
    body.push_str("</ul>\n<h2>Binned residual with 95 % bands</h2>\n");
    for b in &diagnosis.binned {
        let file = format!("binned-{}-{}.png", b.component.name(), b.feature.name());
        binned(&dir.join(&file), b)?;
        let _ = writeln!(body, "<img src=\"{file}\">");
    }
    let index = dir.join("index.html");
    write(&index, &page("flightstack model diagnose", &body))?;
    Ok(index)
}
