//! Spatial smoothing of the bands' bends: each band's reported bend is the weighted straight-line
//! fit, along the spine, of its own and its neighbours' bends (two on each side, the farther ones
//! at half weight), evaluated at its centre.
//!
//! Why: the marker and the path move with the blend of neighbouring bands, so what the person
//! feels and Table IV scores is the *difference* between neighbours. A 7 cm plate between two
//! bands turns about its normal by half their difference in sideways slide over the band spacing:
//! 1 mm of slide noise between neighbours is 0.4°, at the D435's noise floor. A back's twist and
//! bow vary smoothly along the spine (nearly linearly: each vertebra adds a share), so a local
//! straight-line fit keeps them exactly while it averages the bands' independent noise (the
//! difference between neighbours' fitted values has a third of the noise of the raw ones at equal
//! weights). The weights are the bands' pairs: a band the arm hides takes its bend from the
//! line through its better seen neighbours instead of from a guess.
//!
//! A bend is parameterised at its band's centroid c_k: the rotation vector ω_k and the centroid's
//! displacement d_k = D_k c_k − c_k, both linear in the twist angle for a twist about any axis.

use super::bands::{Bands, MAX_SEGMENTS};
use crate::{Point, Real, Vector};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};

/// A bend as the fit sees it: rotation vector and the centroid's displacement.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Bend {
    omega: Vector,
    disp: Vector,
}

fn to_bend(d: &Isometry3<Real>, c: &Point) -> Bend {
    Bend { omega: d.rotation.scaled_axis(), disp: d * c - c }
}

/// The isometry that rotates by `b.omega` about `c` and moves `c` by `b.disp`.
fn from_bend(b: &Bend, c: &Point) -> Isometry3<Real> {
    let r = UnitQuaternion::from_scaled_axis(b.omega);
    let t = c.coords + b.disp - r * c.coords;
    Isometry3::from_parts(Translation3::from(t), r)
}

/// Bands the fit reaches on each side of its own, and each one's weight by distance: the
/// nearest neighbours count fully, the next ones half (so that one hidden neighbour still leaves
/// a line through three seen bands).
const REACH: usize = 2;
const TAPER: [Real; REACH + 1] = [1.0, 1.0, 0.5];

/// The window of the fit for band k of n: k − 2 ..= k + 2, cut to 0..n.
fn window(k: usize, n: usize) -> std::ops::Range<usize> {
    k.saturating_sub(REACH)..(k + REACH + 1).min(n)
}

/// The weighted least-squares line y(s) = ȳ + b (s − s̄) through the window's positions `s` and
/// weights `w`, evaluated at `at`: the statistics of the positions, shared by every quantity
/// fitted over the same window (the rotation vector and the displacement).
struct LineFit<'a> {
    s: &'a [Real],
    w: &'a [Real],
    sw: Real,
    sbar: Real,
    /// Σ w (s − s̄)²; None when the positions do not spread (one weighted band): the weighted
    /// mean.
    sxx: Option<Real>,
    at: Real,
}

impl<'a> LineFit<'a> {
    /// None when no weight is positive.
    fn new(s: &'a [Real], w: &'a [Real], at: Real) -> Option<Self> {
        let sw: Real = w.iter().sum();
        if sw <= 0.0 {
            return None;
        }
        let sbar = s.iter().zip(w).map(|(s, w)| s * w).sum::<Real>() / sw;
        let sxx: Real = s.iter().zip(w).map(|(s, w)| w * (s - sbar) * (s - sbar)).sum();
        // Spread below 1 % of the span squared: a line through one point.
        let span = s.iter().cloned().fold(Real::NEG_INFINITY, Real::max)
            - s.iter().cloned().fold(Real::INFINITY, Real::min);
        let sxx = (sxx > 1e-4 * span * span * sw).then_some(sxx);
        Some(Self { s, w, sw, sbar, sxx, at })
    }

    /// The fitted value at `at` of the quantity `y(j)` of window entry j.
    fn value<F: Fn(usize) -> Vector>(&self, y: F) -> Vector {
        let (s, w) = (self.s, self.w);
        let ybar = (0..s.len()).fold(Vector::zeros(), |acc, j| acc + y(j) * w[j]) / self.sw;
        let Some(sxx) = self.sxx else { return ybar };
        let sxy =
            (0..s.len()).fold(Vector::zeros(), |acc, j| acc + (y(j) - ybar) * (w[j] * (s[j] - self.sbar)));
        ybar + sxy * ((self.at - self.sbar) / sxx)
    }
}

/// The bends `deform` (relative to the global T, at `centroids`), each replaced by the
/// `share`-weighted mix of itself and its window's line fit (weights `pairs`, at least 1e-3 so
/// that no window is empty); `share` 0 returns them unchanged. No heap: arrays of K.
pub fn smooth_bends(
    deform: &[Isometry3<Real>; MAX_SEGMENTS],
    centroids: &[Point; MAX_SEGMENTS],
    bands: &Bands,
    pairs: &[usize; MAX_SEGMENTS],
    share: Real,
) -> [Isometry3<Real>; MAX_SEGMENTS] {
    let n = bands.count;
    if share <= 0.0 || n < 2 {
        return *deform;
    }
    let mut out = *deform;
    for (k, o) in out.iter_mut().enumerate().take(n) {
        let win = window(k, n);
        let m = win.len();
        let (mut s, mut w) = ([0.0; 2 * REACH + 1], [0.0; 2 * REACH + 1]);
        let mut b = [Bend { omega: Vector::zeros(), disp: Vector::zeros() }; 2 * REACH + 1];
        for (i, j) in win.enumerate() {
            s[i] = bands.centre(j);
            w[i] = (pairs[j] as Real).max(1e-3) * TAPER[j.abs_diff(k)];
            // Band j's bend seen at band k's centroid: its rotation, and where it moves c_k.
            b[i] = to_bend(&deform[j], &centroids[k]);
        }
        if let Some(line) = LineFit::new(&s[..m], &w[..m], bands.centre(k)) {
            let (omega, disp) = (line.value(|i| b[i].omega), line.value(|i| b[i].disp));
            let own = to_bend(&deform[k], &centroids[k]);
            let mixed = Bend {
                omega: own.omega + (omega - own.omega) * share,
                disp: own.disp + (disp - own.disp) * share,
            };
            *o = from_bend(&mixed, &centroids[k]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Bands along y (0.05 m apart from y = 0.025), centroids on the axis, each band's bend a
    /// rotation about the vertical axis x = 0, z = `depth` by `angle(k)`: a twist.
    fn twisted(
        angle: impl Fn(usize) -> Real,
        depth: Real,
    ) -> ([Isometry3<Real>; MAX_SEGMENTS], [Point; MAX_SEGMENTS], Bands) {
        let bands = Bands::new(6, 0.0, 0.3).unwrap();
        let centroids = std::array::from_fn(|k| Point::new(0.0, bands.centre(k), 0.0));
        let pivot = Point::new(0.0, 0.0, depth);
        let d = std::array::from_fn(|k| {
            let r = UnitQuaternion::from_scaled_axis(Vector::y() * angle(k));
            Isometry3::from_parts(Translation3::from(pivot.coords - r * pivot.coords), r)
        });
        (d, centroids, bands)
    }

    fn max_diff(
        a: &[Isometry3<Real>; MAX_SEGMENTS],
        b: &[Isometry3<Real>; MAX_SEGMENTS],
        c: &[Point],
    ) -> (Real, Real) {
        (0..6).fold((0.0, 0.0), |(r, m), k| {
            let dr = (a[k].rotation.inverse() * b[k].rotation).angle();
            (r.max(dr), m.max((a[k] * c[k] - b[k] * c[k]).norm()))
        })
    }

    #[test]
    fn a_twist_growing_linearly_along_the_spine_is_kept_exactly() {
        let (d, c, bands) = twisted(|k| (2.0 * k as Real).to_radians(), 0.1);
        let pairs = [500, 300, 50, 800, 10, 400, 0, 0];
        let s = smooth_bends(&d, &c, &bands, &pairs, 1.0);
        let (rot, lin) = max_diff(&d, &s, &c);
        // The rotations exactly (rotation vectors about one axis add); the displacements to
        // second order in the angle (1 − cos ψ along the normal): 0.09 mm at 10° over the back.
        assert!(rot < 1e-9 && lin < 1.5e-4, "rotation {rot:e} rad, displacement {lin:e} m");
    }

    #[test]
    fn noise_between_neighbours_is_cut_and_a_hidden_band_follows_the_line() {
        // The true twist is 1.5° per band; band 2 is 0.5° off, band 3 is hidden (no pairs) and
        // 3° off.
        let truth = |k: usize| (1.5 * k as Real).to_radians();
        let noisy = |k: usize| truth(k) + Real::to_radians([0.0, 0.0, 0.5, 3.0, 0.0, 0.0][k.min(5)]);
        let (t, c, bands) = twisted(truth, 0.1);
        let (d, _, _) = twisted(noisy, 0.1);
        let pairs = [400, 400, 400, 0, 400, 400, 0, 0];
        let s = smooth_bends(&d, &c, &bands, &pairs, 1.0);
        let err = |x: &[Isometry3<Real>; MAX_SEGMENTS], k: usize| {
            (t[k].rotation.inverse() * x[k].rotation).angle().to_degrees()
        };
        assert!(err(&s, 3) < 0.3, "hidden band {:.3}° off (raw {:.3}°)", err(&s, 3), err(&d, 3));
        assert!(err(&s, 2) < 0.3, "noisy band {:.3}° off (raw {:.3}°)", err(&s, 2), err(&d, 2));
        // Share 0: unchanged.
        assert_eq!(smooth_bends(&d, &c, &bands, &pairs, 0.0), d);
    }
}
