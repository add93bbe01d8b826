//! Depth frame → masked point cloud (paper Section II-B): label mask, ROI, depth range, deprojection.
//!
//! The undistorted ray of every pixel depends only on the intrinsics, so [`Extractor::new`]
//! computes the whole table once with [`crate::camera::pixel_to_ray`]; a frame then costs one
//! multiply per coordinate and gives exactly `rs2_deproject_pixel_to_point`'s result.

use crate::Point;
use crate::camera::{Intrinsics, pixel_to_ray};
use crate::cloud::PointCloud;
use crate::error::{Error, check_range};

/// BodyPix part id of the back (`torso_back`), the default mask.
pub const TORSO_BACK: i8 = 13;

/// Label the robot self-filter writes on the pixels it clears (never a BodyPix id, so never in
/// a mask): the outline ([`crate::boundary`]) keeps away from where the arm was taken out.
pub const SELF_FILTERED: i8 = -2;

/// A set of BodyPix part ids (0..=23) as a bit mask: membership is one AND per pixel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LabelSet(u32);

impl LabelSet {
    /// The empty set.
    pub const fn empty() -> Self {
        Self(0)
    }

    /// The set of the given part ids; ids outside 0..=23 are rejected with the config key.
    pub fn from_ids(ids: &[i64]) -> Result<Self, Error> {
        let mut s = 0u32;
        for &id in ids {
            if !(0..=23).contains(&id) {
                return Err(Error::InvalidConfig {
                    key: "mask.labels",
                    value: id as f64,
                    allowed: "BodyPix part ids 0..=23",
                });
            }
            s |= 1 << id;
        }
        Ok(Self(s))
    }

    /// True when `label` (−1 = background) is in the set.
    #[inline]
    pub fn contains(&self, label: i8) -> bool {
        // Branch-free (per-pixel loops vectorise): a negative label is ≥ 128 as u8.
        let i = label as u8 as u32;
        (i <= 23) & ((self.0 >> (i & 31)) & 1 != 0)
    }

    /// True when no id is in the set.
    pub fn is_empty(&self) -> bool {
        self.0 == 0
    }
}

impl Default for LabelSet {
    fn default() -> Self {
        Self(1 << TORSO_BACK)
    }
}

/// Half-open pixel rectangle [x0, x1) × [y0, y1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Roi {
    /// First column inside.
    pub x0: u32,
    /// First row inside.
    pub y0: u32,
    /// One past the last column inside.
    pub x1: u32,
    /// One past the last row inside.
    pub y1: u32,
}

/// How a depth frame becomes a cloud.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExtractConfig {
    /// Metres per depth unit (the D435 default is 0.001).
    pub depth_scale: f32,
    /// Nearest depth kept (m); the D435 sees nothing below ~0.17 m at 848x480.
    pub min_depth_m: f32,
    /// Farthest depth kept (m).
    pub max_depth_m: f32,
    /// Only pixels inside this rectangle, when set.
    pub roi: Option<Roi>,
    /// Only pixels whose part label is in this set, when the frame carries labels.
    pub labels: LabelSet,
}

impl Default for ExtractConfig {
    fn default() -> Self {
        Self {
            depth_scale: 0.001,
            min_depth_m: 0.2,
            max_depth_m: 2.0,
            roi: None,
            labels: LabelSet::default(),
        }
    }
}

impl ExtractConfig {
    /// Checks every value against its allowed range, naming the key.
    pub fn validate(&self, intr: &Intrinsics) -> Result<(), Error> {
        check_range("camera.depth_scale", self.depth_scale as f64, 1e-6, 0.1, "1e-6..=0.1 m per unit")?;
        check_range("mask.min_depth_m", self.min_depth_m as f64, 0.0, 20.0, "0..=20 m")?;
        check_range("mask.max_depth_m", self.max_depth_m as f64, 0.0, 20.0, "0..=20 m")?;
        if self.max_depth_m <= self.min_depth_m {
            return Err(Error::InvalidConfig {
                key: "mask.max_depth_m",
                value: self.max_depth_m as f64,
                allowed: "greater than mask.min_depth_m",
            });
        }
        if let Some(r) = self.roi
            && (r.x0 >= r.x1 || r.y0 >= r.y1 || r.x1 > intr.width || r.y1 > intr.height)
        {
            return Err(Error::InvalidConfig {
                key: "mask.roi",
                value: r.x1 as f64,
                allowed: "x0 < x1 <= width and y0 < y1 <= height",
            });
        }
        if self.labels.is_empty() {
            return Err(Error::InvalidConfig {
                key: "mask.labels",
                value: 0.0,
                allowed: "at least one part id",
            });
        }
        Ok(())
    }
}

/// One depth image, optionally with a part-label image of the same size aligned to it.
#[derive(Debug, Clone, Copy)]
pub struct DepthFrame<'a> {
    /// Raw depth units, row-major, width × height; 0 = no depth.
    pub depth: &'a [u16],
    /// BodyPix part id per pixel (−1 = background), or None when no segmentation is available
    /// (the mask is then the ROI and depth range alone, and the report says so).
    pub labels: Option<&'a [i8]>,
}

/// What happened to every pixel of a frame: the counts add up to `pixels`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ExtractReport {
    /// Pixels in the frame.
    pub pixels: usize,
    /// Pixels outside the ROI.
    pub outside_roi: usize,
    /// Pixels whose label is not in the mask.
    pub label_rejected: usize,
    /// Pixels with no depth (0).
    pub no_depth: usize,
    /// Pixels with depth outside [min, max].
    pub out_of_range: usize,
    /// Pixels whose point came out non-finite (cannot happen with validated intrinsics).
    pub non_finite: usize,
    /// Points written to the cloud.
    pub kept: usize,
    /// Valid points dropped because the cloud was full.
    pub truncated: usize,
    /// False when the frame had no label image and the label mask was not applied.
    pub label_mask_applied: bool,
}

/// Pixels [`Extractor::step`] tests for a label in the set at once before it looks at them
/// one by one.
const LABEL_CHUNK: usize = 32;

/// Deprojects masked depth pixels into a cloud; the ray table is built once in [`Extractor::new`].
#[derive(Debug, Clone)]
pub struct Extractor {
    cfg: ExtractConfig,
    intr: Intrinsics,
    rays: Vec<[f32; 2]>,
}

impl Extractor {
    /// Validates intrinsics and config and precomputes the per-pixel rays.
    pub fn new(intr: &Intrinsics, cfg: &ExtractConfig) -> Result<Self, Error> {
        intr.validate()?;
        cfg.validate(intr)?;
        let (w, h) = (intr.width as usize, intr.height as usize);
        let mut rays = Vec::with_capacity(w * h);
        for v in 0..h {
            for u in 0..w {
                rays.push(pixel_to_ray(intr, [u as f32, v as f32]));
            }
        }
        Ok(Self { cfg: *cfg, intr: *intr, rays })
    }

    /// The intrinsics this extractor was built for.
    pub fn intrinsics(&self) -> &Intrinsics {
        &self.intr
    }

    /// The mask it applies.
    pub fn config(&self) -> &ExtractConfig {
        &self.cfg
    }

    /// Checks that `frame`'s depth (and label) image has this extractor's size.
    pub fn check_frame(&self, frame: &DepthFrame) -> Result<(), Error> {
        let n = self.rays.len();
        if frame.depth.len() != n {
            return Err(Error::InputSize { what: "depth image", got: frame.depth.len(), expected: n });
        }
        if let Some(l) = frame.labels
            && l.len() != n
        {
            return Err(Error::InputSize { what: "label image", got: l.len(), expected: n });
        }
        Ok(())
    }

    /// The depth (m) of pixel (`u`, `v`) when that pixel is inside this extractor's mask for
    /// `frame` — exactly the test [`Extractor::step`] applies before it deprojects a pixel (inside
    /// the ROI, label in the set when the frame has labels, depth non-zero and within range) —
    /// else None (also outside the image, or outside a wrong-sized frame: never a panic).
    #[inline]
    pub fn masked_depth(&self, frame: &DepthFrame, u: u32, v: u32) -> Option<f32> {
        if u >= self.intr.width || v >= self.intr.height {
            return None;
        }
        let i = v as usize * self.intr.width as usize + u as usize;
        let raw = *frame.depth.get(i)?;
        let label = match frame.labels {
            Some(l) => Some(*l.get(i)?),
            None => None,
        };
        match self.classify(&self.roi(), label, raw, u, v) {
            Pixel::Kept(z) => Some(z),
            _ => None,
        }
    }

    /// [`Extractor::masked_depth`] of every pixel of row `v` into `out` (0 where not kept;
    /// `out` longer than the row is left alone beyond it, a row outside the image is all 0):
    /// one pass per row for the stages that need the whole mask, without the per-pixel index
    /// and bounds arithmetic.
    pub fn masked_row(&self, frame: &DepthFrame, v: u32, out: &mut [f32]) {
        let w = self.intr.width as usize;
        let n = w.min(out.len());
        let out = &mut out[..n];
        let start = v as usize * w;
        let Some(depth) = frame.depth.get(start..start + w) else { return out.fill(0.0) };
        let labels = frame.labels.and_then(|l| l.get(start..start + w));
        if frame.labels.is_some() && labels.is_none() {
            return out.fill(0.0);
        }
        let roi = self.roi();
        if v < roi.y0 || v >= roi.y1 {
            return out.fill(0.0);
        }
        // The ROI's columns of the row; every pixel written once, no clearing pass first.
        let (x0, x1) = ((roi.x0 as usize).min(n), (roi.x1 as usize).min(n));
        let (head, rest) = out.split_at_mut(x0);
        let (span, tail) = rest.split_at_mut(x1 - x0);
        head.fill(0.0);
        tail.fill(0.0);
        let depth = &depth[x0..x1];
        match labels {
            Some(labels) => {
                for ((o, &raw), &l) in span.iter_mut().zip(depth).zip(&labels[x0..x1]) {
                    *o = self.kept_depth(raw, self.cfg.labels.contains(l));
                }
            }
            None => {
                for (o, &raw) in span.iter_mut().zip(depth) {
                    *o = self.kept_depth(raw, true);
                }
            }
        }
    }

    /// [`Extractor::depth_test`] of a pixel inside the ROI whose label test gave `label_ok`,
    /// without branches: its depth when kept, else 0 (a kept depth is never 0: at least one
    /// raw unit times a positive scale).
    #[inline(always)]
    fn kept_depth(&self, raw: u16, label_ok: bool) -> f32 {
        let z = raw as f32 * self.cfg.depth_scale;
        // z is finite (a u16 times the validated scale), so >= and <= are the negated < and >.
        let kept = label_ok & (raw != 0) & (z >= self.cfg.min_depth_m) & (z <= self.cfg.max_depth_m);
        if kept { z } else { 0.0 }
    }

    /// The undistorted ray (x/z, y/z) of pixel (`u`, `v`) from the table (None outside the
    /// image): the point seen there at depth z is z·(x, y, 1), as [`Extractor::step`] computes it.
    #[inline]
    pub fn ray(&self, u: u32, v: u32) -> Option<[f32; 2]> {
        if u >= self.intr.width || v >= self.intr.height {
            return None;
        }
        self.rays.get(v as usize * self.intr.width as usize + u as usize).copied()
    }

    /// The ROI in use (the whole image when none is configured).
    fn roi(&self) -> Roi {
        self.cfg.roi.unwrap_or(Roi { x0: 0, y0: 0, x1: self.intr.width, y1: self.intr.height })
    }

    /// The mask test of one pixel (`label`: None when the frame has no label image), in the
    /// order [`ExtractReport`] counts the rejections; the depth in metres when it is kept.
    #[inline(always)]
    fn classify(&self, roi: &Roi, label: Option<i8>, raw: u16, u: u32, v: u32) -> Pixel {
        if u < roi.x0 || u >= roi.x1 || v < roi.y0 || v >= roi.y1 {
            return Pixel::OutsideRoi;
        }
        if let Some(l) = label
            && !self.cfg.labels.contains(l)
        {
            return Pixel::LabelRejected;
        }
        self.depth_test(raw)
    }

    /// The depth part of [`Extractor::classify`]: no depth, out of range, or kept with its
    /// depth in metres.
    #[inline(always)]
    fn depth_test(&self, raw: u16) -> Pixel {
        if raw == 0 {
            return Pixel::NoDepth;
        }
        // The SDK's depth in metres: raw units times the scale, in single precision.
        let z = raw as f32 * self.cfg.depth_scale;
        if z < self.cfg.min_depth_m || z > self.cfg.max_depth_m {
            return Pixel::OutOfRange;
        }
        Pixel::Kept(z)
    }

    /// Appends the masked points of `frame` to `out` (cleared first). Never allocates.
    ///
    /// Row by row over the ROI alone (the pixels outside it are counted, not visited), the
    /// label test first: most of a frame is not the back, and a tight loop that only counts
    /// rejected labels costs a fraction of the full per-pixel test. Same points in the same
    /// order, same counts, as testing every pixel with [`Extractor::masked_depth`].
    pub fn step(&mut self, frame: &DepthFrame, out: &mut PointCloud) -> Result<ExtractReport, Error> {
        self.check_frame(frame)?;
        let n = self.rays.len();
        out.clear();
        let w = self.intr.width as usize;
        let roi = self.roi();
        let (x0, x1) = (roi.x0 as usize, roi.x1 as usize);
        let roi_pixels = (x1 - x0) * (roi.y1 - roi.y0) as usize;
        let mut rep = ExtractReport {
            pixels: n,
            label_mask_applied: frame.labels.is_some(),
            outside_roi: n - roi_pixels,
            ..Default::default()
        };
        for v in roi.y0 as usize..roi.y1 as usize {
            let span = v * w + x0..v * w + x1;
            let (depth, rays) = (&frame.depth[span.clone()], &self.rays[span.clone()]);
            match frame.labels {
                Some(labels) => {
                    let set = self.cfg.labels;
                    let chunks = depth.chunks(LABEL_CHUNK).zip(rays.chunks(LABEL_CHUNK));
                    for ((depth, rays), labels) in chunks.zip(labels[span].chunks(LABEL_CHUNK)) {
                        // Most of a frame is not the back: a chunk without a pixel in the set
                        // is only counted (the count vectorises).
                        if labels.iter().fold(0, |n, &l| n + usize::from(set.contains(l))) == 0 {
                            rep.label_rejected += labels.len();
                            continue;
                        }
                        for ((&raw, ray), &label) in depth.iter().zip(rays).zip(labels) {
                            if !set.contains(label) {
                                rep.label_rejected += 1;
                                continue;
                            }
                            self.deproject(raw, ray, &mut rep, out);
                        }
                    }
                }
                None => {
                    for (&raw, ray) in depth.iter().zip(rays) {
                        self.deproject(raw, ray, &mut rep, out);
                    }
                }
            }
        }
        Ok(rep)
    }

    /// The depth test ([`Extractor::depth_test`]) of one pixel inside the mask's ROI and labels,
    /// counted, and its point appended to `out` when it passes.
    #[inline(always)]
    fn deproject(&self, raw: u16, ray: &[f32; 2], rep: &mut ExtractReport, out: &mut PointCloud) {
        let z = match self.depth_test(raw) {
            Pixel::Kept(z) => z,
            Pixel::NoDepth => {
                rep.no_depth += 1;
                return;
            }
            _ => {
                rep.out_of_range += 1;
                return;
            }
        };
        let p = [z * ray[0], z * ray[1], z];
        if !p.iter().all(|c| c.is_finite()) {
            rep.non_finite += 1;
            return;
        }
        match out.push(Point::new(p[0] as f64, p[1] as f64, p[2] as f64)) {
            Ok(()) => rep.kept += 1,
            Err(_) => rep.truncated += 1,
        }
    }
}

/// One pixel's fate under the mask (see [`Extractor::masked_depth`]).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Pixel {
    OutsideRoi,
    LabelRejected,
    NoDepth,
    OutOfRange,
    /// In the mask, with its depth (m).
    Kept(f32),
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Distortion;

    fn intr() -> Intrinsics {
        Intrinsics {
            width: 8,
            height: 6,
            ppx: 3.5,
            ppy: 2.5,
            fx: 10.0,
            fy: 10.0,
            model: Distortion::None,
            coeffs: [0.0; 5],
        }
    }

    /// An extractor with an ROI that leaves out column 0 and a 0.5–1.5 m range, and an 8 × 6
    /// frame with one pixel of each kind of rejection: no depth, out of range, not a person,
    /// another body part.
    fn mixed_frame() -> (Extractor, Vec<u16>, Vec<i8>) {
        let cfg = ExtractConfig {
            roi: Some(Roi { x0: 1, y0: 0, x1: 8, y1: 6 }),
            min_depth_m: 0.5,
            max_depth_m: 1.5,
            ..Default::default()
        };
        let ex = Extractor::new(&intr(), &cfg).unwrap();
        let mut depth = vec![1000u16; 48];
        let mut labels = vec![TORSO_BACK; 48];
        (depth[9], depth[10], labels[11], labels[12]) = (0, 3000, -1, 12);
        (ex, depth, labels)
    }

    #[test]
    fn every_pixel_is_accounted_for() {
        let (mut ex, depth, labels) = mixed_frame();
        let mut out = PointCloud::with_capacity(30);
        let rep = ex.step(&DepthFrame { depth: &depth, labels: Some(&labels) }, &mut out).unwrap();
        assert_eq!(rep.outside_roi, 6);
        assert_eq!((rep.no_depth, rep.out_of_range, rep.label_rejected), (1, 1, 2));
        assert_eq!(rep.kept + rep.truncated, 48 - 6 - 4);
        assert_eq!(rep.kept, 30);
        assert_eq!(rep.truncated, 8);
        assert!(rep.label_mask_applied);
        let sum =
            rep.outside_roi + rep.label_rejected + rep.no_depth + rep.out_of_range + rep.kept + rep.truncated;
        assert_eq!(sum, rep.pixels);
    }

    #[test]
    fn points_follow_the_pinhole_model() {
        let mut ex = Extractor::new(&intr(), &ExtractConfig::default()).unwrap();
        let depth = vec![1000u16; 48];
        let mut out = PointCloud::with_capacity(48);
        let rep = ex.step(&DepthFrame { depth: &depth, labels: None }, &mut out).unwrap();
        assert!(!rep.label_mask_applied);
        assert_eq!(rep.kept, 48);
        let p = out.points()[0]; // pixel (0, 0)
        assert!((p.x - (-0.35)).abs() < 1e-6 && (p.y - (-0.25)).abs() < 1e-6 && (p.z - 1.0).abs() < 1e-7);
    }

    #[test]
    fn masked_depth_is_the_step_mask() {
        let (mut ex, depth, labels) = mixed_frame();
        let frame = DepthFrame { depth: &depth, labels: Some(&labels) };
        let mut out = PointCloud::with_capacity(48);
        ex.step(&frame, &mut out).unwrap();
        let mut kept = Vec::new();
        for v in 0..6 {
            for u in 0..8 {
                if let Some(z) = ex.masked_depth(&frame, u, v) {
                    let r = ex.ray(u, v).unwrap();
                    kept.push(Point::new((z * r[0]) as f64, (z * r[1]) as f64, z as f64));
                }
            }
        }
        assert_eq!(kept, out.points());
        assert_eq!(ex.masked_depth(&frame, 8, 0), None);
        assert_eq!(ex.ray(0, 6), None);
        let short = DepthFrame { depth: &depth[..40], labels: None };
        assert_eq!(ex.masked_depth(&short, 2, 5), None, "outside a short frame: None, no panic");
    }

    #[test]
    fn a_masked_row_is_masked_depth_pixel_by_pixel() {
        let (ex, depth, labels) = mixed_frame();
        let frame = DepthFrame { depth: &depth, labels: Some(&labels) };
        let mut row = [7.0f32; 9];
        for v in 0..7 {
            ex.masked_row(&frame, v, &mut row);
            for u in 0..8 {
                assert_eq!(row[u as usize], ex.masked_depth(&frame, u, v).unwrap_or(0.0), "({u}, {v})");
            }
            assert_eq!(row[8], 7.0, "beyond the row: left alone");
        }
        let short = DepthFrame { depth: &depth, labels: Some(&labels[..40]) };
        ex.masked_row(&short, 5, &mut row);
        assert!(row[..8].iter().all(|&z| z == 0.0), "labels too short for the row: none kept, no panic");
    }

    #[test]
    fn wrong_sizes_and_bad_config_are_errors() {
        let mut ex = Extractor::new(&intr(), &ExtractConfig::default()).unwrap();
        let mut out = PointCloud::with_capacity(48);
        let short = vec![1u16; 47];
        assert!(matches!(
            ex.step(&DepthFrame { depth: &short, labels: None }, &mut out),
            Err(Error::InputSize { what: "depth image", .. })
        ));
        let bad = ExtractConfig { min_depth_m: 2.0, max_depth_m: 1.0, ..Default::default() };
        assert!(matches!(
            Extractor::new(&intr(), &bad),
            Err(Error::InvalidConfig { key: "mask.max_depth_m", .. })
        ));
        let roi = ExtractConfig { roi: Some(Roi { x0: 0, y0: 0, x1: 9, y1: 6 }), ..Default::default() };
        assert!(matches!(Extractor::new(&intr(), &roi), Err(Error::InvalidConfig { key: "mask.roi", .. })));
        assert!(LabelSet::from_ids(&[13, 24]).is_err());
        assert!(LabelSet::from_ids(&[12, 13]).unwrap().contains(12));
        assert!(!LabelSet::default().contains(-1));
    }
}
