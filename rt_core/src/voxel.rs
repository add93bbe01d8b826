//! Voxel downsampling: one centroid per occupied voxel, with Open3D's `voxel_down_sample` rules.
//!
//! Open3D places the grid at `min_bound − v/2` and assigns point p to voxel
//! `floor((p − (min_bound − v/2)) / v)` per axis, then averages the points of each voxel in input
//! order. This module uses the same grid and the same summation order, so the centroids agree to
//! the last bit. Instead of a hash map it packs the three voxel indices into one integer key and
//! sorts (key, index) pairs with an LSD radix sort: strictly O(N) — `passes × N` with
//! `passes = ceil(key_bits / 11)` (2 for a 0.5 m back at 5 mm) — no probing worst case, no
//! allocation after [`VoxelGrid::new`], and an output ordered by (ix, iy, iz), which is
//! deterministic and what the tests compare against.

use crate::cloud::{PointCloud, bounds, is_finite};
use crate::error::{Error, check_range};
use crate::{Point, Real};

const DIGIT_BITS: u32 = 11;
const BUCKETS: usize = 1 << DIGIT_BITS;

/// Voxel downsampling parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VoxelConfig {
    /// Voxel edge length (m).
    pub voxel_size: Real,
}

impl VoxelConfig {
    /// Checks the voxel size, naming the key.
    pub fn validate(&self) -> Result<(), Error> {
        check_range("model.voxel_size_m", self.voxel_size, 1e-4, 0.5, "1e-4..=0.5 m")
    }
}

/// Health of one downsampling step.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct VoxelReport {
    /// Points read.
    pub points_in: usize,
    /// Non-finite points skipped.
    pub non_finite: usize,
    /// Occupied voxels.
    pub voxels: usize,
    /// Centroids written.
    pub points_out: usize,
    /// Centroids dropped because the output cloud was full.
    pub truncated: usize,
    /// Radix passes the sort needed (the O(N) constant).
    pub passes: u32,
}

/// The downsampler; every buffer is sized for `max_points` inputs at construction.
#[derive(Debug, Clone)]
pub struct VoxelGrid {
    cfg: VoxelConfig,
    keys: Vec<u64>,
    idx: Vec<u32>,
    keys_tmp: Vec<u64>,
    idx_tmp: Vec<u32>,
    hist: Vec<usize>,
    max_points: usize,
}

impl VoxelGrid {
    /// Allocates the sort buffers for up to `max_points` input points.
    pub fn new(cfg: &VoxelConfig, max_points: usize) -> Result<Self, Error> {
        cfg.validate()?;
        Ok(Self {
            cfg: *cfg,
            keys: Vec::with_capacity(max_points),
            idx: Vec::with_capacity(max_points),
            keys_tmp: vec![0; max_points],
            idx_tmp: vec![0; max_points],
            hist: vec![0; BUCKETS],
            max_points,
        })
    }

    /// The voxel size in use.
    pub fn voxel_size(&self) -> Real {
        self.cfg.voxel_size
    }

    /// Writes one centroid per occupied voxel of `input` into `out` (cleared first).
    pub fn step(&mut self, input: &[Point], out: &mut PointCloud) -> Result<VoxelReport, Error> {
        if input.len() > self.max_points {
            return Err(Error::Capacity {
                what: "voxel input points",
                got: input.len(),
                capacity: self.max_points,
            });
        }
        out.clear();
        let mut rep = VoxelReport { points_in: input.len(), ..Default::default() };
        let v = self.cfg.voxel_size;
        // Bounds over finite points only, like Open3D after RemoveNonFinitePoints.
        let (lo, hi) = bounds(input.iter().filter(|p| is_finite(p)))
            .ok_or(Error::Empty { what: "voxel input (no finite point)" })?;
        let origin = grid_origin(&lo, v);
        let mut bits = [0u32; 3];
        for k in 0..3 {
            let cells = ((hi[k] - origin[k]) / v).floor() + 1.0;
            if !(cells.is_finite() && cells < (1u64 << 40) as Real) {
                return Err(Error::VoxelExtent { extent_m: hi[k] - lo[k], voxel_m: v });
            }
            bits[k] = 64 - (cells as u64).leading_zeros();
        }
        let total_bits = bits.iter().sum::<u32>();
        if total_bits > 63 {
            return Err(Error::VoxelExtent {
                extent_m: (0..3).map(|k| hi[k] - lo[k]).fold(0.0, Real::max),
                voxel_m: v,
            });
        }
        self.keys.clear();
        self.idx.clear();
        for (i, p) in input.iter().enumerate() {
            if !is_finite(p) {
                rep.non_finite += 1;
                continue;
            }
            let c = voxel_index(p, &origin, v);
            let key = (c[0] << (bits[1] + bits[2])) | (c[1] << bits[2]) | c[2];
            self.keys.push(key);
            self.idx.push(i as u32);
        }
        rep.passes = self.radix_sort(total_bits);
        // Average each run of equal keys, summing in input order (the sort is stable).
        let n = self.keys.len();
        let mut start = 0;
        while start < n {
            let key = self.keys[start];
            let mut end = start;
            let mut sum = nalgebra::Vector3::<Real>::zeros();
            while end < n && self.keys[end] == key {
                sum += input[self.idx[end] as usize].coords;
                end += 1;
            }
            rep.voxels += 1;
            let centroid = Point::from(sum / (end - start) as Real);
            match out.push(centroid) {
                Ok(()) => rep.points_out += 1,
                Err(_) => rep.truncated += 1,
            }
            start = end;
        }
        Ok(rep)
    }

    /// Stable LSD radix sort of (keys, idx) by key; returns the number of passes. The passes
    /// alternate between the buffers and the temporaries (no copy back after each; one at the
    /// end when the count is odd).
    fn radix_sort(&mut self, total_bits: u32) -> u32 {
        let n = self.keys.len();
        let passes = total_bits.div_ceil(DIGIT_BITS).max(1);
        for pass in 0..passes {
            let shift = pass * DIGIT_BITS;
            let (src_k, src_i, dst_k, dst_i) = if pass % 2 == 0 {
                (&self.keys[..], &self.idx[..], &mut self.keys_tmp[..n], &mut self.idx_tmp[..n])
            } else {
                (&self.keys_tmp[..n], &self.idx_tmp[..n], &mut self.keys[..], &mut self.idx[..])
            };
            radix_pass(src_k, src_i, dst_k, dst_i, shift, &mut self.hist);
        }
        if passes % 2 == 1 {
            self.keys.copy_from_slice(&self.keys_tmp[..n]);
            self.idx.copy_from_slice(&self.idx_tmp[..n]);
        }
        passes
    }
}

/// One stable counting-sort pass of (`keys`, `idx`) by the digit at `shift` into (`out_k`,
/// `out_i`), `hist` the buckets' counts.
fn radix_pass(
    keys: &[u64],
    idx: &[u32],
    out_k: &mut [u64],
    out_i: &mut [u32],
    shift: u32,
    hist: &mut [usize],
) {
    hist.fill(0);
    for &k in keys {
        hist[((k >> shift) as usize) & (BUCKETS - 1)] += 1;
    }
    let mut acc = 0;
    for h in hist.iter_mut() {
        let c = *h;
        *h = acc;
        acc += c;
    }
    for (&k, &i) in keys.iter().zip(idx) {
        let b = ((k >> shift) as usize) & (BUCKETS - 1);
        let dst = hist[b];
        hist[b] += 1;
        out_k[dst] = k;
        out_i[dst] = i;
    }
}

/// Open3D's grid origin: the cloud's minimum bound minus half a voxel.
#[inline]
pub fn grid_origin(min_bound: &Point, v: Real) -> Point {
    Point::new(min_bound.x - v * 0.5, min_bound.y - v * 0.5, min_bound.z - v * 0.5)
}

/// Open3D's voxel index of `p`: `floor((p − origin) / v)` per axis (non-negative inside bounds).
#[inline]
pub fn voxel_index(p: &Point, origin: &Point, v: Real) -> [u64; 3] {
    [0, 1, 2].map(|k| ((p[k] - origin[k]) / v).floor().max(0.0) as u64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    fn lcg(seed: &mut u64) -> Real {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((*seed >> 11) as Real) / ((1u64 << 53) as Real)
    }

    /// Reference: a map from voxel index to the running sum, as Open3D does it.
    fn reference(pts: &[Point], v: Real) -> Vec<Point> {
        let (lo, _) = bounds(pts).unwrap();
        let o = grid_origin(&lo, v);
        let mut m: BTreeMap<[u64; 3], (nalgebra::Vector3<Real>, usize)> = BTreeMap::new();
        for p in pts {
            let e = m.entry(voxel_index(p, &o, v)).or_insert((nalgebra::Vector3::zeros(), 0));
            e.0 += p.coords;
            e.1 += 1;
        }
        m.values().map(|(s, n)| Point::from(s / *n as Real)).collect()
    }

    #[test]
    fn matches_a_hash_map_reference_exactly() {
        let mut s = 5;
        let pts: Vec<Point> = (0..20000)
            .map(|_| Point::new(lcg(&mut s) * 0.4 - 0.2, lcg(&mut s) * 0.5, 0.9 + lcg(&mut s) * 0.1))
            .collect();
        let mut g = VoxelGrid::new(&VoxelConfig { voxel_size: 0.01 }, pts.len()).unwrap();
        let mut out = PointCloud::with_capacity(pts.len());
        let rep = g.step(&pts, &mut out).unwrap();
        let want = reference(&pts, 0.01);
        assert_eq!(rep.voxels, want.len());
        assert_eq!(out.points(), want.as_slice());
        assert_eq!(rep.truncated, 0);
    }

    #[test]
    fn overflow_truncates_and_reports() {
        let pts: Vec<Point> = (0..100).map(|i| Point::new(i as Real * 0.1, 0.0, 1.0)).collect();
        let mut g = VoxelGrid::new(&VoxelConfig { voxel_size: 0.01 }, 100).unwrap();
        let mut out = PointCloud::with_capacity(40);
        let rep = g.step(&pts, &mut out).unwrap();
        assert_eq!((rep.voxels, rep.points_out, rep.truncated), (100, 40, 60));
    }

    #[test]
    fn non_finite_points_are_skipped_and_counted() {
        let mut pts: Vec<Point> = (0..10).map(|i| Point::new(i as Real * 0.02, 0.0, 1.0)).collect();
        pts[3].x = Real::NAN;
        pts[7].z = Real::INFINITY;
        let mut g = VoxelGrid::new(&VoxelConfig { voxel_size: 0.01 }, 10).unwrap();
        let mut out = PointCloud::with_capacity(10);
        let rep = g.step(&pts, &mut out).unwrap();
        assert_eq!((rep.non_finite, rep.points_out), (2, 8));
        let all_nan = vec![Point::new(Real::NAN, 0.0, 0.0); 3];
        assert!(matches!(g.step(&all_nan, &mut out), Err(Error::Empty { .. })));
    }

    #[test]
    fn rejects_bad_size_and_huge_extent() {
        assert!(matches!(
            VoxelGrid::new(&VoxelConfig { voxel_size: 0.0 }, 1),
            Err(Error::InvalidConfig { key: "model.voxel_size_m", .. })
        ));
        let mut g = VoxelGrid::new(&VoxelConfig { voxel_size: 1e-4 }, 2).unwrap();
        let pts = [Point::new(0.0, 0.0, 0.0), Point::new(1e9, 1e9, 1e9)];
        let mut out = PointCloud::with_capacity(2);
        assert!(matches!(g.step(&pts, &mut out), Err(Error::VoxelExtent { .. })));
    }
}
