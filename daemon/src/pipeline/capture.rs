//! The capture thread: the backend fills pooled slots; it never waits for the tracker, except
//! for a lossless source (a recording replayed as fast as the tracker goes).

use super::FramePool;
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
/// control thread judges the camera lost from the age of the newest frame.
pub fn run_capture(cam: &mut dyn CameraBackend, pool: &FramePool, stop: &AtomicBool) -> CaptureEnd {
    while !stop.load(Ordering::Acquire) {
        let slot = if cam.lossless() { pool.take_free_when_idle() } else { pool.take_for_capture() };
        let Some(mut slot) = slot else {
            // Every slot is with the tracker (only if the pool has fewer slots than users), or
            // a lossless source waits for the tracker: wait a little rather than spin.
            std::thread::sleep(std::time::Duration::from_millis(1));
            continue;
        };
        match cam.next_frame(&mut slot) {
            Ok(info) => pool.publish(slot, info),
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
