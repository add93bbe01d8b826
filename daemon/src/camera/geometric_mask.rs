//! The geometric fallback segmenter, for frames that come without part labels (a recording, a
//! camera with no BodyPix running): of the pixels inside `[mask]`'s depth range and ROI, the
//! largest 4-connected region whose neighbouring depths differ by less than a step is taken for
//! the back and labelled with the mask's part id; everything else is background (−1).
//!
//! A person's back in front of the head camera is the largest smooth surface within the range;
//! the arm in front of it, the room behind it and objects beside it are cut off by their depth
//! steps. Written by hand: a breadth-first flood fill over preallocated buffers (no crate labels
//! connected components of a depth image with a depth-step predicate and no allocation).

use rt_core::extract::ExtractConfig;

/// The segmenter's settings (`[mask] geometric_*`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeometricConfig {
    /// Largest depth difference between 4-neighbours of one surface (m).
    pub max_step_m: f32,
    /// Fewest pixels of a region taken for the back; a smaller largest region labels nothing.
    pub min_pixels: u32,
    /// The part id given to the region (the first of `[mask] labels`).
    pub label: i8,
}

/// What one frame gave.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct GeometricReport {
    /// Pixels inside the depth range and ROI.
    pub candidates: u32,
    /// Regions found among them.
    pub regions: u32,
    /// Pixels of the region labelled (0 when none was large enough).
    pub labelled: u32,
}

/// The segmenter with its buffers, sized once for one image size.
pub struct GeometricMask {
    cfg: GeometricConfig,
    extract: ExtractConfig,
    width: u32,
    height: u32,
    /// Region id per pixel (0 = not a candidate / not visited yet).
    region: Vec<u32>,
    /// The flood fill's queue of pixel indices.
    queue: Vec<u32>,
}

impl GeometricMask {
    /// Sizes every buffer for `width` x `height`.
    pub fn new(cfg: GeometricConfig, extract: &ExtractConfig, width: u32, height: u32) -> Self {
        let n = width as usize * height as usize;
        Self { cfg, extract: *extract, width, height, region: vec![0; n], queue: Vec::with_capacity(n) }
    }

    /// Writes `labels` (−1 everywhere but the largest smooth region) from `depth` in units of
    /// `depth_scale` m. Both must be `width` x `height` (else nothing is labelled).
    pub fn step(&mut self, depth: &[u16], depth_scale: f32, labels: &mut [i8]) -> GeometricReport {
        let n = self.region.len();
        labels.iter_mut().for_each(|l| *l = -1);
        if depth.len() != n || labels.len() != n {
            return GeometricReport::default();
        }
        let (w, h) = (self.width as usize, self.height as usize);
        let e = self.extract;
        let (x0, y0, x1, y1) = e.roi.map_or((0, 0, w, h), |r| {
            (r.x0 as usize, r.y0 as usize, (r.x1 as usize).min(w), (r.y1 as usize).min(h))
        });
        let metres = |d: u16| d as f32 * depth_scale;
        let candidate = move |i: usize| {
            let (x, y) = (i % w, i / w);
            let z = metres(depth[i]);
            depth[i] != 0
                && x >= x0
                && x < x1
                && y >= y0
                && y < y1
                && z >= e.min_depth_m
                && z <= e.max_depth_m
        };
        self.region.iter_mut().for_each(|r| *r = 0);
        let mut rep = GeometricReport::default();
        let (mut best, mut best_size) = (0u32, 0u32);
        for seed in 0..n {
            if self.region[seed] != 0 || !candidate(seed) {
                continue;
            }
            rep.regions += 1;
            let id = rep.regions;
            let size = self.fill(seed, id, depth, depth_scale, &candidate);
            rep.candidates += size;
            if size > best_size {
                (best, best_size) = (id, size);
            }
        }
        if best_size >= self.cfg.min_pixels {
            for (l, &r) in labels.iter_mut().zip(&self.region) {
                if r == best {
                    *l = self.cfg.label;
                }
            }
            rep.labelled = best_size;
        }
        rep
    }

    /// Floods region `id` from `seed`; returns its size.
    fn fill(
        &mut self,
        seed: usize,
        id: u32,
        depth: &[u16],
        scale: f32,
        candidate: &impl Fn(usize) -> bool,
    ) -> u32 {
        let (w, n) = (self.width as usize, self.region.len());
        self.queue.clear();
        self.queue.push(seed as u32);
        self.region[seed] = id;
        let mut head = 0;
        while head < self.queue.len() {
            let i = self.queue[head] as usize;
            head += 1;
            let z = depth[i] as f32 * scale;
            let (x, y) = (i % w, i / w);
            let nbrs = [
                (x > 0).then(|| i - 1),
                (x + 1 < w).then(|| i + 1),
                (y > 0).then(|| i - w),
                (i + w < n).then(|| i + w),
            ];
            for j in nbrs.into_iter().flatten() {
                if self.region[j] == 0
                    && candidate(j)
                    && (depth[j] as f32 * scale - z).abs() < self.cfg.max_step_m
                {
                    self.region[j] = id;
                    // Capacity n: every pixel is queued at most once, so this never reallocates.
                    self.queue.push(j as u32);
                }
            }
        }
        self.queue.len() as u32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> GeometricConfig {
        GeometricConfig { max_step_m: 0.02, min_pixels: 10, label: 13 }
    }

    /// A 40x30 image: wall at 2.5 m (out of range), a "back" at 1.0 m over x 5..30, an "arm"
    /// at 0.8 m over x 12..16 across it, a small box at 1.2 m in a corner.
    fn scene() -> Vec<u16> {
        let (w, h) = (40, 30);
        let mut d = vec![2500u16; w * h];
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                if (5..30).contains(&x) {
                    d[i] = 1000 + (x as u16 % 3); // a smooth, slightly rough surface
                }
                if (12..16).contains(&x) && y < 20 {
                    d[i] = 800;
                }
                if x >= 35 && y >= 26 {
                    d[i] = 1200;
                }
            }
        }
        d
    }

    #[test]
    fn the_largest_smooth_region_in_range_is_the_back() {
        let d = scene();
        let mut g = GeometricMask::new(cfg(), &ExtractConfig::default(), 40, 30);
        let mut labels = vec![0i8; d.len()];
        let rep = g.step(&d, 0.001, &mut labels);
        // Back: 25 columns x 30 rows less the arm's 4 x 20; the arm and the box are regions too.
        assert_eq!(rep.labelled, 25 * 30 - 4 * 20);
        assert_eq!(rep.regions, 3);
        assert_eq!(labels[10 * 40 + 6], 13, "back");
        assert_eq!(labels[10 * 40 + 13], -1, "arm in front");
        assert_eq!(labels[10 * 40 + 2], -1, "wall out of range");
        assert_eq!(labels[28 * 40 + 37], -1, "box");
        // Allocation-free after construction: the queue's capacity is untouched.
        let cap = g.queue.capacity();
        g.step(&d, 0.001, &mut labels);
        assert_eq!(g.queue.capacity(), cap);
    }

    #[test]
    fn a_too_small_region_or_a_wrong_size_labels_nothing() {
        let d = scene();
        let mut g = GeometricMask::new(
            GeometricConfig { min_pixels: 10_000, ..cfg() },
            &ExtractConfig::default(),
            40,
            30,
        );
        let mut labels = vec![0i8; d.len()];
        assert_eq!(g.step(&d, 0.001, &mut labels).labelled, 0);
        assert!(labels.iter().all(|&l| l == -1));
        let mut short = vec![0i8; 10];
        assert_eq!(g.step(&d[..10], 0.001, &mut short), GeometricReport::default());
    }
}
