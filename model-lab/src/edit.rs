//! `flightstack model add`: writes an effect into a model file, keeping the
//! user's comments, order and formatting (the file is edited with
//! `toml_edit`, not rewritten), and records the new model version with its
//! held-out error in the history beside the model.

use crate::file_io::FileIoError;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use sim_plant::effects::Effect;
use vehicle::config_error::ConfigError;

use crate::history::{append_history, effect_label, load_history, HistoryEntry, HistoryError};
use crate::model_file::Model;

/// Fitted parameters are written with this many significant digits.
const SIGNIFICANT_DIGITS: i32 = 6;

/// The parts of a diagnosis JSON (`flightstack model diagnose --json`) that `add` reads.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Diagnosis {
    /// `missing-effect`, `adequate` or `unexplained`.
    pub verdict: String,
    /// Held-out force RMSE of the model as diagnosed, N.
    pub heldout_rmse_before: f64,
    /// The force error no model can remove, N.
    pub noise_floor_rmse_n: f64,
    /// How the noise floor was estimated.
    #[serde(default)]
    pub noise_floor_method: Option<String>,
    /// The candidates, best first.
    pub ranking: Vec<RankedCandidate>,
}

/// One candidate effect of a diagnosis, fitted and scored.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct RankedCandidate {
    /// The effect id, e.g. `ground-effect`.
    pub effect: String,
    /// The form, for effects with several.
    pub form: Option<String>,
    /// The neighbour a downwash was fitted to (the model file keeps only the
    /// effect: it is the vehicle's; the neighbours belong to each flight).
    #[serde(default)]
    pub neighbour: Option<String>,
    /// The fitted parameters, keyed exactly as in model files.
    pub params: serde_json::Map<String, serde_json::Value>,
    /// Held-out force RMSE without the candidate, N.
    pub heldout_rmse_before: f64,
    /// Held-out force RMSE with the candidate, N.
    pub heldout_rmse_after: f64,
    /// Held-out error reduction, %.
    pub reduction_pct: f64,
}

impl RankedCandidate {
    /// `effect/form`, `effect` or `downwash from cf1`.
    pub fn name(&self) -> String {
        crate::candidates::candidate_name(&self.effect, self.form.as_deref(), self.neighbour.as_deref())
    }
}

impl Diagnosis {
    /// Reads a diagnosis JSON file.
    pub fn load(file: &Path) -> Result<Self, EditError> {
        let text = std::fs::read_to_string(file).map_err(FileIoError::read(file))?;
        serde_json::from_str(&text).map_err(|e| EditError::Diagnosis {
            file: file.to_path_buf(),
            reason: format!("line {}, column {}: {e}", e.line(), e.column()),
        })
    }

    /// The best-ranked candidate with effect id `effect` (and `form`, if given), with its index.
    pub fn candidate(&self, effect: &str, form: Option<&str>) -> Option<(usize, &RankedCandidate)> {
        self.ranking
            .iter()
            .enumerate()
            .find(|(_, c)| c.effect == effect && form.is_none_or(|f| c.form.as_deref() == Some(f)))
    }
}

/// A model edit that could not be made; the model file is left as it was.
#[derive(Debug, thiserror::Error)]
pub enum EditError {
    /// The model file is not valid (before the edit).
    #[error(transparent)]
    Model(#[from] ConfigError),
    /// A file could not be read or written.
    #[error(transparent)]
    Io(#[from] crate::file_io::FileIoError),
    /// The model already has an effect with that id.
    #[error("{file}: the model already has a `{id}` effect ({existing}); edit or remove it by hand instead")]
    Duplicate {
        /// The model file.
        file: PathBuf,
        /// The effect id.
        id: String,
        /// The existing effect, `id/form`.
        existing: String,
    },
    /// The effect table is not a valid effect.
    #[error("{file}: cannot add {effect}: {reason}")]
    InvalidEffect {
        /// The model file.
        file: PathBuf,
        /// The effect as given, `id/form`.
        effect: String,
        /// Why.
        reason: String,
    },
    /// The diagnosis JSON cannot be used.
    #[error("{file}: {reason}")]
    Diagnosis {
        /// The diagnosis file.
        file: PathBuf,
        /// Why, with line and column or the key.
        reason: String,
    },
    /// The history file could not be read or written.
    #[error(transparent)]
    History(#[from] HistoryError),
}

/// What `add_from_diagnosis` did.
#[derive(Debug, Clone, PartialEq)]
pub struct AddOutcome {
    /// The model as it now is.
    pub model: Model,
    /// The effect added, `id/form`.
    pub added: String,
    /// The other form of it that the model had and no longer has, `id/form`.
    pub replaced: Option<String>,
    /// The history entries appended (version 0 first when the history was empty).
    pub history: Vec<HistoryEntry>,
    /// Why the diagnosis does not support this effect, when it does not.
    pub warning: Option<String>,
}

/// Appends `effect` (a table: `id`, `form` for effects with several forms,
/// then the parameters) as a new `[[effect]]` at the end of the model file,
/// preceded by `# comment` lines when given. Another form of an effect the
/// model has replaces it (its table is removed); the same form again is
/// refused. The edited file is re-loaded to prove it valid; if it is not,
/// the original text is restored. Returns the edited model and the label of
/// the effect replaced, if any.
pub fn add_effect(
    model_path: &Path,
    effect: &toml::Table,
    comment: Option<&str>,
) -> Result<(Model, Option<String>), EditError> {
    let text = std::fs::read_to_string(model_path).map_err(FileIoError::read(model_path))?;
    let model = Model::from_toml(&text, model_path)?;
    let parsed = parse_effect(model_path, effect)?;
    let replaced = model.effects.iter().find(|e| e.id() == parsed.id()).map(effect_label);
    if replaced.as_deref() == Some(effect_label(&parsed).as_str()) {
        return Err(EditError::Duplicate {
            file: model_path.to_path_buf(),
            id: parsed.id().to_string(),
            existing: effect_label(&parsed),
        });
    }
    let replacing = replaced.is_some().then(|| parsed.id());
    let edited = append_effect_table(&text, model_path, effect, comment, replacing)?;
    let write = |contents: &str| {
        std::fs::write(model_path, contents).map_err(|e| EditError::from(FileIoError::write(model_path)(e)))
    };
    write(&edited)?;
    match Model::load(model_path) {
        Ok(model) => Ok((model, replaced)),
        Err(e) => {
            write(&text)?;
            Err(EditError::InvalidEffect {
                file: model_path.to_path_buf(),
                effect: effect_label(&parsed),
                reason: format!("the edited model did not load ({e}); the original file is restored"),
            })
        }
    }
}

/// Adds the diagnosis's best-ranked candidate with id `effect` (and `form`,
/// if given) with its fitted parameters, then appends to the history beside
/// the model: version 0 (the model before, with the candidate's held-out
/// error before) if the history is empty, then the new version with the
/// held-out error after. If the history cannot be written the model file is
/// restored.
pub fn add_from_diagnosis(
    model_path: &Path,
    diagnosis_path: &Path,
    effect: &str,
    form: Option<&str>,
) -> Result<AddOutcome, EditError> {
    let diagnosis = Diagnosis::load(diagnosis_path)?;
    let (index, candidate) = diagnosis.candidate(effect, form).ok_or_else(|| {
        let ranked: Vec<String> = diagnosis.ranking.iter().map(RankedCandidate::name).collect();
        let wanted = crate::candidates::effect_name(effect, form);
        EditError::Diagnosis {
            file: diagnosis_path.to_path_buf(),
            reason: format!("no ranked candidate {wanted} (ranked: {})", ranked.join(", ")),
        }
    })?;
    let table = candidate_table(diagnosis_path, index, candidate)?;
    let before_text = std::fs::read_to_string(model_path).map_err(FileIoError::read(model_path))?;
    let before = Model::from_toml(&before_text, model_path)?;
    let comment = format!(
        "added by `flightstack model add` from {} ({}): held-out force RMSE {:.5} -> {:.5} N ({:.1} % less)",
        diagnosis_path.display(),
        candidate.name(),
        candidate.heldout_rmse_before,
        candidate.heldout_rmse_after,
        candidate.reduction_pct
    );
    let (model, replaced) = add_effect(model_path, &table, Some(&comment))?;
    let added = effect_label(model.effects.last().expect("the effect just added"));
    let history = match record_history(model_path, diagnosis_path, &diagnosis, candidate, &before, &model, &added) {
        Ok(history) => history,
        Err(e) => {
            std::fs::write(model_path, &before_text).map_err(|e| EditError::from(FileIoError::write(model_path)(e)))?;
            return Err(e);
        }
    };
    let warning = match (diagnosis.verdict.as_str(), index) {
        ("missing-effect", 0) => None,
        (verdict, _) => Some(format!(
            "the diagnosis's verdict is `{verdict}` and ranks {added} number {} of {}: the held-out data may not support it",
            index + 1,
            diagnosis.ranking.len()
        )),
    };
    Ok(AddOutcome { model, added, replaced, history, warning })
}

fn record_history(
    model_path: &Path,
    diagnosis_path: &Path,
    diagnosis: &Diagnosis,
    candidate: &RankedCandidate,
    before: &Model,
    after: &Model,
    added: &str,
) -> Result<Vec<HistoryEntry>, EditError> {
    let existing = load_history(model_path)?;
    let labels = |m: &Model| m.effects.iter().map(effect_label).collect::<Vec<_>>();
    let entry = |version, model: &Model, rmse, added: Option<&str>| HistoryEntry {
        version,
        effects: labels(model),
        heldout_rmse_n: rmse,
        noise_floor_rmse_n: diagnosis.noise_floor_rmse_n,
        noise_floor_method: diagnosis.noise_floor_method.clone(),
        diagnosis: diagnosis_path.display().to_string(),
        added: added.map(String::from),
    };
    let mut new = Vec::new();
    if existing.is_empty() {
        new.push(entry(0, before, candidate.heldout_rmse_before, None));
    }
    let version = existing.last().map_or(1, |e| e.version + 1);
    new.push(entry(version, after, candidate.heldout_rmse_after, Some(added)));
    for e in &new {
        append_history(model_path, e)?;
    }
    Ok(new)
}

/// A ranked candidate as an effect table (`id`, `form`, parameters rounded
/// to [`SIGNIFICANT_DIGITS`]); a parameter that is not a number or a list of
/// numbers is an error naming `ranking[index].params.<key>`.
fn candidate_table(file: &Path, index: usize, candidate: &RankedCandidate) -> Result<toml::Table, EditError> {
    let mut table = toml::Table::new();
    table.insert("id".into(), toml::Value::String(candidate.effect.clone()));
    if let Some(form) = &candidate.form {
        table.insert("form".into(), toml::Value::String(form.clone()));
    }
    for (key, value) in &candidate.params {
        let bad = || EditError::Diagnosis {
            file: file.to_path_buf(),
            reason: format!("ranking[{index}].params.{key}: {value} is not a number or a list of numbers"),
        };
        let number = |v: &serde_json::Value| v.as_f64().map(|x| toml::Value::Float(round_significant(x)));
        let converted = match value {
            serde_json::Value::Array(items) => {
                toml::Value::Array(items.iter().map(number).collect::<Option<_>>().ok_or_else(bad)?)
            }
            single => number(single).ok_or_else(bad)?,
        };
        table.insert(key.clone(), converted);
    }
    Ok(table)
}

fn round_significant(x: f64) -> f64 {
    format!("{x:.*e}", (SIGNIFICANT_DIGITS - 1) as usize).parse().unwrap_or(x)
}

/// The effect `table` describes, validated; errors name the model file and the effect.
fn parse_effect(model_path: &Path, table: &toml::Table) -> Result<Effect, EditError> {
    let label = match (table.get("id").and_then(|v| v.as_str()), table.get("form").and_then(|v| v.as_str())) {
        (Some(id), Some(form)) => format!("{id}/{form}"),
        (Some(id), None) => id.to_string(),
        (None, _) => "an effect without an `id`".to_string(),
    };
    let invalid =
        |reason: String| EditError::InvalidEffect { file: model_path.to_path_buf(), effect: label.clone(), reason };
    let effect: Effect = toml::Value::Table(table.clone()).try_into().map_err(|e| invalid(format!("{e}")))?;
    effect.validate(model_path, "the new [[effect]]").map_err(|e| invalid(e.to_string()))?;
    Ok(effect)
}

/// `text` with `table` appended as the last `[[effect]]`, by `toml_edit`, so
/// every other line stays as the user wrote it.
fn append_effect_table(
    text: &str,
    model_path: &Path,
    table: &toml::Table,
    comment: Option<&str>,
    replacing: Option<&str>,
) -> Result<String, EditError> {
    let mut doc: toml_edit::DocumentMut =
        text.parse().map_err(|e| ConfigError::Syntax { file: model_path.to_path_buf(), reason: format!("{e}") })?;
    let mut new = toml_edit::Table::new();
    // `id` and `form` first, then the parameters.
    let keys = ["id", "form"].into_iter().filter(|k| table.contains_key(*k));
    for key in keys.chain(table.keys().map(String::as_str).filter(|k| !["id", "form"].contains(k))) {
        new.insert(key, toml_edit::Item::Value(edit_value(&table[key])));
    }
    let prefix: String = comment.map(|c| c.lines().map(|l| format!("# {l}\n")).collect()).unwrap_or_default();
    new.decor_mut().set_prefix(format!("\n{prefix}"));
    new.set_position(isize::MAX);
    let is_replaced = |id: Option<&str>| replacing.is_some() && id == replacing;
    match doc.entry("effect").or_insert(toml_edit::Item::ArrayOfTables(toml_edit::ArrayOfTables::new())) {
        toml_edit::Item::ArrayOfTables(effects) => {
            effects.retain(|t| !is_replaced(t.get("id").and_then(|v| v.as_str())));
            effects.push(new)
        }
        toml_edit::Item::Value(toml_edit::Value::Array(effects)) => {
            effects.retain(|v| !is_replaced(v.as_inline_table().and_then(|t| t.get("id")).and_then(|v| v.as_str())));
            effects.push_formatted(toml_edit::Value::InlineTable(new.into_inline_table()))
        }
        _ => {
            return Err(ConfigError::invalid(model_path, "effect", "is neither [[effect]] tables nor a list").into());
        }
    }
    Ok(doc.to_string())
}

/// A parameter value in `toml_edit`'s form.
fn edit_value(value: &toml::Value) -> toml_edit::Value {
    match value {
        toml::Value::String(s) => s.as_str().into(),
        toml::Value::Integer(i) => (*i).into(),
        toml::Value::Float(f) => (*f).into(),
        toml::Value::Boolean(b) => (*b).into(),
        toml::Value::Array(items) => toml_edit::Value::Array(items.iter().map(edit_value).collect()),
        other => other.to_string().as_str().into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_files::TestDir;

    const MODEL: &str = "# My Crazyflie, measured on our stand.\nfloor_z_m = 0.0   # the lab floor\n\n\
        [vehicle]\nmass_kg   = 0.03812  # with the marker deck\narm_m = 0.035\n\
        inertia_kg_m2 = [2.661e-5, 2.858e-5, 5.799e-5]\n\n[vehicle.thrust_map]\nk_f_n_per_pwm = 2.083e-6\n\
        offset_n = -0.00396\nk_m_nm_per_pwm = 7.707e-9\n\n[vehicle.geometry]\nrotor_radius_m = 0.0225\n\
        rotor_plane_offset_m = 0.005\ncontact_offset_m = 0.015\n";

    fn table(text: &str) -> toml::Table {
        text.parse().unwrap()
    }

    #[test]
    fn add_appends_the_effect_and_keeps_every_other_line() {
        let dir = TestDir::new("edit-add");
        let path = dir.write("m.toml", MODEL);
        let (model, _) =
            add_effect(&path, &table("id = \"motor-lag\"\ntime_constant_s = 0.05\n"), Some("fitted")).unwrap();
        assert_eq!(model.effects.len(), 1);
        let (model, replaced) =
            add_effect(&path, &table("id = \"drag\"\nform = \"quadratic\"\ncoefficients = [0.01, 0.01, 0.02]\n"), None)
                .unwrap();
        assert_eq!((model.effects[1].form(), replaced), (Some("quadratic"), None));
        let text = std::fs::read_to_string(&path).unwrap();
        let appended =
            "\n# fitted\n[[effect]]\nid = \"motor-lag\"\ntime_constant_s = 0.05\n\n[[effect]]\nid = \"drag\"\n\
                        form = \"quadratic\"\ncoefficients = [0.01, 0.01, 0.02]\n";
        assert_eq!(text, format!("{MODEL}{appended}"));
    }

    #[test]
    fn another_form_of_a_present_effect_replaces_it() {
        let dir = TestDir::new("edit-replace");
        let path = dir.write("m.toml", MODEL);
        add_effect(&path, &table("id = \"ground-effect\"\nform = \"linear\"\n"), None).unwrap();
        let (model, replaced) = add_effect(
            &path,
            &table("id = \"ground-effect\"\nform = \"cheeseman-bennett\"\ncoefficient = 20.0\n"),
            None,
        )
        .unwrap();
        assert_eq!(replaced.as_deref(), Some("ground-effect/linear"));
        let labels: Vec<String> = model.effects.iter().map(effect_label).collect();
        assert_eq!(labels, ["ground-effect/cheeseman-bennett"]);
        assert!(!std::fs::read_to_string(&path).unwrap().contains("linear"));
    }

    #[test]
    fn add_refuses_a_duplicate_and_a_bad_effect_and_leaves_the_file() {
        let dir = TestDir::new("edit-refuse");
        let path = dir.write("m.toml", MODEL);
        add_effect(&path, &table("id = \"ground-effect\"\nform = \"linear\"\n"), None).unwrap();
        let before = std::fs::read_to_string(&path).unwrap();
        let err = add_effect(&path, &table("id = \"ground-effect\"\nform = \"linear\"\n"), None).unwrap_err();
        let err = err.to_string();
        assert!(err.contains("m.toml") && err.contains("already has a `ground-effect` effect (ground-effect/linear)"));
        let err = add_effect(&path, &table("id = \"motor-lag\"\ntime_constant_s = -1.0\n"), None).unwrap_err();
        assert!(err.to_string().contains("cannot add motor-lag") && err.to_string().contains("time_constant_s"));
        let err = add_effect(&path, &table("id = \"mass-offset\"\n"), None).unwrap_err().to_string();
        assert!(err.contains("mass_kg"), "{err}");
        assert_eq!(std::fs::read_to_string(&path).unwrap(), before);
    }

    /// A scratch directory `name` with [`MODEL`] in `m.toml` and `diagnosis` in `d.json`.
    fn model_and_diagnosis(name: &str, diagnosis: &str) -> (TestDir, PathBuf, PathBuf) {
        let dir = TestDir::new(name);
        let (model, diagnosis) = (dir.write("m.toml", MODEL), dir.write("d.json", diagnosis));
        (dir, model, diagnosis)
    }

    #[test]
    fn add_from_a_diagnosis_writes_the_fit_and_two_history_versions() {
        let (_dir, path, diagnosis) = model_and_diagnosis(
            "edit-diagnosis",
            r#"{"verdict": "missing-effect", "heldout_rmse_before": 0.02, "noise_floor_rmse_n": 0.003,
               "ranking": [{"effect": "ground-effect", "form": "linear", "params": {"slope": -0.06231234567,
               "intercept": 1.19}, "param_uncertainty": {}, "heldout_rmse_before": 0.02,
               "heldout_rmse_after": 0.004, "reduction_pct": 80.0},
               {"effect": "drag", "form": "linear", "params": {"coefficients": [0.01, 0.01, "x"]},
               "heldout_rmse_before": 0.02, "heldout_rmse_after": 0.019, "reduction_pct": 5.0}]}"#,
        );
        let outcome = add_from_diagnosis(&path, &diagnosis, "ground-effect", None).unwrap();
        assert_eq!(outcome.added, "ground-effect/linear");
        assert_eq!(outcome.warning, None);
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("intercept = 1.19\nslope = -0.0623123\n"), "{text}");
        let history = load_history(&path).unwrap();
        assert_eq!(history, outcome.history);
        assert_eq!((history[0].version, history[0].heldout_rmse_n, history[0].added.as_deref()), (0, 0.02, None));
        assert_eq!(history[1].effects, ["ground-effect/linear"]);
        assert_eq!((history[1].version, history[1].heldout_rmse_n), (1, 0.004));
        let err = add_from_diagnosis(&path, &diagnosis, "drag", None).unwrap_err().to_string();
        assert!(err.contains("d.json") && err.contains("ranking[1].params.coefficients"), "{err}");
        let err = add_from_diagnosis(&path, &diagnosis, "motor-lag", None).unwrap_err().to_string();
        assert!(err.contains("no ranked candidate motor-lag (ranked: ground-effect/linear, drag/linear)"), "{err}");
        assert_eq!(std::fs::read_to_string(&path).unwrap(), text);
    }

    #[test]
    fn a_downwash_fitted_to_a_neighbour_is_written_as_the_vehicles_effect() {
        let (_dir, path, diagnosis) = model_and_diagnosis(
            "edit-downwash",
            r#"{"verdict": "missing-effect", "heldout_rmse_before": 0.01, "noise_floor_rmse_n": 0.002,
               "ranking": [{"effect": "downwash", "form": null, "neighbour": "cf1",
               "params": {"coefficient": 0.4987, "spread": 0.15, "core_radius_m": 0.05},
               "heldout_rmse_before": 0.01, "heldout_rmse_after": 0.0025, "reduction_pct": 75.0}]}"#,
        );
        let outcome = add_from_diagnosis(&path, &diagnosis, "downwash", None).unwrap();
        assert_eq!((outcome.added.as_str(), outcome.warning), ("downwash", None));
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("(downwash from cf1)"), "the comment names the neighbour: {text}");
        assert!(
            text.contains("id = \"downwash\"\ncoefficient = 0.4987\ncore_radius_m = 0.05\nspread = 0.15\n"),
            "{text}"
        );
        assert!(!text.contains("neighbour ="), "the neighbour belongs to the flight: {text}");
        assert_eq!(outcome.model.effects, [Effect::Downwash(sim_plant::effects::Downwash::with_coefficient(0.4987))]);
    }
}
