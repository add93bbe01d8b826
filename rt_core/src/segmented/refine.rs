//! One refinement iteration: association under the current band transforms, hat-weighted pair
//! sums per band (point to point, or point to plane with P's normals), the smoothness
//! pseudo-pairs at the band boundaries, and each band's solve (closed form, or one Gauss-Newton
//! step); bands with too few pairs take the blend of their nearest solved neighbours.

use super::band_map::BandMap;
use super::bands::MAX_SEGMENTS;
use super::blend::blend;
use super::config::SegmentedConfig;
use super::layout::{ANCHORS, Layout};
use super::spine::{SpinePoint, add_spine_ties};
use crate::icp::Objective;
use crate::icp::kernel::{Kernel, weight};
use crate::icp::plane::PlaneSums;
use crate::icp::umeyama::{PairSums, rigid_from_sums};
use crate::nn_index::{Memo, ModelIndex, Nearest};
use crate::{Point, Real, Vector};
use nalgebra::{Isometry3, Matrix3};

/// What one association pass found, per band.
#[derive(Debug, Clone, Copy)]
pub struct Pass {
    /// Hat-weighted pair sums of each band (its point-to-point data term).
    pub sums: [PairSums; MAX_SEGMENTS],
    /// Hat- and kernel-weighted point-to-plane normal equations of each band, about the band's
    /// moved centroid T_k c_k (filled only with model normals).
    pub plane: [PlaneSums; MAX_SEGMENTS],
    /// Pairs whose model point lies in each band's extent (nearest centre).
    pub pairs: [usize; MAX_SEGMENTS],
    /// Σ squared pair distance of those pairs (m², measured in P's frame).
    pub sse: [Real; MAX_SEGMENTS],
    /// Finite points of Q.
    pub finite: usize,
}

/// Correspondences of the piecewise-rigid model (Eq. (1)'s nearest-within-τ pairs, per band):
/// each finite q is placed in P's frame at x = (1 − f) T_k⁻¹q + f T_{k+1}⁻¹q, with (k, f) the hat
/// weights at the axis coordinate of global⁻¹q (bounded: no per-point state, no search over
/// bands), and paired with the nearest model point p within τ of x. The pair enters band j's
/// sums with p's own hat weight w_j(p). One index query per q. With `normals` (P's, with the
/// kernel on the residual), the pair enters band j's point-to-plane sums instead:
/// residual (T_j p − q)·R_j n(p), weight w_j(p)·w(r) (Chen & Medioni, as [`crate::icp::plane`]).
/// `search` holds the search's buffers; with `hinted`, the last pass was over the same `q` and
/// `edges`, and its searches' memos apply ([`ModelIndex::nearest_batch`]).
#[allow(clippy::too_many_arguments)]
pub fn associate(
    index: &ModelIndex,
    layout: &Layout,
    global: &Isometry3<Real>,
    t: &[Isometry3<Real>; MAX_SEGMENTS],
    q: &[Point],
    tau2: Real,
    normals: Option<(&[Vector], &Kernel)>,
    outline: Option<&OutlinePairs>,
    search: &mut Search,
    hinted: bool,
) -> Pass {
    let (axis, bands) = (&layout.axis, &layout.bands);
    let mut pass = Pass {
        sums: std::array::from_fn(|k| {
            let c = layout.centroids[k];
            PairSums::new(c.coords, (t[k] * c).coords)
        }),
        plane: [PlaneSums::default(); MAX_SEGMENTS],
        pairs: [0; MAX_SEGMENTS],
        sse: [0.0; MAX_SEGMENTS],
        finite: 0,
    };
    let fwd: [Matrix3<Real>; MAX_SEGMENTS] =
        std::array::from_fn(|k| t[k].rotation.to_rotation_matrix().into_inner());
    let centres: [Point; MAX_SEGMENTS] = std::array::from_fn(|k| t[k] * layout.centroids[k]);
    // q in P's frame under the blended band transforms.
    let map = BandMap::new(layout, global, t);
    let Search { found, memo, edge_memo } = search;
    nearest_all(index, &map, q, memo, hinted, found);
    for (qi, f) in q.iter().zip(found.iter()) {
        if !crate::cloud::is_finite(qi) {
            continue;
        }
        pass.finite += 1;
        let Some((i, p, d2)) = f.get() else { continue };
        if d2 > tau2 {
            continue;
        }
        let s = axis.coordinate(&p);
        let (j, g) = bands.hat(s);
        for (b, w) in [(j, 1.0 - g), (j + 1, g)] {
            if w <= 0.0 {
                continue;
            }
            match normals {
                Some((n, kernel)) => {
                    let y = Point::from(fwd[b] * p.coords + t[b].translation.vector);
                    let nb = fwd[b] * n[i as usize];
                    let r = (y - qi).dot(&nb);
                    pass.plane[b].add(&y, &nb, qi, &centres[b], w * weight(kernel, r));
                }
                None => pass.sums[b].add(&p, qi, w),
            }
        }
        let b = bands.band_of(s);
        pass.pairs[b] += 1;
        pass.sse[b] += d2;
    }
    // The outline: each edge point of Q with the nearest edge point of P, point to point
    // (its along-edge part is near zero for a nearest pair; across the edge it pins the band's
    // slide and turn), kernel-weighted like the surface pairs; not counted in the fitness.
    if let Some(o) = outline {
        nearest_all(o.index, &map, o.points, edge_memo, hinted, found);
        for (e, f) in o.points.iter().zip(found.iter()) {
            let Some((_, p, d2)) = f.get() else { continue };
            if d2 > o.tau2 {
                continue;
            }
            let (j, g) = bands.hat(axis.coordinate(&p));
            for (b, w) in [(j, 1.0 - g), (j + 1, g)] {
                if w <= 0.0 {
                    continue;
                }
                let y = Point::from(fwd[b] * p.coords + t[b].translation.vector);
                match normals {
                    Some((_, kernel)) => {
                        let kw = weight(kernel, (y - e).norm());
                        add_point_pair(&mut pass.plane[b], &y, e, &centres[b], o.weight * w * kw);
                    }
                    None => pass.sums[b].add(&p, e, o.weight * w),
                }
            }
        }
    }
    pass
}

/// The nearest model point of every finite point of `pts` mapped into P's frame by `map`, into
/// `found` (one entry per point, none for a non-finite one), all queries ahead of the sums:
/// they overlap in memory ([`ModelIndex::nearest_batch`]; `memo` and `reuse` as there).
fn nearest_all(
    index: &ModelIndex,
    map: &BandMap,
    pts: &[Point],
    memo: &mut Vec<Memo>,
    reuse: bool,
    found: &mut Vec<Nearest>,
) {
    let xs = pts.iter().map(|e| crate::cloud::is_finite(e).then(|| map.to_model(e)));
    index.nearest_batch(xs, memo, reuse, found);
}

/// The association's search buffers, sized once: the results of a pass and what its searches
/// left for the next pass over the same points of Q and of the outline ([`Memo`]).
#[derive(Debug, Clone)]
pub struct Search {
    found: Vec<Nearest>,
    memo: Vec<Memo>,
    edge_memo: Vec<Memo>,
}

impl Search {
    /// For at most `points` points of Q and `edges` outline points.
    pub fn new(points: usize, edges: usize) -> Self {
        Self {
            found: Vec::with_capacity(points.max(edges)),
            memo: Vec::with_capacity(points),
            edge_memo: Vec::with_capacity(edges),
        }
    }
}

/// The outline term's inputs for one frame: P's edge index, Q's edge points, the weight of a
/// pair and the squared threshold.
#[derive(Debug, Clone, Copy)]
pub struct OutlinePairs<'a> {
    /// Index over P's edge points (built at start-up).
    pub index: &'a ModelIndex,
    /// This frame's edge points.
    pub points: &'a [Point],
    /// Weight of one pair relative to a surface pair.
    pub weight: Real,
    /// Squared correspondence threshold (m²).
    pub tau2: Real,
}

/// Adds the smoothness pseudo-pairs (a, T_nb a) of one boundary's anchors, weight `w` each.
fn add_anchors(sums: &mut PairSums, anchors: &[Point; ANCHORS], neighbour: &Isometry3<Real>, w: Real) {
    for a in anchors {
        sums.add(a, &(neighbour * a), w);
    }
}

/// A point-to-point pseudo-pair (y = T_k a, `target`) in point-to-plane form: ‖y − target‖² is
/// the sum of three plane residuals along the axes, linearised about T_k with the centre `c`.
fn add_point_pair(sums: &mut PlaneSums, y: &Point, target: &Point, c: &Point, w: Real) {
    for e in [Vector::x(), Vector::y(), Vector::z()] {
        sums.add(y, &e, target, c, w);
    }
}

/// The smoothness pseudo-pairs (T_k a, T_nb a) of one boundary's anchors in point-to-plane
/// form, linearised about `own` (T_k).
fn add_anchor_planes(
    sums: &mut PlaneSums,
    anchors: &[Point; ANCHORS],
    own: &Isometry3<Real>,
    neighbour: &Isometry3<Real>,
    c: &Point,
    w: Real,
) {
    for a in anchors {
        add_point_pair(sums, &(own * a), &(neighbour * a), c, w);
    }
}

/// A weak prior tying band k to the straight-line trend of its neighbours (`target`, see
/// [`trend`]): pseudo-pairs (T_k a, B_k a) for the seven points a = c_k and c_k ± L e_i
/// (L = [`PRIOR_LENGTH_M`]), along the three axes, of total weight `weight` = ε (see
/// [`TREND_PRIOR`]) times the band's count of model points. A band half hidden by the arm has
/// little data, and a smooth stretch of back leaves some of its motion barely constrained (it
/// slides along itself): without a prior a band carried over frames drifts (measured: 5.6 cm
/// sideways on a pure bow, strokerd eval --only pitch/middle --runs 2, #1, the bands below the
/// ball hidden by the arm). Tied to the global T instead, a hidden band cannot follow a twist's
/// shear (yaw/higher 4.5–5.8 cm off). The trend is rigid when the neighbours are and continues a
/// shear when they shear; scaled by what the band has when fully seen, the prior is negligible
/// for a band in full view and grows as its share of its data shrinks.
fn add_trend_prior(
    s: &mut PlaneSums,
    own: &Isometry3<Real>,
    target: &Isometry3<Real>,
    c_model: &Point,
    c: &Point,
    weight: Real,
) {
    let w = weight / 7.0;
    let axes = [Vector::x(), Vector::y(), Vector::z()];
    let star = std::iter::once(*c_model)
        .chain(axes.iter().flat_map(|e| [c_model + PRIOR_LENGTH_M * e, c_model - PRIOR_LENGTH_M * e]));
    for a in star {
        add_point_pair(s, &(own * a), &(target * a), c, w);
    }
}

/// The trend of band k's neighbours at its centre: the midway blend of T_{k−1} and T_{k+1} for
/// an inner band (the bands are equally spaced: a straight-line trend), the one neighbour for
/// an end band (K ≥ 2 always: the config allows no fewer). Extrapolating the next two at an
/// end instead (blend at f = −1) makes the neighbour coupling amplify a zigzag between
/// iterations.
fn trend(layout: &Layout, t: &[Isometry3<Real>; MAX_SEGMENTS], k: usize) -> Isometry3<Real> {
    let n = layout.bands.count;
    match k {
        0 => t[1],
        k if k + 1 >= n => t[n - 2],
        k => blend(&t[k - 1], &t[k + 1], 0.5, &layout.axis.point_at(layout.bands.centre(k))),
    }
}

/// A band's step is kept only if it turns less than [`MAX_STEP_RAD`] and moves its centre `c`
/// less than [`MAX_STEP_M`]: one frame never throws a band (and the path on it) across the back.
fn plausible_step(prev: &Isometry3<Real>, next: &Isometry3<Real>, c: &Point) -> bool {
    let d = next * prev.inverse();
    d.rotation.angle() < MAX_STEP_RAD && (d * c - c).norm() < MAX_STEP_M
}

/// ε of [`add_trend_prior`] (relative to a band's count of model points).
pub const TREND_PRIOR: Real = 0.005;
/// See [`add_trend_prior`] (m): about a band's half-extent.
const PRIOR_LENGTH_M: Real = 0.1;
/// See [`plausible_step`] (5°).
const MAX_STEP_RAD: Real = 0.087;
/// See [`plausible_step`] (m).
const MAX_STEP_M: Real = 0.03;

/// Solves every band into `out`: T_k minimises
///   Σ_pairs w_k(p) ‖q − T p‖² + λ Σ_{nb = k±1} Σ_{a ∈ anchors(k, nb)} ‖T_nb a − T a‖²
/// in closed form (Umeyama, [`rigid_from_sums`]), with the neighbours at their previous values
/// (`prev`, Jacobi style) and λ = `cfg.smoothness` × (pairs / K) / ANCHORS: one boundary weighs
/// `smoothness` times an average band's data. A band with fewer than `cfg.min_points` pairs (or a
/// degenerate solve) is not solved: it takes the blend of its nearest solved neighbours at its
/// centre, or the one solved neighbour's transform, or keeps `prev` when none was solved.
/// Returns the number of bands so filled. With `cfg.objective` point to plane it solves the
/// point-to-plane sums instead, one Gauss-Newton step from `prev` with the anchors as
/// point-to-point residuals and the weak prior toward the neighbours' trend ([`add_trend_prior`]).
pub fn solve(
    layout: &Layout,
    pass: &Pass,
    prev: &[Isometry3<Real>; MAX_SEGMENTS],
    cfg: &SegmentedConfig,
    spine: &[Option<SpinePoint>; MAX_SEGMENTS],
    out: &mut [Isometry3<Real>; MAX_SEGMENTS],
) -> usize {
    let (smoothness, min_points) = (cfg.smoothness, cfg.min_points);
    let plane = cfg.objective == Objective::PointToPlane;
    let n = layout.bands.count;
    let total: usize = pass.pairs[..n].iter().sum();
    let lambda = smoothness * (total as Real / n as Real) / ANCHORS as Real;
    // Each band's spine-tie weight, `spine_tie` per pair ([`add_spine_ties`] takes the weaker
    // band's of each tie).
    let ties: [Real; MAX_SEGMENTS] = std::array::from_fn(|k| cfg.spine_tie * pass.pairs[k] as Real);
    let mut solved = [false; MAX_SEGMENTS];
    for k in 0..n {
        out[k] = prev[k];
        if pass.pairs[k] < min_points {
            continue;
        }
        let solved_k = if plane {
            let c = prev[k] * layout.centroids[k];
            let mut s = pass.plane[k];
            if lambda > 0.0 {
                if k > 0 {
                    add_anchor_planes(&mut s, &layout.anchors[k - 1], &prev[k], &prev[k - 1], &c, lambda);
                }
                if k + 1 < n {
                    add_anchor_planes(&mut s, &layout.anchors[k], &prev[k], &prev[k + 1], &c, lambda);
                }
            }
            let weight = TREND_PRIOR * layout.model_weight[k];
            add_trend_prior(&mut s, &prev[k], &trend(layout, prev, k), &layout.centroids[k], &c, weight);
            if cfg.spine_tie > 0.0 {
                add_spine_ties(&mut s, k, prev, spine, n, &c, &ties);
            }
            s.step(&prev[k], &c).filter(|t| plausible_step(&prev[k], t, &c))
        } else {
            let mut s = pass.sums[k];
            if lambda > 0.0 {
                if k > 0 {
                    add_anchors(&mut s, &layout.anchors[k - 1], &prev[k - 1], lambda);
                }
                if k + 1 < n {
                    add_anchors(&mut s, &layout.anchors[k], &prev[k + 1], lambda);
                }
            }
            rigid_from_sums(&s)
        };
        if let Some(t) = solved_k {
            out[k] = t;
            solved[k] = true;
        }
    }
    let mut filled = 0;
    for k in (0..n).filter(|&k| !solved[k]) {
        filled += 1;
        let left = (0..k).rev().find(|&i| solved[i]);
        let right = (k + 1..n).find(|&i| solved[i]);
        let c = |i: usize| layout.bands.centre(i);
        out[k] = match (left, right) {
            (Some(l), Some(r)) => {
                let f = (c(k) - c(l)) / (c(r) - c(l));
                blend(&out[l], &out[r], f, &layout.axis.point_at(c(k)))
            }
            (Some(i), None) | (None, Some(i)) => out[i],
            (None, None) => prev[k],
        };
    }
    filled
}
