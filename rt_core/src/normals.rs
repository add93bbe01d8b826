//! Normals by PCA of each point's neighbourhood (paper Section II-C, steps 1–4).
//!
//! 1. neighbours of p: k nearest (default 30, Open3D's `KDTreeSearchParamKNN(30)`), or all
//!    within a radius up to a maximum count (`KDTreeSearchParamHybrid`);
//! 2. covariance of the neighbour positions;
//! 3. the normal is the eigenvector of the smallest eigenvalue;
//! 4. it is flipped so that it points along the orientation reference (default (0, 0, −1):
//!    z < 0 in the camera frame, toward the camera).
//!
//! A point whose neighbourhood cannot define a plane is flagged instead of being given a
//! garbage normal: fewer than `min_neighbours` neighbours, a (near) collinear neighbourhood
//! (second-smallest eigenvalue ≈ 0), or no dominant plane (smallest / middle eigenvalue above
//! `max_flatness`).

use crate::eigen3::symmetric_smallest_eigen;
use crate::error::{Error, check_range};
use crate::kdtree::{KnnQuery, NeighbourIndex, Neighbours};
use crate::{Point, Real, Vector};
use nalgebra::Matrix3;

/// How the neighbourhood of a point is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NeighbourSearch {
    /// The k nearest points (the point itself included, as Open3D counts).
    Knn {
        /// Neighbour count.
        k: usize,
    },
    /// Points within `radius`, at most `max_nn` of the nearest.
    Hybrid {
        /// Search radius (m).
        radius: Real,
        /// Cap on the neighbour count.
        max_nn: usize,
    },
}

/// Normal estimation parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalConfig {
    /// Neighbourhood rule.
    pub search: NeighbourSearch,
    /// Fewer neighbours than this (itself included) → flagged.
    pub min_neighbours: usize,
    /// λ_min / λ_mid above this → no dominant plane → flagged.
    pub max_flatness: Real,
    /// Normals are flipped to have a non-negative dot with this direction.
    pub orientation: Vector,
}

impl Default for NormalConfig {
    fn default() -> Self {
        Self {
            search: NeighbourSearch::Knn { k: 30 },
            min_neighbours: 5,
            max_flatness: 0.5,
            orientation: Vector::new(0.0, 0.0, -1.0),
        }
    }
}

/// Largest neighbour count accepted (bounds the per-point work and the buffer).
pub const MAX_NEIGHBOURS: usize = 256;

impl NormalConfig {
    /// Checks every value, naming the key.
    pub fn validate(&self) -> Result<(), Error> {
        let max = MAX_NEIGHBOURS as f64;
        match self.search {
            NeighbourSearch::Knn { k } => check_range("model.normals.k", k as f64, 3.0, max, "3..=256")?,
            NeighbourSearch::Hybrid { radius, max_nn } => {
                check_range("model.normals.radius_m", radius, 1e-4, 1.0, "1e-4..=1 m")?;
                check_range("model.normals.max_nn", max_nn as f64, 3.0, max, "3..=256")?;
            }
        }
        check_range("model.normals.min_neighbours", self.min_neighbours as f64, 3.0, max, "3..=256")?;
        check_range("model.normals.max_flatness", self.max_flatness, 0.0, 1.0, "0..=1")?;
        let n = self.orientation.norm();
        check_range("model.normals.orientation", n, 1e-9, Real::INFINITY, "a non-zero finite vector")?;
        Ok(())
    }

    fn query(&self) -> KnnQuery {
        match self.search {
            NeighbourSearch::Knn { k } => KnnQuery::knn(k),
            NeighbourSearch::Hybrid { radius, max_nn } => KnnQuery::radius(radius, max_nn),
        }
    }
}

/// Whether a point's normal can be trusted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NormalStatus {
    /// A plane fits the neighbourhood; the normal is valid.
    #[default]
    Ok,
    /// Too few neighbours to fit a plane.
    TooFewNeighbours,
    /// Neighbours (nearly) collinear or coincident: the plane is undefined.
    Collinear,
    /// Neighbourhood not flat enough for a dominant plane.
    NotPlanar,
}

/// Counts per status over one step.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct NormalReport {
    /// Points processed.
    pub points: usize,
    /// Valid normals.
    pub ok: usize,
    /// Flagged: too few neighbours.
    pub too_few: usize,
    /// Flagged: collinear neighbourhood.
    pub collinear: usize,
    /// Flagged: not planar.
    pub not_planar: usize,
    /// Normals flipped to match the orientation reference.
    pub flipped: usize,
}

/// The estimator: holds the neighbour buffer, sized at construction.
#[derive(Debug, Clone)]
pub struct NormalEstimator {
    cfg: NormalConfig,
    nb: Neighbours,
}

impl NormalEstimator {
    /// Validates the config and sizes the neighbour buffer.
    pub fn new(cfg: &NormalConfig) -> Result<Self, Error> {
        cfg.validate()?;
        let cap = match cfg.search {
            NeighbourSearch::Knn { k } => k,
            NeighbourSearch::Hybrid { max_nn, .. } => max_nn,
        };
        Ok(Self { cfg: *cfg, nb: Neighbours::with_capacity(cap) })
    }

    /// Estimates a normal for each of `points` (indexed by `index`, built on the same slice: the
    /// column grid for P, or a [`crate::kdtree::KdTree`]; both give the same neighbours).
    /// Flagged points get a zero normal and a non-Ok status.
    pub fn step<I: NeighbourIndex + ?Sized>(
        &mut self,
        points: &[Point],
        index: &I,
        normals: &mut [Vector],
        status: &mut [NormalStatus],
    ) -> Result<NormalReport, Error> {
        if index.indexed() != points.len() {
            return Err(Error::InputSize {
                what: "neighbour index points",
                got: index.indexed(),
                expected: points.len(),
            });
        }
        for (what, got) in [("normals", normals.len()), ("normal status", status.len())] {
            if got != points.len() {
                return Err(Error::InputSize { what, got, expected: points.len() });
            }
        }
        let mut rep = NormalReport { points: points.len(), ..Default::default() };
        let query = self.cfg.query();
        let reference = self.cfg.orientation.normalize();
        for (i, p) in points.iter().enumerate() {
            index.neighbour_set(p, query, &mut self.nb);
            let (n, s) = plane_normal(points, &self.nb, &self.cfg);
            let n =
                if s == NormalStatus::Ok { orient(n, &reference, &mut rep.flipped) } else { Vector::zeros() };
            match s {
                NormalStatus::Ok => rep.ok += 1,
                NormalStatus::TooFewNeighbours => rep.too_few += 1,
                NormalStatus::Collinear => rep.collinear += 1,
                NormalStatus::NotPlanar => rep.not_planar += 1,
            }
            normals[i] = n;
            status[i] = s;
        }
        Ok(rep)
    }
}

/// Steps 2–3: covariance of the neighbourhood and its smallest eigenvector, with the checks.
pub fn plane_normal(points: &[Point], nb: &Neighbours, cfg: &NormalConfig) -> (Vector, NormalStatus) {
    let n = nb.len();
    if n < cfg.min_neighbours {
        return (Vector::zeros(), NormalStatus::TooFewNeighbours);
    }
    let ([l0, l1, l2], v) = symmetric_smallest_eigen(&covariance(points, nb));
    if l2.is_nan() || l2 <= 0.0 || l1 <= l2 * 1e-10 {
        return (Vector::zeros(), NormalStatus::Collinear);
    }
    if l0.max(0.0) > cfg.max_flatness * l1 {
        return (Vector::zeros(), NormalStatus::NotPlanar);
    }
    (v, NormalStatus::Ok)
}

/// Covariance matrix of the neighbour positions (mean-centred, divided by n, as Open3D).
///
/// One pass over the neighbours (in any order), of offsets from the first of them: the offsets
/// are neighbourhood-sized, so `E[dd^T] − E[d]E[d]^T` loses no more than rounding of the
/// neighbourhood's own extent, unlike raw camera coordinates ~1 m away.
pub fn covariance(points: &[Point], nb: &Neighbours) -> Matrix3<Real> {
    let Some(first) = nb.as_slice().first() else { return Matrix3::zeros() };
    let o = points[first.index as usize].coords;
    // Sums of d and of the upper triangle of d d^T: xx, xy, xz, yy, yz, zz.
    let (mut s, mut t) = (Vector::zeros(), [0.0; 6]);
    for m in nb.as_slice() {
        let d = points[m.index as usize].coords - o;
        s += d;
        t[0] += d.x * d.x;
        t[1] += d.x * d.y;
        t[2] += d.x * d.z;
        t[3] += d.y * d.y;
        t[4] += d.y * d.z;
        t[5] += d.z * d.z;
    }
    let inv = 1.0 / nb.len() as Real;
    let c = s * inv;
    let (xx, xy, xz) = (t[0] * inv - c.x * c.x, t[1] * inv - c.x * c.y, t[2] * inv - c.x * c.z);
    let (yy, yz, zz) = (t[3] * inv - c.y * c.y, t[4] * inv - c.y * c.z, t[5] * inv - c.z * c.z);
    Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz)
}

/// Step 4: flip `n` so it points along `reference` (Open3D's `orient_normals_to_align_with_direction`).
#[inline]
pub fn orient(n: Vector, reference: &Vector, flipped: &mut usize) -> Vector {
    if n.dot(reference) < 0.0 {
        *flipped += 1;
        -n
    } else {
        n
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid_index::GridIndex;
    use crate::kdtree::KdTree;

    fn lcg(seed: &mut u64) -> Real {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((*seed >> 11) as Real) / ((1u64 << 53) as Real)
    }

    /// Runs on the kd-tree and on the column grid and checks they agree exactly.
    fn run(points: &[Point], cfg: &NormalConfig) -> (Vec<Vector>, Vec<NormalStatus>, NormalReport) {
        let mut tree = KdTree::with_capacity(points.len());
        tree.build(points).unwrap();
        let mut grid = GridIndex::new(points.len());
        grid.build(points, 0.005).unwrap();
        let mut est = NormalEstimator::new(cfg).unwrap();
        let mut n = vec![Vector::zeros(); points.len()];
        let mut s = vec![NormalStatus::Ok; points.len()];
        let rep = est.step(points, &tree, &mut n, &mut s).unwrap();
        let (mut n2, mut s2) = (n.clone(), s.clone());
        assert_eq!(est.step(points, &grid, &mut n2, &mut s2).unwrap(), rep);
        // Same neighbour sets; only the summation order (the grid skips the sort) differs.
        assert_eq!(s2, s);
        assert!(n.iter().zip(&n2).all(|(a, b)| (a - b).norm() < 1e-12));
        (n, s, rep)
    }

    #[test]
    fn tilted_plane_gets_its_normal_toward_the_camera() {
        let mut seed = 1;
        let axis = Vector::new(0.3, -0.2, 1.0).normalize();
        let u = axis.cross(&Vector::x()).normalize();
        let v = axis.cross(&u);
        let pts: Vec<Point> = (0..2000)
            .map(|_| {
                Point::from(
                    Vector::new(0.0, 0.0, 1.0)
                        + u * (lcg(&mut seed) - 0.5) * 0.3
                        + v * (lcg(&mut seed) - 0.5) * 0.3,
                )
            })
            .collect();
        for search in [NeighbourSearch::Knn { k: 30 }, NeighbourSearch::Hybrid { radius: 0.03, max_nn: 30 }] {
            let (n, s, rep) = run(&pts, &NormalConfig { search, ..Default::default() });
            assert_eq!(rep.ok, pts.len());
            assert!(s.iter().all(|x| *x == NormalStatus::Ok));
            for ni in &n {
                assert!(ni.z < 0.0);
                assert!(ni.dot(&-axis) > (0.1f64).to_radians().cos(), "{ni:?}");
            }
        }
    }

    #[test]
    fn degenerate_neighbourhoods_are_flagged() {
        // A line: collinear.
        let line: Vec<Point> = (0..50).map(|i| Point::new(i as Real * 0.001, 0.0, 1.0)).collect();
        let (n, s, rep) = run(&line, &NormalConfig::default());
        assert_eq!(rep.collinear, 50);
        assert!(s.iter().all(|x| *x == NormalStatus::Collinear) && n.iter().all(|v| *v == Vector::zeros()));
        // An isotropic blob: no plane.
        let mut seed = 3;
        let blob: Vec<Point> =
            (0..500).map(|_| Point::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed))).collect();
        let (_, _, rep) = run(&blob, &NormalConfig::default());
        assert!(rep.not_planar > 250, "{rep:?}");
        // Isolated points with a radius search: too few neighbours.
        let sparse: Vec<Point> = (0..10).map(|i| Point::new(i as Real, 0.0, 1.0)).collect();
        let cfg = NormalConfig {
            search: NeighbourSearch::Hybrid { radius: 0.1, max_nn: 30 },
            ..Default::default()
        };
        let (_, _, rep) = run(&sparse, &cfg);
        assert_eq!(rep.too_few, 10);
    }

    #[test]
    fn invalid_config_names_the_key() {
        let bad = NormalConfig { search: NeighbourSearch::Knn { k: 1 }, ..Default::default() };
        assert!(matches!(
            NormalEstimator::new(&bad),
            Err(Error::InvalidConfig { key: "model.normals.k", .. })
        ));
        let bad = NormalConfig { orientation: Vector::zeros(), ..Default::default() };
        assert!(matches!(
            NormalEstimator::new(&bad),
            Err(Error::InvalidConfig { key: "model.normals.orientation", .. })
        ));
    }
}
