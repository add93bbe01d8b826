//! Axis scales: "nice" tick positions (1, 2 or 5 × 10ⁿ apart), autoscaled ranges and tick labels.

/// Most ticks ever returned, whatever the range.
const MAX_TICKS: usize = 50;

/// The step of 1, 2, 5 or 10 × 10ⁿ nearest to `x`.
fn nice_num(x: f64) -> f64 {
    let e = x.log10().floor();
    let f = x / 10f64.powf(e);
    let nf = if f < 1.5 {
        1.0
    } else if f < 3.0 {
        2.0
    } else if f < 7.0 {
        5.0
    } else {
        10.0
    };
    nf * 10f64.powf(e)
}

/// The tick step for about `target` ticks over `lo..hi`, or `None` for a degenerate range.
pub(crate) fn tick_step(lo: f64, hi: f64, target: usize) -> Option<f64> {
    let span = hi - lo;
    if !(span.is_finite() && span > 0.0) {
        return None;
    }
    let step = nice_num(span / (target.max(2) - 1) as f64);
    (step.is_finite() && step > 0.0).then_some(step)
}

/// Nice tick positions inside `lo..=hi`, about `target` of them (e.g. 0..1 → 0, 0.2, …, 1).
/// A degenerate or non-finite range gives its finite ends only.
pub fn nice_ticks(lo: f64, hi: f64, target: usize) -> Vec<f64> {
    ticks_in(lo, hi, tick_step(lo, hi, target))
}

/// The multiples of `step` inside `lo..=hi` (at most 50); without a step, the finite ends.
pub(crate) fn ticks_in(lo: f64, hi: f64, step: Option<f64>) -> Vec<f64> {
    let Some(step) = step.filter(|s| s.is_finite() && *s > 0.0) else {
        return [lo, hi].into_iter().filter(|v| v.is_finite()).take(if lo == hi { 1 } else { 2 }).collect();
    };
    let eps = step * 1e-9;
    let first = ((lo - eps) / step).ceil();
    (0..MAX_TICKS)
        .map(|i| (first + i as f64) * step)
        .take_while(|v| *v <= hi + eps)
        .map(|v| if v.abs() < eps { 0.0 } else { v })
        .collect()
}

/// The finite range `lo..hi` widened to whole steps for about `target` ticks, and that step; a
/// single value or nothing becomes a small range around it (or 0..1).
pub(crate) fn nice_bounds(lo: f64, hi: f64, target: usize) -> (f64, f64, Option<f64>) {
    let (lo, hi) = match (lo.is_finite(), hi.is_finite()) {
        (true, true) if lo < hi => (lo, hi),
        (true, true) if lo == hi => {
            let pad = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
            (lo - pad, hi + pad)
        }
        _ => (0.0, 1.0),
    };
    match tick_step(lo, hi, target) {
        Some(step) => {
            let (a, b) = ((lo / step).floor() * step, (hi / step).ceil() * step);
            if a.is_finite() && b.is_finite() && a < b { (a, b, Some(step)) } else { (lo, hi, None) }
        }
        None => (lo, hi, None),
    }
}

/// The label of tick `v` on an axis whose ticks are `step` apart: just enough decimals, or
/// exponent notation for very large or very small numbers.
pub(crate) fn tick_label(v: f64, step: f64) -> String {
    if v == 0.0 || (step > 0.0 && v.abs() < step * 1e-6) {
        return "0".into();
    }
    if v.abs() >= 1e6 || (step > 0.0 && step < 1e-3) {
        return format!("{v:.1e}");
    }
    let decimals = if step > 0.0 && step.is_finite() { (-step.log10().floor()).clamp(0.0, 6.0) } else { 2.0 };
    format!("{v:.*}", decimals as usize)
}

/// A linear map from a data range onto a pixel range (which may run backwards, as y does).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Scale {
    /// Data range start.
    pub d0: f64,
    /// Data range end.
    pub d1: f64,
    /// Pixel coordinate of `d0`.
    pub p0: f64,
    /// Pixel coordinate of `d1`.
    pub p1: f64,
}

impl Scale {
    /// The pixel coordinate of data value `v` (not clamped).
    pub fn map(&self, v: f64) -> f64 {
        let span = self.d1 - self.d0;
        let t = if span != 0.0 { (v - self.d0) / span } else { 0.5 };
        self.p0 + t * (self.p1 - self.p0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &[f64], b: &[f64]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12)
    }

    #[test]
    fn nice_ticks_for_common_ranges() {
        assert!(close(&nice_ticks(0.0, 1.0, 6), &[0.0, 0.2, 0.4, 0.6, 0.8, 1.0]));
        assert!(close(&nice_ticks(0.0, 100.0, 6), &[0.0, 20.0, 40.0, 60.0, 80.0, 100.0]));
        assert!(close(&nice_ticks(-1.0, 1.0, 5), &[-1.0, -0.5, 0.0, 0.5, 1.0]));
        assert!(close(&nice_ticks(0.13, 0.87, 6), &[0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8]));
        assert!(close(&nice_ticks(0.38, 0.88, 4), &[0.4, 0.6, 0.8]));
        assert!(close(&nice_ticks(3.0, 17.0, 4), &[5.0, 10.0, 15.0]));
        assert_eq!(nice_ticks(1.0, 1.0, 5), vec![1.0]);
        assert_eq!(nice_ticks(f64::NAN, 1.0, 5), vec![1.0]);
        assert!(nice_ticks(-1e308, 1e308, 5).len() <= 2);
        assert!(nice_ticks(0.0, 1e-300, 5).len() <= MAX_TICKS);
    }

    #[test]
    fn bounds_widen_to_ticks_and_handle_degenerate_input() {
        assert_eq!(nice_bounds(0.03, 0.97, 6), (0.0, 1.0, Some(0.2)));
        assert_eq!(nice_bounds(f64::INFINITY, 0.0, 6), (0.0, 1.0, Some(0.2)));
        let (a, b, _) = nice_bounds(5.0, 5.0, 6);
        assert!(a < 5.0 && b > 5.0);
    }

    #[test]
    fn labels_have_enough_decimals() {
        assert_eq!(tick_label(0.4, 0.2), "0.4");
        assert_eq!(tick_label(20.0, 20.0), "20");
        assert_eq!(tick_label(0.25, 0.05), "0.25");
        assert_eq!(tick_label(1e-17, 0.2), "0");
        assert_eq!(tick_label(2e7, 1e7), "2.0e7");
    }
}
