//! The robustness sweep's file (`strokerd eval --sweep FILE`, `config/sweep.toml`): which
//! `[sim]` knobs it turns, to which values, and the combined corners, parsed and checked into
//! a [`SweepPlan`] before any trial runs. Every value is checked by the simulator's own
//! validation (`SimSection::to_config`) on the config its trials will run with, so the sweep
//! accepts exactly what `[sim]` accepts, and an error names the sweep file's key and value.

use super::scenario::{Mode, Pattern, TrialKind, TrialSpec, seed_of, trial_config};
use super::sweep_knob::{Knob, Setting, apply_settings};
use super::sweep_reach::out_of_reach;
use crate::config::Config;
use serde::Deserialize;
use std::path::Path;

/// The seed of the sweep's run 0 when the file names none: far from every seed the tuning
/// used (1 + k·7919 for the evaluation's runs, the tests' small seeds), and never equal to
/// one of the evaluation's (900 000 is no multiple of 7919).
pub const DEFAULT_SEED: u64 = 900_001;

/// Why a sweep file was rejected. Codes in the 1600 block; never renumber, only append.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The file could not be read.
    #[error("{path}: cannot read the sweep file: {source}")]
    Read {
        /// The file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// The TOML is malformed, or `[sweep]` has an unknown key or a value of the wrong type.
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// What toml reported (it names the key and the line).
        message: String,
    },
    /// An axis or a corner names a knob the sweep does not know.
    #[error("{path}: {place}: unknown sweep key {key:?} (known: {known})")]
    UnknownKey {
        /// The file.
        path: String,
        /// Where: `[[axis]] #2` or `corner "near"`.
        place: String,
        /// The key as written.
        key: String,
        /// The keys the sweep knows.
        known: String,
    },
    /// A value is of the wrong kind or outside what the simulator (or the sweep) allows.
    #[error("{path}: {key} = {value}: {allowed}")]
    Invalid {
        /// The file.
        path: String,
        /// The key, e.g. `axis noise_factor values[1]` or `corner "far".distance_m`.
        key: String,
        /// The value as written.
        value: String,
        /// What is allowed (with the `[sim]` key that checked it).
        allowed: String,
    },
    /// Nothing to sweep: no axis and no corner, an axis without values, no patterns.
    #[error("{path}: {what}")]
    Empty {
        /// The file.
        path: String,
        /// What is missing.
        what: String,
    },
}

impl SweepError {
    /// Stable numeric code, for the exit status and logs.
    pub fn code(&self) -> u16 {
        match self {
            Self::Read { .. } => 1600,
            Self::Parse { .. } => 1601,
            Self::UnknownKey { .. } => 1602,
            Self::Invalid { .. } => 1603,
            Self::Empty { .. } => 1604,
        }
    }
}

/// What a grid point is: the baseline, one axis's value, or a combined corner.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PointKind {
    /// No knob set: the evaluation's own trial configs on the sweep's seeds.
    Baseline,
    /// One knob set, all others at their defaults.
    Axis(Knob),
    /// Several knobs set together.
    Corner,
}

/// One grid point of the matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct GridPoint {
    /// Place in the matrix (0 = the baseline), the table's row order.
    pub index: usize,
    /// What it is.
    pub kind: PointKind,
    /// A corner's name (empty otherwise).
    pub name: String,
    /// The knobs it sets.
    pub settings: Vec<Setting>,
    /// Why a D435 cannot see the back there (the point is not run), if so.
    pub out_of_reach: Option<String>,
}

impl GridPoint {
    /// The table's axis column: "baseline", the knob's name, or "corner".
    pub fn axis(&self) -> &'static str {
        match self.kind {
            PointKind::Baseline => "baseline",
            PointKind::Axis(k) => k.name(),
            PointKind::Corner => "corner",
        }
    }

    /// The table's value column: "defaults", "0.7 m", or "near: distance_m = 0.7 m, …".
    pub fn value(&self) -> String {
        match self.kind {
            PointKind::Baseline => "defaults".into(),
            PointKind::Axis(_) => self.settings.first().map_or(String::new(), Setting::value_text),
            PointKind::Corner => {
                let s: Vec<String> = self.settings.iter().map(Setting::describe).collect();
                format!("{}: {}", self.name, s.join(", "))
            }
        }
    }

    /// The seed of the point's run 0: its seed knob, else the sweep's.
    pub fn seed(&self, sweep_seed: u64) -> u64 {
        self.settings.iter().find(|s| s.knob == Knob::Seed).map_or(sweep_seed, |s| s.seed)
    }
}

/// The checked sweep: what to stroke at every point, and the points.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPlan {
    /// The Table I patterns every point strokes, in order.
    pub patterns: Vec<Pattern>,
    /// Runs (seeds) per pattern and point: strokes per point = patterns × runs.
    pub runs: u32,
    /// Seed of run 0 (run k uses [`seed_of`]).
    pub seed: u64,
    /// A stroke not done by then fails (simulated s).
    pub max_s: f64,
    /// The baseline first, then every axis's values in file order, then the corners.
    pub points: Vec<GridPoint>,
}

impl SweepPlan {
    /// Strokes per point.
    pub fn strokes_per_point(&self) -> usize {
        self.patterns.len() * self.runs as usize
    }

    /// Every stroke of `point`, run by run (pattern order within a run).
    pub fn specs(&self, point: &GridPoint) -> Vec<TrialSpec> {
        let seed0 = point.seed(self.seed);
        let mut out = Vec::with_capacity(self.strokes_per_point());
        for run in 0..self.runs {
            for &p in &self.patterns {
                let seed = seed_of(seed0, run);
                out.push(TrialSpec { kind: TrialKind::Success(p), mode: Mode::Strokerd, run, seed });
            }
        }
        out
    }
}

/// The config one stroke of a point runs with: the evaluation's trial config (seed, motion,
/// strokerd's gate, the segmenter noise it derives from the seed), then the point's knobs.
pub fn point_config(base: &Config, point: &GridPoint, spec: &TrialSpec) -> Config {
    let mut c = trial_config(base, spec);
    apply_settings(&point.settings, &mut c);
    c
}

/// `[sweep]` as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepSection {
    patterns: Option<Vec<String>>,
    runs: Option<i64>,
    seed: Option<i64>,
    max_s: Option<f64>,
}

/// `[[axis]]` as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct AxisFile {
    key: String,
    values: Vec<toml::Value>,
}

/// The whole file as written; corners stay tables (their keys are the knobs).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    sweep: Option<SweepSection>,
    #[serde(default)]
    axis: Vec<AxisFile>,
    #[serde(default)]
    corner: Vec<toml::Table>,
}

/// Most grid points a sweep may have: one row each in the PNG, which stays under the plot's
/// largest side (and a matrix that large is days of CPU).
pub const MAX_POINTS: usize = 200;

/// The patterns every point strokes when the file names none: each axis set and each speed
/// once (Table I).
pub const DEFAULT_PATTERNS: [&str; 3] = ["pitch/middle", "yaw/higher", "pitch+yaw/lower"];

/// Reads and checks a sweep file against the base config its trials start from.
pub fn load_sweep(path: &Path, base: &Config) -> Result<SweepPlan, SweepError> {
    let p = path.display().to_string();
    let text =
        std::fs::read_to_string(path).map_err(|source| SweepError::Read { path: p.clone(), source })?;
    parse_sweep(&text, &p, base)
}

/// Parses and checks sweep TOML; `origin` names it in errors.
pub fn parse_sweep(text: &str, origin: &str, base: &Config) -> Result<SweepPlan, SweepError> {
    let file: SweepFile = toml::from_str(text)
        .map_err(|e| SweepError::Parse { path: origin.into(), message: e.to_string().trim_end().into() })?;
    let sweep = file.sweep.unwrap_or(SweepSection { patterns: None, runs: None, seed: None, max_s: None });
    let patterns = patterns_of(sweep.patterns, origin)?;
    let runs = sweep.runs.unwrap_or(1);
    if !(1..=100).contains(&runs) {
        return Err(invalid(origin, "sweep.runs", runs.to_string(), "1..=100 runs per pattern and point"));
    }
    let seed = match sweep.seed {
        None => DEFAULT_SEED,
        Some(s) => u64::try_from(s)
            .map_err(|_| invalid(origin, "sweep.seed", s.to_string(), "a whole number ≥ 0"))?,
    };
    let max_s = sweep.max_s.unwrap_or(60.0);
    if !(5.0..=600.0).contains(&max_s) {
        return Err(invalid(origin, "sweep.max_s", max_s.to_string(), "5..=600 simulated s"));
    }
    if file.axis.is_empty() && file.corner.is_empty() {
        return Err(SweepError::Empty {
            path: origin.into(),
            what: "no [[axis]] and no [[corner]]: nothing to sweep beyond the baseline".into(),
        });
    }
    let mut points = vec![GridPoint {
        index: 0,
        kind: PointKind::Baseline,
        name: String::new(),
        settings: vec![],
        out_of_reach: None,
    }];
    axis_points(&file.axis, origin, &mut points)?;
    corner_points(&file.corner, origin, &mut points)?;
    if points.len() > MAX_POINTS {
        return Err(invalid(
            origin,
            "[[axis]] values and [[corner]]s",
            format!("{} grid points", points.len()),
            "at most 200 grid points, the baseline included",
        ));
    }
    let plan = SweepPlan { patterns, runs: runs as u32, seed, max_s, points };
    check_points(plan, base, origin)
}

/// A value error of the file `origin`.
fn invalid(origin: &str, key: impl Into<String>, value: String, allowed: &str) -> SweepError {
    SweepError::Invalid { path: origin.into(), key: key.into(), value, allowed: allowed.into() }
}

/// The sweep's knobs, for an unknown key's message.
fn known_keys() -> String {
    Knob::ALL.iter().map(|k| k.name()).collect::<Vec<_>>().join(", ")
}

/// `[sweep] patterns` (the default when not written), each a Table I pattern, each once.
fn patterns_of(names: Option<Vec<String>>, origin: &str) -> Result<Vec<Pattern>, SweepError> {
    let names: Vec<String> =
        names.unwrap_or_else(|| DEFAULT_PATTERNS.iter().map(|s| s.to_string()).collect());
    if names.is_empty() {
        return Err(SweepError::Empty {
            path: origin.into(),
            what: "[sweep] patterns is empty: name at least one Table I pattern".into(),
        });
    }
    let mut patterns = Vec::new();
    for (i, n) in names.iter().enumerate() {
        let Some(p) = Pattern::all().into_iter().find(|p| TrialKind::Success(*p).name() == *n) else {
            return Err(invalid(
                origin,
                format!("sweep.patterns[{i}]"),
                format!("{n:?}"),
                "a Table I pattern: pitch|yaw|pitch+yaw / lower|middle|higher, e.g. \"yaw/higher\"",
            ));
        };
        if patterns.contains(&p) {
            return Err(invalid(
                origin,
                format!("sweep.patterns[{i}]"),
                format!("{n:?}"),
                "each pattern once",
            ));
        }
        patterns.push(p);
    }
    Ok(patterns)
}

/// One point per value of every `[[axis]]`, in file order, appended to `points`.
fn axis_points(axes: &[AxisFile], origin: &str, points: &mut Vec<GridPoint>) -> Result<(), SweepError> {
    let mut seen = Vec::new();
    for (i, a) in axes.iter().enumerate() {
        let Some(knob) = Knob::from_name(&a.key) else {
            return Err(SweepError::UnknownKey {
                path: origin.into(),
                place: format!("[[axis]] #{}", i + 1),
                key: a.key.clone(),
                known: known_keys(),
            });
        };
        if seen.contains(&knob) {
            return Err(invalid(
                origin,
                format!("[[axis]] #{} key", i + 1),
                format!("{:?}", a.key),
                "each axis once",
            ));
        }
        seen.push(knob);
        if a.values.is_empty() {
            return Err(SweepError::Empty {
                path: origin.into(),
                what: format!("axis {}: values is empty", a.key),
            });
        }
        for (j, v) in a.values.iter().enumerate() {
            let set = setting(knob, v, &format!("axis {} values[{j}]", a.key), origin)?;
            points.push(GridPoint {
                index: points.len(),
                kind: PointKind::Axis(knob),
                name: String::new(),
                settings: vec![set],
                out_of_reach: None,
            });
        }
    }
    Ok(())
}

/// One point per `[[corner]]`, in file order, appended to `points`.
fn corner_points(
    corners: &[toml::Table],
    origin: &str,
    points: &mut Vec<GridPoint>,
) -> Result<(), SweepError> {
    let mut names: Vec<String> = Vec::new();
    for (i, c) in corners.iter().enumerate() {
        let place = format!("[[corner]] #{}", i + 1);
        let name = match c.get("name") {
            Some(toml::Value::String(s)) if !s.trim().is_empty() => s.clone(),
            Some(v) => {
                return Err(invalid(origin, format!("{place} name"), v.to_string(), "a non-empty string"));
            }
            None => return Err(SweepError::Empty { path: origin.into(), what: format!("{place}: no name") }),
        };
        if names.contains(&name) {
            return Err(invalid(
                origin,
                format!("{place} name"),
                format!("{name:?}"),
                "each corner name once",
            ));
        }
        names.push(name.clone());
        let mut settings = Vec::new();
        for (key, v) in c.iter().filter(|(k, _)| k.as_str() != "name") {
            let Some(knob) = Knob::from_name(key) else {
                return Err(SweepError::UnknownKey {
                    path: origin.into(),
                    place: format!("corner {name:?}"),
                    key: key.clone(),
                    known: known_keys(),
                });
            };
            settings.push(setting(knob, v, &format!("corner {name:?}.{key}"), origin)?);
        }
        if settings.is_empty() {
            return Err(SweepError::Empty {
                path: origin.into(),
                what: format!("corner {name:?} sets no knob"),
            });
        }
        // The file's order of a table's keys is not kept: show them in the knobs' own order.
        settings.sort_by_key(|s| Knob::ALL.iter().position(|k| *k == s.knob));
        points.push(GridPoint {
            index: points.len(),
            kind: PointKind::Corner,
            name,
            settings,
            out_of_reach: None,
        });
    }
    Ok(())
}

/// One value of a knob, checked for its kind (the range is the simulator's, checked later).
fn setting(knob: Knob, v: &toml::Value, key: &str, origin: &str) -> Result<Setting, SweepError> {
    let bad = |allowed: &str| SweepError::Invalid {
        path: origin.into(),
        key: key.into(),
        value: v.to_string(),
        allowed: allowed.into(),
    };
    if knob == Knob::Seed {
        return match v.as_integer().and_then(|s| u64::try_from(s).ok()) {
            Some(seed) => Ok(Setting { knob, value: seed as f64, seed }),
            None => Err(bad("a whole number ≥ 0 (the seed of the point's run 0)")),
        };
    }
    let value = match v {
        toml::Value::Integer(i) => *i as f64,
        toml::Value::Float(f) => *f,
        _ => return Err(bad("a number")),
    };
    if !value.is_finite() {
        return Err(bad("a finite number"));
    }
    if knob.whole() && value.fract() != 0.0 {
        return Err(bad("a whole number"));
    }
    // Whole knobs go through an i32/u32 cast; out of that they are out of any range.
    if knob == Knob::LabelBlobs && !(0.0..=f64::from(u32::MAX)).contains(&value) {
        return Err(bad("0..=100 blobs per frame (sim.label_blobs)"));
    }
    if knob == Knob::LabelGrowPx && value.abs() > f64::from(i32::MAX) {
        return Err(bad("-20..=20 px (sim.label_grow_px)"));
    }
    Ok(Setting { knob, value, seed: 0 })
}

/// Checks every point's config with the simulator's own validation (naming the sweep's key
/// and value) and marks the points a D435 cannot see the back at.
fn check_points(mut plan: SweepPlan, base: &Config, origin: &str) -> Result<SweepPlan, SweepError> {
    for i in 0..plan.points.len() {
        let point = &plan.points[i];
        let specs = plan.specs(point);
        let Some(spec) = specs.first() else { continue };
        let cfg = point_config(base, point, spec);
        let sim = match cfg.sim.to_config() {
            Ok(s) => s,
            Err(e) => return Err(range_error(point, &e, origin)),
        };
        let reach = out_of_reach(&cfg, &sim);
        plan.points[i].out_of_reach = reach;
    }
    Ok(plan)
}

/// The simulator's range error as the sweep file's: the key and value of the knob that set
/// the `[sim]` key, or the point and the `[sim]` key when no knob of the point did.
fn range_error(point: &GridPoint, e: &rt_core::Error, origin: &str) -> SweepError {
    let (sim_key, sim_value, allowed) = match *e {
        rt_core::Error::InvalidConfig { key, value, allowed } => (key, value, allowed),
        _ => ("sim", f64::NAN, "a valid [sim] section"),
    };
    let place = match point.kind {
        PointKind::Baseline => "baseline (the base config)".to_string(),
        PointKind::Axis(k) => format!("axis {}", k.name()),
        PointKind::Corner => format!("corner {:?}", point.name),
    };
    match point.settings.iter().find(|s| s.knob.sim_keys().contains(&sim_key)) {
        Some(s) => SweepError::Invalid {
            path: origin.into(),
            key: match point.kind {
                PointKind::Corner => format!("{place}.{}", s.knob.name()),
                _ => place,
            },
            value: if s.knob == Knob::Seed { s.seed.to_string() } else { s.value.to_string() },
            allowed: format!("{allowed} ({sim_key})"),
        },
        None => SweepError::Invalid {
            path: origin.into(),
            key: format!("{place}: {sim_key}"),
            value: sim_value.to_string(),
            allowed: allowed.into(),
        },
    }
}
