//! Sweep files: a base scenario, fields set for every run, and fields varied over a grid or
//! random draws. Read and checked here; `crate::sweep` generates and runs the jobs.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::error::{read_toml, ConfigError};
use crate::drive::ControllerKind;
use crate::plant::PlantKind;

/// How runs are generated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SweepMode {
    /// `runs` random draws.
    #[default]
    Random,
    /// The Cartesian product of every `values` list.
    Grid,
    /// Each `values` list's values in turn, every other field at the scenario's own value,
    /// after one run of the scenario as written: a sensitivity study, one field at a time.
    OneAtATime,
}

/// How one field is varied.
#[derive(Clone, Debug, PartialEq)]
pub enum VaryKind {
    /// Random: uniform in `[lo, hi]`.
    Uniform([f64; 2]),
    /// Random: a vector `norm · direction` with the norm uniform in `range`.
    Norm {
        /// `[lo, hi]` of the norm.
        range: [f64; 2],
        /// Direction (normalised when drawn).
        direction: [f64; 3],
    },
    /// Grid points, or a random pick among them: values as TOML text (`0.1`, `[1, 2, 3]`,
    /// `literal`), the form `--set` takes.
    Values(Vec<String>),
}

/// One varied field.
#[derive(Clone, Debug, PartialEq)]
pub struct Vary {
    /// Dotted scenario field (as for `--set`).
    pub field: String,
    /// How it varies.
    pub kind: VaryKind,
}

/// A validated sweep file.
#[derive(Clone, Debug, PartialEq)]
pub struct Sweep {
    /// The file it came from (for messages).
    pub file: PathBuf,
    /// Name for reports and the default output directory.
    pub name: String,
    /// The base scenario file (resolved against the sweep file's directory).
    pub scenario: PathBuf,
    /// Random or grid.
    pub mode: SweepMode,
    /// Number of random draws.
    pub runs: usize,
    /// Sweep seed; every run's seed derives from it and the run index.
    pub seed: u64,
    /// Controllers, each run with every one (empty: the scenario's own).
    pub controllers: Vec<ControllerKind>,
    /// Plant (default: the scenario's).
    pub plant: Option<PlantKind>,
    /// Fields set for every run: key and TOML text.
    pub set: Vec<(String, String)>,
    /// Varied fields.
    pub vary: Vec<Vary>,
    /// Success bound: the largest swing a run may reach [deg].
    pub max_swing_deg: f64,
    /// Success bound: the largest tilt a run may reach [deg].
    pub max_tilt_deg: f64,
    /// Most simulations (runs × controllers) the sweep may have.
    pub max_jobs: u64,
    /// Every run also flies its paper twin (the same scenario with the paper's model of its
    /// vehicle, docs/model_form.md 5), and reports the model's error against it.
    pub against_paper_model: bool,
}

/// Default of a sweep's `max_jobs`.
pub const DEFAULT_MAX_JOBS: u64 = 1_000_000;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct VaryFile {
    field: String,
    uniform: Option<[f64; 2]>,
    norm: Option<[f64; 2]>,
    direction: Option<[f64; 3]>,
    values: Option<Vec<toml::Value>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    name: String,
    scenario: PathBuf,
    #[serde(default)]
    mode: SweepMode,
    #[serde(default)]
    runs: usize,
    #[serde(default)]
    seed: u64,
    #[serde(default)]
    controllers: Vec<ControllerKind>,
    plant: Option<PlantKind>,
    #[serde(default)]
    set: BTreeMap<String, toml::Value>,
    #[serde(default)]
    vary: Vec<VaryFile>,
    #[serde(default = "default_limit")]
    max_swing_deg: f64,
    #[serde(default = "default_limit")]
    max_tilt_deg: f64,
    #[serde(default = "default_max_jobs")]
    max_jobs: u64,
    #[serde(default)]
    against_paper_model: bool,
}

fn default_max_jobs() -> u64 {
    DEFAULT_MAX_JOBS
}

fn default_limit() -> f64 {
    45.0
}

/// A TOML value as `--set` takes it: strings bare, everything else as TOML writes it.
fn toml_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

impl Sweep {
    /// Reads and checks a sweep file.
    pub fn load(file: &Path) -> Result<Self, ConfigError> {
        let s: SweepFile = read_toml(file)?;
        let bad = |field: String, reason: String| ConfigError::Invalid {
            file: file.to_path_buf(),
            field,
            reason,
        };
        let mut vary = Vec::with_capacity(s.vary.len());
        for (i, v) in s.vary.into_iter().enumerate() {
            let kinds = [v.uniform.is_some(), v.norm.is_some(), v.values.is_some()]
                .iter()
                .filter(|x| **x)
                .count();
            if kinds != 1 {
                return Err(bad(
                    format!("vary[{i}]"),
                    "give exactly one of uniform, norm (with direction), values".into(),
                ));
            }
            if v.norm.is_some()
                && v.direction
                    .is_none_or(|d| d.iter().all(|x| *x == 0.0) || d.iter().any(|x| !x.is_finite()))
            {
                return Err(bad(
                    format!("vary[{i}].direction"),
                    "norm needs a finite, non-zero direction".into(),
                ));
            }
            for r in [v.uniform, v.norm].into_iter().flatten() {
                if !(r[0].is_finite() && r[1].is_finite() && r[0] <= r[1]) {
                    return Err(bad(
                        format!("vary[{i}]"),
                        format!("range {r:?} must be finite with lo <= hi"),
                    ));
                }
            }
            if v.values.as_ref().is_some_and(|vals| vals.is_empty()) {
                return Err(bad(
                    format!("vary[{i}].values"),
                    "must list at least one value".into(),
                ));
            }
            if s.mode != SweepMode::Random && v.values.is_none() {
                return Err(bad(
                    format!("vary[{i}]"),
                    "a grid or a one-at-a-time sweep varies `values` lists only".into(),
                ));
            }
            let kind = match (v.uniform, v.norm, v.direction, v.values) {
                (Some(r), _, _, _) => VaryKind::Uniform(r),
                (_, Some(range), Some(direction), _) => VaryKind::Norm { range, direction },
                (_, _, _, Some(vals)) => VaryKind::Values(vals.iter().map(toml_text).collect()),
                _ => unreachable!("exactly one kind, checked above"),
            };
            vary.push(Vary {
                field: v.field,
                kind,
            });
        }
        if s.mode == SweepMode::Random && s.runs == 0 {
            return Err(bad("runs".into(), "a random sweep needs runs >= 1".into()));
        }
        if s.max_jobs == 0 {
            return Err(bad("max_jobs".into(), "must be at least 1".into()));
        }
        for (field, v) in [
            ("max_swing_deg", s.max_swing_deg),
            ("max_tilt_deg", s.max_tilt_deg),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(
                    field.into(),
                    format!("must be a positive angle, got {v}"),
                ));
            }
        }
        Ok(Self {
            file: file.to_path_buf(),
            name: s.name,
            scenario: file.parent().unwrap_or(Path::new(".")).join(&s.scenario),
            mode: s.mode,
            runs: s.runs,
            seed: s.seed,
            controllers: s.controllers,
            plant: s.plant,
            set: s
                .set
                .iter()
                .map(|(k, v)| (k.clone(), toml_text(v)))
                .collect(),
            vary,
            max_swing_deg: s.max_swing_deg,
            max_tilt_deg: s.max_tilt_deg,
            max_jobs: s.max_jobs,
            against_paper_model: s.against_paper_model,
        })
    }
}
