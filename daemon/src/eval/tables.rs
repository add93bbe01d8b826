//! The evaluation's tables as Markdown, in the paper's layout with the paper's own numbers
//! beside ours (printed to stdout and written to `tables.md`).

use super::metrics::Stats;
use super::paper::{TABLE3, TABLE4, success_claim};
use super::summary::{ConditionCell, SuccessCell, TimingCell};
use std::fmt::Write as _;

/// "mean (SD)" with `d` decimals, "–" when there is no data.
fn msd(mean: f64, sd: f64, d: usize) -> String {
    if mean.is_finite() { format!("{mean:.d$} ({sd:.d$})") } else { "–".into() }
}

/// A number with `d` decimals, "–" when there is none.
fn num(x: f64, d: usize) -> String {
    if x.is_finite() { format!("{x:.d$}") } else { "–".into() }
}

/// The success table (paper Section III): one row per pattern, successes per mode.
pub fn success_table(cells: &[SuccessCell], tolerance_m: f64) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "### Success rate (Table I patterns; success = reached G, never tripped, ball within {:.1} cm of the true path; a run ends when the lift-off at G completes)\n",
        tolerance_m * 100.0
    );
    let _ = writeln!(
        s,
        "| pattern | speed (deg/s) | paper (5 runs) | mode | finished, no trip (the paper's criterion) | success (+ within the tolerance) | why not | worst path dist. (cm) |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for c in cells {
        let w = crate::camera::sim::WaistMotion::table1(c.pattern.axes, c.pattern.level);
        let speed = |p: &crate::camera::sim::MotionProfile| p.rate_rad_s(0.0).to_degrees();
        let sp = match c.pattern.axes {
            crate::camera::sim::Axes::Pitch => format!("{:.2}", speed(&w.pitch)),
            crate::camera::sim::Axes::Yaw => format!("{:.2}", speed(&w.yaw)),
            crate::camera::sim::Axes::Both => format!("{:.2} + {:.2}", speed(&w.pitch), speed(&w.yaw)),
        };
        let mut why: Vec<String> = c.trips.iter().map(|(n, k)| format!("{n} ×{k}")).collect();
        if c.off_path > 0 {
            why.push(format!("off path ×{}", c.off_path));
        }
        let _ = writeln!(
            s,
            "| {} {} | {sp} | {} | {} | {}/{} ({:.0} %) | {}/{} ({:.0} %) | {} | {:.1} |",
            c.pattern.axes_name(),
            c.pattern.level_name(),
            success_claim(c.pattern.axes),
            c.mode.name(),
            c.finished,
            c.runs,
            100.0 * c.finished as f64 / c.runs.max(1) as f64,
            c.successes,
            c.runs,
            100.0 * c.successes as f64 / c.runs.max(1) as f64,
            if why.is_empty() { "–".into() } else { why.join(", ") },
            c.worst_path_m * 100.0
        );
    }
    s
}

/// Table III: fitness per condition, the paper's beside ours (raw Eq. (2) and visibility-aware).
pub fn fitness_table(cells: &[ConditionCell]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "### Table III — alignment success score (fitness)\n");
    let _ = writeln!(
        s,
        "| cond. | paper mean (SD) | paper min | mode | frames | Eq. (2) mean (SD) | Eq. (2) min | visible mean (SD) | visible min | runs tripped |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
    for c in cells {
        let p = TABLE3[c.condition.index()];
        let _ = writeln!(
            s,
            "| {} | {} | {:.3} | {} | {} | {} | {} | {} | {} | {} |",
            c.condition.name(),
            msd(p[0], p[1], 3),
            p[2],
            c.mode.name(),
            c.frames,
            msd(c.fitness.mean, c.fitness.sd, 3),
            num(c.fitness.min, 3),
            msd(c.fitness_visible.mean, c.fitness_visible.sd, 3),
            num(c.fitness_visible.min, 3),
            c.tripped_runs
        );
    }
    s
}

/// Table IV: |orientation error| per marker axis, the paper's beside ours.
pub fn orientation_table(cells: &[ConditionCell]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "### Table IV — orientation error against the marker, a rigid 7 cm plate on the skin (deg): mean (SD) / max\n"
    );
    let _ =
        writeln!(s, "| cond. | source | X mean (SD) | X max | Y mean (SD) | Y max | Z mean (SD) | Z max |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    let mut last = None;
    for c in cells {
        let i = c.condition.index();
        if last != Some(i) {
            let p = TABLE4[i];
            let _ = writeln!(
                s,
                "| {} | paper | {} | {:.2} | {} | {:.2} | {} | {:.2} |",
                c.condition.name(),
                msd(p[0][0], p[0][1], 2),
                p[0][2],
                msd(p[1][0], p[1][1], 2),
                p[1][2],
                msd(p[2][0], p[2][1], 2),
                p[2][2]
            );
            last = Some(i);
        }
        orientation_row(&mut s, c, &c.orientation);
    }
    s
}

/// One mode's row of a Table IV: per axis mean (SD) and max.
fn orientation_row(s: &mut String, c: &ConditionCell, o: &[Stats; 3]) {
    let _ = writeln!(
        s,
        "| {} | {} | {} | {} | {} | {} | {} | {} |",
        c.condition.name(),
        c.mode.name(),
        msd(o[0].mean, o[0].sd, 2),
        num(o[0].max, 2),
        msd(o[1].mean, o[1].sd, 2),
        num(o[1].max, 2),
        msd(o[2].mean, o[2].sd, 2),
        num(o[2].max, 2)
    );
}

/// Table IV's error against the marker's surface frame instead of the rigid plate (ours only:
/// the paper measured a physical marker): on a twisting back the two differ by the skin's shear
/// under the marker, which this truth counts as a rotation about the normal.
pub fn surface_frame_table(cells: &[ConditionCell]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "### Table IV against the marker's surface frame (x on the u tangent) instead of the rigid plate (deg): mean (SD) / max\n"
    );
    let _ = writeln!(s, "| cond. | mode | X mean (SD) | X max | Y mean (SD) | Y max | Z mean (SD) | Z max |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for c in cells {
        orientation_row(&mut s, c, &c.orientation_surface);
    }
    s
}

/// The tracker's per-frame time (self-filter + extraction + ICP) against the frame period.
pub fn timing_table(cells: &[TimingCell], fps: f64) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "### Tracker time per frame (wall clock, during the evaluation; period {:.1} ms)\n",
        1e3 / fps
    );
    let _ = writeln!(s, "| mode | frames | median (ms) | p99 (ms) | max (ms) | max / period |");
    let _ = writeln!(s, "|---|---|---|---|---|---|");
    for c in cells {
        let _ = writeln!(
            s,
            "| {} | {} | {:.2} | {:.2} | {:.2} | {:.2} |",
            c.mode.name(),
            c.frames,
            c.median_ms,
            c.p99_ms,
            c.max_ms,
            c.max_over_period
        );
    }
    s
}
