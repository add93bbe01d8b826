//! PNG charts for the evaluation command: line charts (time series), panels of them, and a grid of
//! cells coloured by value (success rates).
//!
//! Why drawn by hand: the `plotters` crate renders text through font-kit (system fonts, which a
//! fresh Debian machine or CI may not have) or ab_glyph (a TTF file we would have to ship), so
//! charts would fail or lose their text exactly where they are needed. Instead this module
//! rasterises lines itself (anti-aliased, clipped to the plot area) and takes its text from the
//! `noto-sans-mono-bitmap` crate, which carries Noto Sans Mono pre-rasterised at 16 and 20 px as
//! constants (anti-aliased, no dependencies, no files, no system fonts), and writes the image with
//! the `png` crate the daemon already uses. Only the characters of Basic Latin and Latin-1 are
//! drawn; others show as `?`.

mod axes;
mod canvas;
mod grid;
mod line;
#[cfg(test)]
mod tests;

use std::io::BufWriter;
use std::path::{Path, PathBuf};

pub use axes::nice_ticks;

/// Largest image side in pixels; larger requests are an error, not an allocation.
pub const MAX_SIDE: u32 = 8000;

/// One line of a chart.
#[derive(Debug, Clone, Copy)]
pub struct Series<'a> {
    /// Legend text; an empty label leaves the series out of the legend.
    pub label: &'a str,
    /// `(x, y)` points joined in order; a NaN or infinite point breaks the line there.
    pub points: &'a [(f64, f64)],
    /// Line colour (RGB).
    pub color: [u8; 3],
}

/// A line chart (time series).
#[derive(Debug, Clone, Copy)]
pub struct LineChart<'a> {
    /// Title above the chart.
    pub title: &'a str,
    /// Label under the x axis.
    pub x_label: &'a str,
    /// Label beside the y axis (drawn rotated).
    pub y_label: &'a str,
    /// Fixed y range `(min, max)`; `None` = autoscale over the finite values and the hlines.
    pub y_range: Option<(f64, f64)>,
    /// The lines, drawn in order (later ones on top).
    pub series: &'a [Series<'a>],
    /// Horizontal reference lines `(y, label)`, drawn dashed, e.g. the gate at 0.4.
    pub hlines: &'a [(f64, &'a str)],
}

/// A table of cells coloured by value (rows = patterns, cols = modes/speeds).
#[derive(Debug, Clone, Copy)]
pub struct GridChart<'a> {
    /// Title above the table.
    pub title: &'a str,
    /// One label per row, drawn left of the cells.
    pub row_labels: &'a [&'a str],
    /// One label per column, drawn above the cells.
    pub col_labels: &'a [&'a str],
    /// `rows * cols` values, row-major, 0..=1 (red → yellow → green); NaN = no data (grey).
    pub values: &'a [f64],
    /// `rows * cols` texts drawn in the cells (e.g. "5/5"), or empty for no text.
    pub cell_text: &'a [String],
}

/// Why a chart could not be drawn or written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The OS refused to create or write the file.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The PNG encoder failed.
    #[error("{}: PNG encoding: {what}", path.display())]
    Png {
        /// The file.
        path: PathBuf,
        /// The encoder's message.
        what: String,
    },
    /// A size is zero, too large (> 8000 px per side) or too small for the chart's text.
    #[error("invalid size: {what}")]
    InvalidSize {
        /// What is wrong, with the numbers.
        what: String,
    },
    /// Nothing to draw: no panels, no grid rows or columns.
    #[error("nothing to draw: {what}")]
    Empty {
        /// What is missing.
        what: String,
    },
    /// Two inputs that must have the same length do not (e.g. grid values vs rows × cols).
    #[error("mismatched input: {what}")]
    Mismatch {
        /// Which lengths differ.
        what: String,
    },
    /// A fixed axis range is not finite or not increasing.
    #[error("invalid range: {what}")]
    InvalidRange {
        /// The range and the chart.
        what: String,
    },
}

impl PlotError {
    /// Stable numeric code (the 1300 block).
    pub fn code(&self) -> u16 {
        match self {
            Self::Io { .. } => 1300,
            Self::Png { .. } => 1301,
            Self::InvalidSize { .. } => 1302,
            Self::Empty { .. } => 1303,
            Self::Mismatch { .. } => 1304,
            Self::InvalidRange { .. } => 1305,
        }
    }
}

/// Draws one line chart into a `width` × `height` PNG at `path`.
pub fn line_chart_png(path: &Path, width: u32, height: u32, chart: &LineChart) -> Result<(), PlotError> {
    check_side("width", u64::from(width))?;
    check_side("height", u64::from(height))?;
    let mut c = canvas::Canvas::new(width, height, canvas::WHITE);
    line::draw(&mut c, canvas::Rect::new(0, 0, width, height), chart)?;
    write_png(path, &c)
}

/// Draws several line charts as panels of one image, `cols` panels per row, each
/// `panel_w` × `panel_h` (e.g. one panel per condition C1..C6).
pub fn panels_png(
    path: &Path,
    panel_w: u32,
    panel_h: u32,
    cols: usize,
    charts: &[LineChart],
) -> Result<(), PlotError> {
    if charts.is_empty() {
        return Err(PlotError::Empty { what: "panels_png got no charts".into() });
    }
    if cols == 0 {
        return Err(PlotError::InvalidSize { what: "panels_png: cols is 0".into() });
    }
    check_side("panel width", u64::from(panel_w))?;
    check_side("panel height", u64::from(panel_h))?;
    let ncols = cols.min(charts.len());
    let nrows = charts.len().div_ceil(ncols);
    let w = check_side("panels image width", u64::from(panel_w).saturating_mul(ncols as u64))?;
    let h = check_side("panels image height", u64::from(panel_h).saturating_mul(nrows as u64))?;
    let mut c = canvas::Canvas::new(w, h, canvas::WHITE);
    for (i, chart) in charts.iter().enumerate() {
        // i < charts.len() and the image sides were checked, so these fit in u32.
        let (r, k) = ((i / ncols) as u32, (i % ncols) as u32);
        let rect = canvas::Rect::new(k * panel_w, r * panel_h, panel_w, panel_h);
        line::draw(&mut c, rect, chart).map_err(|e| match e {
            PlotError::InvalidSize { what } => PlotError::InvalidSize { what: format!("panel {i}: {what}") },
            PlotError::InvalidRange { what } => {
                PlotError::InvalidRange { what: format!("panel {i}: {what}") }
            }
            other => other,
        })?;
    }
    write_png(path, &c)
}

/// Draws a grid chart with `cell_w` × `cell_h` cells; the image size follows from the labels.
pub fn grid_png(path: &Path, cell_w: u32, cell_h: u32, chart: &GridChart) -> Result<(), PlotError> {
    let c = grid::render(cell_w, cell_h, chart)?;
    write_png(path, &c)
}

/// Checks one image side: not zero, at most [`MAX_SIDE`]; returns it as `u32`.
fn check_side(what: &str, v: u64) -> Result<u32, PlotError> {
    if v == 0 {
        return Err(PlotError::InvalidSize { what: format!("{what} is 0") });
    }
    if v > u64::from(MAX_SIDE) {
        return Err(PlotError::InvalidSize { what: format!("{what} {v} px is larger than {MAX_SIDE} px") });
    }
    Ok(v as u32)
}

/// Writes the canvas as an 8-bit RGB PNG.
fn write_png(path: &Path, c: &canvas::Canvas) -> Result<(), PlotError> {
    let file = std::fs::File::create(path).map_err(|source| PlotError::Io { path: path.into(), source })?;
    let mut enc = png::Encoder::new(BufWriter::new(file), c.width(), c.height());
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let png_err = |e: png::EncodingError| match e {
        png::EncodingError::IoError(source) => PlotError::Io { path: path.into(), source },
        other => PlotError::Png { path: path.into(), what: other.to_string() },
    };
    let mut w = enc.write_header().map_err(png_err)?;
    w.write_image_data(c.pixels()).map_err(png_err)?;
    w.finish().map_err(png_err)
}
