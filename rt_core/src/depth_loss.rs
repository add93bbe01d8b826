//! Depth lost over the back: of the pixels the segmenter labels as the back (inside the ROI,
//! after the robot self-filter took its own arm out), the share for which the camera returned
//! no depth, and the limit above which the frame cannot be tracked.
//!
//! Why a gate of its own: the D435 reports "no data" as depth 0, and every stage after the
//! extraction forgives it. Q simply lacks those points, so Eq. (2)'s N_K / N_Q stays high on
//! the remnant; the visibility-aware fitness ([`crate::visibility`]) does not expect a model
//! point where the mask has no depth (that is how it forgives the self-filtered arm), so it
//! falls only through its floor, once less than a tenth of P is matched. A back of which most
//! returns no data leaves ICP a strip of its outline: measured on the fault campaign's depth
//! holes (90–100 % of the back's box per side), the remnant kept a visible fitness of 0.44–0.50
//! (no trip) with 0.87–0.89 of the back's pixels without depth, and with 0.99 of them gone ICP
//! slid 5 cm on 47 points, named pose_jump. The share is counted on the frame's own pixels, so
//! no pose (right or wrong) can hide it, and before the fit can slide.
//!
//! The limit, [`NO_DEPTH_SHARE_MAX`] = 0.5 ("most of the back"), comes from what a healthy
//! frame loses, not from runs:
//! * the D435 itself: on a matte surface at 1 m nearly every pixel has depth; what it misses
//!   are flying pixels at the silhouette and specular spots (the simulator's sensor model
//!   drops 1–5 % of the back's pixels, measured over the campaign's clean strokes);
//! * the robot's own arm: its pixels are labelled self-filtered and are not counted. Its stereo
//!   shadow (back visible to one imager, hidden from the other by the arm) is counted: a band
//!   f·B·(1/z_arm − 1/z_back) pixels wide beside an arm f·2r/z_arm pixels wide, i.e. at most
//!   B(1 − z_arm/z_back)/(2r) < 0.56 of the arm's own width (B = 50 mm, forearm r = 45 mm),
//!   and near 0.05 where the arm meets the back (z_arm/z_back ≈ 0.9). Even the bound stays
//!   under half of the uncovered back while the arm covers less than 47 % of it
//!   (0.56·A < 0.5·(1 − A)).
//!
//! Frames without labels give 0 (no back to count on: the ROI's no-depth pixels are mostly
//! background beyond range); so does a frame with no back pixel at all (nothing to judge; the
//! fitness gate sees the empty cloud).

use crate::Real;
use crate::extract::ExtractReport;

/// Highest acceptable [`no_depth_share`]: above it most of the back returned no depth (see the
/// module doc for where 0.5 comes from).
pub const NO_DEPTH_SHARE_MAX: Real = 0.5;

/// The share of the back's pixels (label in the mask's set, inside the ROI) without depth:
/// no_depth / (no_depth + out of range + non-finite + kept + truncated), 0 when the frame had no
/// label image or no such pixel. The self-filtered arm is not among them (its label is not the
/// back's).
pub fn no_depth_share(e: &ExtractReport) -> Real {
    let back = e.no_depth + e.out_of_range + e.non_finite + e.kept + e.truncated;
    if !e.label_mask_applied || back == 0 {
        return 0.0;
    }
    e.no_depth as Real / back as Real
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{Distortion, Intrinsics};
    use crate::cloud::PointCloud;
    use crate::extract::{DepthFrame, ExtractConfig, Extractor, SELF_FILTERED, TORSO_BACK};

    const W: usize = 40;
    const H: usize = 30;

    /// A synthetic frame: the back labelled over the whole image at 1 m, the wall label (-1)
    /// on the first 5 columns.
    fn frame() -> (Vec<u16>, Vec<i8>) {
        let mut labels = vec![TORSO_BACK; W * H];
        for y in 0..H {
            for x in 0..5 {
                labels[y * W + x] = -1;
            }
        }
        (vec![1000; W * H], labels)
    }

    fn share(depth: &[u16], labels: Option<&[i8]>) -> Real {
        let intr = Intrinsics {
            width: W as u32,
            height: H as u32,
            fx: 40.0,
            fy: 40.0,
            ppx: 20.0,
            ppy: 15.0,
            model: Distortion::None,
            coeffs: [0.0; 5],
        };
        let mut ex = Extractor::new(&intr, &ExtractConfig::default()).unwrap();
        let mut out = PointCloud::with_capacity(W * H);
        no_depth_share(&ex.step(&DepthFrame { depth, labels }, &mut out).unwrap())
    }

    /// Sets depth 0 on the back's pixels of columns `x0..x1`, as the campaign's hole does.
    fn hole(depth: &mut [u16], x0: usize, x1: usize) {
        for y in 0..H {
            depth[y * W + x0..y * W + x1].fill(0);
        }
    }

    #[test]
    fn a_hole_over_most_of_the_back_is_counted_on_the_back_alone() {
        let (mut depth, labels) = frame();
        assert_eq!(share(&depth, Some(&labels)), 0.0);
        // 28 of the back's 35 columns without depth: 0.8, above the limit.
        hole(&mut depth, 5, 33);
        let s = share(&depth, Some(&labels));
        assert!((s - 0.8).abs() < 1e-12 && s > NO_DEPTH_SHARE_MAX, "{s}");
        // No depth off the back (the wall's columns) counts for nothing.
        let (mut depth, labels) = frame();
        hole(&mut depth, 0, 5);
        assert_eq!(share(&depth, Some(&labels)), 0.0);
    }

    #[test]
    fn the_self_filtered_arm_is_not_lost_depth() {
        // The arm taken out over 30 of the back's 35 columns (depth 0, label self-filtered),
        // a 1-column stereo shadow beside it: 1 of the 5 columns left, 0.2.
        let (mut depth, mut labels) = frame();
        hole(&mut depth, 5, 36);
        for y in 0..H {
            labels[y * W + 5..y * W + 35].fill(SELF_FILTERED);
        }
        let s = share(&depth, Some(&labels));
        assert!((s - 0.2).abs() < 1e-12 && s <= NO_DEPTH_SHARE_MAX, "{s}");
    }

    #[test]
    fn no_labels_or_no_back_gives_zero() {
        let (mut depth, mut labels) = frame();
        hole(&mut depth, 5, 40);
        assert_eq!(share(&depth, None), 0.0, "no label image");
        labels.fill(-1);
        assert_eq!(share(&depth, Some(&labels)), 0.0, "no back pixel");
    }
}
