//! The real-time setup as it stands now, for `status`: each thread publishes what it obtained
//! once it has set its own policy, so a status asked for at any time reports what `chrt -p`
//! shows, not a snapshot from before the threads started (issue 24, hole 5).
//!
//! One atomic byte per thread (set, SCHED_FIFO, pinned as configured), written once at thread
//! start and read by the telemetry thread: no lock.

use super::record::RtStatus;
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};

/// The thread has published its setup.
const SET: u8 = 1;
/// It runs under SCHED_FIFO.
const FIFO: u8 = 2;
/// Its affinity is as configured (pinned, or no CPU configured).
const PINNED: u8 = 4;

/// The threads whose scheduling `status` reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RtThread {
    /// The control loop.
    Control,
    /// The tracker.
    Tracker,
    /// The camera capture.
    Capture,
}

/// What each thread obtained, published as it happens.
#[derive(Debug, Default)]
pub struct LiveRtStatus {
    memory_locked: AtomicBool,
    threads: [AtomicU8; 3],
}

impl LiveRtStatus {
    /// Starts with what the process obtained (mlockall), no thread published yet.
    pub fn new(memory_locked: bool) -> Self {
        Self { memory_locked: AtomicBool::new(memory_locked), threads: Default::default() }
    }

    /// A fixed status (tests, tools that have no threads).
    pub fn fixed(s: RtStatus) -> Self {
        let live = Self::new(s.memory_locked);
        live.publish(RtThread::Control, s.control_fifo, s.affinity_applied);
        live.publish(RtThread::Tracker, s.tracker_fifo, s.affinity_applied);
        live.publish(RtThread::Capture, s.capture_fifo, s.affinity_applied);
        live
    }

    /// Called by `thread` after it set its own policy: whether it runs SCHED_FIFO and whether
    /// its affinity is as configured.
    pub fn publish(&self, thread: RtThread, fifo: bool, pinned: bool) {
        let v = SET | if fifo { FIFO } else { 0 } | if pinned { PINNED } else { 0 };
        self.threads[thread as usize].store(v, Ordering::Release);
    }

    /// The status now. A thread that has not published yet counts as not SCHED_FIFO; the
    /// affinity is applied when every thread that published has it.
    pub fn snapshot(&self) -> RtStatus {
        let t = |k: RtThread| self.threads[k as usize].load(Ordering::Acquire);
        let (c, tr, ca) = (t(RtThread::Control), t(RtThread::Tracker), t(RtThread::Capture));
        let fifo = |v: u8| v & FIFO != 0;
        RtStatus {
            memory_locked: self.memory_locked.load(Ordering::Acquire),
            control_fifo: fifo(c),
            tracker_fifo: fifo(tr),
            capture_fifo: fifo(ca),
            affinity_applied: [c, tr, ca].iter().all(|v| v & SET == 0 || v & PINNED != 0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_thread_that_sets_its_policy_later_is_reported_then() {
        let live = LiveRtStatus::new(true);
        let before = live.snapshot();
        assert!(before.memory_locked && !before.control_fifo && before.affinity_applied);
        live.publish(RtThread::Control, true, true);
        live.publish(RtThread::Tracker, true, false);
        let after = live.snapshot();
        assert!(after.control_fifo && after.tracker_fifo && !after.capture_fifo);
        assert!(!after.affinity_applied, "the tracker is not pinned as configured");
        let s = RtStatus {
            memory_locked: true,
            control_fifo: true,
            tracker_fifo: false,
            capture_fifo: true,
            affinity_applied: true,
        };
        assert_eq!(LiveRtStatus::fixed(s).snapshot(), s);
    }
}
