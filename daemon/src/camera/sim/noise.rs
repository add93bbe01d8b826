//! The D435 sensor model applied to the clean z-buffer: Intel's stereo RMS noise
//! (RMS = z² × subpixel / (f × baseline)), 1 mm quantisation and the invalid pixels a real
//! unit produces (i.i.d. dropouts, grazing incidence, depth edges, Min-Z, max range).
//!
//! Random draws are counter-based: each pair of pixels gets its own generator keyed by
//! (frame seed, pair index), so a pixel's noise does not depend on what the rest of the image
//! shows (adding an occluder changes only the pixels it covers) and the same seed gives the
//! same image bit for bit.

use super::raster::Frame;
use super::render::RenderReport;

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

/// Uniform in [0, 1) from 53 bits.
#[inline]
fn unit(bits: u64) -> f64 {
    (bits >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Turns `frame` into Z16 depth in `out` (0 = no depth) and counts the outcomes in `report`.
pub fn apply(
    cfg: &NoiseConfig,
    fx: f32,
    frame: &Frame,
    seed: u64,
    out: &mut [u16],
    report: &mut RenderReport,
) {
    let (w, h) = (frame.width, frame.height);
    let key = mix(seed ^ 0x5EED_DE97_u64);
    let (min_mm, max_mm) = (cfg.min_z(fx) / DEPTH_UNIT_M, cfg.max_z_m / DEPTH_UNIT_M);
    let graze_span = (cfg.grazing_cos_start - cfg.grazing_cos_end).max(f32::EPSILON);
    let (z, cos) = (&frame.z[..w * h], &frame.cos[..w * h]);
    let out = &mut out[..w * h];
    let edge_jump = cfg.edge_jump_m;
    // Each pair of pixels (2m, 2m + 1) has its own generator k, giving four 64-bit draws
    // mix(k ^ 0..=3): one uniform per pixel, then two normals per pair from one Box–Muller.
    let (mut k, mut normals) = (0u64, None);
    for y in 0..h {
        let row = y * w;
        for x in 0..w {
            let i = row + x;
            let s = i & 1;
            if s == 0 {
                (k, normals) = (mix(key ^ (i >> 1) as u64), None);
            }
            out[i] = 0;
            let zi = z[i];
            if !zi.is_finite() {
                report.no_surface += 1;
                continue;
            }
            // One uniform decides every dropout kind in turn (edge, grazing, i.i.d.).
            let mut u = unit(mix(k ^ s as u64)) as f32;
            let p_edge = if cfg.edge_drop > 0.0 {
                let jump = |j: usize| (z[j] - zi).abs() > edge_jump; // inf - finite = inf
                let edge = (x > 0 && jump(i - 1))
                    || (x + 1 < w && jump(i + 1))
                    || (y > 0 && jump(i - w))
                    || (y + 1 < h && jump(i + w));
                if edge { cfg.edge_drop } else { 0.0 }
            } else {
                0.0
            };
            if u < p_edge {
                report.dropped_edge += 1;
                continue;
            }
            if p_edge > 0.0 {
                u = (u - p_edge) / (1.0 - p_edge); // (u − 0) / 1 = u exactly, so skip it otherwise
            }
            let p_graze = ((cfg.grazing_cos_start - cos[i]) / graze_span).clamp(0.0, 1.0);
            if u < p_graze {
                report.dropped_grazing += 1;
                continue;
            }
            if p_graze > 0.0 {
                u = (u - p_graze) / (1.0 - p_graze);
            }
            if u < cfg.dropout {
                report.dropped_iid += 1;
                continue;
            }
            let (n0, n1) = *normals.get_or_insert_with(|| {
                let r = (-2.0 * ((1.0 - unit(mix(k ^ 2))) as f32).ln()).sqrt();
                let (sn, cs) = (std::f32::consts::TAU * unit(mix(k ^ 3)) as f32).sin_cos();
                (r * cs, r * sn)
            });
            let n = if s == 0 { n0 } else { n1 };
            let mm = round_mm((zi + n * cfg.rms_m(zi, fx)) / DEPTH_UNIT_M);
            if mm < min_mm {
                report.too_close += 1;
            } else if mm > max_mm || mm > u16::MAX as f32 {
                report.too_far += 1;
            } else {
                out[i] = mm as u16;
                report.valid_pixels += 1;
            }
        }
    }
}

/// `x.round()` (half away from zero) without libm's `roundf`, which the baseline x86-64 target
/// cannot inline; bit-identical for every input.
#[inline]
fn round_mm(x: f32) -> f32 {
    // |x| < 2^23: truncation and the fraction x − trunc(x) are exact. Beyond, x is an integer
    // (or inf/NaN) already.
    if x.is_nan() || x.abs() >= 8_388_608.0 {
        return x;
    }
    let t = x as i32 as f32;
    let f = x - t;
    // Branch-free: the fraction is random, a branch on it would mispredict half the time.
    t + (f >= 0.5) as u8 as f32 - (f <= -0.5) as u8 as f32
}
