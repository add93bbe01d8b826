//! What the simulated colour camera sees of a surface: its albedo times the room's light.
//!
//! A care room is lit from the ceiling, mostly diffusely: brightness = albedo × (A + D·max(0,
//! n·l)) with l pointing up and back toward the camera (camera frame: y down, z forward). The
//! directional share makes a bow change the brightness of the back; a twist about the vertical
//! barely does, as under a ceiling light.

use rt_core::Real;

/// Share of the light that reaches every surface alike.
const AMBIENT: f32 = 0.6;
/// Share that comes from the ceiling light.
const DIFFUSE: f32 = 0.4;
/// Unit direction toward the light, camera frame (up and behind the camera).
const LIGHT: [Real; 3] = [0.0, -0.8, -0.6];

/// Shading of a surface whose unit normal `n` (camera frame) faces the camera.
#[inline]
pub fn shade(n: [Real; 3]) -> f32 {
    let d = n[0] * LIGHT[0] + n[1] * LIGHT[1] + n[2] * LIGHT[2];
    AMBIENT + DIFFUSE * d.max(0.0) as f32
}

/// Albedo of a primitive by its label: the person's arms and head are skin, anything else
/// (the robot's links and ball, a dropped object) is the robot's dark grey.
pub fn primitive_albedo(label: i8) -> f32 {
    if (0..=23).contains(&label) { 0.55 } else { 0.3 }
}

/// The colour image of a clean frame's brightness (`grey`, 0..1, rows of `width`; 0 where
/// nothing was hit): RGB8, the same value in each channel, plus the sensor's noise, σ =
/// [`COLOUR_NOISE`]. The noise is a 32-bit hash of the column plus a 32-bit offset drawn per
/// row from `seed` (so no two rows or frames share a run of values): deterministic,
/// allocation-free, and in 32-bit lanes so the loop vectorises (a whole 848×480 image a frame).
pub fn expose(grey: &[f32], width: usize, seed: u64, out: &mut [u8]) {
    // Sum of two uniforms on [0, 1) minus 1: triangular, σ = 1/√6 ≈ 0.408 of one unit.
    let scale = COLOUR_NOISE / 0.408 / 65_536.0;
    let rows = grey.chunks_exact(width.max(1)).zip(out.chunks_exact_mut(3 * width.max(1)));
    for (r, (row, px_row)) in rows.enumerate() {
        let offset = mix(seed ^ (r as u64).wrapping_mul(0xD1B5_4A32_D192_ED03)) as u32;
        for (x, (g, px)) in row.iter().zip(px_row.chunks_exact_mut(3)).enumerate() {
            let h = hash32((x as u32).wrapping_add(offset));
            let n = ((h >> 16) as f32 + (h & 0xFFFF) as f32 - 65_536.0) * scale;
            let v = trunc_u8((g + n).clamp(0.0, 1.0) * 255.0 + 0.5);
            px[0] = v;
            px[1] = v;
            px[2] = v;
        }
    }
}

/// `y as u8` for y in [0, 2^23) or NaN (0), as float arithmetic the loop vectorises (the
/// saturating float-to-u8 cast is one scalar conversion per pixel): RNE rounding by adding
/// 2^23 and subtracting it again (exact there), one down when that went up (the floor, which
/// the cast's truncation is for y ≥ 0), the integer read from the low mantissa bits of
/// k + 2^23. Only y below 256 gives what the cast gives; the exposure's y is in [0.5, 255.5].
#[inline(always)]
fn trunc_u8(y: f32) -> u8 {
    const TWO23: f32 = 8_388_608.0;
    let r = (y + TWO23) - TWO23;
    let k = r - (r > y) as u8 as f32;
    let b = ((k + TWO23).to_bits() & 0xFF) as u8;
    if y >= 0.0 { b } else { 0 }
}

/// A 32-bit integer hash (the finaliser of MurmurHash3).
#[inline(always)]
fn hash32(mut h: u32) -> u32 {
    h = h.wrapping_mul(0x9E37_79B1);
    h ^= h >> 16;
    h = h.wrapping_mul(0x85EB_CA6B);
    h ^= h >> 13;
    h = h.wrapping_mul(0xC2B2_AE35);
    h ^ (h >> 16)
}

/// Colour sensor noise σ (of full scale): about 2.5 of 255 grey levels in indoor light.
pub const COLOUR_NOISE: f32 = 0.01;

/// SplitMix64's finaliser: a well-mixed 64-bit hash.
#[inline]
pub fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_vectorisable_truncation_is_the_cast_over_the_exposure_range() {
        // Every integer and half-integer, their neighbours a few ulp either side, NaN.
        let mut ys = vec![f32::NAN, 0.0, -0.0];
        for k in 0..=511 {
            let y = 0.5 * k as f32;
            let mut lo = y;
            let mut hi = y;
            for _ in 0..3 {
                lo = lo.next_down();
                hi = hi.next_up();
                ys.extend([lo, hi]);
            }
            ys.push(y);
        }
        // And a sweep of the range in steps that are not multiples of its spacing.
        ys.extend((0..1_000_000).map(|i| i as f32 * 0.000_255_5 + 0.5));
        for y in ys.into_iter().filter(|y| y.is_nan() || (0.0..=255.5).contains(y)) {
            assert_eq!(trunc_u8(y), y as u8, "{y}");
        }
    }

    #[test]
    fn the_ceiling_light_brightens_surfaces_facing_up_and_noise_is_small_and_centred() {
        let facing = shade([0.0, 0.0, -1.0]);
        let up = shade([0.0, -0.6, -0.8]);
        let down = shade([0.0, 0.6, -0.8]);
        assert!(up > facing && facing > down && down >= AMBIENT, "{up} {facing} {down}");
        // Turning about the vertical (the twist) changes the shading less than bowing.
        let twisted = shade([0.34, 0.0, -0.94]);
        assert!((facing - twisted).abs() < (facing - up).abs());
        let grey = vec![0.5f32; 20_000];
        let mut rgb = vec![0u8; 60_000];
        expose(&grey, 200, 7, &mut rgb);
        let vals: Vec<f64> = rgb.chunks(3).map(|p| p[0] as f64 / 255.0).collect();
        let mean = vals.iter().sum::<f64>() / vals.len() as f64;
        let sd = (vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / vals.len() as f64).sqrt();
        assert!((mean - 0.5).abs() < 0.002, "{mean}");
        assert!((sd - COLOUR_NOISE as f64).abs() < 0.002, "{sd}");
        assert!(rgb.chunks(3).all(|p| p[0] == p[1] && p[1] == p[2]));
        let mut again = vec![0u8; 60_000];
        expose(&grey, 200, 7, &mut again);
        assert_eq!(rgb, again);
    }
}
