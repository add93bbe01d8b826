//! The D435 sensor model applied to the clean z-buffer: Intel's stereo RMS noise
//! (RMS = z² × subpixel / (f × baseline)), 1 mm quantisation and the invalid pixels a real
//! unit produces (i.i.d. dropouts, grazing incidence, depth edges, Min-Z, max range).
//!
//! Random draws are counter-based: each pixel's come from one hash of (frame seed, pixel
//! index), so a pixel's noise does not depend on what the rest of the image shows (adding an
//! occluder changes only the pixels it covers) and the same seed gives the same image bit for
//! bit.

use super::raster::Frame;
use super::render::RenderReport;
use super::sensor::{Counts, Params, PixelRow, sensor_row};

/// Metres per depth unit (the D435 default, 1 mm).
pub const DEPTH_UNIT_M: f32 = 0.001;

/// Sensor imperfections. Defaults: Intel's D435 figures, which give 3.76 mm RMS at 1 m for
/// 848x480 (fx 425) and 4.10 mm for 640x480 (fx 390.43).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseConfig {
    /// Subpixel disparity RMS (Intel: 0.05–0.1 on a well-textured target).
    pub subpixel: f32,
    /// Stereo baseline (m).
    pub baseline_m: f32,
    /// Multiplies the RMS: real surfaces are often 3–5× noisier than Intel's floor.
    pub extra_factor: f32,
    /// Probability that any valid pixel has no depth.
    pub dropout: f32,
    /// Incidence |cos| below which grazing dropouts start (probability 0 here …).
    pub grazing_cos_start: f32,
    /// … rising linearly to 1 at this |cos|.
    pub grazing_cos_end: f32,
    /// A 4-neighbour depth jump beyond this (m) marks a depth edge.
    pub edge_jump_m: f32,
    /// Probability that a depth-edge pixel has no depth.
    pub edge_drop: f32,
    /// Nearest measurable depth (m); None = the D435's f × B / 126.
    pub min_z_m: Option<f32>,
    /// Farthest measurable depth (m).
    pub max_z_m: f32,
}

impl Default for NoiseConfig {
    fn default() -> Self {
        Self {
            subpixel: 0.08,
            baseline_m: 0.050,
            extra_factor: 1.0,
            dropout: 0.01,
            grazing_cos_start: 0.35,
            grazing_cos_end: 0.10,
            edge_jump_m: 0.03,
            edge_drop: 0.5,
            min_z_m: None,
            max_z_m: 10.0,
        }
    }
}

impl NoiseConfig {
    /// Gaussian noise and quantisation only: no invalid pixels besides the range limits.
    pub fn gaussian_only() -> Self {
        Self { dropout: 0.0, grazing_cos_start: 0.0, grazing_cos_end: 0.0, edge_drop: 0.0, ..Self::default() }
    }

    /// Depth RMS (m) at depth `z` (m) for focal length `fx` (pixels).
    pub fn rms_m(&self, z: f32, fx: f32) -> f32 {
        z * z * self.subpixel / (fx * self.baseline_m) * self.extra_factor
    }

    /// Min-Z (m) for focal length `fx`.
    pub fn min_z(&self, fx: f32) -> f32 {
        self.min_z_m.unwrap_or(fx * self.baseline_m / 126.0)
    }
}

/// splitmix64's finaliser: a bijective 64-bit hash.
#[inline]
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Per-row scratch of [`apply`]: each pixel's dropout uniform, standard normal and depth-edge
/// flag, allocated once for an image width (by the renderer) so that frames allocate nothing.
#[derive(Debug, Clone)]
pub struct NoiseRows {
    uniform: Vec<f32>,
    normal: Vec<f32>,
    edge: Vec<u32>,
}

impl NoiseRows {
    /// Room for rows of `width` pixels.
    pub fn new(width: usize) -> Self {
        Self { uniform: vec![0.0; width], normal: vec![0.0; width], edge: vec![0; width] }
    }
}

/// Turns `frame` into Z16 depth in `out` (0 = no depth) and counts the outcomes in `report`
/// (if given).
///
/// Row by row, in three passes that give what one pass per pixel would, bit for bit: the hash
/// of every pixel (scalar: 64-bit multiplies), the depth-edge flags, then the sensor model as
/// branch-free selects (the compiler vectorises the last two).
///
/// # Panics
/// If `rows` was made for a narrower image than `frame`.
pub fn apply(
    cfg: &NoiseConfig,
    fx: f32,
    frame: &Frame,
    seed: u64,
    out: &mut [u16],
    report: Option<&mut RenderReport>,
    rows: &mut NoiseRows,
) {
    let (w, h) = (frame.width, frame.height);
    assert!(rows.edge.len() >= w, "noise rows for width {} < {w}", rows.edge.len());
    let key = mix(seed ^ 0x5EED_DE97_u64);
    let graze_span = (cfg.grazing_cos_start - cfg.grazing_cos_end).max(f32::EPSILON);
    // Per-pixel divisions become multiplications by these (a few ulp of difference, far below
    // the noise and the 1 mm step).
    let p = Params {
        edge_drop: cfg.edge_drop,
        graze_start: cfg.grazing_cos_start,
        inv_graze: 1.0 / graze_span,
        dropout: cfg.dropout,
        rms_per_z2: cfg.rms_m(1.0, fx),
        min_mm: cfg.min_z(fx) / DEPTH_UNIT_M,
        max_mm: cfg.max_z_m / DEPTH_UNIT_M,
    };
    let table = normal_table();
    let (z, cos) = (&frame.z[..w * h], &frame.cos[..w * h]);
    let out = &mut out[..w * h];
    let (uniform, normal, edge) = (&mut rows.uniform[..w], &mut rows.normal[..w], &mut rows.edge[..w]);
    let mut counts = Counts::default();
    for y in 0..h {
        let row = y * w;
        let zr = &z[row..row + w];
        hashes(key, row, table, uniform, normal);
        if cfg.edge_drop > 0.0 {
            let up = (y > 0).then(|| &z[row - w..row]);
            let down = (y + 1 < h).then(|| &z[row + w..row + 2 * w]);
            edges(zr, up, down, cfg.edge_jump_m, edge);
        } else {
            edge.fill(0);
        }
        let px = PixelRow { z: zr, cos: &cos[row..row + w], uniform, normal, edge };
        match report {
            Some(_) => sensor_row::<true>(&p, &px, &mut out[row..row + w], &mut counts),
            None => sensor_row::<false>(&p, &px, &mut out[row..row + w], &mut counts),
        }
    }
    let Some(report) = report else { return };
    report.valid_pixels += counts.valid;
    report.no_surface += counts.none;
    report.dropped_edge += counts.edge;
    report.dropped_grazing += counts.grazing;
    report.dropped_iid += counts.iid;
    report.too_close += counts.close;
    report.too_far += counts.far;
}

/// Each pixel's random draws from one 64-bit hash, mix(key ^ pixel index): its low 24 bits give
/// the dropout uniform, its high 24 bits the normal (independent bits of a good hash).
fn hashes(key: u64, row: usize, table: &[f32; TABLE + 1], uniform: &mut [f32], normal: &mut [f32]) {
    for (x, (u, n)) in uniform.iter_mut().zip(normal.iter_mut()).enumerate() {
        let bits = mix(key ^ (row + x) as u64);
        *u = (bits as u32 & 0xFF_FFFF) as i32 as f32 * (1.0 / (1u32 << 24) as f32);
        *n = standard_normal(table, bits);
    }
}

/// Depth-edge flags of one row: a 4-neighbour whose depth differs by more than `jump_m`
/// (inf − finite = inf: a neighbour without a surface counts).
fn edges(zr: &[f32], up: Option<&[f32]>, down: Option<&[f32]>, jump_m: f32, edge: &mut [u32]) {
    let jump = |zj: f32, zi: f32| ((zj - zi).abs() > jump_m) as u32;
    let w = zr.len();
    edge.fill(0);
    if w >= 2 {
        edge[0] = jump(zr[1], zr[0]);
        edge[w - 1] = jump(zr[w - 2], zr[w - 1]);
        let inner = edge[1..w - 1].iter_mut().zip(&zr[..w - 2]).zip(&zr[1..w - 1]).zip(&zr[2..]);
        for (((e, &l), &c), &r) in inner {
            *e = jump(l, c) | jump(r, c);
        }
    }
    for other in [up, down].into_iter().flatten() {
        for ((e, &o), &c) in edge.iter_mut().zip(other).zip(zr) {
            *e |= jump(o, c);
        }
    }
}

/// Entries of the inverse normal CDF table (plus one for interpolation).
const TABLE: usize = 4096;

/// Φ⁻¹ at TABLE + 1 evenly spaced probabilities (the ends at ½/TABLE from 0 and 1), computed
/// once by Acklam's rational approximation (relative error < 1.2e-9).
fn normal_table() -> &'static [f32; TABLE + 1] {
    static T: std::sync::OnceLock<Box<[f32; TABLE + 1]>> = std::sync::OnceLock::new();
    T.get_or_init(|| {
        let mut t = Box::new([0f32; TABLE + 1]);
        for (i, v) in t.iter_mut().enumerate() {
            let p = (i as f64 + 0.5) / (TABLE as f64 + 1.0);
            *v = inverse_normal_cdf(p) as f32;
        }
        t
    })
}

/// A standard normal draw from 64 random bits: the table interpolated linearly (the
/// distribution is exact to < 1e-3 σ inside ±3.4 σ and clipped beyond: the variance is
/// 0.997 of the ideal, which the noise tests bound at 10 %).
///
/// The position in the table is the top 24 bits m times TABLE / 2^24 = 2^-12 (exact in f32):
/// its integer part is m >> 12 and its fraction (m & 0xFFF) · 2^-12, both exact, so integer
/// shifts give them without a float-to-int conversion.
#[inline]
fn standard_normal(t: &[f32; TABLE + 1], bits: u64) -> f32 {
    const _: () = assert!(TABLE == 1 << 12, "the shifts below assume a 2^12-entry table");
    let i = (bits >> 52) as usize; // < 4096 = TABLE
    let f = ((bits >> 40) as u32 & 0xFFF) as i32 as f32 * (1.0 / TABLE as f32);
    t[i] + f * (t[i + 1] - t[i])
}

/// Acklam's rational approximation of the inverse standard normal CDF.
fn inverse_normal_cdf(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.38357751867269e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [7.784695709041462e-3, 3.224671290700398e-1, 2.445134137142996, 3.754408661907416];
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

#[cfg(test)]
#[path = "noise_tests.rs"]
mod tests;
