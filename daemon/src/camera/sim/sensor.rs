//! The per-pixel part of the D435 sensor model ([`super::noise`]): one image row's dropouts,
//! noise and quantisation, as branch-free selects so that the compiler vectorises the loop.

use super::noise::DEPTH_UNIT_M;

/// Per-frame constants of the model ([`super::noise::apply`] derives them from the config).
pub struct Params {
    /// Dropout probability of a depth-edge pixel.
    pub edge_drop: f32,
    /// Incidence |cos| below which grazing dropouts start.
    pub graze_start: f32,
    /// 1 / (start − end) of the grazing ramp.
    pub inv_graze: f32,
    /// i.i.d. dropout probability.
    pub dropout: f32,
    /// Depth RMS (m) per z² (m²).
    pub rms_per_z2: f32,
    /// Min-Z in depth units.
    pub min_mm: f32,
    /// Max range in depth units.
    pub max_mm: f32,
}

/// Outcome counts (the [`super::RenderReport`] fields of the same names).
#[derive(Default)]
pub struct Counts {
    /// Pixels with a depth value.
    pub valid: u32,
    /// No surface.
    pub none: u32,
    /// Dropped at a depth edge.
    pub edge: u32,
    /// Dropped at grazing incidence.
    pub grazing: u32,
    /// Dropped i.i.d.
    pub iid: u32,
    /// Nearer than Min-Z.
    pub close: u32,
    /// Beyond the max range.
    pub far: u32,
}

/// One row's clean depth (m), incidence, random draws and depth-edge flags.
pub struct PixelRow<'a> {
    /// Clean depth (m); not finite = no surface.
    pub z: &'a [f32],
    /// Incidence |cos|.
    pub cos: &'a [f32],
    /// Dropout uniform in [0, 1).
    pub uniform: &'a [f32],
    /// Standard normal.
    pub normal: &'a [f32],
    /// 1 on a depth edge, else 0.
    pub edge: &'a [u32],
}

/// The sensor model over one row, into `out` (Z16, 0 = no depth). Per pixel, in turn: no
/// surface; one uniform decides every dropout kind (edge, then grazing, then i.i.d., rescaled
/// to [0, 1) after each kind it survives); the noisy depth rounded to 1 mm, too close or too
/// far; else valid. The outcomes are counted into `counts` if `COUNT`.
pub fn sensor_row<const COUNT: bool>(p: &Params, px: &PixelRow, out: &mut [u16], counts: &mut Counts) {
    let n = out.len();
    let (z, cos, uni, nrm) = (&px.z[..n], &px.cos[..n], &px.uniform[..n], &px.normal[..n]);
    let edge = &px.edge[..n];
    let mut c = [0u32; 7];
    for i in 0..n {
        let zi = z[i];
        let surface = zi.abs() < f32::INFINITY; // is_finite, as a comparison that vectorises
        let u = uni[i];
        let p_edge = if edge[i] != 0 { p.edge_drop } else { 0.0 };
        let edge_drop = u < p_edge;
        // (u − 0) / 1 = u exactly, so the rescaling is skipped without a dropout probability.
        let u = if p_edge > 0.0 { (u - p_edge) / (1.0 - p_edge) } else { u };
        let p_graze = ((p.graze_start - cos[i]) * p.inv_graze).clamp(0.0, 1.0);
        let graze_drop = u < p_graze;
        let u = if p_graze > 0.0 { (u - p_graze) / (1.0 - p_graze) } else { u };
        let iid_drop = u < p.dropout;
        let mm = round_mm((zi + nrm[i] * (p.rms_per_z2 * zi * zi)) * (1.0 / DEPTH_UNIT_M));
        let close = mm < p.min_mm;
        let far = (mm > p.max_mm) | (mm > u16::MAX as f32);
        let kept = surface & !edge_drop & !graze_drop & !iid_drop;
        let valid = kept & !close & !far;
        out[i] = if valid { to_u16(mm) } else { 0 };
        if !COUNT {
            continue;
        }
        c[0] += valid as u32;
        c[1] += !surface as u32;
        c[2] += (surface & edge_drop) as u32;
        c[3] += (surface & !edge_drop & graze_drop) as u32;
        c[4] += (surface & !edge_drop & !graze_drop & iid_drop) as u32;
        c[5] += (kept & close) as u32;
        c[6] += (kept & !close & far) as u32;
    }
    counts.valid += c[0];
    counts.none += c[1];
    counts.edge += c[2];
    counts.grazing += c[3];
    counts.iid += c[4];
    counts.close += c[5];
    counts.far += c[6];
}

/// `mm as u16` for a valid depth (an integer in min_mm..=65535, or NaN) without a float-to-int
/// conversion, which does not vectorise on the baseline x86-64 target: an integer
/// 0 ≤ m < 2^23 plus 2^23 is exact and holds m in its low mantissa bits. Below 0 (or NaN) it
/// gives 0, as the saturating cast does.
#[inline]
pub fn to_u16(mm: f32) -> u16 {
    ((mm.max(0.0) + 8_388_608.0).to_bits() & 0xFFFF) as u16
}

/// `x.round()` (half away from zero) without libm's `roundf`, which the baseline x86-64 target
/// cannot inline, nor a float-to-int conversion: the value truncation-based rounding gives
/// for every input (+0 for −0.5 < x ≤ 0), branch-free.
#[inline]
pub fn round_mm(x: f32) -> f32 {
    const TWO23: f32 = 8_388_608.0;
    // |x| < 2^23: |x| + 2^23 lies in [2^23, 2^24), where the float spacing is 1, so the sum
    // rounds |x| to the nearest integer (ties to even) and the subtraction is exact; the
    // remainder (exact) tells a tie that went down, which rounds up instead.
    let a = x.abs();
    let even = (a + TWO23) - TWO23;
    let away = even + ((a - even) == 0.5) as u8 as f32;
    // 0 − away, not −away: a negative x that rounds to 0 gives +0.
    let r = if x < 0.0 { 0.0 - away } else { away };
    // Beyond 2^23, x is an integer (or inf/NaN) already.
    if x.is_nan() | (a >= TWO23) { x } else { r }
}
