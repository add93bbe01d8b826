//! The shifted-line row pass against the sliding count it replaces, bit for bit.

use super::*;

/// Row pass by a sliding count over the clipped window (the reference): bit 0 in, bit 1 out.
fn sliding_rows(m: &mut [u8], w: usize, r: usize, any: bool) {
    for line in m.chunks_exact_mut(w) {
        let mut count = line[..r.min(w)].iter().filter(|&&b| b & 1 != 0).count() as u32;
        for p in 0..w {
            if p + r < w {
                count += (line[p + r] & 1) as u32;
            }
            if p > r {
                count -= (line[p - r - 1] & 1) as u32;
            }
            let span = ((p + r).min(w - 1) + 1 - p.saturating_sub(r)) as u32;
            line[p] = if hit(count, span, any) { line[p] | 2 } else { line[p] & !2 };
        }
    }
}

#[test]
fn row_pass_matches_the_sliding_count() {
    let mut rng = SplitMix64::new(9);
    for (w, h) in [(1, 3), (2, 2), (7, 5), (64, 9), (848, 4)] {
        for r in [1, 2, 3, 7, 20, 100] {
            for any in [true, false] {
                // Blocky masks (runs of ones and zeros) and salt-and-pepper ones.
                let density = rng.uniform();
                let mask: Vec<u8> = (0..w * h).map(|_| (rng.uniform() < density) as u8).collect();
                let (mut a, mut b) = (mask.clone(), mask);
                sliding_rows(&mut a, w, r, any);
                window_rows(&mut b, &mut vec![0; w], r, any);
                assert_eq!(a, b, "w {w} h {h} r {r} any {any}");
            }
        }
    }
}
