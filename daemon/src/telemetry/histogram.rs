//! A fixed-bucket latency histogram (nanoseconds), preallocated at construction.
//!
//! Built on the `hdrhistogram` crate (a maintained port of Gil Tene's HdrHistogram), used with
//! default features off (no serialisation, no sync, so no extra dependencies) and fixed bounds:
//! auto-resize is off, so `record` only increments a counter in the bucket array allocated by
//! `new` — no allocation, bounded time. Values outside 1 ns..=10 s are clamped into the range
//! (a clamp is counted, never an error). Resolution: 2 significant digits, i.e. a recorded value
//! is reported within < 1 % of itself.

use hdrhistogram::Histogram;

/// Largest value tracked exactly (ns): 10 s. Larger values are clamped to it.
pub const HIGHEST_NS: u64 = 10_000_000_000;

/// Significant decimal digits kept per value.
const SIGFIG: u8 = 2;

/// The summary numbers every histogram reports (ns), for JSON and the exit summary.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Summary {
    /// Values recorded.
    pub count: u64,
    /// Smallest value (0 when empty).
    pub min: u64,
    /// 50th percentile.
    pub median: u64,
    /// 99th percentile.
    pub p99: u64,
    /// 99.9th percentile.
    pub p999: u64,
    /// Largest value.
    pub max: u64,
    /// Mean (of the bucket midpoints).
    pub mean: f64,
}

/// A latency histogram over 1 ns..=10 s with ~1 % resolution; `record` never allocates.
#[derive(Debug, Clone)]
pub struct LatencyHistogram {
    inner: Histogram<u64>,
    clamped: u64,
}

impl Default for LatencyHistogram {
    fn default() -> Self {
        Self::new()
    }
}

impl LatencyHistogram {
    /// Allocates the bucket array (a few tens of kB) once.
    pub fn new() -> Self {
        // The bounds are constants that satisfy the crate's conditions (low >= 1, high >= 2 low,
        // sigfig <= 5), so this cannot fail whatever the input; the tests construct it.
        #[allow(clippy::expect_used)]
        let inner = Histogram::new_with_bounds(1, HIGHEST_NS, SIGFIG).expect("constant bounds are valid");
        Self { inner, clamped: 0 }
    }

    /// Records one value (ns); out-of-range values are clamped and counted in `clamped`.
    pub fn record(&mut self, ns: u64) {
        if ns == 0 || ns > HIGHEST_NS {
            self.clamped += 1;
        }
        self.inner.saturating_record(ns.clamp(1, HIGHEST_NS));
    }

    /// Records a signed value (a wake-up latency can be negative if the clock misbehaves):
    /// negative values are recorded as 0 and counted as clamped.
    pub fn record_signed(&mut self, ns: i64) {
        self.record(u64::try_from(ns).unwrap_or(0));
    }

    /// Values recorded.
    pub fn count(&self) -> u64 {
        self.inner.len()
    }

    /// Values that were outside 1 ns..=10 s and were clamped into it.
    pub fn clamped(&self) -> u64 {
        self.clamped
    }

    /// Smallest recorded value (lowest value of its bucket); 0 when empty.
    pub fn min(&self) -> u64 {
        if self.count() == 0 { 0 } else { self.inner.min_nz() }
    }

    /// Largest recorded value (highest value of its bucket); 0 when empty.
    pub fn max(&self) -> u64 {
        if self.count() == 0 { 0 } else { self.inner.max() }
    }

    /// Mean of the recorded values (at bucket resolution); 0 when empty.
    pub fn mean(&self) -> f64 {
        self.inner.mean()
    }

    /// The value at quantile `q` (0..=1; NaN or out-of-range `q` is clamped): the highest value
    /// of the bucket holding the ⌈q·n⌉-th smallest value. 0 when empty.
    pub fn quantile(&self, q: f64) -> u64 {
        if self.count() == 0 {
            return 0;
        }
        let q = if q.is_nan() { 0.0 } else { q.clamp(0.0, 1.0) };
        self.inner.value_at_quantile(q)
    }

    /// Count, min, median, p99, p99.9, max and mean in one go.
    pub fn summary(&self) -> Summary {
        Summary {
            count: self.count(),
            min: self.min(),
            median: self.quantile(0.5),
            p99: self.quantile(0.99),
            p999: self.quantile(0.999),
            max: self.max(),
            mean: self.mean(),
        }
    }

    /// Forgets every value (keeps the bucket array).
    pub fn reset(&mut self) {
        self.inner.reset();
        self.clamped = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Within the histogram's resolution: 2 significant digits → relative error < 1 %.
    fn close(got: u64, want: u64) -> bool {
        let tol = (want as f64 * 0.01).max(1.0);
        (got as f64 - want as f64).abs() <= tol
    }

    #[test]
    fn empty_reports_zeros() {
        let h = LatencyHistogram::new();
        assert_eq!(h.summary(), Summary::default());
    }

    #[test]
    fn uniform_one_to_ten_thousand_us() {
        let mut h = LatencyHistogram::new();
        for i in 1..=10_000u64 {
            h.record(i * 1_000);
        }
        assert_eq!(h.count(), 10_000);
        // Exact quantiles of 1..=10000 µs: the ⌈q n⌉-th value.
        assert!(close(h.quantile(0.5), 5_000_000), "{}", h.quantile(0.5));
        assert!(close(h.quantile(0.99), 9_900_000), "{}", h.quantile(0.99));
        assert!(close(h.quantile(0.999), 9_990_000), "{}", h.quantile(0.999));
        assert!(close(h.min(), 1_000));
        assert!(close(h.max(), 10_000_000));
        assert!((h.mean() - 5_000_500.0).abs() < 5_000_500.0 * 0.01, "{}", h.mean());
    }

    #[test]
    fn heavy_tail_quantiles() {
        // 990 values at 50 µs, 9 at 2 ms, 1 at 1 s: median 50 µs, p99 50 µs, p99.9 2 ms, max 1 s.
        let mut h = LatencyHistogram::new();
        for _ in 0..990 {
            h.record(50_000);
        }
        for _ in 0..9 {
            h.record(2_000_000);
        }
        h.record(1_000_000_000);
        assert!(close(h.quantile(0.5), 50_000));
        assert!(close(h.quantile(0.99), 50_000));
        assert!(close(h.quantile(0.999), 2_000_000));
        assert!(close(h.max(), 1_000_000_000));
        assert!(close(h.quantile(1.0), 1_000_000_000));
    }

    #[test]
    fn out_of_range_is_clamped_and_counted_never_panics() {
        let mut h = LatencyHistogram::new();
        h.record(0);
        h.record(u64::MAX);
        h.record_signed(-5);
        h.record_signed(i64::MIN);
        assert_eq!(h.count(), 4);
        assert_eq!(h.clamped(), 4);
        assert!(close(h.max(), HIGHEST_NS));
        assert_eq!(h.min(), 1);
        assert!(close(h.quantile(f64::NAN), 1));
        assert!(close(h.quantile(7.0), HIGHEST_NS));
        assert!(close(h.quantile(-1.0), 1));
    }

    #[test]
    fn reset_forgets_everything() {
        let mut h = LatencyHistogram::new();
        h.record(123_456);
        h.record(0);
        h.reset();
        assert_eq!(h.count(), 0);
        assert_eq!(h.clamped(), 0);
        assert_eq!(h.quantile(0.5), 0);
    }

    #[test]
    fn small_values_are_exact() {
        let mut h = LatencyHistogram::new();
        for v in [1u64, 2, 3, 100, 200] {
            h.record(v);
        }
        assert_eq!(h.min(), 1);
        assert_eq!(h.quantile(0.5), 3);
        assert_eq!(h.max(), 200);
    }
}
