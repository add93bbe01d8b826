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

/// Applies the label noise in place; `scratch` holds `labels.len() + w` bytes and `counts` `w`
/// entries.
pub fn apply(
    cfg: &LabelNoiseConfig,
    w: usize,
    seed: u64,
    labels: &mut [i8],
    scratch: &mut [u8],
    counts: &mut [u32],
) {
    let h = labels.len() / w.max(1);
    let k = cfg.torso_grow_px.clamp(-100, 100);
    if k != 0 && w > 0 && h > 0 {
        let (r, grow) = (k.unsigned_abs() as usize, k > 0);
        let (scratch, row) = scratch.split_at_mut(w * h);
        for (s, l) in scratch.iter_mut().zip(labels.iter()) {
            *s = (*l == TORSO_BACK) as u8;
        }
        // Separable min/max filter: rows into the high bit, then columns back into bit 0.
        window_rows(scratch, &mut row[..w], r, grow);
        window_cols(scratch, w, h, r, grow, counts);
        for (l, s) in labels.iter_mut().zip(scratch.iter()) {
            let inside = *s & 1 == 1;
            // A select (every label rewritten, most with itself), which vectorises.
            *l = if grow && inside {
                TORSO_BACK
            } else if !grow && !inside && *l == TORSO_BACK {
                -1
            } else {
                *l
            };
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

/// Whether a window of `span` pixels holding `count` set ones passes the any/all filter.
#[inline]
fn hit(count: u32, span: u32, any: bool) -> bool {
    if any { count > 0 } else { count == span }
}

/// Row pass of the any/all filter of half-width `r` (window clipped at the image border): reads
/// bit 0 (0/1 bytes), writes bit 1. Each line is copied to `row` (one line long) and combined
/// with itself shifted by 1..=r either way (a pixel beyond the border is not in its window),
/// loops that vectorise; what a sliding count over the window gives.
fn window_rows(m: &mut [u8], row: &mut [u8], r: usize, any: bool) {
    let w = row.len();
    for line in m.chunks_exact_mut(w) {
        row.copy_from_slice(line);
        for (px, &b) in line.iter_mut().zip(row.iter()) {
            *px = b * 3; // bit 1 = bit 0: the pixel itself
        }
        for o in 1..=r.min(w - 1) {
            let (ahead, behind) = (&row[o..], &row[..w - o]);
            if any {
                line[..w - o].iter_mut().zip(ahead).for_each(|(px, &b)| *px |= b << 1);
                line[o..].iter_mut().zip(behind).for_each(|(px, &b)| *px |= b << 1);
            } else {
                line[..w - o].iter_mut().zip(ahead).for_each(|(px, &b)| *px &= 1 | (b << 1));
                line[o..].iter_mut().zip(behind).for_each(|(px, &b)| *px &= 1 | (b << 1));
            }
        }
    }
}

/// Column pass of the same filter, swept row by row with one running count per column (so the
/// image is read contiguously): reads bit 1, writes bit 0. `counts` holds at least `w` entries.
fn window_cols(m: &mut [u8], w: usize, h: usize, r: usize, any: bool, counts: &mut [u32]) {
    let counts = &mut counts[..w];
    counts.fill(0);
    for row in m[..r.min(h) * w].chunks_exact(w) {
        for (c, &b) in counts.iter_mut().zip(row) {
            *c += ((b >> 1) & 1) as u32;
        }
    }
    for p in 0..h {
        if p + r < h {
            let add = &m[(p + r) * w..(p + r + 1) * w];
            for (c, &b) in counts.iter_mut().zip(add) {
                *c += ((b >> 1) & 1) as u32;
            }
        }
        if p > r {
            let sub = &m[(p - r - 1) * w..(p - r) * w];
            for (c, &b) in counts.iter_mut().zip(sub) {
                *c -= ((b >> 1) & 1) as u32;
            }
        }
        let span = ((p + r).min(h - 1) + 1 - p.saturating_sub(r)) as u32;
        for (px, &c) in m[p * w..(p + 1) * w].iter_mut().zip(counts.iter()) {
            *px = if hit(c, span, any) { *px | 1 } else { *px & !1 };
        }
    }
}

/// Pixel counts per label value (index id + 1); ids outside −1..=23 are not counted.
pub fn count(labels: &[i8], out: &mut [u32; LABEL_SLOTS]) {
    // Four interleaved histograms over all 256 byte values (index id + 1, wrapping), so runs of
    // one label do not serialise on a single counter.
    let mut hist = [[0u32; 256]; 4];
    let mut quads = labels.chunks_exact(4);
    for q in &mut quads {
        for (hh, &l) in hist.iter_mut().zip(q) {
            hh[(l as u8).wrapping_add(1) as usize] += 1;
        }
    }
    for &l in quads.remainder() {
        hist[0][(l as u8).wrapping_add(1) as usize] += 1;
    }
    for (k, o) in out.iter_mut().enumerate() {
        *o = hist.iter().map(|hh| hh[k]).sum();
    }
}

#[cfg(test)]
#[path = "labels_tests.rs"]
mod tests;
