//! Label noise standing in for an imperfect BodyPix: the torso_back region grown or shrunk by a
//! few pixels at its boundary, and a few stray discs of wrong labels per frame.
//!
//! Noise-free labels are the part id of the visible surface, aligned with the depth pixel for
//! pixel; a pixel that lost its depth keeps its label, since BodyPix segments the colour image.

use crate::synth::SplitMix64;
use rt_core::extract::TORSO_BACK;

/// Number of label values counted per frame: −1 (background) and BodyPix ids 0..=23.
pub const LABEL_SLOTS: usize = 25;

/// How wrong the simulated segmenter is. The default is a perfect segmenter.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LabelNoiseConfig {
    /// Pixels by which torso_back grows (> 0, taking over its neighbours) or shrinks (< 0,
    /// leaving background −1); square structuring element, |k| ≤ 100.
    pub torso_grow_px: i32,
    /// Stray discs per frame, each with a label drawn uniformly from −1..=23.
    pub blobs: u32,
    /// Disc radius range (pixels), drawn uniformly per disc.
    pub blob_radius_px: [f32; 2],
}

impl LabelNoiseConfig {
    /// A plausible imperfect segmenter: torso eroded by 2 px, three stray discs of 3–8 px.
    pub fn typical() -> Self {
        Self { torso_grow_px: -2, blobs: 3, blob_radius_px: [3.0, 8.0] }
    }
}

/// Applies the label noise in place; `scratch` holds `labels.len()` bytes.
pub fn apply(cfg: &LabelNoiseConfig, w: usize, seed: u64, labels: &mut [i8], scratch: &mut [u8]) {
    let h = labels.len() / w.max(1);
    let k = cfg.torso_grow_px.clamp(-100, 100);
    if k != 0 {
        let (r, grow) = (k.unsigned_abs() as usize, k > 0);
        for (s, l) in scratch.iter_mut().zip(labels.iter()) {
            *s = (*l == TORSO_BACK) as u8;
        }
        // Separable min/max filter: rows into the high bit, then columns back into bit 0.
        window(scratch, w, h, r, grow, true);
        window(scratch, w, h, r, grow, false);
        for (l, s) in labels.iter_mut().zip(scratch.iter()) {
            let inside = *s & 1 == 1;
            if grow && inside {
                *l = TORSO_BACK;
            } else if !grow && !inside && *l == TORSO_BACK {
                *l = -1;
            }
        }
    }
    if cfg.blobs == 0 || w == 0 || h == 0 {
        return;
    }
    let mut rng = SplitMix64::new(seed ^ 0x1ABE_15EE_D000_0001);
    for _ in 0..cfg.blobs {
        let (cx, cy) = (rng.range(0.0, w as f64), rng.range(0.0, h as f64));
        let r =
            rng.range(cfg.blob_radius_px[0] as f64, cfg.blob_radius_px[1].max(cfg.blob_radius_px[0]) as f64);
        let label = (rng.next_u64() % LABEL_SLOTS as u64) as i8 - 1;
        let (y0, y1) = (((cy - r).floor().max(0.0)) as usize, ((cy + r).ceil() as usize).min(h));
        let (x0, x1) = (((cx - r).floor().max(0.0)) as usize, ((cx + r).ceil() as usize).min(w));
        for y in y0..y1 {
            for x in x0..x1 {
                if (x as f64 - cx).powi(2) + (y as f64 - cy).powi(2) <= r * r {
                    labels[y * w + x] = label;
                }
            }
        }
    }
}

/// One pass of a sliding any/all filter of half-width `r` (window clipped at the image border).
/// Rows read bit 0 and write bit 1; columns read bit 1 and write bit 0.
fn window(m: &mut [u8], w: usize, h: usize, r: usize, any: bool, rows: bool) {
    let (lines, len) = if rows { (h, w) } else { (w, h) };
    let (rbit, wbit) = if rows { (1u8, 2u8) } else { (2u8, 1u8) };
    let idx = |line: usize, p: usize| if rows { line * w + p } else { p * w + line };
    for line in 0..lines {
        let mut count = (0..r.min(len)).filter(|&p| m[idx(line, p)] & rbit != 0).count();
        for p in 0..len {
            if p + r < len && m[idx(line, p + r)] & rbit != 0 {
                count += 1;
            }
            if p > r && m[idx(line, p - r - 1)] & rbit != 0 {
                count -= 1;
            }
            let span = (p + r).min(len - 1) + 1 - p.saturating_sub(r);
            let hit = if any { count > 0 } else { count == span };
            let i = idx(line, p);
            m[i] = if hit { m[i] | wbit } else { m[i] & !wbit };
        }
    }
}

/// Pixel counts per label value (index id + 1); ids outside −1..=23 are not counted.
pub fn count(labels: &[i8], out: &mut [u32; LABEL_SLOTS]) {
    out.fill(0);
    for &l in labels {
        if let Some(c) = out.get_mut((l as i32 + 1) as usize) {
            *c += 1;
        }
    }
}
