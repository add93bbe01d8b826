//! Lays out and draws one line chart into a rectangle of a canvas: title, legend, grid, dashed
//! reference lines, the series (broken at non-finite points), axes with ticks and labels.

use super::axes::{Scale, nice_bounds, tick_label, tick_step, ticks_in};
use super::canvas::{Align, Canvas, Font, INK, Rect, WHITE};
use super::{LineChart, PlotError};

const PAD: i64 = 8;
const TICK: i64 = 5;
const GRID: [u8; 3] = [228, 228, 228];
const FRAME: [u8; 3] = [80, 80, 80];
const HLINE: [u8; 3] = [90, 90, 90];
/// Series line width in pixels.
const LINE_W: f64 = 2.0;
/// Smallest plot area (inside the axes) worth drawing.
const MIN_PLOT: (i64, i64) = (40, 30);

/// Draws `chart` into `area` of `c`; an area too small for the text is an error.
pub(crate) fn draw(c: &mut Canvas, area: Rect, chart: &LineChart) -> Result<(), PlotError> {
    let fh = Font::Normal.height();

    // Vertical layout: title, legend rows, plot, x tick labels, x label.
    let mut top = area.y0 + PAD;
    if !chart.title.is_empty() {
        top += Font::Title.height() + 4;
    }
    let legend = legend_layout(chart, area.w() - 2 * PAD);
    let legend_top = top;
    if let Some(last) = legend.last() {
        top += (last.row + 1) * (fh + 2) + 4;
    }
    let plot_top = top + fh / 2;
    let x_label_h = if chart.x_label.is_empty() { 0 } else { fh + 2 };
    let plot_bottom = area.y1 - PAD - x_label_h - fh - TICK - 2;

    // Y ticks decide the left margin; the x ticks then get the width that is left.
    let y_target = ((plot_bottom - plot_top) / 35).clamp(3, 8) as usize;
    let (y_lo, y_hi, y_step) = y_extent(chart, y_target)?;
    let y_ticks = ticks_in(y_lo, y_hi, y_step);
    let y_step = y_step.unwrap_or(y_hi - y_lo);
    let y_labels: Vec<String> = y_ticks.iter().map(|&v| tick_label(v, y_step)).collect();
    let y_lab_w = y_labels.iter().map(|s| Font::Normal.width(s)).max().unwrap_or(0);
    let y_label_w = if chart.y_label.is_empty() { 0 } else { fh + 6 };
    let plot_left = area.x0 + PAD + y_label_w + y_lab_w + TICK + 3;
    let plot_right = area.x1 - PAD - 3 * Font::Normal.char_width();
    let plot = Rect { x0: plot_left, y0: plot_top, x1: plot_right, y1: plot_bottom };
    if plot.w() < MIN_PLOT.0 || plot.h() < MIN_PLOT.1 {
        return Err(PlotError::InvalidSize {
            what: format!(
                "chart \"{}\": {}x{} px leaves a {}x{} px plot area (at least {}x{} needed)",
                chart.title,
                area.w(),
                area.h(),
                plot.w(),
                plot.h(),
                MIN_PLOT.0,
                MIN_PLOT.1
            ),
        });
    }
    let (x_lo, x_hi, x_ticks, x_labels) = x_axis(chart, plot.w());

    let sx = Scale { d0: x_lo, d1: x_hi, p0: plot.x0 as f64 + 0.5, p1: plot.x1 as f64 - 0.5 };
    let sy = Scale { d0: y_lo, d1: y_hi, p0: plot.y1 as f64 - 0.5, p1: plot.y0 as f64 + 0.5 };

    // Grid, frame, reference lines, data.
    for &v in &x_ticks {
        let x = sx.map(v).floor() as i64;
        c.fill_rect(Rect { x0: x, x1: x + 1, ..plot }, GRID);
    }
    for &v in &y_ticks {
        let y = sy.map(v).floor() as i64;
        c.fill_rect(Rect { y0: y, y1: y + 1, ..plot }, GRID);
    }
    c.stroke_rect(plot, FRAME);
    draw_hlines(c, plot, &sy, chart);
    for s in chart.series {
        draw_series(c, plot, &sx, &sy, s.points, s.color);
    }

    // Ticks and their labels outside the frame.
    for (&v, lab) in x_ticks.iter().zip(&x_labels) {
        let x = sx.map(v).floor() as i64;
        c.fill_rect(Rect { x0: x, y0: plot.y1, x1: x + 1, y1: plot.y1 + TICK }, FRAME);
        c.text(x, plot.y1 + TICK + 1, lab, Font::Normal, INK, (Align::Center, Align::Start));
    }
    for (&v, lab) in y_ticks.iter().zip(&y_labels) {
        let y = sy.map(v).floor() as i64;
        c.fill_rect(Rect { x0: plot.x0 - TICK, y0: y, x1: plot.x0, y1: y + 1 }, FRAME);
        c.text(plot.x0 - TICK - 3, y, lab, Font::Normal, INK, (Align::End, Align::Center));
    }

    // Axis labels, title, legend.
    if !chart.x_label.is_empty() {
        let s = Font::Normal.fit(chart.x_label, area.w() - 2 * PAD);
        c.text((plot.x0 + plot.x1) / 2, area.y1 - PAD, &s, Font::Normal, INK, (Align::Center, Align::End));
    }
    if !chart.y_label.is_empty() {
        let s = Font::Normal.fit(chart.y_label, plot.h() + fh);
        c.text_up(area.x0 + PAD + fh / 2, (plot.y0 + plot.y1) / 2, &s, Font::Normal, INK);
    }
    if !chart.title.is_empty() {
        let s = Font::Title.fit(chart.title, area.w() - 2 * PAD);
        c.text((area.x0 + area.x1) / 2, area.y0 + PAD, &s, Font::Title, INK, (Align::Center, Align::Start));
    }
    for e in &legend {
        let (x, y) = (area.x0 + PAD + e.x, legend_top + e.row * (fh + 2));
        c.fill_rect(Rect { x0: x, y0: y + fh / 2 - 1, x1: x + SWATCH, y1: y + fh / 2 + 2 }, e.color);
        c.text(x + SWATCH + 5, y, &e.text, Font::Normal, INK, (Align::Start, Align::Start));
    }
    Ok(())
}

/// The fixed y range (checked), or the finite y values and reference lines, padded by 4 % so
/// nothing lies on the frame, widened to whole steps of about `target` ticks; and the tick step.
fn y_extent(chart: &LineChart, target: usize) -> Result<(f64, f64, Option<f64>), PlotError> {
    if let Some((lo, hi)) = chart.y_range {
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(PlotError::InvalidRange {
                what: format!(
                    "chart \"{}\": y_range ({lo}, {hi}) must be finite with min < max",
                    chart.title
                ),
            });
        }
        return Ok((lo, hi, tick_step(lo, hi, target)));
    }
    let hl = chart.hlines.iter().map(|h| h.0).filter(|v| v.is_finite());
    let ys = finite_points(chart).map(|p| p.1).chain(hl);
    let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| (a.min(y), b.max(y)));
    let pad = if lo < hi { (hi - lo) * 0.04 } else { 0.0 };
    Ok(nice_bounds(lo - pad, hi + pad, target))
}

fn finite_points<'c>(chart: &'c LineChart) -> impl Iterator<Item = (f64, f64)> + 'c {
    chart.series.iter().flat_map(|s| s.points.iter().copied()).filter(|p| p.0.is_finite() && p.1.is_finite())
}

/// The x range (finite x values widened to whole tick steps, 0..1 if none) and ticks whose
/// labels do not overlap in `width` pixels, with their labels.
fn x_axis(chart: &LineChart, width: i64) -> (f64, f64, Vec<f64>, Vec<String>) {
    let xs = finite_points(chart).map(|p| p.0);
    let (data_lo, data_hi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    let mut target = (width / 80).clamp(2, 10) as usize;
    loop {
        let (lo, hi, step) = nice_bounds(data_lo, data_hi, target);
        let ticks = ticks_in(lo, hi, step);
        let step = step.unwrap_or(hi - lo);
        let labels: Vec<String> = ticks.iter().map(|&v| tick_label(v, step)).collect();
        let widest = labels.iter().map(|s| Font::Normal.width(s)).max().unwrap_or(0);
        let spacing = width as f64 * step / (hi - lo);
        if target <= 2 || (widest + 2 * Font::Normal.char_width()) as f64 <= spacing {
            return (lo, hi, ticks, labels);
        }
        target -= 1;
    }
}

/// Draws the reference lines inside the y range, dashed, each with its label above it.
fn draw_hlines(c: &mut Canvas, plot: Rect, sy: &Scale, chart: &LineChart) {
    let fh = Font::Normal.height();
    for &(v, label) in chart.hlines {
        let lo = sy.d0.min(sy.d1);
        let hi = sy.d0.max(sy.d1);
        if !v.is_finite() || v < lo || v > hi {
            continue;
        }
        let y = sy.map(v).floor() as i64;
        c.dashed_hline(plot.x0 + 1, plot.x1 - 1, y, 2, (8, 5), HLINE);
        if label.is_empty() {
            continue;
        }
        let s = Font::Normal.fit(label, plot.w() - 8);
        let w = Font::Normal.width(&s);
        let below = y - fh - 3 < plot.y0;
        let ty = if below { y + 4 } else { y - 2 - fh };
        let x = plot.x1 - 6 - w;
        c.fill_rect(Rect { x0: x - 2, y0: ty, x1: x + w + 2, y1: ty + fh }, WHITE);
        c.text(x, ty, &s, Font::Normal, HLINE, (Align::Start, Align::Start));
    }
}

/// Draws one series as connected runs of finite points; a lone point becomes a dot.
fn draw_series(c: &mut Canvas, plot: Rect, sx: &Scale, sy: &Scale, pts: &[(f64, f64)], color: [u8; 3]) {
    let to_px = |p: &(f64, f64)| (sx.map(p.0), sy.map(p.1));
    for run in pts.split(|p| !(p.0.is_finite() && p.1.is_finite())) {
        match run {
            [] => {}
            [p] => c.dot(to_px(p), LINE_W, color, plot),
            _ => {
                for w in run.windows(2) {
                    c.line(to_px(&w[0]), to_px(&w[1]), LINE_W, color, plot);
                }
            }
        }
    }
}

/// Length of the colour swatch before a legend label.
const SWATCH: i64 = 22;

/// One legend entry: where it goes (x offset from the left padding, row) and what it says.
struct LegendEntry {
    x: i64,
    row: i64,
    color: [u8; 3],
    text: String,
}

/// Flows the labelled series left to right into rows `width` pixels wide.
fn legend_layout(chart: &LineChart, width: i64) -> Vec<LegendEntry> {
    let mut out = Vec::new();
    let (mut x, mut row) = (0, 0);
    for s in chart.series.iter().filter(|s| !s.label.is_empty()) {
        let text = Font::Normal.fit(s.label, width - SWATCH - 5);
        let w = SWATCH + 5 + Font::Normal.width(&text);
        if x > 0 && x + w > width {
            x = 0;
            row += 1;
        }
        out.push(LegendEntry { x, row, color: s.color, text });
        x += w + 18;
    }
    out
}
