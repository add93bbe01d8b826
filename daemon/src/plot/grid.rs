//! Lays out and draws a grid chart: title, column labels, row labels, cells coloured by value
//! (red → yellow → green over 0..=1, grey for no data) with their text, and a colour key.

use super::canvas::{Align, Canvas, Font, INK, Rect, WHITE};
use super::{GridChart, PlotError, check_side};

const PAD: i64 = 10;
const NO_DATA: [u8; 3] = [200, 200, 200];
/// Colour stops of the value scale at 0, 0.5 and 1 (ColorBrewer RdYlGn ends and middle).
const STOPS: [[u8; 3]; 3] = [[215, 48, 39], [255, 255, 191], [26, 152, 80]];
const KEY_BAR: (i64, i64) = (160, 12);

/// The colour of `v` on the value scale (clamped to 0..=1); NaN is grey.
pub(crate) fn value_color(v: f64) -> [u8; 3] {
    if v.is_nan() {
        return NO_DATA;
    }
    let t = v.clamp(0.0, 1.0) * 2.0;
    let (a, b, f) = if t <= 1.0 { (STOPS[0], STOPS[1], t) } else { (STOPS[1], STOPS[2], t - 1.0) };
    let mix = |k: usize| (f64::from(a[k]) + (f64::from(b[k]) - f64::from(a[k])) * f).round() as u8;
    [mix(0), mix(1), mix(2)]
}

/// Black or white, whichever reads better on `bg`.
fn text_on(bg: [u8; 3]) -> [u8; 3] {
    let lum = 0.299 * f64::from(bg[0]) + 0.587 * f64::from(bg[1]) + 0.114 * f64::from(bg[2]);
    if lum < 110.0 { WHITE } else { INK }
}

/// Checks the chart and renders it onto a canvas sized to fit labels, cells and key.
pub(crate) fn render(cell_w: u32, cell_h: u32, chart: &GridChart) -> Result<Canvas, PlotError> {
    let (rows, cols) = (chart.row_labels.len(), chart.col_labels.len());
    if rows == 0 || cols == 0 {
        return Err(PlotError::Empty {
            what: format!("grid \"{}\" has {rows} row labels and {cols} column labels", chart.title),
        });
    }
    let n = rows * cols;
    if chart.values.len() != n {
        return Err(PlotError::Mismatch {
            what: format!(
                "grid \"{}\": {} values for {rows} rows x {cols} columns (need {n})",
                chart.title,
                chart.values.len()
            ),
        });
    }
    if !chart.cell_text.is_empty() && chart.cell_text.len() != n {
        return Err(PlotError::Mismatch {
            what: format!(
                "grid \"{}\": {} cell texts for {rows} rows x {cols} columns (need {n} or none)",
                chart.title,
                chart.cell_text.len()
            ),
        });
    }
    check_side("cell width", u64::from(cell_w))?;
    check_side("cell height", u64::from(cell_h))?;
    let (cw, ch) = (i64::from(cell_w), i64::from(cell_h));
    let fh = Font::Normal.height();

    // Layout; sides are computed in u64 so huge inputs are a size error, not an overflow.
    let row_lab_w = chart.row_labels.iter().map(|s| Font::Normal.width(s)).max().unwrap_or(0).min(400) + 12;
    let title_h = if chart.title.is_empty() { 0 } else { Font::Title.height() + 8 };
    let header_h = fh + 8;
    let key_w = Font::Normal.width("0") + KEY_BAR.0 + Font::Normal.width("1  no data") + 40;
    let body_w = (row_lab_w as u64).saturating_add(u64::from(cell_w).saturating_mul(cols as u64));
    let title_w = Font::Title.width(chart.title).min(1200) as u64;
    let w = 2 * PAD as u64 + body_w.max(title_w).max(key_w as u64);
    let body_h = u64::from(cell_h).saturating_mul(rows as u64);
    let h = (2 * PAD + title_h + header_h + 12 + fh + 4) as u64 + body_h;
    let w = check_side("grid image width", w)?;
    let h = check_side("grid image height", h)?;

    let mut c = Canvas::new(w, h, WHITE);
    if !chart.title.is_empty() {
        let s = Font::Title.fit(chart.title, i64::from(w) - 2 * PAD);
        c.text(i64::from(w) / 2, PAD, &s, Font::Title, INK, (Align::Center, Align::Start));
    }
    let (x0, y0) = (PAD + row_lab_w, PAD + title_h + header_h);
    for (k, lab) in chart.col_labels.iter().enumerate() {
        let s = Font::Normal.fit(lab, cw - 4);
        let cx = x0 + k as i64 * cw + cw / 2;
        c.text(cx, y0 - 4, &s, Font::Normal, INK, (Align::Center, Align::End));
    }
    for (r, lab) in chart.row_labels.iter().enumerate() {
        let y = y0 + r as i64 * ch;
        let s = Font::Normal.fit(lab, row_lab_w - 12);
        c.text(PAD, y + ch / 2, &s, Font::Normal, INK, (Align::Start, Align::Center));
        for k in 0..cols {
            let i = r * cols + k;
            let x = x0 + k as i64 * cw;
            let bg = value_color(chart.values[i]);
            c.fill_rect(Rect { x0: x + 1, y0: y + 1, x1: x + cw - 1, y1: y + ch - 1 }, bg);
            if let Some(t) = chart.cell_text.get(i) {
                let s = Font::Normal.fit(t, cw - 4);
                c.text(x + cw / 2, y + ch / 2, &s, Font::Normal, text_on(bg), (Align::Center, Align::Center));
            }
        }
    }
    draw_key(&mut c, PAD, y0 + rows as i64 * ch + 12);
    Ok(c)
}

/// The colour key: "0", a gradient bar, "1", then a grey swatch "no data".
fn draw_key(c: &mut Canvas, x: i64, y: i64) {
    let fh = Font::Normal.height();
    let bar_y = y + (fh - KEY_BAR.1) / 2;
    c.text(x, y, "0", Font::Normal, INK, (Align::Start, Align::Start));
    let bx = x + Font::Normal.width("0") + 6;
    for i in 0..KEY_BAR.0 {
        let col = value_color(i as f64 / (KEY_BAR.0 - 1) as f64);
        c.fill_rect(Rect { x0: bx + i, y0: bar_y, x1: bx + i + 1, y1: bar_y + KEY_BAR.1 }, col);
    }
    let after = bx + KEY_BAR.0 + 6;
    c.text(after, y, "1", Font::Normal, INK, (Align::Start, Align::Start));
    let gx = after + Font::Normal.width("1") + 20;
    c.fill_rect(Rect { x0: gx, y0: bar_y, x1: gx + KEY_BAR.1, y1: bar_y + KEY_BAR.1 }, NO_DATA);
    c.text(gx + KEY_BAR.1 + 6, y, "no data", Font::Normal, INK, (Align::Start, Align::Start));
}
