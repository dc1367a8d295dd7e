//! The model's history: one JSON line per model version in
//! `<model stem>.history.jsonl` beside the model file, written by
//! `flightstack model add` and shown by `flightstack model history` as a
//! table and a plot of the held-out force error falling towards the noise
//! floor.
//!
//! ```json
//! {"version":1,"effects":["ground-effect/linear"],"heldout_rmse_n":0.004,"noise_floor_rmse_n":0.003,
//!  "noise_floor_method":"...","diagnosis":"diag.json","added":"ground-effect/linear"}
//! ```

use std::io::Write;
use std::path::{Path, PathBuf};

use plotters::prelude::*;
use serde::{Deserialize, Serialize};
use sim_plant::effects::Effect;

/// One model version.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HistoryEntry {
    /// Version number: 0 for the model before the first `add`, then 1, 2, ...
    pub version: u32,
    /// The model's effects as `id/form` (or `id` for effects with one form), in file order.
    pub effects: Vec<String>,
    /// Held-out force residual RMSE of this version, N.
    pub heldout_rmse_n: f64,
    /// The noise floor estimated by the diagnosis, N: the force error no model can remove.
    pub noise_floor_rmse_n: f64,
    /// How the diagnosis estimated the noise floor, when it says.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise_floor_method: Option<String>,
    /// The diagnosis JSON the numbers came from.
    pub diagnosis: String,
    /// The effect this version added (`None` for version 0).
    pub added: Option<String>,
}

/// A history file that could not be used.
#[derive(Debug, thiserror::Error)]
pub enum HistoryError {
    /// The file could not be read or written.
    #[error("{file}: {action}: {source}")]
    Io {
        /// The file.
        file: PathBuf,
        /// `cannot read` or `cannot write`.
        action: &'static str,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A line is not a history entry.
    #[error("{file}: line {line}, column {column}: {reason}")]
    Syntax {
        /// The file.
        file: PathBuf,
        /// Line number, from 1.
        line: usize,
        /// Column number, from 1.
        column: usize,
        /// The JSON parser's message.
        reason: String,
    },
    /// The plot could not be drawn.
    #[error("{file}: cannot draw the plot: {reason}")]
    Plot {
        /// The PNG file.
        file: PathBuf,
        /// The drawing backend's message.
        reason: String,
    },
}

/// How an effect is named in the history: `id/form`, or `id` for effects with one form.
pub fn effect_label(effect: &Effect) -> String {
    match effect.form() {
        Some(form) => format!("{}/{form}", effect.id()),
        None => effect.id().to_string(),
    }
}

/// The history file of the model at `model_path`: `<stem>.history.jsonl` beside it.
pub fn history_path(model_path: &Path) -> PathBuf {
    let stem = model_path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    model_path.with_file_name(format!("{stem}.history.jsonl"))
}

/// The model's history, oldest first; empty when there is no history file yet.
pub fn load_history(model_path: &Path) -> Result<Vec<HistoryEntry>, HistoryError> {
    let file = history_path(model_path);
    let text = match std::fs::read_to_string(&file) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(source) => return Err(HistoryError::Io { file, action: "cannot read", source }),
    };
    text.lines()
        .enumerate()
        .filter(|(_, line)| !line.trim().is_empty())
        .map(|(i, line)| {
            serde_json::from_str(line).map_err(|e| HistoryError::Syntax {
                file: file.clone(),
                line: i + 1,
                column: e.column(),
                reason: e.to_string(),
            })
        })
        .collect()
}

/// Appends `entry` as one line to the model's history file (created if needed).
pub fn append_history(model_path: &Path, entry: &HistoryEntry) -> Result<(), HistoryError> {
    let file = history_path(model_path);
    let io = |source| HistoryError::Io { file: file.clone(), action: "cannot write", source };
    let line = serde_json::to_string(entry).expect("a history entry serializes");
    let mut out = std::fs::OpenOptions::new().create(true).append(true).open(&file).map_err(io)?;
    writeln!(out, "{line}").map_err(io)
}

/// The history as a text table: version, held-out RMSE (N and % of the first
/// version), the effect added, and the noise floor.
pub fn render_history_table(entries: &[HistoryEntry]) -> String {
    let mut out =
        format!("{:>7}  {:>15}  {:>8}  {:>15}  {}\n", "version", "held-out RMSE N", "vs v0", "noise floor N", "added");
    let first = entries.first().map(|e| e.heldout_rmse_n);
    for e in entries {
        let relative = match first {
            Some(f) if f > 0.0 => format!("{:.1} %", 100.0 * e.heldout_rmse_n / f),
            _ => "-".to_string(),
        };
        let added = e.added.as_deref().map_or_else(|| "(base model)".to_string(), |a| format!("+ {a}"));
        out += &format!(
            "{:>7}  {:>15.5}  {relative:>8}  {:>15.5}  {added}\n",
            e.version, e.heldout_rmse_n, e.noise_floor_rmse_n
        );
    }
    if let Some(last) = entries.last() {
        let how = last.noise_floor_method.as_deref().map(|m| format!(": {m}")).unwrap_or_default();
        out += &format!(
            "noise floor: {:.5} N, the force error no model can remove, estimated by {}{how}\n",
            last.noise_floor_rmse_n, last.diagnosis
        );
    }
    out
}

/// Plots the held-out RMSE of every version (N) against the version, with the
/// latest noise floor as a labelled dashed line, into the PNG `png_path`.
pub fn plot_history(entries: &[HistoryEntry], png_path: &Path) -> Result<(), HistoryError> {
    let failed = |e: &dyn std::fmt::Display| HistoryError::Plot { file: png_path.to_path_buf(), reason: e.to_string() };
    let root = BitMapBackend::new(png_path, (900, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| failed(&e))?;
    let floor = entries.last().map_or(0.0, |e| e.noise_floor_rmse_n);
    let top = entries.iter().map(|e| e.heldout_rmse_n).fold(floor, f64::max).max(1e-6) * 1.15;
    let count = entries.len().max(1) as u32;
    let labels: Vec<String> = entries
        .iter()
        .map(|e| e.added.as_deref().map_or_else(|| format!("v{}", e.version), |a| format!("v{} +{a}", e.version)))
        .collect();
    let mut chart = ChartBuilder::on(&root)
        .caption("held-out force error per model version", ("sans-serif", 22))
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d((0..count - 1).into_segmented(), 0.0..top)
        .map_err(|e| failed(&e))?;
    chart
        .configure_mesh()
        .x_labels(count as usize)
        .x_label_formatter(&|v| match v {
            SegmentValue::CenterOf(i) => labels.get(*i as usize).cloned().unwrap_or_default(),
            _ => String::new(),
        })
        .y_desc("held-out force RMSE (N)")
        .draw()
        .map_err(|e| failed(&e))?;
    let points: Vec<(SegmentValue<u32>, f64)> =
        entries.iter().enumerate().map(|(i, e)| (SegmentValue::CenterOf(i as u32), e.heldout_rmse_n)).collect();
    chart
        .draw_series(LineSeries::new(points.iter().cloned(), BLUE.stroke_width(2)))
        .map_err(|e| failed(&e))?
        .label("held-out RMSE")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
    chart.draw_series(points.iter().map(|p| Circle::new(p.clone(), 5, BLUE.filled()))).map_err(|e| failed(&e))?;
    let floor_line = DashedLineSeries::new(
        [SegmentValue::Exact(0), SegmentValue::Exact(count)].into_iter().map(|x| (x, floor)),
        8,
        5,
        RED.stroke_width(2),
    );
    chart
        .draw_series(floor_line)
        .map_err(|e| failed(&e))?
        .label(format!("noise floor {floor:.4} N"))
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
    let floor_label = Text::new(
        format!("noise floor {floor:.4} N: the error no model can remove"),
        (SegmentValue::Exact(0), floor + 0.05 * top),
        ("sans-serif", 15).into_font().color(&RED),
    );
    chart.draw_series(std::iter::once(floor_label)).map_err(|e| failed(&e))?;
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| failed(&e))?;
    root.present().map_err(|e| failed(&e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_files::TestDir;

    fn entry(version: u32, rmse: f64, added: Option<&str>) -> HistoryEntry {
        HistoryEntry {
            version,
            effects: added.into_iter().map(String::from).collect(),
            heldout_rmse_n: rmse,
            noise_floor_rmse_n: 0.003,
            noise_floor_method: Some("position noise through the differentiator".into()),
            diagnosis: "diag.json".into(),
            added: added.map(String::from),
        }
    }

    #[test]
    fn history_round_trips_beside_the_model() {
        let dir = TestDir::new("history");
        let model = dir.path("crazyflie.toml");
        assert_eq!(history_path(&model), dir.path("crazyflie.history.jsonl"));
        assert!(load_history(&model).unwrap().is_empty());
        plot_history(&[entry(0, 0.02, None)], &dir.path("one.png")).unwrap();
        let entries = [entry(0, 0.02, None), entry(1, 0.005, Some("ground-effect/linear"))];
        for e in &entries {
            append_history(&model, e).unwrap();
        }
        assert_eq!(load_history(&model).unwrap(), entries);
        let table = render_history_table(&entries);
        assert!(table.contains("(base model)") && table.contains("+ ground-effect/linear"), "{table}");
        assert!(
            table.contains("25.0 %")
                && table.contains(
                    "noise floor: 0.00300 N, the force error no model can remove, estimated by diag.json: position"
                ),
            "{table}"
        );
        let png = dir.path("history.png");
        plot_history(&entries, &png).unwrap();
        assert!(std::fs::metadata(&png).unwrap().len() > 1000);
    }

    #[test]
    fn a_bad_line_names_file_line_and_column() {
        let dir = TestDir::new("history-bad");
        let model = dir.path("m.toml");
        append_history(&model, &entry(0, 0.02, None)).unwrap();
        std::fs::OpenOptions::new()
            .append(true)
            .open(history_path(&model))
            .unwrap()
            .write_all(b"{\"version\": x}\n")
            .unwrap();
        let err = load_history(&model).unwrap_err().to_string();
        assert!(err.contains("m.history.jsonl: line 2, column 13"), "{err}");
    }
}
