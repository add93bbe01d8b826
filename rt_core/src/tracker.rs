//! The per-frame tracker (paper Section II-D): the current cloud Q extracted the same way as P
//! (mask → deproject → voxel), capped, then ICP from the previous frame's T.
//!
//! After ICP, [`Tracker::step`] also scores the result with the visibility-aware fitness
//! ([`crate::visibility`]) on the same frame: the share of P that should be visible at T and is.
//!
//! Every buffer is sized in [`Tracker::new`]; [`Tracker::step`] allocates nothing. Stage times
//! come from the caller's clock (rt_core reads none).
//!
//! The optional terms are given their model data at start-up ([`Tracker::set_spine`],
//! [`Tracker::set_outline`], [`Tracker::set_appearance`]); one whose data the model frame lacks
//! switches itself off and is listed by [`Tracker::disabled_terms`] ([`crate::degraded`]).

#[cfg(test)]
mod degrade_tests;
mod setup;

use crate::boundary::{BoundaryConfig, Outliner};
use crate::camera::Intrinsics;
use crate::clock::Clock;
use crate::cloud::PointCloud;
use crate::degraded::{DegradedTerms, Reason, Term};
use crate::error::{Error, check_range};
use crate::extract::{DepthFrame, ExtractConfig, ExtractReport, Extractor};
use crate::front_noise::FrontNoise;
use crate::icp::{Icp, IcpConfig, IcpReport};
use crate::occluder::across_the_back;
use crate::segmented::photometric::ColourInput;
use crate::segmented::{MAX_SEGMENTS, SegmentedConfig, SegmentedPose, SegmentedReport, SegmentedTracker};
use crate::support::{ModelSupport, SupportConfig, SupportCounts, count_landings, keep_supported_mapped};
use crate::thinning::thin_to_cap;
use crate::visibility::{VisibilityConfig, VisibilityReport, in_pixel_order, visibility_fitness};
use crate::voxel::{VoxelConfig, VoxelGrid, VoxelReport};
use crate::{Point, Real, Vector};
use nalgebra::Isometry3;

/// Tracker parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerConfig {
    /// Mask and deprojection (as for P).
    pub extract: ExtractConfig,
    /// Voxel size (as for P).
    pub voxel: VoxelConfig,
    /// Cap on N_Q; excess is thinned deterministically.
    pub max_points: usize,
    /// ICP.
    pub icp: IcpConfig,
    /// The visibility-aware fitness computed after ICP ([`Tracker::step`] only).
    pub visibility: VisibilityConfig,
    /// Drop Q points the model never saw before ICP (once [`Tracker::set_support`] gave the
    /// model frame).
    pub support: SupportConfig,
    /// Piecewise-rigid refinement along the spine after ICP (once [`Tracker::set_spine`] gave
    /// the axis): the back bends and twists, one T cannot fit both ends.
    pub segmented: SegmentedConfig,
    /// What counts as the back's outline for the bands' outline term.
    pub outline: BoundaryConfig,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        let icp = IcpConfig::default();
        Self {
            extract: ExtractConfig::default(),
            voxel: VoxelConfig { voxel_size: 0.005 },
            max_points: icp.max_points,
            visibility: VisibilityConfig {
                threshold_m: icp.index.max_distance_m,
                ..VisibilityConfig::default()
            },
            icp,
            support: SupportConfig::default(),
            segmented: SegmentedConfig { enabled: false, ..SegmentedConfig::default() },
            outline: BoundaryConfig::default(),
        }
    }
}

impl TrackerConfig {
    /// Checks every value, naming the key.
    pub fn validate(&self) -> Result<(), Error> {
        self.voxel.validate()?;
        check_range("tracker.max_points", self.max_points as f64, 10.0, 1e6, "10..=1000000")?;
        self.icp.validate()?;
        self.visibility.validate()?;
        self.support.validate()?;
        self.outline.validate()?;
        self.segmented.validate()
    }
}

/// Health of one frame, stage by stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackReport {
    /// Extraction (None for a cloud given directly).
    pub extract: Option<ExtractReport>,
    /// Voxel stage.
    pub voxel: VoxelReport,
    /// Points thinned away by the cap.
    pub thinned: usize,
    /// Points of Q dropped because the model never saw where they are ([`crate::support`]):
    /// `support.dropped()`.
    pub unsupported: usize,
    /// The model-support test on Q point by point: kept, and dropped as off the model's mask,
    /// in front of its back or behind it (all 0 when the test did not run).
    pub support: SupportCounts,
    /// The same test on the frame's masked points before the voxel grid (every k-th, at most
    /// `max_points`: [`crate::support::count_landings`]), nothing dropped: image area, not
    /// voxels. Its `front_share()` goes to the interlock as
    /// [`crate::track_sample::TrackSample::front_share`] (all 0 when the test did not run).
    pub coverage: SupportCounts,
    /// The band transforms along the spine and their health (None when not configured).
    pub segmented: Option<(SegmentedPose, SegmentedReport)>,
    /// Segmented refinement time (ns).
    pub time_segmented_ns: u64,
    /// The alignment and its health.
    pub icp: IcpReport,
    /// Extraction time (ns), the outline's included.
    pub time_extract_ns: u64,
    /// Voxel + thinning time (ns).
    pub time_voxel_ns: u64,
    /// ICP time (ns).
    pub time_icp_ns: u64,
    /// The visibility-aware fitness of the ICP result on this frame: None for a cloud given
    /// directly ([`Tracker::step_cloud`]) or when `visibility.enabled` is off.
    pub visibility: Option<VisibilityReport>,
    /// Visibility time (ns; 0 when not computed).
    pub time_visibility_ns: u64,
}

/// Outline pixels a frame may have before they are counted as dropped (a back's edge at
/// 848×480 is ~2 000; label noise adds some).
const OUTLINE_RAW_CAP: usize = 32_768;

/// What one step carries into the next: the warm start and the bands' deformation. Saved and
/// restored around a step, it lets a benchmark time the same frame's step repeatedly from the
/// same state (the minimum of the repeats is the step's own work, without the machine's stalls).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerState {
    last: Isometry3<Real>,
    deform: Option<[Isometry3<Real>; MAX_SEGMENTS]>,
    /// The bands' brightness offsets (photometric term on only).
    offsets: Option<[Real; MAX_SEGMENTS]>,
    /// The front share's noise calibration (it runs over the model's first frames).
    front_noise: FrontNoise,
}

/// Extraction + ICP with warm start.
#[derive(Debug, Clone)]
pub struct Tracker {
    cfg: TrackerConfig,
    extractor: Option<Extractor>,
    voxel: VoxelGrid,
    raw: PointCloud,
    down: PointCloud,
    q: PointCloud,
    icp: Icp,
    last: Isometry3<Real>,
    support: Option<ModelSupport>,
    /// The depth noise the front share is judged against ([`crate::front_noise`]), measured
    /// over the first frames after [`Tracker::set_support`].
    front_noise: FrontNoise,
    segments: Option<SegmentedTracker>,
    /// This frame's outline points, all and thinned to the bands' cap.
    outline_raw: PointCloud,
    outline: PointCloud,
    outliner: Option<Outliner>,
    /// The optional terms switched off for want of data (at start-up).
    disabled: DegradedTerms,
    /// P in the model frame's pixel order, for the visibility-aware fitness
    /// ([`crate::visibility::in_pixel_order`]; empty without intrinsics).
    vis_model: Vec<Point>,
}

impl Tracker {
    /// Sizes every buffer; builds the ICP index over the model P (`points`, `normals`).
    /// `intrinsics` is None when only clouds will be given ([`Tracker::step_cloud`]).
    pub fn new(
        cfg: &TrackerConfig,
        intrinsics: Option<&Intrinsics>,
        points: &[Point],
        normals: &[Vector],
    ) -> Result<Self, Error> {
        cfg.validate()?;
        let extractor = intrinsics.map(|i| Extractor::new(i, &cfg.extract)).transpose()?;
        // Clouds given directly may be a whole 848×480 frame's worth.
        let raw_cap =
            intrinsics.map_or((cfg.max_points * 8).max(848 * 480), |i| (i.width * i.height) as usize);
        let icp_cfg = IcpConfig { max_points: cfg.max_points, ..cfg.icp };
        let mut disabled = DegradedTerms::default();
        if cfg.visibility.enabled && intrinsics.is_none() {
            disabled.record(Term::Visibility, Reason::CloudsOnly);
        }
        Ok(Self {
            cfg: *cfg,
            extractor,
            voxel: VoxelGrid::new(&cfg.voxel, raw_cap)?,
            raw: PointCloud::with_capacity(raw_cap),
            down: PointCloud::with_capacity(raw_cap),
            q: PointCloud::with_capacity(cfg.max_points),
            icp: Icp::new(&icp_cfg, points, normals)?,
            last: Isometry3::identity(),
            support: None,
            front_noise: front_noise_of(&cfg.support),
            segments: None,
            outline_raw: PointCloud::with_capacity(OUTLINE_RAW_CAP),
            outline: PointCloud::with_capacity(cfg.segmented.outline_max_points),
            outliner: intrinsics.map(|i| Outliner::new(&cfg.outline, i.width, i.height)).transpose()?,
            disabled,
            vis_model: intrinsics.map_or_else(Vec::new, |i| in_pixel_order(i, points)),
        })
    }

    /// The ICP (for its index report and config).
    pub fn icp(&self) -> &Icp {
        &self.icp
    }

    /// The current cloud Q of the last frame.
    pub fn current_cloud(&self) -> &[Point] {
        self.q.points()
    }

    /// Sets the warm start (e.g. identity when a new stroke begins).
    pub fn reset(&mut self, t: Isometry3<Real>) {
        self.last = t;
    }

    /// The time since the frame the warm start came from (s): scales ICP's motion prior
    /// ([`crate::icp::prior`]); 1/30 s until set.
    pub fn set_frame_interval(&mut self, dt_s: Real) {
        self.icp.set_frame_interval(dt_s);
    }

    /// The depth intrinsics it extracts with (None when built for clouds only).
    pub fn intrinsics(&self) -> Option<Intrinsics> {
        self.extractor.as_ref().map(|e| *e.intrinsics())
    }

    /// The warm start the next frame will use (the last frame's T).
    pub fn warm_start(&self) -> Isometry3<Real> {
        self.last
    }

    /// The state the next step starts from (copied; allocates nothing).
    pub fn state(&self) -> TrackerState {
        let seg = self.segments.as_ref();
        TrackerState {
            last: self.last,
            deform: seg.map(|s| s.deformation()),
            offsets: seg.and_then(SegmentedTracker::brightness_offsets),
            front_noise: self.front_noise,
        }
    }

    /// Puts back a state saved with [`Tracker::state`] (allocates nothing).
    pub fn restore(&mut self, state: &TrackerState) {
        self.last = state.last;
        self.front_noise = state.front_noise;
        if let (Some(seg), Some(d)) = (self.segments.as_mut(), state.deform.as_ref()) {
            seg.set_deformation(d);
        }
        if let (Some(seg), Some(o)) = (self.segments.as_mut(), state.offsets.as_ref()) {
            seg.set_brightness_offsets(o);
        }
    }

    /// Tracks one depth frame: extraction, voxel, cap, ICP, then (when `visibility.enabled`)
    /// the visibility-aware fitness of the ICP result on the same frame. Allocates nothing.
    /// The visibility stage is bounded by |P|·(2w+1)² pixel tests (w = `visibility.window_px`;
    /// 9·|P| with the default), on top of the ICP bound of [`crate::icp`].
    pub fn step(&mut self, frame: &DepthFrame, clock: &dyn Clock) -> Result<TrackReport, Error> {
        self.step_coloured(frame, None, clock)
    }

    /// [`Tracker::step`] with the frame's colour image (RGB8, aligned to depth) for the bands'
    /// photometric term (used once [`Tracker::set_appearance`] gave the model's). Its bound:
    /// `segmented.iterations` × `segmented.photo_max_points` × 2 bands × 10 pixel reads.
    pub fn step_coloured(
        &mut self,
        frame: &DepthFrame,
        rgb: Option<&[u8]>,
        clock: &dyn Clock,
    ) -> Result<TrackReport, Error> {
        let c0 = clock.now_ns();
        let ex = self
            .extractor
            .as_mut()
            .ok_or(Error::Empty { what: "tracker intrinsics (built for clouds only)" })?;
        let extract = ex.step(frame, &mut self.raw)?;
        self.outline.clear();
        // Only once the bands have the model's outline: without it (switched off for want of
        // one) a frame's outline would not be used.
        let outlined = self.segments.as_ref().is_some_and(SegmentedTracker::has_outline);
        if let (true, Some(o)) = (self.cfg.segmented.outline_weight > 0.0 && outlined, self.outliner.as_mut())
        {
            o.step(ex, frame, &mut self.outline_raw)?;
            thin_to_cap(self.outline_raw.points(), self.cfg.segmented.outline_max_points, &mut self.outline);
        }
        let c1 = clock.now_ns();
        let mut rep = self.track_raw(clock, Some(frame), rgb)?;
        rep.extract = Some(extract);
        rep.time_extract_ns = c1.saturating_sub(c0);
        if self.cfg.visibility.enabled
            && let Some(ex) = self.extractor.as_ref()
        {
            let c4 = clock.now_ns();
            let v = visibility_fitness(&self.cfg.visibility, ex, frame, &self.vis_model, &rep.icp.transform)?;
            rep.visibility = Some(v);
            rep.time_visibility_ns = clock.now_ns().saturating_sub(c4);
        }
        Ok(rep)
    }

    /// Tracks one already-deprojected cloud (e.g. from a file): voxel, cap, ICP.
    pub fn step_cloud(&mut self, cloud: &[Point], clock: &dyn Clock) -> Result<TrackReport, Error> {
        if cloud.len() > self.raw.capacity() {
            return Err(Error::Capacity {
                what: "tracker input cloud",
                got: cloud.len(),
                capacity: self.raw.capacity(),
            });
        }
        self.raw.clear();
        for p in cloud {
            let _ = self.raw.push(*p);
        }
        self.track_raw(clock, None, None)
    }

    fn track_raw(
        &mut self,
        clock: &dyn Clock,
        frame: Option<&DepthFrame>,
        rgb: Option<&[u8]>,
    ) -> Result<TrackReport, Error> {
        let colour = frame.zip(rgb);
        let c1 = clock.now_ns();
        let voxel = match self.voxel.step(self.raw.points(), &mut self.down) {
            Ok(v) => v,
            // No finite point at all: an empty Q, which ICP reports as fitness 0.
            Err(Error::Empty { .. }) => {
                self.down.clear();
                VoxelReport { points_in: self.raw.len(), non_finite: self.raw.len(), ..Default::default() }
            }
            Err(e) => return Err(e),
        };
        let thinned = thin_to_cap(self.down.points(), self.cfg.max_points, &mut self.q);
        let max = self.cfg.max_points;
        // Off the model's mask, an object across the back is found in the frame itself.
        let across = |q: &Point| match (frame, self.extractor.as_ref(), &self.support) {
            (Some(f), Some(ex), Some(s)) => {
                across_the_back(ex.intrinsics(), &|u, v| ex.masked_depth(f, u, v), q, s.depth_margin_m())
            }
            _ => false,
        };
        let (support, coverage) = match (&self.support, self.cfg.support.enabled) {
            (Some(s), true) => match self.segments.as_ref() {
                Some(seg) if self.cfg.support.banded && seg.config().enabled => {
                    let map = seg.start_map(&self.last);
                    let to_model = |q: &Point| map.to_model(q);
                    let coverage =
                        count_landings(self.raw.points(), s, to_model, across, max, &mut self.front_noise);
                    (keep_supported_mapped(&mut self.q, s, to_model), coverage)
                }
                _ => {
                    let inv = self.last.inverse();
                    let to_model = |q: &Point| inv * q;
                    let coverage =
                        count_landings(self.raw.points(), s, to_model, across, max, &mut self.front_noise);
                    (keep_supported_mapped(&mut self.q, s, to_model), coverage)
                }
            },
            _ => (SupportCounts::default(), SupportCounts::default()),
        };
        let c2 = clock.now_ns();
        let icp = self.icp.step(self.q.points(), &self.last, clock)?;
        let c3 = clock.now_ns();
        if icp.iterations > 0 {
            self.last = icp.transform;
        }
        let c4 = clock.now_ns();
        let segmented = match self.segments.as_mut() {
            Some(seg) if icp.q_points > 0 => {
                let mut pose = SegmentedPose::default();
                let colour = match (colour, self.extractor.as_ref()) {
                    (Some((frame, rgb)), Some(extractor)) => Some(ColourInput { rgb, frame, extractor }),
                    _ => None,
                };
                let (q, edges) = (self.q.points(), self.outline.points());
                let rep = seg.step_coloured(q, edges, colour.as_ref(), &icp.transform, &mut pose)?;
                Some((pose, rep))
            }
            _ => None,
        };
        Ok(TrackReport {
            extract: None,
            voxel,
            thinned,
            unsupported: support.dropped(),
            support,
            coverage,
            segmented,
            time_segmented_ns: clock.now_ns().saturating_sub(c4),
            icp,
            time_extract_ns: 0,
            time_voxel_ns: c2.saturating_sub(c1),
            time_icp_ns: c3.saturating_sub(c2),
            visibility: None,
            time_visibility_ns: 0,
        })
    }
}

/// The front share's noise calibration, not yet started (the support's margins and σ count).
pub(crate) fn front_noise_of(cfg: &SupportConfig) -> FrontNoise {
    FrontNoise::new(cfg.front_sigmas, cfg.front_margin_m, cfg.depth_margin_m)
}
