//! The model-side layout of the refinement, fixed at construction: each band's hat-weighted
//! centroid (the offset its pair sums are taken about) and the anchor points of each band
//! boundary, which carry the smoothness pseudo-pairs tying neighbouring bands together.

use super::bands::{Axis, Bands, MAX_SEGMENTS, MIN_EXTENT_M};
use crate::degraded::Reason;
use crate::error::Error;
use crate::{Point, Real, Vector};
use nalgebra::{Matrix3, SymmetricEigen};

/// Anchor points per band boundary: the one nearest the boundary window's centroid and the
/// extremes of the window in 8 directions of the plane spanned by the axis and P's lateral
/// direction there, so they are never collinear and pin all 6 degrees of freedom.
pub const ANCHORS: usize = 9;

/// A unit vector perpendicular to the unit vector `d`.
fn perpendicular(d: &Vector) -> Vector {
    let a = if d.x.abs() < 0.9 { Vector::x() } else { Vector::y() };
    d.cross(&a).normalize()
}

/// Anchors of the boundary between bands k and k + 1 (at s = c_k + h/2): points of P within
/// h/2 of it — the one nearest their centroid and the extremes along cos θ e + sin θ d for
/// θ = 0°, 45°, …, 315°, with e the principal direction of their spread across the axis.
/// Without any P point there (a gap), synthetic points around the axis point.
pub fn boundary_anchors(p: &[Point], axis: &Axis, bands: &Bands, k: usize) -> [Point; ANCHORS] {
    let b = bands.centre(k) + 0.5 * bands.spacing;
    let near = |q: &&Point| (axis.coordinate(q) - b).abs() <= 0.5 * bands.spacing;
    let n = p.iter().filter(near).count();
    let d = axis.dir;
    if n == 0 {
        let (c, e, r) = (axis.point_at(b), perpendicular(&d), 0.5 * bands.spacing);
        return std::array::from_fn(|i| {
            let th = (i as Real - 1.0) * std::f64::consts::FRAC_PI_4;
            if i == 0 { c } else { c + r * (th.cos() * e + th.sin() * d) }
        });
    }
    let m = p.iter().filter(near).fold(Vector::zeros(), |a, q| a + q.coords) / n as Real;
    let mut cov = Matrix3::zeros();
    for q in p.iter().filter(near) {
        let v = q.coords - m;
        let v = v - v.dot(&d) * d;
        cov += v * v.transpose();
    }
    let eig = SymmetricEigen::new(cov);
    let imax = eig.eigenvalues.imax();
    let e = eig.eigenvectors.column(imax).into_owned();
    let e = if eig.eigenvalues[imax] > 1e-12 && e.norm() > 0.5 { e.normalize() } else { perpendicular(&d) };
    let best = |score: &dyn Fn(&Point) -> Real| {
        *p.iter().filter(near).max_by(|a, b| score(a).total_cmp(&score(b))).unwrap_or(&Point::from(m))
    };
    std::array::from_fn(|i| {
        if i == 0 {
            best(&|q| -(q.coords - m).norm_squared())
        } else {
            let th = (i as Real - 1.0) * std::f64::consts::FRAC_PI_4;
            let u = th.cos() * e + th.sin() * d;
            best(&|q| (q.coords - m).dot(&u))
        }
    })
}

/// The hat-weighted centroid of each band (the offset its pair sums are taken about) and its
/// hat-weighted count of model points (how much data the band has when all of it is seen).
pub fn band_centroids(
    p: &[Point],
    axis: &Axis,
    bands: &Bands,
) -> ([Point; MAX_SEGMENTS], [Real; MAX_SEGMENTS]) {
    let mut sum = [Vector::zeros(); MAX_SEGMENTS];
    let mut w = [0.0; MAX_SEGMENTS];
    for q in p {
        let (k, f) = bands.hat(axis.coordinate(q));
        sum[k] += (1.0 - f) * q.coords;
        w[k] += 1.0 - f;
        sum[k + 1] += f * q.coords;
        w[k + 1] += f;
    }
    let c = std::array::from_fn(|k| {
        if k < bands.count && w[k] > 0.0 {
            Point::from(sum[k] / w[k])
        } else {
            axis.point_at(bands.centre(k.min(bands.count - 1)))
        }
    });
    (c, w)
}

/// Everything model-side the refinement needs, fixed at construction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Layout {
    /// The spine axis.
    pub axis: Axis,
    /// The bands along it.
    pub bands: Bands,
    /// Hat-weighted centroid of each band.
    pub centroids: [Point; MAX_SEGMENTS],
    /// Hat-weighted count of P's points in each band.
    pub model_weight: [Real; MAX_SEGMENTS],
    /// Anchors of the boundary between band k and k + 1 (entry k, k ≤ K − 2).
    pub anchors: [[Point; ANCHORS]; MAX_SEGMENTS - 1],
}

impl Layout {
    /// Coordinates, K bands between P's smallest and largest s, centroids and anchors.
    pub fn new(p: &[Point], axis: Axis, count: usize) -> Result<Self, Error> {
        let (lo, hi) = p
            .iter()
            .map(|q| axis.coordinate(q))
            .fold((Real::INFINITY, Real::NEG_INFINITY), |a, s| (a.0.min(s), a.1.max(s)));
        let bands = Bands::new(count, lo, hi)?;
        let mut anchors = [[axis.origin; ANCHORS]; MAX_SEGMENTS - 1];
        for (k, a) in anchors.iter_mut().enumerate().take(count - 1) {
            *a = boundary_anchors(p, &axis, &bands, k);
        }
        let (centroids, model_weight) = band_centroids(p, &axis, &bands);
        Ok(Self { axis, bands, centroids, model_weight, anchors })
    }
}

/// Why P cannot carry the bands' deformation, if it cannot: it spans less than
/// [`MIN_EXTENT_M`] along `axis` (no bands to lay), or fewer than two of the `count` bands hold
/// `min_points` of its points (a band with fewer pairs is never fitted, and with one fitted band
/// every band takes its transform: no bending). None when P suffices, or when `count` itself
/// is invalid (the construction then reports that). Start-up only: one pass over P.
pub fn shortfall(p: &[Point], axis: &Axis, count: usize, min_points: usize) -> Option<Reason> {
    let (lo, hi) = p
        .iter()
        .map(|q| axis.coordinate(q))
        .fold((Real::INFINITY, Real::NEG_INFINITY), |a, s| (a.0.min(s), a.1.max(s)));
    let extent = hi - lo;
    if extent.is_nan() || extent < MIN_EXTENT_M {
        return Some(Reason::ShortAlongSpine);
    }
    let bands = Bands::new(count, lo, hi).ok()?;
    let mut held = [0usize; MAX_SEGMENTS];
    for q in p {
        held[bands.band_of(axis.coordinate(q))] += 1;
    }
    let fitted = held.iter().take(count).filter(|&&n| n >= min_points).count();
    (fitted < 2).then_some(Reason::TooFewPoints)
}
