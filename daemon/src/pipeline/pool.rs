//! The frame pool: `n` slots allocated once, each owned by exactly one place at a time — the
//! free queue, the ready queue, or the thread working on it. Slots move as `Box`es through
//! crossbeam's `ArrayQueue` (bounded, lock-free): moving a box moves a pointer, never allocates.
//!
//! When the tracker falls behind, the capture thread takes the *oldest* ready frame back and
//! overwrites it (counted as dropped): the producer never blocks and the queue never grows.

use crate::camera::{FrameInfo, FrameSlot};
use crate::telemetry::record::FrameRecord;
use crossbeam::queue::ArrayQueue;
use rt_core::track_sample::TrackSample;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// A filled slot with what the backend said about it.
pub type ReadyFrame = (Box<FrameSlot>, FrameInfo);

/// One tracker result with its timings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackedFrame {
    /// What the interlock and the trajectory update use.
    pub sample: TrackSample,
    /// Timings and health for telemetry.
    pub record: FrameRecord,
}

/// Tracker → control: the newest results (a full queue drops its oldest).
pub type SampleQueue = ArrayQueue<TrackedFrame>;

/// Slots, queues and the counters both threads update.
pub struct FramePool {
    free: ArrayQueue<Box<FrameSlot>>,
    ready: ArrayQueue<ReadyFrame>,
    /// Frames the backend delivered.
    pub captured: AtomicU64,
    /// Frames overwritten or skipped before the tracker got to them.
    pub dropped: AtomicU64,
    /// Capture time of the newest delivered frame (ns; 0 = none yet).
    pub last_frame_ns: AtomicU64,
    /// The backend reported the device gone, or the stream ended.
    pub camera_failed: AtomicBool,
    /// The newest frame was a bit-identical repeat of the one before (a frozen camera,
    /// [`super::freeze`]): the control thread takes the camera as lost while it is set.
    pub camera_frozen: AtomicBool,
    /// Frozen (repeated) frames seen and not tracked.
    pub frozen_frames: AtomicU64,
}

impl FramePool {
    /// Allocates `n` (≥ 2) slots of `width` × `height`.
    pub fn new(n: usize, width: u32, height: u32) -> Self {
        let n = n.max(2);
        let free = ArrayQueue::new(n);
        for _ in 0..n {
            let _ = free.push(Box::new(FrameSlot::new(width, height)));
        }
        Self {
            free,
            ready: ArrayQueue::new(n),
            captured: AtomicU64::new(0),
            dropped: AtomicU64::new(0),
            last_frame_ns: AtomicU64::new(0),
            camera_failed: AtomicBool::new(false),
            camera_frozen: AtomicBool::new(false),
            frozen_frames: AtomicU64::new(0),
        }
    }

    /// A slot to fill: a free one, or else the oldest ready one (counted as dropped).
    pub fn take_for_capture(&self) -> Option<Box<FrameSlot>> {
        self.free.pop().or_else(|| {
            let (slot, _) = self.ready.pop()?;
            self.dropped.fetch_add(1, Ordering::Relaxed);
            Some(slot)
        })
    }

    /// A free slot, only once the tracker has taken every ready frame: a lossless source fills
    /// it without anything being dropped (`None` = wait).
    pub fn take_free_when_idle(&self) -> Option<Box<FrameSlot>> {
        if self.ready.is_empty() { self.free.pop() } else { None }
    }

    /// Publishes a filled slot.
    pub fn publish(&self, slot: Box<FrameSlot>, info: FrameInfo) {
        self.captured.fetch_add(1, Ordering::Relaxed);
        self.last_frame_ns.store(info.t_capture_ns, Ordering::Release);
        // Cannot be full: there are as many places in `ready` as slots. Should it ever be,
        // the frame is dropped, not blocked on.
        if let Err((slot, _)) = self.ready.push((slot, info)) {
            self.dropped.fetch_add(1, Ordering::Relaxed);
            self.give_back(slot);
        }
    }

    /// The newest ready frame; older ready ones are returned to the free queue and counted as
    /// dropped (the tracker always works on the freshest image).
    pub fn take_newest(&self) -> Option<ReadyFrame> {
        let mut newest = self.ready.pop()?;
        while let Some(next) = self.ready.pop() {
            self.dropped.fetch_add(1, Ordering::Relaxed);
            self.give_back(std::mem::replace(&mut newest, next).0);
        }
        Some(newest)
    }

    /// Returns a slot after use.
    pub fn give_back(&self, slot: Box<FrameSlot>) {
        // `free` holds every slot at most once, so it has room.
        let _ = self.free.push(slot);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info(seq: u64) -> FrameInfo {
        FrameInfo { seq, t_capture_ns: seq * 10, has_labels: false, has_colour: false }
    }

    #[test]
    fn a_slow_consumer_gets_the_newest_and_drops_are_counted() {
        let pool = FramePool::new(3, 4, 2);
        for seq in 0..7 {
            let slot = pool.take_for_capture().expect("a slot is always available to the producer");
            pool.publish(slot, info(seq));
        }
        // 3 slots: frames 0..=3 were overwritten by the producer, 4 and 5 are skipped now.
        let (slot, i) = pool.take_newest().unwrap();
        assert_eq!(i.seq, 6);
        assert_eq!(pool.captured.load(Ordering::Relaxed), 7);
        assert_eq!(pool.dropped.load(Ordering::Relaxed), 6);
        assert_eq!(pool.last_frame_ns.load(Ordering::Relaxed), 60);
        pool.give_back(slot);
        assert!(pool.take_newest().is_none());
        // Every slot is back: three can be taken without dropping anything.
        let s: Vec<_> = (0..3).map(|_| pool.take_for_capture().unwrap()).collect();
        assert_eq!(pool.dropped.load(Ordering::Relaxed), 6);
        assert!(pool.take_for_capture().is_none(), "all three are out");
        drop(s);
    }
}
