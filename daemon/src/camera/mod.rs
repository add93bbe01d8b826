//! Depth-camera backends behind one trait, so the capture thread runs the same on the simulator,
//! a live RealSense and a recorded .bag.
//!
//! A backend fills a caller-owned [`FrameSlot`] in place: the capture thread allocates its slots
//! once and never again, whichever backend feeds it.

pub mod back_select;
pub mod bag_replay;
pub mod external_masks;
pub mod frame;
pub mod geometric_mask;
pub mod mask_protocol;
#[cfg(feature = "realsense")]
pub mod realsense_live;
pub mod segmenting;
pub mod sim;
pub mod sim_live;

pub use frame::{FrameInfo, FrameSlot};

use thiserror::Error;

/// Why a backend could not deliver a frame.
///
/// Codes are part of the interface (telemetry, exit statuses): never renumber, only append.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum CameraError {
    /// A finite source (a recording, a scripted simulation) has no more frames: stop, not a fault.
    #[error("the camera stream has ended")]
    EndOfStream,
    /// No frame arrived within the backend's wait; the caller may retry or declare the camera lost.
    #[error("no frame within {after_ms} ms")]
    Timeout {
        /// How long the backend waited.
        after_ms: u64,
    },
    /// The slot was allocated for another resolution than the camera delivers.
    #[error("frame slot is {slot_width}x{slot_height} but the camera delivers {width}x{height}")]
    SlotMismatch {
        /// Slot width (pixels).
        slot_width: u32,
        /// Slot height (pixels).
        slot_height: u32,
        /// Camera width (pixels).
        width: u32,
        /// Camera height (pixels).
        height: u32,
    },
    /// The device or its driver reported an error (message as the driver worded it).
    #[error("camera device error: {0}")]
    Device(String),
}

impl CameraError {
    /// Stable numeric code of the error kind (600 block).
    pub fn code(&self) -> u16 {
        match self {
            CameraError::EndOfStream => 600,
            CameraError::Timeout { .. } => 601,
            CameraError::SlotMismatch { .. } => 602,
            CameraError::Device(_) => 603,
        }
    }
}

/// A source of depth frames (and, when it can, BodyPix-style part labels aligned with them).
///
/// `Send` so that the backend can be moved into the capture thread.
pub trait CameraBackend: Send {
    /// The depth stream's intrinsics, fixed for the backend's lifetime.
    fn intrinsics(&self) -> rt_core::camera::Intrinsics;
    /// Metres per depth unit of the frames this backend writes.
    fn depth_scale(&self) -> f32;
    /// Blocks until the next frame and writes it into `slot` (which must match
    /// [`CameraBackend::intrinsics`]' size); must not allocate once warmed up.
    fn next_frame(&mut self, slot: &mut FrameSlot) -> Result<FrameInfo, CameraError>;
    /// True when every frame must be tracked (a recording replayed as fast as the tracker goes):
    /// the capture thread then waits for the tracker instead of overwriting an untracked frame.
    fn lossless(&self) -> bool {
        false
    }
    /// Called once start-up (the model from the first frame) is done, before the capture thread
    /// starts: a recording played at recorded speed restarts its clock here, so that start-up
    /// does not make the frames after it late (and dropped).
    fn startup_done(&mut self) {}
    /// Why the last frame's labels hold no back, when this backend segments frames itself and
    /// found nothing that looks like one (the geometric fallback): start-up reports it instead
    /// of failing later on an empty or a wrong cloud.
    fn no_back(&self) -> Option<back_select::NoBack> {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_are_distinct_and_messages_name_the_problem() {
        let all = [
            CameraError::EndOfStream,
            CameraError::Timeout { after_ms: 200 },
            CameraError::SlotMismatch { slot_width: 640, slot_height: 480, width: 848, height: 480 },
            CameraError::Device("usb reset".into()),
        ];
        let mut codes: Vec<u16> = all.iter().map(CameraError::code).collect();
        codes.dedup();
        assert_eq!(codes, [600, 601, 602, 603]);
        assert!(all[2].to_string().contains("640x480") && all[2].to_string().contains("848x480"));
        assert!(all[1].to_string().contains("200 ms"));
    }
}
