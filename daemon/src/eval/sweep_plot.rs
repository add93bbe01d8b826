//! The sweep's PNG: one row per grid point, grouped by axis as the table is, with the share of
//! its strokes that finished and that succeeded, coloured red → green (grey: out of reach).

use super::EvalError;
use super::sweep_table::PointRow;
use crate::plot::{GridChart, grid_png};
use std::path::{Path, PathBuf};

/// Draws `sweep.png` into `dir`; None when there are no rows.
pub fn success_png(dir: &Path, rows: &[PointRow], tolerance_m: f64) -> Result<Option<PathBuf>, EvalError> {
    if rows.is_empty() {
        return Ok(None);
    }
    let labels: Vec<String> = rows
        .iter()
        .map(|r| {
            let p = &r.point;
            match p.kind {
                super::sweep_config::PointKind::Corner => format!("{:>2} corner {}", p.index, p.name),
                _ => format!("{:>2} {} {}", p.index, p.axis(), p.value()),
            }
        })
        .collect();
    let row_labels: Vec<&str> = labels.iter().map(String::as_str).collect();
    let col_labels = ["finished, no trip", "success"];
    let mut values = Vec::with_capacity(rows.len() * 2);
    let mut text = Vec::with_capacity(rows.len() * 2);
    for r in rows {
        if r.point.out_of_reach.is_some() {
            values.extend([f64::NAN; 2]);
            text.extend(["out of reach".to_string(), "out of reach".to_string()]);
            continue;
        }
        for k in [r.finished, r.successes] {
            values.push(k as f64 / r.strokes.max(1) as f64);
            text.push(format!("{k}/{}", r.strokes));
        }
    }
    let title = format!(
        "robustness sweep: strokes finished without a trip, and also within {:.0} cm of the true path",
        tolerance_m * 100.0
    );
    let chart = GridChart {
        title: &title,
        row_labels: &row_labels,
        col_labels: &col_labels,
        values: &values,
        cell_text: &text,
    };
    let path = dir.join("sweep.png");
    grid_png(&path, 200, 30, &chart)?;
    Ok(Some(path))
}
