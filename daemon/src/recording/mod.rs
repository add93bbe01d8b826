//! Simulator recordings and previews: what `strokerd sim` writes for a person to look at and for
//! later runs to replay.
//!
//! A recording is a directory: `frames.bin` (a small header, then per frame the raw depth and
//! label images, fixed size, so frame k is at a computed offset), `ground_truth.json` (per frame
//! the time and the true poses) and PNG previews.

pub mod frames;
pub mod preview;

pub use frames::{FrameFileReader, FrameFileWriter, RecordingError};
pub use preview::{depth_preview_rgb, label_preview_rgb, write_png_rgb};
