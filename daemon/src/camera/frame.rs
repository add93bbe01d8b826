//! Preallocated frame storage shared by every camera backend.

use super::CameraError;

/// One frame's depth and part-label images, allocated once and overwritten by every capture.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameSlot {
    /// Depth in the backend's depth units, row-major; 0 = no depth (as the D435 reports).
    pub depth: Vec<u16>,
    /// BodyPix part id per pixel (−1 = background), aligned with `depth`; unused when the frame
    /// has no labels.
    pub labels: Vec<i8>,
    /// Colour aligned to `depth`, RGB8 (3 bytes a pixel); unused when the frame has no colour.
    /// The segmenter (BodyPix) works on it.
    pub colour: Vec<u8>,
    /// Image width (pixels).
    pub width: u32,
    /// Image height (pixels).
    pub height: u32,
}

impl FrameSlot {
    /// Allocates a zero-depth, all-background slot; the only allocation a capture thread makes.
    pub fn new(width: u32, height: u32) -> Self {
        let n = width as usize * height as usize;
        Self { depth: vec![0; n], labels: vec![-1; n], colour: vec![0; 3 * n], width, height }
    }

    /// Number of pixels.
    pub fn len(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// True for a 0×0 slot.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Backends call this first so a wrongly sized slot is an error, not an index panic.
    pub fn check_size(&self, width: u32, height: u32) -> Result<(), CameraError> {
        if self.width == width
            && self.height == height
            && self.depth.len() == self.len()
            && self.labels.len() == self.len()
            && self.colour.len() == 3 * self.len()
        {
            Ok(())
        } else {
            Err(CameraError::SlotMismatch { slot_width: self.width, slot_height: self.height, width, height })
        }
    }
}

/// What a backend tells about the frame it just wrote.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameInfo {
    /// Frame number from the source, so dropped frames show up as gaps.
    pub seq: u64,
    /// Capture time on the backend's clock (ns), the time the tracker's pose refers to.
    pub t_capture_ns: u64,
    /// Whether `labels` was written for this frame (real cameras need a segmenter for that).
    pub has_labels: bool,
    /// Whether `colour` was written for this frame (aligned to depth).
    pub has_colour: bool,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slot_is_sized_once_and_checked() {
        let s = FrameSlot::new(848, 480);
        assert_eq!((s.depth.len(), s.labels.len(), s.len()), (848 * 480, 848 * 480, 848 * 480));
        assert!(s.depth.iter().all(|&d| d == 0) && s.labels.iter().all(|&l| l == -1));
        assert!(s.check_size(848, 480).is_ok());
        assert_eq!(s.check_size(640, 480).unwrap_err().code(), 602);
        assert!(FrameSlot::new(0, 0).is_empty());
    }
}
