//! The back's outline in a depth frame: masked pixels next to a pixel the segmenter labels as
//! something else *behind or level with them* (the edge of the back against the room), as
//! points. Occlusion edges are left out: a neighbour with no depth (the self-filter's cleared
//! arm, a stereo shadow) or nearer than the back (an arm in front) is not where the back ends.
//!
//! Why: the back is smooth and curved across, so from depth alone a band of it barely shows a
//! turn about its own normal or a slide along itself (measured: the in-plane rotation of a
//! band 8 cm tall and 35 cm wide moves its points 0.16 mm per degree off a cylinder, below the
//! D435's noise, and the marker's in-plane error grew to 3.7° at 13.5° of twist in C3, in both
//! modes). The outline moves with the skin and pins exactly those motions.
//!
//! Cost: one pass over the frame's pixels with four neighbour tests for the masked ones;
//! allocates nothing.

use crate::cloud::PointCloud;
use crate::error::{Error, check_range};
use crate::extract::{DepthFrame, Extractor};

/// What counts as the outline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundaryConfig {
    /// A labelled-out neighbour nearer than the pixel by more than this (m) is an occluder in
    /// front, not the room behind: its edge is not the back's.
    pub occluder_m: f32,
}

impl Default for BoundaryConfig {
    fn default() -> Self {
        Self { occluder_m: 0.02 }
    }
}

impl BoundaryConfig {
    /// Checks every value, naming the key.
    pub fn validate(&self) -> Result<(), Error> {
        check_range("tracker.outline_occluder_m", self.occluder_m as f64, 0.0, 1.0, "0..=1 m")
    }
}

/// Writes the outline points of `frame` (camera frame, m) into `out` (cleared first); returns
/// how many did not fit. A frame without labels has no outline (the mask is then only a depth
/// range and an ROI, whose edges are not the back's).
pub fn outline(
    ex: &Extractor,
    frame: &DepthFrame,
    cfg: &BoundaryConfig,
    out: &mut PointCloud,
) -> Result<usize, Error> {
    ex.check_frame(frame)?;
    out.clear();
    let Some(labels) = frame.labels else { return Ok(0) };
    let intr = ex.intrinsics();
    let (w, h) = (intr.width, intr.height);
    let set = ex.config().labels;
    let scale = ex.config().depth_scale;
    let mut dropped = 0;
    for v in 0..h {
        for u in 0..w {
            let Some(z) = ex.masked_depth(frame, u, v) else { continue };
            let room_behind = |du: i64, dv: i64| {
                let (x, y) = (u as i64 + du, v as i64 + dv);
                if x < 0 || y < 0 || x >= w as i64 || y >= h as i64 {
                    return false;
                }
                let j = y as usize * w as usize + x as usize;
                let raw = frame.depth[j];
                !set.contains(labels[j]) && raw != 0 && raw as f32 * scale >= z - cfg.occluder_m
            };
            if !(room_behind(-1, 0) || room_behind(1, 0) || room_behind(0, -1) || room_behind(0, 1)) {
                continue;
            }
            let Some([rx, ry]) = ex.ray(u, v) else { continue };
            let p = crate::Point::new((z * rx) as crate::Real, (z * ry) as crate::Real, z as crate::Real);
            if out.push(p).is_err() {
                dropped += 1;
            }
        }
    }
    Ok(dropped)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{Distortion, Intrinsics};
    use crate::extract::{ExtractConfig, TORSO_BACK};
    use crate::synthetic_depth::raycast;
    use crate::{Point, Real};

    fn intr() -> Intrinsics {
        Intrinsics {
            width: 80,
            height: 60,
            ppx: 39.5,
            ppy: 29.5,
            fx: 80.0,
            fy: 80.0,
            model: Distortion::BrownConrady,
            coeffs: [0.0; 5],
        }
    }

    /// A flat back (|x| ≤ 0.2, |y| ≤ 0.15 at 1 m) in front of a wall at 2 m (background label).
    fn frame() -> (Vec<u16>, Vec<i8>) {
        let i = intr();
        let n = (i.width * i.height) as usize;
        let (mut depth, mut labels) = (vec![2000u16; n], vec![-1i8; n]);
        raycast(
            &i,
            |_, _| 1.0,
            |x, y| x.abs() <= 0.2 && y.abs() <= 0.15,
            TORSO_BACK,
            &mut depth,
            &mut labels,
        );
        (depth, labels)
    }

    fn run(depth: &[u16], labels: Option<&[i8]>) -> Vec<Point> {
        let ex = Extractor::new(&intr(), &ExtractConfig::default()).unwrap();
        let mut out = PointCloud::with_capacity(10_000);
        let dropped =
            outline(&ex, &DepthFrame { depth, labels }, &BoundaryConfig::default(), &mut out).unwrap();
        assert_eq!(dropped, 0);
        out.points().to_vec()
    }

    fn on_edge(p: &Point) -> bool {
        let px = 1.0 / 80.0 + 1e-9; // one pixel at 1 m
        (p.x.abs() - 0.2).abs() <= px || (p.y.abs() - 0.15).abs() <= px
    }

    #[test]
    fn the_outline_is_the_back_against_the_room_and_nothing_inside() {
        let (depth, labels) = frame();
        let pts = run(&depth, Some(&labels));
        assert!(pts.len() > 2 * (30 + 22), "a ring around the back: {}", pts.len());
        assert!(pts.iter().all(on_edge), "only edge pixels");
        assert!(pts.iter().all(|p| (p.z - 1.0).abs() < 1e-3), "the back's own depth");
        // Without labels the mask is a depth range: no outline.
        assert!(run(&depth, None).is_empty());
    }

    #[test]
    fn occlusion_edges_are_not_the_outline() {
        let (mut depth, mut labels) = frame();
        let w = intr().width as usize;
        // An arm in front (labelled out, 0.6 m) over the right half, and a cleared stripe (the
        // self-filter) over the left: their edges on the back are not the back's.
        for v in 0..60 {
            for u in 0..80 {
                let i = v * w + u;
                if (44..50).contains(&u) {
                    depth[i] = 600;
                    labels[i] = -1;
                }
                if (28..32).contains(&u) {
                    depth[i] = 0;
                }
            }
        }
        let pts = run(&depth, Some(&labels));
        assert!(!pts.is_empty());
        assert!(pts.iter().all(on_edge), "no point along the arm or the stripe");
        // Wrong-sized frames are errors, not panics.
        let ex = Extractor::new(&intr(), &ExtractConfig::default()).unwrap();
        let mut out = PointCloud::with_capacity(16);
        let bad = DepthFrame { depth: &depth[1..], labels: Some(&labels) };
        assert!(matches!(
            outline(&ex, &bad, &BoundaryConfig::default(), &mut out),
            Err(Error::InputSize { .. })
        ));
        let r: Real = BoundaryConfig { occluder_m: -1.0 }.validate().map_or(1.0, |_| 0.0);
        assert_eq!(r, 1.0, "a negative occluder margin is refused");
    }
}
