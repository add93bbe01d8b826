//! Time for stage timings, supplied by the caller.
//!
//! rt_core reads no clock itself (its results must not depend on when they run, and tests must
//! be deterministic); a stage that reports its own timing takes a `&dyn Clock`. The daemon passes
//! CLOCK_MONOTONIC; tests pass [`NoClock`] or a counter.

/// A monotonic clock in nanoseconds.
pub trait Clock {
    /// Nanoseconds since an arbitrary fixed origin; never decreases.
    fn now_ns(&self) -> u64;
}

/// A clock that always reads 0: timings come out as 0, everything else is unaffected.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoClock;

impl Clock for NoClock {
    fn now_ns(&self) -> u64 {
        0
    }
}
