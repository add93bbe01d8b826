//! A camera whose frames always leave with part labels: the inner backend's own labels (the
//! simulator's, or BodyPix masks matched to the frame) when it has them, else — or always, when
//! configured — the geometric fallback segmenter's ([`super::geometric_mask`]).

use super::back_select::NoBack;
use super::geometric_mask::{GeometricConfig, GeometricMask, GeometricReport};
use super::{CameraBackend, CameraError, FrameInfo, FrameSlot};
use rt_core::camera::Intrinsics;
use rt_core::extract::ExtractConfig;

/// Where the labels come from (`[mask] segmenter`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SegmenterMode {
    /// The frame's own labels; the geometric segmenter for a frame without any.
    Auto,
    /// The geometric segmenter for every frame (a segmenter's labels are ignored).
    Geometric,
    /// Masks from an external segmenter process (BodyPix) over a local socket
    /// ([`super::external_masks`]); a frame without a matching mask is not tracked.
    External,
}

/// `[mask]`'s choice of segmenter with the geometric one's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmenterConfig {
    /// Which labels.
    pub mode: SegmenterMode,
    /// The geometric segmenter.
    pub geometric: GeometricConfig,
    /// The external segmenter's socket and matching (with [`SegmenterMode::External`]).
    pub external: super::external_masks::ExternalConfig,
}

/// The wrapper.
pub struct Segmenting<C> {
    inner: C,
    mode: SegmenterMode,
    mask: GeometricMask,
    /// The geometric segmenter's report on the last frame (None: the frame's own labels).
    last: Option<GeometricReport>,
}

impl<C: CameraBackend> Segmenting<C> {
    /// Wraps `inner`, sizing the geometric segmenter for its images.
    pub fn new(inner: C, cfg: &SegmenterConfig, extract: &ExtractConfig) -> Self {
        let i = inner.intrinsics();
        Self { mode: cfg.mode, mask: GeometricMask::new(cfg.geometric, extract, &i), inner, last: None }
    }

    /// The geometric segmenter's report on the last frame, when it labelled that frame.
    pub fn last_report(&self) -> Option<&GeometricReport> {
        self.last.as_ref()
    }
}

impl<C: CameraBackend> CameraBackend for Segmenting<C> {
    fn intrinsics(&self) -> Intrinsics {
        self.inner.intrinsics()
    }

    fn depth_scale(&self) -> f32 {
        self.inner.depth_scale()
    }

    fn lossless(&self) -> bool {
        self.inner.lossless()
    }

    fn startup_done(&mut self) {
        self.inner.startup_done();
    }

    fn next_frame(&mut self, slot: &mut FrameSlot) -> Result<FrameInfo, CameraError> {
        let mut info = self.inner.next_frame(slot)?;
        // (External masks are a backend of their own, `ExternalMasks`, and never reach here.)
        if self.mode == SegmenterMode::Geometric || !info.has_labels {
            self.last = Some(self.mask.step(&slot.depth, self.inner.depth_scale(), &mut slot.labels));
            info.has_labels = true;
        } else {
            // Labelled by the source: the next unlabelled frame has no last back to continue.
            self.mask.forget();
            self.last = None;
        }
        Ok(info)
    }

    fn no_back(&self) -> Option<NoBack> {
        self.last.and_then(|r| r.no_back)
    }
}
