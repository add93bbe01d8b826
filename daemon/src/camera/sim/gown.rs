//! The gown's print: a random pattern on the back's surface coordinates (u, v), so it moves
//! with the skin as the person breathes, bows and twists. It is what the colour image shows
//! of a twist that depth alone barely sees (the skin sliding along itself).
//!
//! Two octaves of value noise (a random value per lattice node, smoothstep-interpolated), at
//! [`COARSE_M`] and [`FINE_M`]: a small irregular print of blotches a centimetre or two
//! across, the contrast of a printed hospital gown, no repetition a tracker could slip by.

use super::shading::mix;
use rt_core::Real;

/// Lattice spacing of the coarse octave (m).
pub const COARSE_M: Real = 0.016;
/// Lattice spacing of the fine octave (m).
pub const FINE_M: Real = 0.007;
/// Mean albedo of the gown.
const MEAN: f32 = 0.5;
/// Peak deviation of the print from the mean albedo.
const CONTRAST: f32 = 0.3;

/// One gown's print.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GownPrint {
    seed: u64,
}

impl GownPrint {
    /// The print drawn from `seed` (the body's: every person wears another gown).
    pub fn new(seed: u64) -> Self {
        Self { seed: mix(seed ^ 0x6A09_E667_F3BC_C908) }
    }

    /// Albedo at (u, v) (metres on the surface), in [MEAN − CONTRAST, MEAN + CONTRAST].
    pub fn albedo(&self, u: Real, v: Real) -> f32 {
        let coarse = value_noise(self.seed, u / COARSE_M, v / COARSE_M);
        let fine = value_noise(self.seed ^ 0xBB67_AE85_84CA_A73B, u / FINE_M, v / FINE_M);
        MEAN + CONTRAST * (2.0 * (0.65 * coarse + 0.35 * fine) - 1.0)
    }
}

/// Value noise in [0, 1] at lattice coordinates (x, y).
fn value_noise(seed: u64, x: Real, y: Real) -> f32 {
    let (i, j) = (x.floor(), y.floor());
    let (fx, fy) = (smooth((x - i) as f32), smooth((y - j) as f32));
    let (i, j) = (i as i64, j as i64);
    let node = |a: i64, b: i64| {
        let h = mix(seed
            ^ (a as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (b as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F));
        (h >> 40) as f32 / 16_777_216.0
    };
    let top = node(i, j) + fx * (node(i + 1, j) - node(i, j));
    let bottom = node(i, j + 1) + fx * (node(i + 1, j + 1) - node(i, j + 1));
    top + fy * (bottom - top)
}

/// 3t² − 2t³: continuous slope across lattice cells.
#[inline]
fn smooth(t: f32) -> f32 {
    t * t * (3.0 - 2.0 * t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_print_is_seeded_bounded_continuous_and_varies_on_the_centimetre_scale() {
        let (a, b) = (GownPrint::new(1), GownPrint::new(2));
        let mut diff = 0.0f32;
        let mut vals = Vec::new();
        for k in 0..2_000 {
            let (u, v) = (-0.2 + 0.0002 * k as Real, 0.1 + 0.00013 * k as Real);
            let x = a.albedo(u, v);
            assert!((MEAN - CONTRAST..=MEAN + CONTRAST).contains(&x));
            assert_eq!(x, a.albedo(u, v));
            diff += (x - b.albedo(u, v)).abs();
            vals.push(x);
        }
        assert!(diff / 2_000.0 > 0.03, "two seeds give two gowns");
        // Continuous: 0.24 mm steps change it little; over 4 cm it spans much of its range.
        assert!(vals.windows(2).all(|w| (w[0] - w[1]).abs() < 0.03));
        let (lo, hi) = vals.iter().fold((1.0f32, 0.0f32), |(l, h), &x| (l.min(x), h.max(x)));
        assert!(hi - lo > 0.25, "{lo} {hi}");
    }
}
