//! The depth noise the `object_in_front` share is judged against, measured on the first tracked
//! frames of a model.
//!
//! A point of the current frame that lands on the model's support has a depth residual
//! dz = z − D (its depth in the model frame minus the model frame's depth there). On a healthy
//! back dz is the difference of two D435 depths: zero mean, σ_dz(z) = ε·z² (Intel's stereo RMS
//! grows with z², and the two frames' noise adds: ε = √2 · subpixel / (f · baseline) · the
//! surface's extra factor). A towel d in front of the back adds points at dz ≈ −d. A fixed
//! margin cannot serve both: at Intel's floor (σ_dz 5.4 mm at 1 m) a 5 cm margin lets a towel
//! 3–5 cm in front pass as the back; on a 3× noisier surface at 1.5 m (σ_dz 36 mm) a 2 cm margin
//! puts 29 % of a healthy back in front.
//!
//! So ε is measured, not assumed: over the model's first [`CALIBRATION_FRAMES`] frames
//! (the robot at home, before any stroke) the median of |dz|/z² of every point on the support
//! with a model depth gives ε̂ = 1.4826 · median (the MAD's Gaussian scale; the median ignores
//! the edges' and the self-filter's outliers). From then on a point counts in front beyond
//! m(z) = max(k · ε̂ · z², floor) (k = `model_support_front_sigmas`, floor =
//! `model_support_front_m`; at most [`MAX_MARGIN_M`]), and the share the noise alone is
//! expected to put there, Q(m / ε̂z²) per point (one-sided Gaussian tail), is taken off the
//! count: what is left is something in front of the back. The margin is not held to the
//! support's own `model_support_depth_m`: on a surface so noisy that 4σ exceeds it, an object
//! nearer than 4σ cannot be told from the noise, and a share counted inside it is the noise's
//! (measured: 3× Intel's floor at 1.5 m put 0.23 of a healthy back beyond a 5 cm margin, with
//! the expected 0.08 taken off). While calibrating, each frame is judged with the estimate
//! from every residual seen so far, its own included (the count makes two passes over a
//! calibration frame); before any residual, the margin is the support's
//! `model_support_depth_m` and nothing is taken off.

use crate::Real;

/// Frames (from the model's first tracked one) whose residuals calibrate ε̂: 0.5 s at 30 fps,
/// ~50 000 residuals at the default cap.
pub const CALIBRATION_FRAMES: u32 = 15;

/// Histogram bins of |dz|/z² (each 0.25 mm at 1 m; the last bin takes everything beyond 50 mm).
const BINS: usize = 200;
const BIN_WIDTH: f32 = 0.000_25;

/// The largest margin (m): 4σ of a surface 3× noisier than Intel's floor at 2 m.
pub const MAX_MARGIN_M: f32 = 0.3;

/// Gaussian scale of the median absolute deviation.
const MAD_SCALE: f32 = 1.4826;

/// The calibration's state and result; copied in and out with the tracker's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrontNoise {
    sigmas: f32,
    floor_m: f32,
    uncalibrated_m: f32,
    hist: [u32; BINS],
    /// This frame's residuals, merged into `hist` unless the frame is the model frame again.
    frame_hist: [u32; BINS],
    frame_n: u32,
    frame_zeros: u32,
    /// This frame was merged (it counts toward the calibration).
    frame_merged: bool,
    frames: u32,
    /// ε̂ (m per m²): σ of dz at 1 m. None until calibrated.
    coeff: Option<f32>,
    /// ε̂ from the residuals seen so far, while calibrating (None before the first).
    running: Option<f32>,
}

impl FrontNoise {
    /// Uncalibrated: margin `uncalibrated_m` until [`CALIBRATION_FRAMES`] frames were seen.
    pub fn new(sigmas: Real, floor_m: Real, uncalibrated_m: Real) -> Self {
        Self {
            sigmas: sigmas as f32,
            floor_m: floor_m as f32,
            uncalibrated_m: uncalibrated_m as f32,
            hist: [0; BINS],
            frame_hist: [0; BINS],
            frame_n: 0,
            frame_zeros: 0,
            frame_merged: false,
            frames: 0,
            coeff: None,
            running: None,
        }
    }

    /// ε̂ (σ of dz at 1 m, m), once calibrated.
    pub fn coeff(&self) -> Option<f32> {
        self.coeff
    }

    /// Still collecting residuals.
    #[inline]
    pub fn calibrating(&self) -> bool {
        self.coeff.is_none()
    }

    /// One residual dz (m) of a point at depth z (m) during calibration. Residuals beyond the
    /// support's own margin are left out: an object that arrives while calibrating must not
    /// widen the margin it is to be judged by (at 3× Intel's floor at 1.5 m, σ_dz 36 mm, the
    /// cut reads ε̂ ~18 % low: 3.3σ instead of 4, a healthy tail of 5e-4).
    #[inline]
    pub fn observe(&mut self, dz: f32, z: f32) {
        if self.coeff.is_some() || !(dz.is_finite() && z > 1e-3) || dz.abs() > self.uncalibrated_m {
            return;
        }
        let bin = (dz.abs() / (z * z) / BIN_WIDTH) as usize;
        self.frame_hist[bin.min(BINS - 1)] += 1;
        self.frame_n += 1;
        self.frame_zeros += u32::from(dz.abs() < 1e-6);
    }

    /// While calibrating, merges this frame's residuals and sets ε̂ from every residual so far
    /// (this frame's included): the count of a calibration frame is judged with it, from the
    /// first frame on. A frame most of whose residuals are exactly 0 is the model frame itself
    /// (the tracker is often handed the frame its model was built from first) or a frozen
    /// camera, not a measurement of the noise: it is left out (1 mm depth steps make exact
    /// zeros a few % of a real frame's residuals).
    pub fn update_running(&mut self) {
        if self.coeff.is_some() || self.frame_merged {
            return;
        }
        if self.frame_n > 0 && 2 * self.frame_zeros < self.frame_n {
            for (h, f) in self.hist.iter_mut().zip(&self.frame_hist) {
                *h += f;
            }
            self.frame_merged = true;
        }
        if self.hist.iter().any(|&c| c > 0) {
            self.running = Some(MAD_SCALE * median_of(&self.hist));
        }
    }

    /// Ends a frame; the last calibration frame fixes ε̂ (a frame left out, or with no
    /// residual, does not count toward the calibration).
    pub fn end_frame(&mut self) {
        if self.coeff.is_some() {
            return;
        }
        self.update_running();
        if self.frame_merged {
            self.frames += 1;
            if self.frames >= CALIBRATION_FRAMES {
                self.coeff = Some(MAD_SCALE * median_of(&self.hist));
            }
        }
        self.frame_hist = [0; BINS];
        (self.frame_n, self.frame_zeros, self.frame_merged) = (0, 0, false);
    }

    /// ε̂ as it stands: fixed once calibrated, else the running one.
    #[inline]
    fn current(&self) -> Option<f32> {
        self.coeff.or(self.running)
    }

    /// The margin (m) at depth z: beyond it a point is in front of the back.
    #[inline]
    pub fn margin_at(&self, z: f32) -> f32 {
        self.margin_and_tail(z).0
    }

    /// The probability that noise alone puts a healthy point at depth z beyond
    /// [`FrontNoise::margin_at`] in front (0 until calibrated).
    #[inline]
    pub fn tail_at(&self, z: f32) -> f32 {
        self.margin_and_tail(z).1
    }

    /// [`FrontNoise::margin_at`] and [`FrontNoise::tail_at`] at depth z, computed once (the
    /// front count needs both for every point).
    #[inline]
    pub fn margin_and_tail(&self, z: f32) -> (f32, f32) {
        match self.current() {
            Some(e) => {
                let m = (self.sigmas * e * z * z).max(self.floor_m).min(MAX_MARGIN_M);
                (m, if e > 0.0 { gaussian_tail(m / (e * z * z)) } else { 0.0 })
            }
            None => (self.uncalibrated_m, 0.0),
        }
    }
}

/// The bin-centre median of a histogram of |dz|/z² (m per m²).
fn median_of(hist: &[u32; BINS]) -> f32 {
    let total: u64 = hist.iter().map(|&c| u64::from(c)).sum();
    let mut seen = 0u64;
    for (i, &c) in hist.iter().enumerate() {
        seen += u64::from(c);
        if 2 * seen >= total {
            return (i as f32 + 0.5) * BIN_WIDTH;
        }
    }
    BINS as f32 * BIN_WIDTH
}

/// Q(x) = P(N(0,1) > x) = erfc(x/√2)/2 (std has no erfc; the `libm` crate's).
#[inline]
pub fn gaussian_tail(x: f32) -> f32 {
    0.5 * libm::erfcf(x * std::f32::consts::FRAC_1_SQRT_2)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic N(0, σ²) sample (Box–Muller over a fixed LCG).
    fn normals(n: usize, sigma: f32) -> Vec<f32> {
        let mut s = 12345u64;
        let mut u = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 40) as f32 + 0.5) / (1u64 << 24) as f32
        };
        (0..n).map(|_| sigma * (-2.0 * u().ln()).sqrt() * (std::f32::consts::TAU * u()).cos()).collect()
    }

    #[test]
    fn calibration_measures_the_noise_scale_and_scales_it_with_depth_squared() {
        let mut f = FrontNoise::new(4.0, 0.02, 0.05);
        assert_eq!(f.margin_at(1.0), 0.05, "the support's margin before any residual");
        assert_eq!(f.tail_at(1.0), 0.0);
        // σ_dz = 5.4 mm at 1 m (Intel's floor on two frames), points at 0.8 m: σ 3.46 mm.
        for frame in 0..CALIBRATION_FRAMES {
            assert!(f.calibrating(), "frame {frame}");
            for dz in normals(3000, 0.0054 * 0.64) {
                f.observe(dz, 0.8);
            }
            f.update_running();
            let m = f.margin_at(1.0);
            assert!((m - 4.0 * 0.0054).abs() < 0.0054 * 0.4, "frame {frame}: running margin {m}");
            f.end_frame();
        }
        let e = f.coeff().expect("calibrated");
        assert!((e - 0.0054).abs() < 0.0054 * 0.05, "ε̂ {e}");
        // 4σ at 1 m is 21.6 mm (above the 2 cm floor); at 0.7 m the floor holds; at 2 m, 4σ
        // is 86 mm, beyond the support's 5 cm; at 8 m the largest margin.
        assert!((f.margin_at(1.0) - 4.0 * e).abs() < 1e-6);
        assert_eq!(f.margin_at(0.7), 0.02);
        assert!((f.margin_at(2.0) - 16.0 * e).abs() < 1e-6);
        assert_eq!(f.margin_at(8.0), MAX_MARGIN_M);
        // The tail at 4σ is Q(4) = 3.2e-5; at the floor at 0.7 m it is Q(0.02 / (ε̂ 0.49)).
        assert!((f.tail_at(1.0) - 3.17e-5).abs() < 2e-6, "{}", f.tail_at(1.0));
        let q = gaussian_tail(0.02 / (e * 0.49));
        assert!((f.tail_at(0.7) - q).abs() < 1e-9);
    }

    #[test]
    fn outliers_do_not_move_the_median_and_empty_frames_do_not_count() {
        let mut f = FrontNoise::new(4.0, 0.02, 0.05);
        f.end_frame();
        f.end_frame();
        assert!(f.calibrating());
        for _ in 0..CALIBRATION_FRAMES {
            for dz in normals(1000, 0.01) {
                f.observe(dz, 1.0);
            }
            // 10 % gross outliers within the support's margin (edges, the self-filter's leaks),
            // others beyond it (left out), and garbage.
            for _ in 0..100 {
                f.observe(0.045, 1.0);
                f.observe(0.3, 1.0);
            }
            f.observe(f32::NAN, 1.0);
            f.observe(0.01, 0.0);
            f.end_frame();
        }
        let e = f.coeff().expect("calibrated");
        // The median of |N(0, 1 cm)| with 10 % beyond it reads ~13 % high, not 30× high.
        assert!(e > 0.0095 && e < 0.0125, "ε̂ {e}");
    }

    #[test]
    fn the_model_frame_tracked_again_does_not_calibrate() {
        let mut f = FrontNoise::new(4.0, 0.02, 0.05);
        // The model frame itself: every residual 0 (and a few 1 mm steps).
        for k in 0..3000 {
            f.observe(if k % 50 == 0 { 0.001 } else { 0.0 }, 1.0);
        }
        f.update_running();
        assert_eq!(f.margin_at(1.0), 0.05, "left out: no estimate yet");
        f.end_frame();
        // Real frames then calibrate it, as many as if it had not been there.
        for frame in 0..CALIBRATION_FRAMES {
            assert!(f.calibrating(), "frame {frame}");
            for dz in normals(3000, 0.0054) {
                f.observe(dz, 1.0);
            }
            f.end_frame();
        }
        let e = f.coeff().expect("calibrated");
        assert!((e - 0.0054).abs() < 0.0054 * 0.05, "ε̂ {e}");
    }

    #[test]
    fn the_gaussian_tail_is_erfc() {
        assert!((gaussian_tail(0.0) - 0.5).abs() < 1e-7);
        assert!((gaussian_tail(1.0) - 0.158_655_3).abs() < 1e-6);
        assert!((gaussian_tail(3.0) - 0.001_349_9).abs() < 1e-7);
        assert!((gaussian_tail(-1.0) - 0.841_344_7).abs() < 1e-6);
    }
}
