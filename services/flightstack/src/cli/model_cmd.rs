//! `flightstack model ...`: the model lab's commands.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use model_lab::column_map::ColumnMap;
use model_lab::compare::{compare, DEFAULT_HORIZON_S};
use model_lab::csv_log::read_csv_log;
use model_lab::dataset::Flight;
use model_lab::derivatives::{differentiate, Differentiated, DEFAULT_HALF_WINDOW_S};
use model_lab::diagnose::{diagnose, DiagnoseOptions};
use model_lab::edit::add_from_diagnosis;
use model_lab::ground_contact::drop_ground_contact;
use model_lab::history::{load_history, plot_history, render_history_table};
use model_lab::mcap_log::read_mcap_log;
use model_lab::model_file::Model;
use model_lab::report::{write_compare_report, write_diagnose_report};

/// The logs and model every analysis reads.
#[derive(Debug, Args)]
pub struct DataArgs {
    /// Flight logs: CSV (the schema is in docs/file-formats.md) or flightstack MCAP
    /// recordings; each log is one flight.
    #[arg(required = true, value_name = "LOG")]
    logs: Vec<PathBuf>,
    /// The model file (vehicle, floor, effects), e.g. deploy/models/crazyflie-base.toml.
    #[arg(long, value_name = "M.toml")]
    model: PathBuf,
    /// Column map for logs with other column names or units.
    #[arg(long, value_name = "MAP.toml")]
    columns: Option<PathBuf>,
    /// In MCAP recordings of several vehicles (fleet logs), the vehicle whose
    /// flight to read; the others are its neighbours, whose downwash is a candidate.
    #[arg(long, value_name = "NAME")]
    vehicle: Option<String>,
    /// Half-width of the smoothing differentiator's window, s.
    #[arg(long, default_value_t = DEFAULT_HALF_WINDOW_S)]
    window_s: f64,
    /// Write the results as JSON to F.
    #[arg(long, value_name = "F")]
    json: Option<PathBuf>,
    /// Write an HTML report with PNG plots into DIR.
    #[arg(long, value_name = "DIR")]
    report: Option<PathBuf>,
}

/// Subcommands of `flightstack model`.
#[derive(Debug, Subcommand)]
pub enum ModelCommand {
    /// Predicted against measured: force residual per axis, k-step position
    /// prediction fit, residual whiteness and cross-correlation with the inputs.
    Compare {
        #[command(flatten)]
        data: DataArgs,
        /// Prediction horizon, s.
        #[arg(long, default_value_t = DEFAULT_HORIZON_S)]
        horizon_s: f64,
    },
    /// Where the model fails, which effect of the library is missing (fitted on
    /// training flights, scored on held-out flights), and the verdict:
    /// missing-effect, adequate, unexplained, or inconclusive (saying what to fly).
    Diagnose {
        #[command(flatten)]
        data: DataArgs,
    },
    /// Write an effect, with the parameters a diagnosis fitted, into the model
    /// file (comments and order kept) and append the version to its history.
    Add {
        /// Effect id, e.g. ground-effect.
        effect: String,
        /// Form, for effects with several (e.g. linear).
        #[arg(long)]
        form: Option<String>,
        /// The model file to edit.
        #[arg(long, value_name = "M.toml")]
        model: PathBuf,
        /// The diagnosis JSON whose fitted parameters to use.
        #[arg(long = "from", value_name = "DIAGNOSIS.json")]
        from: PathBuf,
    },
    /// The held-out error of every model version, with the noise floor.
    History {
        /// The model file.
        model: PathBuf,
        /// Write the plot (history.png) into DIR.
        #[arg(long, value_name = "DIR")]
        report: Option<PathBuf>,
    },
}

/// Runs a `flightstack model` subcommand.
pub fn run(command: ModelCommand) -> anyhow::Result<()> {
    match command {
        ModelCommand::Compare { data, horizon_s } => run_compare(&data, horizon_s),
        ModelCommand::Diagnose { data } => run_diagnose(&data),
        ModelCommand::Add { effect, form, model, from } => {
            let outcome = add_from_diagnosis(&model, &from, &effect, form.as_deref())?;
            if let Some(warning) = &outcome.warning {
                eprintln!("warning: {warning}");
            }
            match &outcome.replaced {
                Some(replaced) => println!("added {} to {} in place of {replaced}", outcome.added, model.display()),
                None => println!("added {} to {}", outcome.added, model.display()),
            }
            for entry in &outcome.history {
                println!("history: version {} held-out force RMSE {:.4} N", entry.version, entry.heldout_rmse_n);
            }
            Ok(())
        }
        ModelCommand::History { model, report } => {
            let entries = load_history(&model)?;
            if entries.is_empty() {
                bail!("{}: no history yet; `flightstack model add` starts it", model.display());
            }
            print!("{}", render_history_table(&entries));
            if let Some(dir) = report {
                std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
                let png = dir.join("history.png");
                plot_history(&entries, &png)?;
                println!("wrote {}", png.display());
            }
            Ok(())
        }
    }
}

fn load(data: &DataArgs) -> anyhow::Result<(Model, Vec<Flight>, Differentiated)> {
    if !(data.window_s.is_finite() && data.window_s > 0.0) {
        bail!("--window-s must be a positive number of seconds, got {}", data.window_s);
    }
    let model = Model::load(&data.model)?;
    let map = data.columns.as_deref().map(ColumnMap::load).transpose()?;
    let bar = bar(data.logs.len() as u64, "reading logs");
    // Two readers (this machine's cores), logs dealt out alternately, kept in order.
    let read_every_other = |first: usize| -> anyhow::Result<Vec<(usize, Flight)>> {
        let mut out = Vec::new();
        for (i, log) in data.logs.iter().enumerate().skip(first).step_by(2) {
            out.push((i, read_log(log, map.as_ref(), data.vehicle.as_deref())?));
            bar.inc(1);
        }
        Ok(out)
    };
    let (evens, odds) = std::thread::scope(|scope| {
        let evens = scope.spawn(|| read_every_other(0));
        let odds = read_every_other(1);
        (evens.join().expect("a log reader panicked"), odds)
    });
    let mut indexed = evens?;
    indexed.extend(odds?);
    indexed.sort_by_key(|(i, _)| *i);
    let mut flights: Vec<Flight> = indexed.into_iter().map(|(_, f)| f).collect();
    bar.finish_and_clear();
    for flight in &mut flights {
        if let Some(note) = flight.thrusts_to_pwm(&model.vehicle.thrust_map) {
            flight.notes.push(note);
        }
    }
    for note in flights.iter().flat_map(|f| &f.notes) {
        eprintln!("note: {note}");
    }
    let mut differentiated = differentiate(&flights, data.window_s);
    let resting = drop_ground_contact(&mut differentiated, &model.vehicle, data.window_s);
    if resting > 0 {
        eprintln!("note: {resting} samples resting on the floor (or with idle motors) left out: the model has no contact force");
    }
    if differentiated.samples.len() < 100 {
        bail!(
            "only {} usable samples in {} log(s): the logs are too short or too gappy for a {} s differentiating window",
            differentiated.samples.len(),
            flights.len(),
            data.window_s
        );
    }
    Ok((model, flights, differentiated))
}

fn read_log(path: &Path, map: Option<&ColumnMap>, vehicle: Option<&str>) -> anyhow::Result<Flight> {
    match path.extension().and_then(|e| e.to_str()) {
        Some("mcap") => Ok(read_mcap_log(path, vehicle)?),
        _ => Ok(read_csv_log(path, map)?),
    }
}

fn bar(len: u64, message: &'static str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    if let Ok(style) = ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} ({elapsed})") {
        bar.set_style(style);
    }
    bar.set_message(message);
    bar
}

fn write_json(file: &Path, value: &impl serde::Serialize) -> anyhow::Result<()> {
    std::fs::write(file, serde_json::to_string_pretty(value)?)
        .with_context(|| format!("writing {}", file.display()))?;
    println!("wrote {}", file.display());
    Ok(())
}

fn run_compare(data: &DataArgs, horizon_s: f64) -> anyhow::Result<()> {
    let (model, flights, diff) = load(data)?;
    let (comparison, series) = compare(&model, &diff, horizon_s);
    println!("{} flight(s), {} samples, model {}", flights.len(), comparison.samples, data.model.display());
    println!(
        "force residual RMSE x {:.4}  y {:.4}  z {:.4}  total {:.4} N",
        comparison.residual_rmse_n[0],
        comparison.residual_rmse_n[1],
        comparison.residual_rmse_n[2],
        comparison.residual_rmse_total_n
    );
    println!(
        "{:.2} s-ahead position fit: x {:.1} %  y {:.1} %  z {:.1} %",
        horizon_s, comparison.prediction_fit_pct[0], comparison.prediction_fit_pct[1], comparison.prediction_fit_pct[2]
    );
    for (axis, w) in ["x", "y", "z"].iter().zip(&comparison.whiteness) {
        println!(
            "residual {axis}: lag-1 autocorrelation {:.2}, Ljung-Box p {:.3} ({})",
            w.lag1,
            w.p_value,
            if w.white { "white" } else { "not white" }
        );
    }
    for c in &comparison.cross_correlation {
        println!(
            "residual {} vs {:<16} r = {:+.2} (peak {:+.2} at {:+.3} s)",
            c.axis, c.input, c.at_lag_0, c.peak, c.peak_lag_s
        );
    }
    if let Some(file) = &data.json {
        write_json(file, &comparison)?;
    }
    if let Some(dir) = &data.report {
        let page = write_compare_report(dir, &comparison, &series, &diff.samples, model.floor_z_m)?;
        println!("wrote {}", page.display());
    }
    Ok(())
}

fn run_diagnose(data: &DataArgs) -> anyhow::Result<()> {
    let (model, flights, diff) = load(data)?;
    let bar = bar(1, "fitting candidates");
    let progress = |done: usize, total: usize| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    };
    let diagnosis = diagnose(&model, &diff, &DiagnoseOptions::default(), &progress);
    bar.finish_and_clear();
    println!(
        "{} flight(s), {} samples, model {}; {}",
        flights.len(),
        diagnosis.samples,
        data.model.display(),
        diagnosis.validation
    );
    println!("\nverdict: {}", serde_json::to_value(diagnosis.verdict)?.as_str().unwrap_or("?"));
    println!("{}", diagnosis.explanation);
    println!("\nwhere it fails (largest share first):");
    for r in diagnosis.regions.iter().take(8) {
        println!("  {}, |t| >= {:.1}, share {:.3}", r.describe(), r.significance_t, r.share);
    }
    println!(
        "\ncandidates (held-out force RMSE {:.4} N, noise floor {:.4} N):",
        diagnosis.heldout_rmse_before, diagnosis.noise_floor_rmse_n
    );
    for c in &diagnosis.ranking {
        let name = c.name();
        println!(
            "  {name:<30} after {:.4} N  {:>+6.1} %  z {:>5.1}  {}  {}",
            c.heldout_rmse_after,
            -c.reduction_pct,
            c.significance_z,
            if c.significant { "*" } else { " " },
            serde_json::Value::Object(c.params.clone())
        );
    }
    for s in &diagnosis.skipped {
        let name = s.name();
        println!("  {name:<30} skipped: {}", s.reason);
    }
    if let Some(file) = &data.json {
        write_json(file, &diagnosis)?;
    }
    if let Some(dir) = &data.report {
        let page = write_diagnose_report(dir, &diagnosis)?;
        println!("wrote {}", page.display());
    }
    Ok(())
}
