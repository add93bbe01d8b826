//! The capture thread: the backend fills pooled slots; it never waits for the tracker, except
//! for a lossless source (a recording replayed as fast as the tracker goes).

use super::FramePool;
use super::freeze::FreezeDetector;
use crate::camera::{CameraBackend, CameraError};
use std::sync::atomic::{AtomicBool, Ordering};

/// How a capture loop ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CaptureEnd {
    /// `stop` was set.
    Stopped,
    /// The source has no more frames (a recording).
    EndOfStream,
    /// The device failed; the control thread sees the camera lost.
    Failed(CameraError),
}

/// Captures until `stop` (or the stream ends / the device fails). Timeouts are retried: the
/// control thread judges the camera lost from the age of the newest frame. A frame that is a
/// bit-identical repeat of the one before (a frozen camera) is not published and raises
/// `camera_frozen` until a fresh frame comes: the control thread trips camera_lost on it in the
/// cycle it reads it, instead of after `camera_timeout_s`.
pub fn run_capture(cam: &mut dyn CameraBackend, pool: &FramePool, stop: &AtomicBool) -> CaptureEnd {
    let mut freeze = FreezeDetector::default();
    while !stop.load(Ordering::Acquire) {
        let slot = if cam.lossless() { pool.take_free_when_idle() } else { pool.take_for_capture() };
        let Some(mut slot) = slot else {
            // Every slot is with the tracker (only if the pool has fewer slots than users), or
            // a lossless source waits for the tracker: wait a little rather than spin.
            std::thread::sleep(std::time::Duration::from_millis(1));
            continue;
        };
        match cam.next_frame(&mut slot) {
            Ok(_) if freeze.repeated(&slot.depth) => {
                pool.frozen_frames.fetch_add(1, Ordering::Relaxed);
                pool.camera_frozen.store(true, Ordering::Release);
                pool.give_back(slot);
            }
            Ok(info) => {
                pool.camera_frozen.store(false, Ordering::Release);
                pool.publish(slot, info);
            }
            Err(CameraError::Timeout { .. }) => pool.give_back(slot),
            Err(CameraError::EndOfStream) => {
                pool.give_back(slot);
                pool.camera_failed.store(true, Ordering::Release);
                return CaptureEnd::EndOfStream;
            }
            Err(e) => {
                pool.give_back(slot);
                pool.camera_failed.store(true, Ordering::Release);
                return CaptureEnd::Failed(e);
            }
        }
    }
    CaptureEnd::Stopped
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{FrameInfo, FrameSlot};
    use rt_core::camera::{Distortion, Intrinsics};

    /// Plays a script of depth values (one per frame, every pixel the same), then stops.
    struct Script<'a> {
        frames: &'a [u16],
        next: usize,
        stop: &'a AtomicBool,
    }

    impl CameraBackend for Script<'_> {
        fn intrinsics(&self) -> Intrinsics {
            let (width, height) = (4, 3);
            Intrinsics {
                width,
                height,
                ppx: 2.0,
                ppy: 1.5,
                fx: 5.0,
                fy: 5.0,
                model: Distortion::None,
                coeffs: [0.0; 5],
            }
        }
        fn depth_scale(&self) -> f32 {
            0.001
        }
        fn next_frame(&mut self, slot: &mut FrameSlot) -> Result<FrameInfo, CameraError> {
            let Some(&d) = self.frames.get(self.next) else {
                self.stop.store(true, Ordering::Release);
                return Err(CameraError::Timeout { after_ms: 0 });
            };
            self.next += 1;
            slot.depth.fill(d);
            Ok(FrameInfo {
                seq: self.next as u64,
                t_capture_ns: self.next as u64,
                has_labels: false,
                has_colour: false,
            })
        }
    }

    /// Captures `frames` into a fresh pool; returns it.
    fn capture(frames: &[u16]) -> FramePool {
        let pool = FramePool::new(3, 4, 3);
        let stop = AtomicBool::new(false);
        let mut cam = Script { frames, next: 0, stop: &stop };
        assert_eq!(run_capture(&mut cam, &pool, &stop), CaptureEnd::Stopped);
        pool
    }

    #[test]
    fn a_repeated_frame_is_not_published_and_flags_the_camera_until_a_fresh_one() {
        // Issue 24's fault campaign: a frozen camera (the same frame with fresh timestamps).
        let pool = capture(&[1000, 1001, 1001, 1001]);
        assert_eq!(pool.frozen_frames.load(Ordering::Relaxed), 2);
        assert!(pool.camera_frozen.load(Ordering::Acquire), "frozen at the end: the camera is lost");
        assert_eq!(pool.take_newest().map(|(_, info)| info.seq), Some(2), "the repeats were never published");
        let pool = capture(&[1000, 1001, 1001, 1002]);
        assert_eq!(pool.frozen_frames.load(Ordering::Relaxed), 1);
        assert!(!pool.camera_frozen.load(Ordering::Acquire), "a fresh frame clears it");
        assert_eq!(pool.take_newest().map(|(_, info)| info.seq), Some(4));
    }
}
