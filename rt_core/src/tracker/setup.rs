//! Start-up of the tracker's model-side terms from the frame P was built from: the model
//! support, the bands along the spine, their outline and their appearance. Each allocates (call
//! at start-up, before the first [`Tracker::step`]).
//!
//! Degrade, never refuse: an optional term whose data the model frame lacks (no outline, no
//! texture or no colour, too few points for the bands) is switched off and recorded
//! ([`Tracker::disabled_terms`]); the tracker goes on without it. What still errors is what no
//! term can do without: a frame that does not fit the intrinsics, an invalid config.

use super::{OUTLINE_RAW_CAP, Tracker};
use crate::cloud::PointCloud;
use crate::degraded::{DegradedTerm, Reason, Term};
use crate::error::Error;
use crate::extract::DepthFrame;
use crate::segmented::layout::shortfall;
use crate::segmented::photometric::ColourInput;
use crate::segmented::{Axis, SegmentedConfig, SegmentedTracker};
use crate::support::ModelSupport;

impl Tracker {
    /// The optional terms switched off for want of data, with why, in the order they were (empty
    /// when every configured term is on). The daemon logs and reports them.
    pub fn disabled_terms(&self) -> &[DegradedTerm] {
        self.disabled.as_slice()
    }

    /// Records the frame P was built from as the model's support (allocates: call at start-up);
    /// used when `support.enabled`. Errors on a frame that does not fit the intrinsics.
    pub fn set_support(&mut self, model_frame: &DepthFrame) -> Result<(), Error> {
        let ex = self
            .extractor
            .as_ref()
            .ok_or(Error::Empty { what: "tracker intrinsics (built for clouds only)" })?;
        self.support = Some(ModelSupport::from_frame(ex, model_frame, &self.cfg.support)?);
        // A new model frame: its noise is measured afresh over the frames that follow.
        self.front_noise = super::front_noise_of(&self.cfg.support);
        Ok(())
    }

    /// Lays the refinement's bands along `axis` (P's frame; the stroke path's spine) when
    /// `segmented.enabled` (allocates: call at start-up). A model too short along the axis or
    /// with fewer than two bands' worth of points ([`shortfall`]) switches the bands off.
    pub fn set_spine(&mut self, axis: &Axis) -> Result<(), Error> {
        if !self.cfg.segmented.enabled {
            return Ok(());
        }
        // The bands fit with the global ICP's objective and kernel.
        let cfg = SegmentedConfig {
            max_points: self.cfg.max_points,
            objective: self.cfg.icp.objective,
            kernel: self.cfg.icp.kernel,
            ..self.cfg.segmented
        };
        let (index, p, n) = (self.cfg.icp.index, self.icp.model_points(), self.icp.model_normals());
        if let Some(reason) = shortfall(p, axis, cfg.segments, cfg.min_points) {
            self.segments = None;
            self.disabled.record(Term::Bands, reason);
            return Ok(());
        }
        // The same threshold: the ICP's index serves the bands too (building one is most of
        // the start-up time).
        self.segments = Some(if index.max_distance_m == cfg.threshold_m {
            SegmentedTracker::with_index(&cfg, p, n, axis.origin, axis.dir, self.icp.index().clone())?
        } else {
            SegmentedTracker::new(&cfg, p, n, axis.origin, axis.dir, &index)?
        });
        Ok(())
    }

    /// Gives the bands the model's outline: the back's edge in the frame P was built from
    /// (after [`Tracker::set_spine`], when `segmented.outline_weight` > 0; allocates: call at
    /// start-up). A frame with no labelled edge (no labels, or nothing with depth behind the
    /// back) switches the outline term off. Errors on a frame that does not fit the intrinsics.
    pub fn set_outline(&mut self, model_frame: &DepthFrame) -> Result<(), Error> {
        let Some(seg) = self.segments.as_mut() else { return Ok(()) };
        if self.cfg.segmented.outline_weight <= 0.0 {
            return Ok(());
        }
        let (Some(ex), Some(o)) = (self.extractor.as_ref(), self.outliner.as_mut()) else {
            self.disabled.record(Term::Outline, Reason::CloudsOnly);
            return Ok(());
        };
        let mut all = PointCloud::with_capacity(OUTLINE_RAW_CAP);
        o.step(ex, model_frame, &mut all)?;
        if all.is_empty() {
            self.disabled.record(Term::Outline, Reason::NoOutline);
            return Ok(());
        }
        seg.set_outline(all.points())
    }

    /// Gives the bands' photometric term the model's appearance: `rgb` is the colour image
    /// (RGB8, aligned to depth) of `model_frame`, the frame P was built from, None when it came
    /// without one (after [`Tracker::set_spine`]; when `segmented.photo_weight` > 0 with point
    /// to plane; allocates: call at start-up). No colour, or no model point that sees any
    /// texture, switches the term off. Errors on images that do not fit the intrinsics.
    pub fn set_appearance(&mut self, model_frame: &DepthFrame, rgb: Option<&[u8]>) -> Result<(), Error> {
        let Some(seg) = self.segments.as_mut().filter(|s| s.wants_appearance()) else {
            return Ok(());
        };
        let (Some(ex), Some(rgb)) = (self.extractor.as_ref(), rgb) else {
            let reason = if self.extractor.is_none() { Reason::CloudsOnly } else { Reason::NoColour };
            self.disabled.record(Term::Photometric, reason);
            return Ok(());
        };
        let model = ColourInput { rgb, frame: model_frame, extractor: ex };
        match seg.set_appearance(&model, self.icp.model_points()) {
            // The one Empty the term raises: no model point qualified (a plain gown, or a colour
            // image without texture where the back is).
            Err(Error::Empty { .. }) => {
                self.disabled.record(Term::Photometric, Reason::NoTexture);
                Ok(())
            }
            other => other,
        }
    }

    /// Model points the bands' photometric term uses (0 when it is off).
    pub fn photo_points(&self) -> usize {
        self.segments.as_ref().map_or(0, SegmentedTracker::photo_points)
    }
}
