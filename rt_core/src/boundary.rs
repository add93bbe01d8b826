//! The back's outline in a depth frame: masked pixels at the mask's outer extent next to a pixel
//! the segmenter labels as something else *behind or level with them* (the edge of the back
//! against the room), as points. Occlusion edges are left out: a neighbour with no depth (the
//! self-filter's cleared arm, a stereo shadow) or nearer than the back (an arm in front) is not
//! where the back ends, and neither is a hole the segmenter punched inside it.
//!
//! Why: the back is smooth and curved across, so from depth alone a band of it barely shows a
//! turn about its own normal or a slide along itself (measured: the in-plane rotation of a
//! band 8 cm tall and 35 cm wide moves its points 0.16 mm per degree off a cylinder, below the
//! D435's noise, and the marker's in-plane error grew to 3.7° at 13.5° of twist in C3, in both
//! modes). The outline moves with the skin and pins exactly those motions.
//!
//! Cost: one pass over the frame's pixels (the mask and each row's and column's extent), then
//! four neighbour tests for the masked pixels of each row's extent; allocates nothing after
//! [`Outliner::new`].

use crate::cloud::PointCloud;
use crate::error::{Error, check_range};
use crate::extract::{DepthFrame, Extractor, SELF_FILTERED};

/// What counts as the outline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundaryConfig {
    /// A labelled-out neighbour nearer than the pixel by more than this (m) is an occluder in
    /// front, not the room behind: its edge is not the back's.
    pub occluder_m: f32,
    /// No outline pixel within this many pixels of one the robot self-filter cleared
    /// ([`crate::extract::SELF_FILTERED`]): the segmenter labels the robot as the body part
    /// behind it, so the fringe of the arm the filter's margin left is in the mask, and where the
    /// arm reaches past the back its edge against the room is the arm's.
    pub cleared_window_px: u32,
}

impl Default for BoundaryConfig {
    fn default() -> Self {
        Self { occluder_m: 0.02, cleared_window_px: 8 }
    }
}

impl BoundaryConfig {
    /// Checks every value, naming the key.
    pub fn validate(&self) -> Result<(), Error> {
        check_range("tracker.outline_occluder_m", self.occluder_m as f64, 0.0, 1.0, "0..=1 m")?;
        check_range("tracker.outline_cleared_window_px", self.cleared_window_px as f64, 0.0, 50.0, "0..=50")
    }
}

/// The outline finder: the mask and the row and column extents of one frame, sized once for the
/// intrinsics ([`Outliner::new`]) so that [`Outliner::step`] allocates nothing.
#[derive(Debug, Clone)]
pub struct Outliner {
    cfg: BoundaryConfig,
    width: usize,
    height: usize,
    /// Depth (m) of each masked pixel, 0 elsewhere.
    masked: Vec<f32>,
    /// First and last masked column of each row, first and last masked row of each column
    /// (first > last: none).
    rows: Vec<[u32; 2]>,
    cols: Vec<[u32; 2]>,
    /// Summed-area table of the self-filtered pixels, (width + 1) × (height + 1).
    holes: Vec<u32>,
}

/// Pixels from the mask's outer extent of a row or column that still count as its outline.
const EXTENT_SLACK_PX: u32 = 2;

/// Pixels a chunk of [`first_masked`] and [`last_masked`] tests at once.
const CHUNK: usize = 16;

/// Whether any depth of `chunk` is positive (masked), without an early exit (it vectorises).
#[inline]
fn any_masked(chunk: &[f32]) -> bool {
    chunk.iter().fold(false, |a, &z| a | (z > 0.0))
}

/// The first masked pixel (depth > 0) of a row: chunk by chunk, then within the chunk.
fn first_masked(row: &[f32]) -> Option<usize> {
    let c = row.chunks(CHUNK).position(any_masked)?;
    row[c * CHUNK..].iter().position(|&z| z > 0.0).map(|u| c * CHUNK + u)
}

/// The last masked pixel (depth > 0) of a row: chunk by chunk from the end, then within it.
fn last_masked(row: &[f32]) -> Option<usize> {
    let c = row.chunks(CHUNK).rposition(any_masked)?;
    let chunk = &row[c * CHUNK..((c + 1) * CHUNK).min(row.len())];
    chunk.iter().rposition(|&z| z > 0.0).map(|u| c * CHUNK + u)
}

impl Outliner {
    /// Sizes the buffers for `width` × `height` frames.
    pub fn new(cfg: &BoundaryConfig, width: u32, height: u32) -> Result<Self, Error> {
        cfg.validate()?;
        let (w, h) = (width as usize, height as usize);
        Ok(Self {
            cfg: *cfg,
            width: w,
            height: h,
            masked: vec![0.0; w * h],
            rows: vec![[u32::MAX, 0]; h],
            cols: vec![[u32::MAX, 0]; w],
            holes: vec![0; (w + 1) * (h + 1)],
        })
    }

    /// Self-filtered pixels in the window of half-width r about (u, v), clipped to the image.
    fn holes_near(&self, u: u32, v: u32, r: u32) -> u32 {
        let s = self.width + 1;
        let (x0, y0) = (u.saturating_sub(r) as usize, v.saturating_sub(r) as usize);
        let (x1, y1) = (((u + r + 1) as usize).min(self.width), ((v + r + 1) as usize).min(self.height));
        let at = |x: usize, y: usize| self.holes[y * s + x];
        (at(x1, y1) + at(x0, y0)).wrapping_sub(at(x0, y1)).wrapping_sub(at(x1, y0))
    }

    /// Writes the outline points of `frame` (camera frame, m) into `out` (cleared first);
    /// returns how many did not fit. An outline pixel is masked, has a 4-neighbour that the
    /// segmenter labels as something else with a depth not nearer than it by more than
    /// `occluder_m` (the room, not an arm in front; not a cleared pixel), and lies within two
    /// pixels of its row's or column's outermost masked pixel: a hole the segmenter punched
    /// inside the back is not where the back ends. A frame without labels has no outline (its
    /// mask is a depth range and an ROI, whose edges are not the back's).
    pub fn step(&mut self, ex: &Extractor, frame: &DepthFrame, out: &mut PointCloud) -> Result<usize, Error> {
        ex.check_frame(frame)?;
        out.clear();
        let intr = ex.intrinsics();
        if (intr.width as usize, intr.height as usize) != (self.width, self.height) {
            return Err(Error::InputSize {
                what: "outline frame pixels",
                got: (intr.width * intr.height) as usize,
                expected: self.width * self.height,
            });
        }
        let Some(labels) = frame.labels else { return Ok(0) };
        let (w, h) = (self.width as u32, self.height as u32);
        self.rows.fill([u32::MAX, 0]);
        self.cols.fill([u32::MAX, 0]);
        let s = self.width + 1;
        for v in 0..h as usize {
            let row = v * self.width..(v + 1) * self.width;
            let (above, here) = self.holes[v * s..(v + 2) * s].split_at_mut(s);
            let row_labels = &labels[row.clone()];
            if row_labels.contains(&SELF_FILTERED) {
                let mut run = 0;
                for ((hole, &up), &l) in here[1..].iter_mut().zip(&above[1..]).zip(row_labels) {
                    run += u32::from(l == SELF_FILTERED);
                    *hole = up + run;
                }
            } else {
                // No cleared pixel in the row: the running count stays 0.
                here[1..].copy_from_slice(&above[1..]);
            }
            let masked = &mut self.masked[row];
            ex.masked_row(frame, v as u32, masked);
            // The row's extent is its first and last masked pixel; each column's, the first and
            // last row that masks it (rows come in order).
            let Some(first) = first_masked(masked) else { continue };
            let last = last_masked(masked).unwrap_or(first);
            self.rows[v] = [first as u32, last as u32];
            let v = v as u32;
            for (c, &z) in self.cols[first..=last].iter_mut().zip(&masked[first..=last]) {
                let m = z > 0.0;
                *c = [if m { c[0].min(v) } else { c[0] }, if m { c[1].max(v) } else { c[1] }];
            }
        }
        let (set, scale, near) = (ex.config().labels, ex.config().depth_scale, self.cfg.occluder_m);
        let mut dropped = 0;
        for v in 0..h {
            let [r0, r1] = self.rows[v as usize];
            if r0 > r1 {
                continue;
            }
            for u in r0..=r1 {
                let z = self.masked[(v * w + u) as usize];
                if z <= 0.0 {
                    continue;
                }
                let [c0, c1] = self.cols[u as usize];
                let outer = u <= r0 + EXTENT_SLACK_PX
                    || u + EXTENT_SLACK_PX >= r1
                    || v <= c0 + EXTENT_SLACK_PX
                    || v + EXTENT_SLACK_PX >= c1;
                if !outer {
                    continue;
                }
                let room_behind = |du: i64, dv: i64| {
                    let (x, y) = (u as i64 + du, v as i64 + dv);
                    if x < 0 || y < 0 || x >= w as i64 || y >= h as i64 {
                        return false;
                    }
                    let j = (y * w as i64 + x) as usize;
                    let raw = frame.depth[j];
                    !set.contains(labels[j]) && raw != 0 && raw as f32 * scale >= z - near
                };
                if !(room_behind(-1, 0) || room_behind(1, 0) || room_behind(0, -1) || room_behind(0, 1)) {
                    continue;
                }
                if self.holes_near(u, v, self.cfg.cleared_window_px) > 0 {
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Point;
    use crate::camera::{Distortion, Intrinsics};
    use crate::extract::{ExtractConfig, TORSO_BACK};
    use crate::synthetic_depth::raycast;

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
        let mut o = Outliner::new(&BoundaryConfig::default(), 80, 60).unwrap();
        let dropped = o.step(&ex, &DepthFrame { depth, labels }, &mut out).unwrap();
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
        let mut o = Outliner::new(&BoundaryConfig::default(), 80, 60).unwrap();
        assert!(matches!(o.step(&ex, &bad, &mut out), Err(Error::InputSize { .. })));
        let negative = BoundaryConfig { occluder_m: -1.0, ..BoundaryConfig::default() };
        assert!(matches!(
            negative.validate(),
            Err(Error::InvalidConfig { key: "tracker.outline_occluder_m", .. })
        ));
    }

    #[test]
    fn the_arm_past_the_back_is_not_its_outline() {
        let (mut depth, mut labels) = frame();
        let w = intr().width as usize;
        // The arm reaches from the right past the back's edge (x = 0.2 m is column 56), cleared
        // by the self-filter (columns 60..70, rows 26..34) but for a 2-pixel fringe the segmenter
        // labels as the back, at the arm's depth (0.9 m), against the wall.
        for v in 24..36 {
            for u in 56..72 {
                let i = v * w + u;
                let core = (26..34).contains(&v) && (60..70).contains(&u);
                if core {
                    depth[i] = 0;
                    labels[i] = SELF_FILTERED;
                } else if (58..72).contains(&u) {
                    depth[i] = 900;
                    labels[i] = TORSO_BACK;
                }
            }
        }
        let pts = run(&depth, Some(&labels));
        // The back's own edge near the arm goes too: what is left is most of the ring.
        assert!(pts.len() > 70, "{}", pts.len());
        assert!(pts.iter().all(|p| (p.z - 1.0).abs() < 1e-3), "no point of the arm's fringe");
    }

    #[test]
    fn first_and_last_masked_are_the_scans_results() {
        for n in [0usize, 1, 15, 16, 17, 40, 848] {
            for &(a, b) in &[(0usize, 0usize), (3, 3), (0, 39), (15, 16), (17, 31), (5, 847)] {
                let row: Vec<f32> = (0..n).map(|u| if u == a || u == b { 1.0 } else { 0.0 }).collect();
                assert_eq!(first_masked(&row), row.iter().position(|&z| z > 0.0), "{n} {a} {b}");
                assert_eq!(last_masked(&row), row.iter().rposition(|&z| z > 0.0), "{n} {a} {b}");
            }
        }
    }

    #[test]
    fn a_hole_inside_the_back_is_not_its_outline() {
        let (depth, mut labels) = frame();
        let w = intr().width as usize;
        // The segmenter's stray blob: 4×4 pixels of background label in the middle of the back,
        // at the back's depth.
        for v in 28..32 {
            for u in 38..42 {
                labels[v * w + u] = -1;
            }
        }
        let pts = run(&depth, Some(&labels));
        assert!(pts.len() > 2 * (30 + 22));
        assert!(pts.iter().all(on_edge), "nothing around the hole");
    }
}
