//! The telemetry thread's aggregate of every [`CycleRecord`] it has received: latency
//! histograms, fitness, counters, the latched trip and its history, and a ring of recent records
//! from which `subscribe` streams are decimated. Sized at construction; ingesting never grows it.

use super::histogram::LatencyHistogram;
use super::record::{CycleRecord, Phase, TripRecord};

/// Trips remembered (oldest forgotten first).
pub const TRIP_HISTORY: usize = 16;

/// Recent records kept for subscribers (10 s at 100 Hz).
pub const RECENT: usize = 1024;

/// Every phase in code order (index = `Phase::code()`).
pub const PHASES: [Phase; 11] = [
    Phase::Starting,
    Phase::Idle,
    Phase::Approach,
    Phase::Descend,
    Phase::Follow,
    Phase::LiftOff,
    Phase::Retreat,
    Phase::Done,
    Phase::Stopping,
    Phase::Hold,
    Phase::Release,
];

/// A fixed-capacity ring of `Copy` values, numbered by insertion order.
#[derive(Debug, Clone)]
pub struct Ring<T: Copy + Default> {
    buf: Vec<T>,
    pushed: u64,
}

impl<T: Copy + Default> Ring<T> {
    /// Allocates `capacity` (at least 1) slots once.
    pub fn new(capacity: usize) -> Self {
        Self { buf: vec![T::default(); capacity.max(1)], pushed: 0 }
    }

    /// Appends, overwriting the oldest when full.
    pub fn push(&mut self, v: T) {
        let cap = self.buf.len() as u64;
        self.buf[(self.pushed % cap) as usize] = v;
        self.pushed += 1;
    }

    /// Values ever pushed (the insertion number the next push gets).
    pub fn pushed(&self) -> u64 {
        self.pushed
    }

    /// Insertion number of the oldest value still held.
    pub fn oldest(&self) -> u64 {
        self.pushed.saturating_sub(self.buf.len() as u64)
    }

    /// Values held.
    pub fn len(&self) -> usize {
        (self.pushed - self.oldest()) as usize
    }

    /// Nothing pushed yet.
    pub fn is_empty(&self) -> bool {
        self.pushed == 0
    }

    /// The value with insertion number `n`, if still held.
    pub fn get(&self, n: u64) -> Option<&T> {
        (n >= self.oldest() && n < self.pushed).then(|| &self.buf[(n % self.buf.len() as u64) as usize])
    }

    /// The newest value, if any.
    pub fn newest(&self) -> Option<&T> {
        self.pushed.checked_sub(1).and_then(|n| self.get(n))
    }

    /// Held values from insertion number `first` on, oldest first, with their numbers.
    pub fn iter_from(&self, first: u64) -> impl Iterator<Item = (u64, &T)> {
        (first.max(self.oldest())..self.pushed).filter_map(|n| self.get(n).map(|v| (n, v)))
    }
}

/// Minimum, mean and last Eq. (2) fitness over all tracked frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitnessStats {
    /// Finite fitness values seen.
    pub count: u64,
    /// Non-finite fitness values seen (not in min/mean).
    pub non_finite: u64,
    /// Smallest finite value (NaN when none).
    pub min: f64,
    /// Sum of finite values, for the mean.
    pub sum: f64,
    /// Last value seen, finite or not (NaN when none).
    pub last: f64,
}

impl Default for FitnessStats {
    fn default() -> Self {
        Self { count: 0, non_finite: 0, min: f64::NAN, sum: 0.0, last: f64::NAN }
    }
}

impl FitnessStats {
    fn record(&mut self, f: f64) {
        self.last = f;
        if !f.is_finite() {
            self.non_finite += 1;
            return;
        }
        self.min = if self.count == 0 { f } else { self.min.min(f) };
        self.count += 1;
        self.sum += f;
    }

    /// Mean of the finite values (NaN when none).
    pub fn mean(&self) -> f64 {
        if self.count == 0 { f64::NAN } else { self.sum / self.count as f64 }
    }
}

/// Everything the telemetry thread knows about the control loop and the tracker.
#[derive(Debug, Clone)]
pub struct Stats {
    /// Control-loop wake-up latency (actual − scheduled).
    pub wake_latency: LatencyHistogram,
    /// Control-cycle compute time.
    pub compute: LatencyHistogram,
    /// Tracker: capture → sample published.
    pub frame_latency: LatencyHistogram,
    /// Tracker: mask + deprojection.
    pub extract: LatencyHistogram,
    /// Tracker: voxel + thinning.
    pub voxel: LatencyHistogram,
    /// Tracker: ICP.
    pub icp: LatencyHistogram,
    /// Fitness of tracked frames.
    pub fitness: FitnessStats,
    /// Records received.
    pub records: u64,
    /// Records the queue lost (gaps in the cycle numbers).
    pub records_missed: u64,
    /// Deadline misses, as the control thread counts them (its running total).
    pub deadline_misses: u64,
    /// Frames dropped by the capture side (running total).
    pub frames_dropped: u64,
    /// Frames captured (running total).
    pub frames_captured: u64,
    /// Records that carried a new track sample.
    pub frames_tracked: u64,
    /// Records per phase (index = `Phase::code()`).
    pub phase_cycles: [u64; PHASES.len()],
    /// The newest record.
    pub last: Option<CycleRecord>,
    trips: Ring<TripRecord>,
    recent: Ring<CycleRecord>,
}

impl Default for Stats {
    fn default() -> Self {
        Self::new()
    }
}

impl Stats {
    /// Allocates every histogram and ring once.
    pub fn new() -> Self {
        Self {
            wake_latency: LatencyHistogram::new(),
            compute: LatencyHistogram::new(),
            frame_latency: LatencyHistogram::new(),
            extract: LatencyHistogram::new(),
            voxel: LatencyHistogram::new(),
            icp: LatencyHistogram::new(),
            fitness: FitnessStats::default(),
            records: 0,
            records_missed: 0,
            deadline_misses: 0,
            frames_dropped: 0,
            frames_captured: 0,
            frames_tracked: 0,
            phase_cycles: [0; PHASES.len()],
            last: None,
            trips: Ring::new(TRIP_HISTORY),
            recent: Ring::new(RECENT),
        }
    }

    /// Folds one record in.
    pub fn ingest(&mut self, r: &CycleRecord) {
        if let Some(prev) = &self.last
            && r.cycle > prev.cycle
        {
            self.records_missed += r.cycle - prev.cycle - 1;
        }
        self.wake_latency.record_signed(r.wake_latency_ns);
        self.compute.record(r.compute_ns);
        if let Some(f) = &r.frame {
            self.frames_tracked += 1;
            self.frame_latency.record(f.latency_ns);
            self.extract.record(f.extract_ns);
            self.voxel.record(f.voxel_ns);
            self.icp.record(f.icp_ns);
            self.fitness.record(f.fitness);
        }
        self.deadline_misses = self.deadline_misses.max(r.deadline_misses_total);
        self.frames_dropped = self.frames_dropped.max(r.frames_dropped_total);
        self.frames_captured = self.frames_captured.max(r.frames_captured_total);
        if let Some(n) = self.phase_cycles.get_mut(usize::from(r.phase.code())) {
            *n += 1;
        }
        // A new latched trip: flagged in its own cycle, or noticed as a change (that record lost).
        let prev_trip = self.last.map(|p| p.trip).unwrap_or_default();
        if r.trip.reason_code != 0
            && (r.tripped_now || r.trip != prev_trip)
            && self.trips.newest() != Some(&r.trip)
        {
            self.trips.push(r.trip);
        }
        self.records += 1;
        self.last = Some(*r);
        self.recent.push(*r);
    }

    /// The latched trip of the newest record, if any.
    pub fn latched_trip(&self) -> Option<TripRecord> {
        self.last.map(|r| r.trip).filter(|t| t.reason_code != 0)
    }

    /// The last [`TRIP_HISTORY`] trips, oldest first.
    pub fn trip_history(&self) -> impl Iterator<Item = &TripRecord> {
        self.trips.iter_from(0).map(|(_, t)| t)
    }

    /// Recent records, for subscribers (numbered by arrival).
    pub fn recent(&self) -> &Ring<CycleRecord> {
        &self.recent
    }

    /// Newest fitness, finite or not (NaN before the first frame).
    pub fn last_fitness(&self) -> f64 {
        self.fitness.last
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::telemetry::record::{ArmState, FrameRecord};

    fn rec(cycle: u64) -> CycleRecord {
        CycleRecord { cycle, wake_latency_ns: 1000 * cycle as i64, compute_ns: 500, ..Default::default() }
    }

    #[test]
    fn ring_overwrites_oldest_and_numbers_by_arrival() {
        let mut r = Ring::<u32>::new(3);
        assert!(r.is_empty());
        assert_eq!(r.newest(), None);
        for v in 0..5 {
            r.push(v);
        }
        assert_eq!(r.len(), 3);
        assert_eq!(r.oldest(), 2);
        assert_eq!(r.newest(), Some(&4));
        let got: Vec<_> = r.iter_from(0).map(|(n, v)| (n, *v)).collect();
        assert_eq!(got, vec![(2, 2), (3, 3), (4, 4)]);
        assert_eq!(r.get(1), None);
        assert_eq!(r.iter_from(4).count(), 1);
    }

    #[test]
    fn ingest_counts_frames_phases_gaps_and_trips() {
        let mut s = Stats::new();
        for c in 0..10 {
            let mut r = rec(c);
            r.phase = if c < 5 { Phase::Idle } else { Phase::Follow };
            if c.is_multiple_of(2) {
                r.frame =
                    Some(FrameRecord { fitness: 0.5 + c as f64 * 0.01, icp_ns: 2000, ..Default::default() });
            }
            s.ingest(&r);
        }
        let mut t = rec(12);
        t.arm = ArmState::Tripped;
        t.trip = TripRecord { reason_code: 1, value: 0.3, limit: 0.4, cycle: 12, seq: 3 };
        t.tripped_now = true;
        s.ingest(&t);
        let mut t2 = t;
        t2.cycle = 13;
        t2.tripped_now = false;
        s.ingest(&t2);
        assert_eq!(s.records, 12);
        assert_eq!(s.records_missed, 2);
        assert_eq!(s.frames_tracked, 5);
        assert_eq!(s.phase_cycles[1], 5);
        assert_eq!(s.phase_cycles[4], 5);
        assert_eq!(s.phase_cycles[0], 2);
        assert!((s.fitness.min - 0.5).abs() < 1e-12);
        assert!((s.fitness.last - 0.58).abs() < 1e-12);
        assert!((s.fitness.mean() - 0.54).abs() < 1e-12);
        assert_eq!(s.trip_history().count(), 1);
        assert_eq!(s.latched_trip().map(|t| t.reason_code), Some(1));
        assert_eq!(s.icp.count(), 5);
        assert_eq!(s.recent().len(), 12);
    }

    #[test]
    fn trip_history_is_bounded() {
        let mut s = Stats::new();
        for c in 0..40u64 {
            let mut r = rec(c);
            r.trip = TripRecord { reason_code: 1 + (c % 16) as u16, cycle: c, ..Default::default() };
            r.tripped_now = true;
            s.ingest(&r);
        }
        assert_eq!(s.trip_history().count(), TRIP_HISTORY);
        assert_eq!(s.trip_history().next().map(|t| t.cycle), Some(40 - TRIP_HISTORY as u64));
    }
}
