//! The raster: an RGB buffer with blended pixels, rectangles, anti-aliased lines clipped to a
//! rectangle, dashed lines and text from the pre-rasterised Noto Sans Mono glyphs.

use noto_sans_mono_bitmap::{FontWeight, RasterHeight, get_raster, get_raster_width};

/// Background white.
pub(crate) const WHITE: [u8; 3] = [255, 255, 255];
/// Text and axis colour.
pub(crate) const INK: [u8; 3] = [30, 30, 30];

/// An axis-aligned pixel rectangle, `x0..x1` × `y0..y1` (end exclusive).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Rect {
    pub x0: i64,
    pub y0: i64,
    pub x1: i64,
    pub y1: i64,
}

impl Rect {
    /// The rectangle at `(x, y)` of size `w` × `h`.
    pub fn new(x: u32, y: u32, w: u32, h: u32) -> Self {
        let (x, y) = (i64::from(x), i64::from(y));
        Self { x0: x, y0: y, x1: x + i64::from(w), y1: y + i64::from(h) }
    }
    /// Width in pixels (0 if empty).
    pub fn w(&self) -> i64 {
        (self.x1 - self.x0).max(0)
    }
    /// Height in pixels (0 if empty).
    pub fn h(&self) -> i64 {
        (self.y1 - self.y0).max(0)
    }
}

/// The two text styles: tick labels, axis labels and legend; titles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Font {
    /// Regular, 16 px line height.
    Normal,
    /// Bold, 20 px line height.
    Title,
}

impl Font {
    fn spec(self) -> (FontWeight, RasterHeight) {
        match self {
            Font::Normal => (FontWeight::Regular, RasterHeight::Size16),
            Font::Title => (FontWeight::Bold, RasterHeight::Size20),
        }
    }
    /// Line height in pixels.
    pub fn height(self) -> i64 {
        self.spec().1.val() as i64
    }
    /// Advance of one character in pixels (the font is monospaced).
    pub fn char_width(self) -> i64 {
        let (wt, h) = self.spec();
        get_raster_width(wt, h) as i64
    }
    /// Width of `s` in pixels.
    pub fn width(self, s: &str) -> i64 {
        s.chars().count() as i64 * self.char_width()
    }
    /// `s`, cut and ended with ".." if wider than `max_w` pixels.
    pub fn fit(self, s: &str, max_w: i64) -> String {
        if self.width(s) <= max_w {
            return s.to_string();
        }
        let n = (max_w / self.char_width() - 2).max(0) as usize;
        let mut out: String = s.chars().take(n).collect();
        if max_w >= 2 * self.char_width() {
            out.push_str("..");
        }
        out
    }
}

/// Horizontal or vertical placement of text relative to the given point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Align {
    /// The point is the left (top) edge.
    Start,
    /// The point is the centre.
    Center,
    /// The point is the right (bottom) edge.
    End,
}

fn align(pos: i64, size: i64, a: Align) -> i64 {
    match a {
        Align::Start => pos,
        Align::Center => pos - size / 2,
        Align::End => pos - size,
    }
}

/// An RGB image, 3 bytes per pixel, row-major.
pub(crate) struct Canvas {
    w: u32,
    h: u32,
    px: Vec<u8>,
}

impl Canvas {
    /// A `w` × `h` canvas filled with `bg` (sides already checked by the caller).
    pub fn new(w: u32, h: u32, bg: [u8; 3]) -> Self {
        let n = w as usize * h as usize;
        let mut px = Vec::with_capacity(n * 3);
        for _ in 0..n {
            px.extend_from_slice(&bg);
        }
        Self { w, h, px }
    }
    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.w
    }
    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.h
    }
    /// The RGB bytes.
    pub fn pixels(&self) -> &[u8] {
        &self.px
    }

    fn index(&self, x: i64, y: i64) -> Option<usize> {
        if x < 0 || y < 0 || x >= i64::from(self.w) || y >= i64::from(self.h) {
            return None;
        }
        Some((y as usize * self.w as usize + x as usize) * 3)
    }

    /// Mixes `c` into pixel `(x, y)` with opacity `a` (0..=1); outside the canvas does nothing.
    pub fn blend(&mut self, x: i64, y: i64, c: [u8; 3], a: f64) {
        let a = if a.is_nan() { 0.0 } else { a.clamp(0.0, 1.0) };
        if a <= 0.0 {
            return;
        }
        if let Some(i) = self.index(x, y) {
            for (p, &new) in self.px[i..i + 3].iter_mut().zip(&c) {
                let old = f64::from(*p);
                *p = (old + (f64::from(new) - old) * a).round() as u8;
            }
        }
    }

    /// Fills `r` (clipped to the canvas) with `c`.
    pub fn fill_rect(&mut self, r: Rect, c: [u8; 3]) {
        for y in r.y0.max(0)..r.y1.min(i64::from(self.h)) {
            for x in r.x0.max(0)..r.x1.min(i64::from(self.w)) {
                self.blend(x, y, c, 1.0);
            }
        }
    }

    /// A one-pixel outline just inside `r`.
    pub fn stroke_rect(&mut self, r: Rect, c: [u8; 3]) {
        self.fill_rect(Rect { y1: r.y0 + 1, ..r }, c);
        self.fill_rect(Rect { y0: r.y1 - 1, ..r }, c);
        self.fill_rect(Rect { x1: r.x0 + 1, ..r }, c);
        self.fill_rect(Rect { x0: r.x1 - 1, ..r }, c);
    }

    /// A dashed horizontal line `thick` pixels high from row `y`; `dash` = (pixels drawn, skipped).
    pub fn dashed_hline(&mut self, x0: i64, x1: i64, y: i64, thick: i64, dash: (i64, i64), c: [u8; 3]) {
        let (on, off) = dash;
        let period = (on + off).max(1);
        for x in x0..x1 {
            if (x - x0) % period < on {
                self.fill_rect(Rect { x0: x, y0: y, x1: x + 1, y1: y + thick }, c);
            }
        }
    }

    /// An anti-aliased line `width` pixels wide from `a` to `b` (pixel coordinates, pixel centres
    /// at +0.5), drawn only inside `clip`. Non-finite coordinates draw nothing.
    pub fn line(&mut self, a: (f64, f64), b: (f64, f64), width: f64, c: [u8; 3], clip: Rect) {
        if ![a.0, a.1, b.0, b.1].iter().all(|v| v.is_finite()) {
            return;
        }
        let hw = width / 2.0;
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let x_major = dx.abs() >= dy.abs();
        // Walk the major axis; at each step cover the line's cross-section on the minor axis.
        let (ma, mb, da, dm) = if x_major { (a.0, b.0, dx, dy) } else { (a.1, b.1, dy, dx) };
        let (lo_clip, hi_clip) = if x_major { (clip.x0, clip.x1) } else { (clip.y0, clip.y1) };
        let lo = ((ma.min(mb) - hw - 1.0).floor() as i64).max(lo_clip);
        let hi = ((ma.max(mb) + hw + 1.0).ceil() as i64).min(hi_clip - 1);
        let slope = if da == 0.0 { 0.0 } else { dm / da };
        let ext = hw * (1.0 + slope * slope).sqrt() + 1.5;
        let (ma_start, mi_start) = if x_major { (a.0, a.1) } else { (a.1, a.0) };
        for m in lo..=hi {
            let cm = m as f64 + 0.5;
            let t = if da == 0.0 { 0.0 } else { ((cm - ma_start) / da).clamp(0.0, 1.0) };
            let cmin = mi_start + t * dm;
            let (mlo, mhi) = ((cmin - ext).floor() as i64, (cmin + ext).ceil() as i64);
            for n in mlo..=mhi {
                let (x, y) = if x_major { (m, n) } else { (n, m) };
                if y < clip.y0 || y >= clip.y1 || x < clip.x0 || x >= clip.x1 {
                    continue;
                }
                let d = seg_dist((x as f64 + 0.5, y as f64 + 0.5), a, b);
                self.blend(x, y, c, hw + 0.5 - d);
            }
        }
    }

    /// An anti-aliased filled disc of radius `r` at `p`, drawn only inside `clip`.
    pub fn dot(&mut self, p: (f64, f64), r: f64, c: [u8; 3], clip: Rect) {
        if !(p.0.is_finite() && p.1.is_finite()) {
            return;
        }
        let (x0, x1) =
            (((p.0 - r - 1.0).floor() as i64).max(clip.x0), ((p.0 + r + 1.0).ceil() as i64).min(clip.x1));
        let (y0, y1) =
            (((p.1 - r - 1.0).floor() as i64).max(clip.y0), ((p.1 + r + 1.0).ceil() as i64).min(clip.y1));
        for y in y0..y1 {
            for x in x0..x1 {
                let d = ((x as f64 + 0.5 - p.0).powi(2) + (y as f64 + 0.5 - p.1).powi(2)).sqrt();
                self.blend(x, y, c, r + 0.5 - d);
            }
        }
    }

    /// Draws `s` with its box placed at `(x, y)` according to `anchor` (horizontal, vertical).
    pub fn text(&mut self, x: i64, y: i64, s: &str, font: Font, c: [u8; 3], anchor: (Align, Align)) {
        let (h, v) = anchor;
        let (x, y) = (align(x, font.width(s), h), align(y, font.height(), v));
        for (i, ch) in s.chars().enumerate() {
            let x = x + i as i64 * font.char_width();
            self.glyph(ch, font, c, |gx, gy| (x + gx, y + gy));
        }
    }

    /// Draws `s` rotated a quarter turn counter-clockwise (reading upwards), its box centred on
    /// `(cx, cy)`.
    pub fn text_up(&mut self, cx: i64, cy: i64, s: &str, font: Font, c: [u8; 3]) {
        let (len, fh) = (font.width(s), font.height());
        let (left, bottom) = (cx - fh / 2, cy + len / 2);
        for (i, ch) in s.chars().enumerate() {
            let off = i as i64 * font.char_width();
            self.glyph(ch, font, c, |gx, gy| (left + gy, bottom - 1 - off - gx));
        }
    }

    fn glyph(&mut self, ch: char, font: Font, c: [u8; 3], to: impl Fn(i64, i64) -> (i64, i64)) {
        let (wt, h) = font.spec();
        let Some(g) = get_raster(ch, wt, h).or_else(|| get_raster('?', wt, h)) else {
            return;
        };
        for (gy, row) in g.rows().enumerate() {
            for (gx, &v) in row.iter().enumerate() {
                if v > 0 {
                    let (x, y) = to(gx as i64, gy as i64);
                    self.blend(x, y, c, f64::from(v) / 255.0);
                }
            }
        }
    }

    /// The pixel at `(x, y)`, if inside.
    #[cfg(test)]
    pub fn get(&self, x: i64, y: i64) -> Option<[u8; 3]> {
        self.index(x, y).map(|i| [self.px[i], self.px[i + 1], self.px[i + 2]])
    }
}

/// Distance from `p` to the segment `a`–`b`.
fn seg_dist(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 { (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0) } else { 0.0 };
    let (qx, qy) = (a.0 + t * dx, a.1 + t * dy);
    ((p.0 - qx).powi(2) + (p.1 - qy).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_is_drawn_inside_the_clip_only() {
        let mut c = Canvas::new(40, 20, WHITE);
        let clip = Rect::new(5, 0, 20, 20);
        c.line((-100.0, 10.5), (1e9, 10.5), 2.0, [200, 0, 0], clip);
        assert_eq!(c.get(10, 10), Some([200, 0, 0]));
        assert_eq!(c.get(2, 10), Some(WHITE));
        assert_eq!(c.get(30, 10), Some(WHITE));
        c.line((f64::NAN, 0.0), (3.0, 3.0), 2.0, [0, 0, 0], clip);
    }

    #[test]
    fn text_puts_ink_in_its_box_and_fit_cuts() {
        let mut c = Canvas::new(100, 40, WHITE);
        c.text(0, 0, "Hi", Font::Normal, INK, (Align::Start, Align::Start));
        let dark =
            (0..16).flat_map(|y| (0..20).map(move |x| (x, y))).any(|(x, y)| c.get(x, y) != Some(WHITE));
        assert!(dark);
        assert_eq!(Font::Normal.fit("abcdefghij", Font::Normal.char_width() * 5), "abc..");
        assert_eq!(Font::Normal.fit("abc", 1000), "abc");
    }
}
