//! The evaluation's files: `tables.md` (what is printed), `results.json` (the tables' numbers),
//! `trials.csv` (one line per trial) and `frames.csv` (every frame of the Table II conditions).

use super::EvalError;
use super::EvalOptions;
use super::lockstep::TrialResult;
use super::scenario::TrialKind;
use super::summary::Summary;
use super::tables::{fitness_table, orientation_table, success_table, surface_frame_table, timing_table};
use serde_json::json;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// All tables, in order.
pub fn tables_text(summary: &Summary, opts: &EvalOptions, fps: f64) -> String {
    [
        success_table(&summary.success, opts.tolerance_m),
        fitness_table(&summary.conditions),
        orientation_table(&summary.conditions),
        surface_frame_table(&summary.conditions),
        timing_table(&summary.timing, fps),
    ]
    .join("\n")
}

fn write(path: PathBuf, text: &str) -> Result<PathBuf, EvalError> {
    std::fs::write(&path, text).map_err(|source| EvalError::Write { path: path.clone(), source })?;
    Ok(path)
}

/// Writes every data file into `opts.out` (created if missing); returns their paths.
pub fn write_all(
    results: &[TrialResult],
    summary: &Summary,
    opts: &EvalOptions,
    tables: &str,
    fps: f64,
) -> Result<Vec<PathBuf>, EvalError> {
    let dir: &Path = &opts.out;
    std::fs::create_dir_all(dir).map_err(|source| EvalError::Write { path: dir.to_path_buf(), source })?;
    Ok(vec![
        write(dir.join("tables.md"), tables)?,
        write(dir.join("results.json"), &results_json(summary, opts, fps))?,
        write(dir.join("trials.csv"), &trials_csv(results))?,
        write(dir.join("frames.csv"), &frames_csv(results))?,
    ])
}

/// The tables' numbers as JSON (NaN, where a series is empty, becomes null).
fn results_json(summary: &Summary, opts: &EvalOptions, fps: f64) -> String {
    let f = |x: f64| if x.is_finite() { json!(x) } else { json!(null) };
    let stats = |s: &super::metrics::Stats| json!({"n": s.n, "mean": f(s.mean), "sd": f(s.sd), "min": f(s.min), "max": f(s.max)});
    let success: Vec<_> = summary
        .success
        .iter()
        .map(|c| {
            json!({
                "axes": c.pattern.axes_name(), "level": c.pattern.level_name(), "mode": c.mode.name(),
                "runs": c.runs, "successes": c.successes, "finished": c.finished, "off_path": c.off_path,
                "trips": c.trips.iter().map(|(n, k)| json!({"reason": n, "runs": k})).collect::<Vec<_>>(),
                "worst_path_m": f(c.worst_path_m),
            })
        })
        .collect();
    let conditions: Vec<_> = summary
        .conditions
        .iter()
        .map(|c| {
            json!({
                "condition": c.condition.name(), "mode": c.mode.name(), "frames": c.frames,
                "fitness": stats(&c.fitness), "fitness_visible": stats(&c.fitness_visible),
                "orientation_deg": {"x": stats(&c.orientation[0]), "y": stats(&c.orientation[1]), "z": stats(&c.orientation[2])},
                "orientation_surface_frame_deg": {"x": stats(&c.orientation_surface[0]), "y": stats(&c.orientation_surface[1]), "z": stats(&c.orientation_surface[2])},
                "tripped_runs": c.tripped_runs,
            })
        })
        .collect();
    let timing: Vec<_> = summary
        .timing
        .iter()
        .map(|t| {
            json!({"mode": t.mode.name(), "frames": t.frames, "median_ms": f(t.median_ms), "p99_ms": f(t.p99_ms),
                   "max_ms": f(t.max_ms), "max_over_period": f(t.max_over_period)})
        })
        .collect();
    let doc = json!({
        "runs": opts.runs, "condition_runs": opts.condition_runs, "seed": opts.seed,
        "tolerance_m": opts.tolerance_m, "latency_s": opts.trial.latency_s, "fps": fps,
        "success": success, "conditions": conditions, "tracker_time": timing,
    });
    serde_json::to_string_pretty(&doc).unwrap_or_default() + "\n"
}

/// One line per trial.
fn trials_csv(results: &[TrialResult]) -> String {
    let mut s = String::from(
        "kind,mode,run,seed,completed,trip_code,trip_reason,trip_t_s,path_max_m,path_mean_m,track_max_m,max_force_n,sim_s,wall_s,frames\n",
    );
    for r in results {
        let reason = rt_core::interlock::TripReason::from_code(r.trip_code).map_or("", |t| t.name());
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{:.3},{:.5},{:.5},{:.5},{:.2},{:.2},{:.2},{}",
            r.spec.kind.name(),
            r.spec.mode.name(),
            r.spec.run,
            r.spec.seed,
            r.completed,
            r.trip_code,
            reason,
            r.trip_t_s,
            r.path_max_m,
            r.path_mean_m,
            r.track_max_m,
            r.max_force_n,
            r.sim_s,
            r.wall_s,
            r.frames.len()
        );
    }
    s
}

/// Every frame of the Table II trials.
fn frames_csv(results: &[TrialResult]) -> String {
    let mut s = String::from(
        "condition,mode,run,t_s,phase,fitness,fitness_visible,err_x_deg,err_y_deg,err_z_deg,track_ms,iterations,\
         surface_err_x_deg,surface_err_y_deg,surface_err_z_deg\n",
    );
    for r in results.iter().filter(|r| matches!(r.spec.kind, TrialKind::Condition(_))) {
        for f in &r.frames {
            let (e, es) = (f.orientation_err_deg, f.orientation_err_surface_deg);
            let _ = writeln!(
                s,
                "{},{},{},{:.4},{},{:.4},{:.4},{:.4},{:.4},{:.4},{:.3},{},{:.4},{:.4},{:.4}",
                r.spec.kind.name(),
                r.spec.mode.name(),
                r.spec.run,
                f.t_s,
                f.phase.name(),
                f.fitness,
                f.fitness_visible,
                e[0],
                e[1],
                e[2],
                f.track_ns as f64 * 1e-6,
                f.iterations,
                es[0],
                es[1],
                es[2]
            );
        }
    }
    s
}
