//! The evaluation's PNG plots: fitness over time per condition (Eq. (2) and visibility-aware,
//! with the 0.4 gate), orientation error over time per condition, and the success grid.

use super::EvalError;
use super::EvalOptions;
use super::lockstep::TrialResult;
use super::scenario::{Condition, Mode, Pattern, TrialKind};
use super::summary::Summary;
use crate::plot::{GridChart, LineChart, Series, grid_png, panels_png};
use std::path::PathBuf;

const RAW: [u8; 3] = [31, 119, 180];
const VISIBLE: [u8; 3] = [214, 39, 40];
const AXES: [[u8; 3]; 3] = [[214, 39, 40], [44, 160, 44], [31, 119, 180]];

/// The first run of `condition` in `mode`, if it ran.
fn first_run(results: &[TrialResult], mode: Mode, condition: Condition) -> Option<&TrialResult> {
    results.iter().find(|r| r.spec.mode == mode && r.spec.kind == TrialKind::Condition(condition))
}

/// Draws every plot into `opts.out`; returns the files written.
pub fn draw_all(
    results: &[TrialResult],
    summary: &Summary,
    opts: &EvalOptions,
) -> Result<Vec<PathBuf>, EvalError> {
    let mut files = Vec::new();
    for &mode in &opts.modes {
        let runs: Vec<(Condition, &TrialResult)> =
            Condition::ALL.iter().filter_map(|&c| first_run(results, mode, c).map(|r| (c, r))).collect();
        if runs.is_empty() {
            continue;
        }
        let series = |r: &TrialResult, f: &dyn Fn(&super::lockstep::FrameRow) -> f64| -> Vec<(f64, f64)> {
            r.frames.iter().map(|x| (x.t_s, f(x))).collect()
        };
        let raw: Vec<_> = runs.iter().map(|(_, r)| series(r, &|f| f.fitness)).collect();
        let vis: Vec<_> = runs.iter().map(|(_, r)| series(r, &|f| f.fitness_visible)).collect();
        let titles: Vec<String> =
            runs.iter().map(|(c, _)| format!("{} {} ({})", c.name(), describe(*c), mode.name())).collect();
        let fit_series: Vec<[Series; 2]> = (0..runs.len())
            .map(|i| {
                [
                    Series { label: "Eq. (2) N_K/N_Q", points: &raw[i], color: RAW },
                    Series { label: "visibility-aware", points: &vis[i], color: VISIBLE },
                ]
            })
            .collect();
        let gate = [(0.4, "paper's stop: 0.4")];
        let charts: Vec<LineChart> = (0..runs.len())
            .map(|i| LineChart {
                title: &titles[i],
                x_label: "time (s)",
                y_label: "fitness",
                y_range: Some((0.0, 1.05)),
                series: &fit_series[i],
                hlines: &gate,
            })
            .collect();
        let path = opts.out.join(format!("fitness_{}.png", mode.name()));
        panels_png(&path, 560, 340, 3, &charts)?;
        files.push(path);

        let err: Vec<[Vec<(f64, f64)>; 3]> = runs
            .iter()
            .map(|(_, r)| {
                [0, 1, 2].map(|k| r.frames.iter().map(|f| (f.t_s, f.orientation_err_deg[k])).collect())
            })
            .collect();
        let err_series: Vec<[Series; 3]> = err
            .iter()
            .map(|e| {
                [
                    Series { label: "X", points: &e[0], color: AXES[0] },
                    Series { label: "Y", points: &e[1], color: AXES[1] },
                    Series { label: "Z", points: &e[2], color: AXES[2] },
                ]
            })
            .collect();
        let charts: Vec<LineChart> = (0..runs.len())
            .map(|i| LineChart {
                title: &titles[i],
                x_label: "time (s)",
                y_label: "|orientation error| (deg)",
                y_range: None,
                series: &err_series[i],
                hlines: &[],
            })
            .collect();
        let path = opts.out.join(format!("orientation_{}.png", mode.name()));
        panels_png(&path, 560, 340, 3, &charts)?;
        files.push(path);
    }
    if let Some(p) = success_grid(summary, opts)? {
        files.push(p);
    }
    Ok(files)
}

/// Table II's words for a condition.
fn describe(c: Condition) -> &'static str {
    [
        "no stroke, still",
        "no stroke, pitch",
        "no stroke, yaw",
        "stroke, still",
        "stroke, pitch",
        "stroke, yaw",
    ][c.index()]
}

/// The success grid: rows = the nine patterns; per mode two columns, the paper's criterion
/// (finished, no trip) and ours (also within the tolerance of the true path).
fn success_grid(summary: &Summary, opts: &EvalOptions) -> Result<Option<PathBuf>, EvalError> {
    let cells = &summary.success;
    if cells.is_empty() {
        return Ok(None);
    }
    let rows: Vec<String> =
        Pattern::all().iter().map(|p| format!("{} {}", p.axes_name(), p.level_name())).collect();
    let row_labels: Vec<&str> = rows.iter().map(String::as_str).collect();
    let cols: Vec<String> = opts
        .modes
        .iter()
        .flat_map(|m| [format!("{} finished", m.name()), format!("{} on path", m.name())])
        .collect();
    let col_labels: Vec<&str> = cols.iter().map(String::as_str).collect();
    let mut values = Vec::new();
    let mut text = Vec::new();
    for p in Pattern::all() {
        for &m in &opts.modes {
            match cells.iter().find(|c| c.pattern == p && c.mode == m) {
                Some(c) => {
                    for k in [c.finished, c.successes] {
                        values.push(k as f64 / c.runs.max(1) as f64);
                        text.push(format!("{k}/{}", c.runs));
                    }
                }
                None => {
                    values.extend([f64::NAN; 2]);
                    text.extend(["-".to_string(), "-".to_string()]);
                }
            }
        }
    }
    let title = format!(
        "strokes finished without a trip, and also within {:.0} cm of the true path",
        opts.tolerance_m * 100.0
    );
    let chart = GridChart {
        title: &title,
        row_labels: &row_labels,
        col_labels: &col_labels,
        values: &values,
        cell_text: &text,
    };
    let path = opts.out.join("success.png");
    grid_png(&path, 170, 36, &chart)?;
    Ok(Some(path))
}
