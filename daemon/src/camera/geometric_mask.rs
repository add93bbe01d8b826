//! The geometric fallback segmenter, for frames that come without part labels (a recording, a
//! camera with no BodyPix running): the pixels inside `[mask]`'s depth range and ROI are cut
//! into 4-connected regions whose neighbouring depths differ by less than a step, each region
//! is measured (area in m², depth, centroid, overlap with the last frame's back), and the ones
//! that look like a back ([`super::back_select`]) are labelled with the mask's part id;
//! everything else is background (−1). When none looks like a back the report says why
//! ([`NoBack`]).
//!
//! The arm in front of a back, the room behind it and objects beside it are cut off by their
//! depth steps; which of the remaining surfaces is the back is decided by size, place, depth and
//! continuity, not by pixel count (the largest region in range was the wall behind the person).
//! Written by hand: a breadth-first flood fill over preallocated buffers (no crate labels
//! connected components of a depth image with a depth-step predicate and no allocation).

use super::back_select::{self, BackLooks, CONTINUITY_DEPTH_M, Frame, NoBack, Region, Selection};
use rt_core::camera::Intrinsics;
use rt_core::extract::ExtractConfig;

/// The segmenter's settings (`[mask] geometric_*`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeometricConfig {
    /// Largest depth difference between 4-neighbours of one surface (m).
    pub max_step_m: f32,
    /// Fewest pixels of the back (its pieces together); fewer labels nothing.
    pub min_pixels: u32,
    /// Smallest area facing the camera that is taken for a back (m²).
    pub min_area_m2: f32,
    /// Largest such area (m²): a larger surface is the room.
    pub max_area_m2: f32,
    /// The part id given to the back (the first of `[mask] labels`).
    pub label: i8,
}

/// What one frame gave.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GeometricReport {
    /// Pixels inside the depth range and ROI.
    pub candidates: u32,
    /// Regions found among them.
    pub regions: u32,
    /// Regions large enough to be a piece of the back but left out because the region table was
    /// full (only with a tiny `geometric_min_pixels`): they cannot be chosen.
    pub overflow: u32,
    /// Pixels labelled as the back (0 when nothing looked like one).
    pub labelled: u32,
    /// Regions labelled (more than one: the back's pieces around an occluder).
    pub pieces: u32,
    /// Whether they were found again from the last frame's back (else chosen on this frame).
    pub continued: bool,
    /// Area of the labelled regions (m²).
    pub area_m2: f64,
    /// Why nothing was labelled, when nothing was.
    pub no_back: Option<NoBack>,
}

/// Marks a visited pixel whose region is not kept in the table (too small: never the back).
const NOT_KEPT: u32 = u32::MAX;

/// Marks a pixel inside the depth range and ROI not yet visited.
const CANDIDATE: u32 = u32::MAX - 1;

/// Most regions kept in one frame (a table of 48-byte entries; 407 040 pixels of 848x480 hold
/// at most 6 361 regions of the default 250 pixels).
const MAX_REGIONS: usize = 8192;

/// The smallest region kept as a possible piece of the back: an eighth of the back's fewest
/// pixels (a piece of a split back), at least 64 pixels (or `min_pixels` when that is smaller).
/// Smaller regions are noise or small objects.
pub fn piece_pixels(min_pixels: u32) -> u32 {
    (min_pixels / 8).max(min_pixels.min(64)).max(1)
}

/// The segmenter with its buffers, sized once for one image size.
pub struct GeometricMask {
    cfg: GeometricConfig,
    extract: ExtractConfig,
    width: u32,
    height: u32,
    fx: f32,
    fy: f32,
    /// Per pixel: 0 = not a candidate, [`CANDIDATE`] = not visited yet, [`NOT_KEPT`], else 1 +
    /// the index of its region in `regions` (at most [`MAX_REGIONS`]).
    region: Vec<u32>,
    /// The flood fill's queue of pixel indices; after a fill, exactly the region's pixels.
    queue: Vec<u32>,
    /// This frame's regions of at least [`piece_pixels`] (capacity fixed in `new`).
    regions: Vec<Region>,
    /// The last frame's back: its depth where it was labelled, 0 elsewhere.
    previous: Vec<u16>,
    /// Pixels labelled in the last frame (0 = none: nothing to continue).
    previous_pixels: u32,
}

impl GeometricMask {
    /// Sizes every buffer for images of `intr`'s size.
    pub fn new(cfg: GeometricConfig, extract: &ExtractConfig, intr: &Intrinsics) -> Self {
        let n = intr.width as usize * intr.height as usize;
        let table = (n / piece_pixels(cfg.min_pixels) as usize + 1).min(MAX_REGIONS);
        Self {
            cfg,
            extract: *extract,
            width: intr.width,
            height: intr.height,
            fx: intr.fx,
            fy: intr.fy,
            region: vec![0; n],
            queue: Vec::with_capacity(n),
            regions: Vec::with_capacity(table),
            previous: vec![0; n],
            previous_pixels: 0,
        }
    }

    /// This frame's regions of at least [`piece_pixels`] (for diagnostics and tests).
    pub fn regions(&self) -> &[Region] {
        &self.regions
    }

    /// Forgets the last frame's back (the next frame is judged on its own): for a stream whose
    /// frames were labelled by someone else in between.
    pub fn forget(&mut self) {
        self.previous_pixels = 0;
    }

    /// Writes `labels` (the back's part id on the regions that look like a back, −1 elsewhere)
    /// from `depth` in units of `depth_scale` m. Both must be `width` x `height` (else nothing
    /// is labelled).
    pub fn step(&mut self, depth: &[u16], depth_scale: f32, labels: &mut [i8]) -> GeometricReport {
        let n = self.region.len();
        labels.iter_mut().for_each(|l| *l = -1);
        if depth.len() != n || labels.len() != n {
            self.previous_pixels = 0;
            return GeometricReport::default();
        }
        let (w, h) = (self.width as usize, self.height as usize);
        let e = self.extract;
        // Clamped to the image (an ROI beyond it searches nothing there, never past the buffers).
        let (x0, y0, x1, y1) = e.roi.map_or((0, 0, w, h), |r| {
            let (x1, y1) = ((r.x1 as usize).min(w), (r.y1 as usize).min(h));
            ((r.x0 as usize).min(x1), (r.y0 as usize).min(y1), x1, y1)
        });
        // Candidates first, row by row over the ROI (the fill then tests a mark, not the range).
        self.region.iter_mut().for_each(|r| *r = 0);
        for y in y0..y1 {
            let row = y * w + x0..y * w + x1;
            for (r, &d) in self.region[row.clone()].iter_mut().zip(&depth[row]) {
                let z = d as f32 * depth_scale;
                if d != 0 && z >= e.min_depth_m && z <= e.max_depth_m {
                    *r = CANDIDATE;
                }
            }
        }
        self.regions.clear();
        let mut rep = GeometricReport::default();
        let piece = piece_pixels(self.cfg.min_pixels);
        let mut largest: Option<Region> = None;
        for seed in 0..n {
            if self.region[seed] != CANDIDATE {
                continue;
            }
            rep.regions += 1;
            let id = self.regions.len() as u32 + 1;
            let r = self.fill(seed, id, depth, depth_scale);
            rep.candidates += r.pixels;
            if largest.is_none_or(|l| r.area_m2 > l.area_m2) {
                largest = Some(r);
            }
            let full = self.regions.len() == self.regions.capacity();
            if r.pixels < piece || full {
                rep.overflow += u32::from(r.pixels >= piece);
                self.queue.iter().for_each(|&i| self.region[i as usize] = NOT_KEPT);
                continue;
            }
            // Within the capacity reserved in `new` (checked above): never reallocates.
            self.regions.push(r);
        }
        self.count_continued(depth, depth_scale);
        let looks = BackLooks {
            min_area_m2: self.cfg.min_area_m2,
            max_area_m2: self.cfg.max_area_m2,
            min_pixels: self.cfg.min_pixels,
        };
        let frame = Frame {
            previous: self.previous_pixels,
            rect: [x0 as f64, y0 as f64, x1 as f64, y1 as f64],
            range: (e.min_depth_m, e.max_depth_m),
            largest,
        };
        match back_select::select(&mut self.regions, &frame, &looks) {
            Selection::Continued => rep.continued = true,
            Selection::Fresh => {}
            Selection::None(why) => rep.no_back = Some(why),
        }
        for r in self.regions.iter().filter(|r| r.chosen) {
            rep.pieces += 1;
            rep.area_m2 += r.area_m2;
        }
        let regions = &self.regions;
        let chosen = |r: u32| r != 0 && regions.get(r as usize - 1).is_some_and(|g| g.chosen);
        for ((l, p), (&r, &d)) in labels.iter_mut().zip(&mut self.previous).zip(self.region.iter().zip(depth))
        {
            if chosen(r) {
                *l = self.cfg.label;
                *p = d;
                rep.labelled += 1;
            } else {
                *p = 0;
            }
        }
        self.previous_pixels = rep.labelled;
        rep
    }

    /// Counts, for every kept region, its pixels that were the back in the last frame at the
    /// same depth: one pass in pixel order (in the fill's order the last frame's mask would be
    /// read at random).
    fn count_continued(&mut self, depth: &[u16], scale: f32) {
        if self.previous_pixels == 0 {
            return;
        }
        for ((&r, &p), &d) in self.region.iter().zip(&self.previous).zip(depth) {
            if p != 0 && d.abs_diff(p) as f32 * scale < CONTINUITY_DEPTH_M {
                // Kept regions only (ids 1..=len); the sentinels are beyond the table.
                if let Some(g) = (r as usize).checked_sub(1).and_then(|k| self.regions.get_mut(k)) {
                    g.continued += 1;
                }
            }
        }
    }

    /// Floods region `id` from `seed` over the candidates and measures it on the way: its
    /// pixels, area, mean depth and centroid.
    fn fill(&mut self, seed: usize, id: u32, depth: &[u16], scale: f32) -> Region {
        let (w, n) = (self.width as usize, self.region.len());
        // Sums in depth units and pixels, as integers: exact, and no float chain per pixel.
        let (mut sum_d2, mut sum_d, mut sum_x, mut sum_y) = (0u64, 0u64, 0u64, 0u64);
        self.queue.clear();
        self.queue.push(seed as u32);
        self.region[seed] = id;
        let mut head = 0;
        while head < self.queue.len() {
            let i = self.queue[head] as usize;
            head += 1;
            let d = depth[i];
            let z = d as f32 * scale;
            // 32-bit division (pixel indices fit): the fill's one division per pixel.
            let y = (i as u32 / w as u32) as usize;
            let x = i - y * w;
            sum_d2 += d as u64 * d as u64;
            sum_d += d as u64;
            sum_x += x as u64;
            sum_y += y as u64;
            let nbrs = [
                (x > 0).then(|| i - 1),
                (x + 1 < w).then(|| i + 1),
                (y > 0).then(|| i - w),
                (i + w < n).then(|| i + w),
            ];
            for j in nbrs.into_iter().flatten() {
                if self.region[j] == CANDIDATE && (depth[j] as f32 * scale - z).abs() < self.cfg.max_step_m {
                    self.region[j] = id;
                    // Capacity n: every pixel is queued at most once, so this never reallocates.
                    self.queue.push(j as u32);
                }
            }
        }
        let (k, scale) = (self.queue.len().max(1) as f64, scale as f64);
        Region {
            pixels: self.queue.len() as u32,
            area_m2: back_select::area_m2(sum_d2 as f64 * scale * scale, self.fx, self.fy),
            depth_m: sum_d as f64 * scale / k,
            centre: [sum_x as f64 / k, sum_y as f64 / k],
            continued: 0,
            chosen: false,
        }
    }
}

#[cfg(test)]
#[path = "geometric_mask_tests.rs"]
mod tests;
