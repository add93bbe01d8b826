//! The integer pixel spans against the float bounding-box spans they replace.

use super::*;
use crate::synth::SplitMix64;

/// The pixel centres `ceil(max(lo, 0))..=floor(min(hi, max))` by float min/max and casts (the
/// reference).
fn float_span(xs: &[Real], max: Real) -> Option<(usize, usize)> {
    let lo = xs.iter().copied().fold(Real::INFINITY, Real::min).max(0.0);
    let hi = xs.iter().copied().fold(Real::NEG_INFINITY, Real::max).min(max);
    if lo > hi {
        return None;
    }
    let (l, h) = (lo.ceil() as usize, hi.floor() as usize);
    (l <= h).then_some((l, h))
}

#[test]
fn integer_spans_match_float_spans() {
    let mut r = SplitMix64::new(5);
    let max = 847;
    for k in 0..200_000 {
        // Around the image, at pixel and sub-pixel scales, whole and half pixels, far outside.
        let scale = [2.0, 30.0, 1500.0, 1e7][k % 4];
        let mut x = || {
            let v = r.range(-0.1, 1.1) * max as Real + r.range(-scale, scale);
            if r.uniform() < 0.2 { (2.0 * v).round() * 0.5 } else { v }
        };
        let xs = [x(), x(), x(), x()];
        for n in [3, 4] {
            let bounds: Vec<[i32; 2]> = xs[..n].iter().map(|&v| pixel_bounds(v, max)).collect();
            let got = if n == 3 {
                span([bounds[0], bounds[1], bounds[2]], max)
            } else {
                span([bounds[0], bounds[1], bounds[2], bounds[3]], max)
            };
            assert_eq!(got, float_span(&xs[..n], max as Real), "{:?}", &xs[..n]);
        }
    }
    // A NaN vertex is ignored, as f64::min and f64::max ignore it.
    let nan = pixel_bounds(Real::NAN, max);
    assert_eq!(span([nan, pixel_bounds(3.2, max), pixel_bounds(5.7, max)], max), Some((4, 5)));
}
