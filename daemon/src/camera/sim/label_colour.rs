//! The simulated camera's colour image: the part labels painted in a fixed code, so that an
//! external segmenter process can be tested end to end without a neural network (the test's
//! stand-in reads the parts back from the colour, adds label noise and answers with a mask).
//!
//! Code: background (−1) = (0, 0, 0); part `k` (0..=23) = (10·k + 10, 200, 245 − 10·k).

/// The colour of part id `id`.
pub fn label_colour(id: i8) -> [u8; 3] {
    if (0..=23).contains(&id) {
        let k = id as u8;
        [10 * k + 10, 200, 245 - 10 * k]
    } else {
        [0, 0, 0]
    }
}

/// Paints `labels` into `rgb` (3 bytes a pixel); stops at the shorter.
pub fn paint(labels: &[i8], rgb: &mut [u8]) {
    for (l, px) in labels.iter().zip(rgb.chunks_exact_mut(3)) {
        px.copy_from_slice(&label_colour(*l));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_part_has_its_own_colour_and_background_is_black() {
        let mut seen: Vec<[u8; 3]> = (0..=23).map(label_colour).collect();
        seen.dedup();
        assert_eq!(seen.len(), 24);
        assert_eq!(label_colour(-1), [0, 0, 0]);
        assert_eq!(label_colour(13), [140, 200, 115]);
        let mut rgb = [9u8; 6];
        paint(&[13, -1], &mut rgb);
        assert_eq!(rgb, [140, 200, 115, 0, 0, 0]);
    }
}
