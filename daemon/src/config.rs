//! The TOML configuration: typed, validated as a whole before anything runs.
//!
//! Unknown keys are errors (a misspelt safety limit must not silently fall back to a default).
//! Every value is checked against its allowed range by the rt_core stage that uses it, and the
//! error names the key, the value and the range. `config/strokerd.toml` documents every key.

use rt_core::Real;
use rt_core::bpa::BpaConfig;
use rt_core::extract::{ExtractConfig, LabelSet, Roi};
use rt_core::hand_pose::ContactConfig;
use rt_core::icp::{IcpConfig, Kernel, Objective};
use rt_core::interlock::{FitnessGate, InterlockConfig};
use rt_core::model::ModelConfig;
use rt_core::nn_index::IndexConfig;
use rt_core::normals::{NeighbourSearch, NormalConfig};
use rt_core::path::PathConfig;
use rt_core::progress::StrokeConfig;
use rt_core::segmented::SegmentedConfig;
use rt_core::stroke_ends::StrokeEnds;
use rt_core::support::SupportConfig;
use rt_core::tracker::TrackerConfig;
use rt_core::visibility::VisibilityConfig;
use rt_core::voxel::VoxelConfig;
use serde::Deserialize;
use std::path::Path;

/// Largest ball radius of `[model.bpa] radii_voxels` (voxels): five times Open3D's customary
/// largest (4); a ball that size bridges the back's own features.
const MAX_BPA_RADIUS_VOXELS: Real = 20.0;

/// `[model.stroke] start` coordinate by coordinate, for the error message.
const STROKE_START_KEYS: [&str; 3] =
    ["model.stroke.start[0] (x)", "model.stroke.start[1] (y)", "model.stroke.start[2] (z)"];

/// `[model.stroke] goal` coordinate by coordinate.
const STROKE_GOAL_KEYS: [&str; 3] =
    ["model.stroke.goal[0] (x)", "model.stroke.goal[1] (y)", "model.stroke.goal[2] (z)"];

/// Why a configuration was rejected.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{path}: cannot read config: {source}")]
    Read {
        /// The file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// The TOML is malformed, has an unknown key or a value of the wrong type.
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// What toml reported (it names the key and the line).
        message: String,
    },
    /// A value is out of range.
    #[error("{path}: {}", describe(source, written.as_deref()))]
    Invalid {
        /// The file.
        path: String,
        /// The range error, naming the key as the file spells it.
        source: rt_core::Error,
        /// The value as written in the file (TOML text), when the key is in it.
        written: Option<String>,
    },
}

/// An out-of-range error with the value as written in the file when it is there (a string, or
/// a number as the file spells it rather than as an f32 widens), else the value checked.
fn describe(e: &rt_core::Error, written: Option<&str>) -> String {
    match *e {
        rt_core::Error::InvalidConfig { key, value, allowed } => {
            let shown = match written {
                Some(w) => w.to_string(),
                None if value.is_nan() => "(not set in the file: its default)".into(),
                None => value.to_string(),
            };
            format!("invalid config value {key} = {shown}: {allowed}")
        }
        other => other.to_string(),
    }
}

impl ConfigError {
    /// Stable numeric code, for the exit status and logs.
    pub fn code(&self) -> u16 {
        match self {
            Self::Read { .. } => 500,
            Self::Parse { .. } => 501,
            Self::Invalid { .. } => 502,
        }
    }
}

/// The file as written: every section optional, every key defaulted.
#[derive(Debug, Clone, Default, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct FileConfig {
    /// `[mask]`: which pixels become points.
    pub mask: MaskSection,
    /// `[model]`: the one-time model pipeline.
    pub model: ModelSection,
    /// `[tracker]`: the per-frame ICP.
    pub tracker: TrackerSection,
    /// `[interlock]`: the safety gate.
    pub interlock: InterlockConfigSection,
    /// `[stroke]`: the motion along the path.
    pub stroke: StrokeMotionSection,
    /// `[sim]`: the simulated world (`strokerd sim`).
    pub sim: crate::sim_config::SimSection,
    /// `[control]`: the control loop and the stroke's phases.
    pub control: crate::control::ControlSection,
    /// `[robot]`: the HSR's home pose, camera mount, workspace.
    pub robot: crate::control::RobotSection,
    /// `[motion]`: per-joint velocity, acceleration and jerk limits.
    pub motion: crate::motion::MotionSection,
    /// `[rt]`: memory locking, priorities, CPUs.
    pub rt: crate::rt::RtSection,
    /// `[telemetry]`: the Unix socket.
    pub telemetry: crate::telemetry::TelemetrySection,
    /// `[camera]`: which camera (simulator, recording, RealSense).
    pub camera: crate::backend_config::CameraSection,
    /// `[ros1]`: the ROS 1 master and the HSR's topics (with `[robot] backend = "ros1"`).
    pub ros1: crate::backend_config::Ros1Section,
}

/// `[tracker]`.
#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct TrackerSection {
    /// Cap on the points of Q (thinned deterministically beyond).
    pub max_points: usize,
    /// "point_to_point" (the paper's Eq. 1) or "point_to_plane".
    pub objective: String,
    /// "none", "huber" or "geman_mcclure".
    pub kernel: String,
    /// Kernel scale (m).
    pub kernel_scale_m: Real,
    /// Correspondence threshold τ (m).
    pub max_correspondence_m: Real,
    /// Iteration cap.
    pub max_iterations: usize,
    /// Convergence: change of fitness.
    pub relative_fitness: Real,
    /// Convergence: change of inlier RMSE (m).
    pub relative_rmse: Real,
    /// Convergence: rotation of one update (rad).
    pub delta_rotation_rad: Real,
    /// Convergence: translation of one update (m).
    pub delta_translation_m: Real,
    /// Fewer correspondences: no update.
    pub min_correspondences: usize,
    /// Motion prior of the point-to-plane step: how fast the back plausibly turns (deg/s,
    /// 1σ) …
    pub motion_prior_deg_s: Real,
    /// … and its centroid moves (m/s, 1σ) beyond the warm start; either 0 = no prior.
    pub motion_prior_m_s: Real,
    /// Cell of the model index (m).
    pub index_cell_m: Real,
    /// Per-query candidate cap of the model index.
    pub index_max_candidates: usize,
    /// Robot self-filter: the arm's and ball's silhouettes, grown by this margin (pixels), are
    /// removed from each depth frame before extraction; 0 = off (the paper's method).
    pub self_filter_margin_px: Real,
    /// Compute the visibility-aware fitness after ICP (the share of P expected visible in the
    /// frame that is seen within `max_correspondence_m` of where T puts it).
    pub visibility: bool,
    /// Half-width w of its (2w+1)² pixel window (0..=5).
    pub visibility_window_px: u32,
    /// Floor of its denominator, as a share of the model's points (0..=1).
    pub visibility_min_share: Real,
    /// Leave out of ICP the points of Q that the model frame never saw (rt_core `support`).
    pub model_support: bool,
    /// Growth of the model frame's mask for that test (pixels, 0..=30).
    pub model_support_margin_px: u32,
    /// Largest depth difference from the model frame at that pixel (m, 0.005..=0.5).
    pub model_support_depth_m: Real,
    /// Least margin in front of the model frame's depth beyond which a point counts toward
    /// `object_in_front` (m, 0.005..=model_support_depth_m).
    pub model_support_front_m: Real,
    /// That margin in σ of the depth noise measured on the first frames (2..=10).
    pub model_support_front_sigmas: Real,
    /// Map q into the model frame for that test by the bands' carried transforms (true) or the
    /// one rigid T (false); only with `segmented`.
    pub model_support_banded: bool,
    /// Piecewise-rigid refinement along the spine after ICP (the stroke path moves with the
    /// local transforms).
    pub segmented: bool,
    /// Its number of bands (2..=8).
    pub segments: usize,
    /// Its iterations per frame (1..=10).
    pub segment_iterations: usize,
    /// Weight tying neighbouring bands together (0..=100).
    pub segment_smoothness: Real,
    /// Low-pass share per frame of each band's bend (0.01..=1; 1 = none).
    pub segment_bend_smoothing: Real,
    /// Weight of one outline pair (the back's edge) against one surface pair in the bands' fit
    /// (0..=100; 0 = off).
    pub segment_outline_weight: Real,
    /// Weight of the tie holding neighbouring bands together sideways at the spine's depth, per
    /// pair of the band (0..=10; 0 = off).
    pub segment_spine_tie: Real,
    /// Depth of the spine under the skin (m, 0.01..=0.3).
    pub segment_spine_depth_m: Real,
    /// Share of the way each reported bend moves toward the line fit of its own and its
    /// neighbours' bends along the spine (0..=1; 0 = off).
    pub segment_spatial_smoothing: Real,
    /// Weight of one photometric residual (the gown's brightness in the colour image aligned
    /// to depth, full scale 1) against one surface pair (m) in the bands' fit (0..=10; 0 = off;
    /// used only when the camera gives colour).
    pub segment_photo_weight: Real,
    /// Least brightness gradient (full scale per pixel) of a model point that term uses (0..=1).
    pub segment_photo_min_gradient: Real,
    /// Most model points that term uses (1..=100000): its worst-case bound.
    pub segment_photo_max_points: usize,
    /// After a few frames below the fitness gate, restart ICP from the last trusted pose.
    pub reacquire: bool,
}

impl Default for TrackerSection {
    fn default() -> Self {
        let t = TrackerConfig::default();
        Self {
            max_points: t.max_points,
            // Ours, not the paper's (see config/strokerd.toml; `strokerd eval` compares them).
            objective: "point_to_plane".into(),
            kernel: "geman_mcclure".into(),
            kernel_scale_m: 0.01,
            max_correspondence_m: t.icp.index.max_distance_m,
            max_iterations: t.icp.max_iterations,
            relative_fitness: t.icp.relative_fitness,
            // Looser than rt_core's Open3D-equal defaults: see config/strokerd.toml.
            relative_rmse: 1e-5,
            delta_rotation_rad: 1e-4,
            delta_translation_m: 5e-5,
            min_correspondences: t.icp.min_correspondences,
            motion_prior_deg_s: 0.0,
            motion_prior_m_s: 0.0,
            index_cell_m: t.icp.index.cell_m,
            index_max_candidates: t.icp.index.max_candidates,
            self_filter_margin_px: 4.0,
            visibility: t.visibility.enabled,
            visibility_window_px: t.visibility.window_px,
            visibility_min_share: t.visibility.min_visible_share,
            model_support: true,
            model_support_margin_px: t.support.margin_px,
            model_support_depth_m: t.support.depth_margin_m,
            model_support_front_m: t.support.front_margin_m,
            model_support_front_sigmas: t.support.front_sigmas,
            model_support_banded: t.support.banded,
            segmented: true,
            // Six bands untied (measured in config/strokerd.toml): a twist is a shear, and rigid
            // bands tied at their boundaries cannot bend with it.
            segments: 6,
            segment_iterations: t.segmented.iterations,
            segment_smoothness: 0.0,
            segment_bend_smoothing: 0.3,
            // Measured in config/strokerd.toml.
            segment_outline_weight: 10.0,
            // With the spatial smoothing: measured in config/strokerd.toml.
            segment_spine_tie: 0.3,
            segment_spine_depth_m: 0.10,
            segment_spatial_smoothing: 1.0,
            segment_photo_weight: 0.02,
            segment_photo_min_gradient: t.segmented.photo_min_gradient,
            segment_photo_max_points: t.segmented.photo_max_points,
            reacquire: true,
        }
    }
}

/// `[interlock]` (field for field rt_core's `InterlockConfig`).
#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct InterlockConfigSection {
    /// Stop below this fitness (N_K / N_Q).
    pub fitness_min: f64,
    /// Stop above this inlier RMSE (m).
    pub rmse_max_m: f64,
    /// Stop when the newest sample is older (s).
    pub stale_max_s: f64,
    /// Stop when the back moves faster (m/s).
    pub max_speed_m_s: f64,
    /// Stop when the back turns faster (deg/s).
    pub max_angular_speed_deg_s: f64,
    /// Estimate-noise standard deviations the pose-jump gate allows on top of its limits.
    pub pose_noise_sigmas: f64,
    /// Stop above this contact force (N).
    pub contact_force_max_n: f64,
    /// Deadline misses allowed per window.
    pub deadline_overrun_budget: u32,
    /// Window of the budget (cycles).
    pub deadline_window: u32,
    /// Healthy cycles required before a re-arm.
    pub rearm_healthy_cycles: u64,
    /// Consecutive capped ICP frames that stop the robot.
    pub max_unconverged_frames: u32,
    /// A capped frame counts only when its last ICP update moved the model more than this (m).
    pub unconverged_step_m: f64,
    /// Which fitness `fitness_min` gates: "raw" (Eq. 2) or "visible" (visibility-aware).
    pub fitness_gate: String,
    /// Stop when more than this share of the masked points on the model's support lie in front
    /// of the model's back (0..=1).
    pub front_share_max: f64,
}

impl Default for InterlockConfigSection {
    fn default() -> Self {
        let d = InterlockConfig::default();
        Self {
            fitness_min: d.fitness_min,
            rmse_max_m: d.rmse_max_m,
            stale_max_s: d.stale_max_s,
            max_speed_m_s: d.max_speed_m_s,
            max_angular_speed_deg_s: d.max_angular_speed_deg_s,
            pose_noise_sigmas: d.pose_noise_sigmas,
            contact_force_max_n: d.contact_force_max_n,
            deadline_overrun_budget: d.deadline_overrun_budget,
            deadline_window: d.deadline_window,
            rearm_healthy_cycles: d.rearm_healthy_cycles,
            max_unconverged_frames: d.max_unconverged_frames,
            unconverged_step_m: d.unconverged_step_m,
            // Ours: the visibility-aware fitness (rt_core's default is the paper's raw Eq. 2).
            fitness_gate: "visible".into(),
            front_share_max: d.front_share_max,
        }
    }
}

/// `[stroke]`.
#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct StrokeMotionSection {
    /// Speed of the ball along the path (m/s), 0.01..=0.10.
    pub speed_m_s: Real,
    /// Ramp up from rest and down into G (s), 0..=5.
    pub ramp_s: Real,
}

impl Default for StrokeMotionSection {
    fn default() -> Self {
        let d = StrokeConfig::default();
        Self { speed_m_s: d.speed_m_s, ramp_s: d.ramp_s }
    }
}

/// `[mask]`.
#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct MaskSection {
    /// BodyPix part ids kept (default [13], torso_back).
    pub labels: Vec<i64>,
    /// Nearest depth kept (m).
    pub min_depth_m: f32,
    /// Farthest depth kept (m).
    pub max_depth_m: f32,
    /// Optional pixel rectangle [x0, y0, x1, y1) kept.
    pub roi: Option<[u32; 4]>,
    /// Depth scale (m per unit) used when the input does not state one.
    pub depth_scale: f32,
    /// "auto" (the frame's part labels, the geometric segmenter when it has none) or
    /// "geometric" (always the geometric one).
    pub segmenter: String,
    /// The geometric segmenter's largest depth step between neighbours of one surface (m).
    pub geometric_max_step_m: f32,
    /// Fewest pixels of the region(s) it takes for the back.
    pub geometric_min_pixels: u32,
    /// Smallest area facing the camera it takes for a back (m²).
    pub geometric_min_area_m2: f32,
    /// Largest such area (m²); a larger surface is the room.
    pub geometric_max_area_m2: f32,
    /// The external segmenter's socket (with segmenter = "external").
    pub external_socket: String,
    /// Largest capture-time difference between a depth frame and its mask (s).
    pub external_tolerance_s: f64,
    /// How long a frame waits for its mask before it is not tracked (s).
    pub external_wait_s: f64,
    /// How long the first frame waits for the segmenter to connect and answer (s).
    pub external_connect_wait_s: f64,
    /// Longest one mask message may take from its first byte to its last (s).
    pub external_message_s: f64,
    /// A segmenter answering none of the frames sent to it for this long is dropped (s).
    pub external_stall_s: f64,
}

impl Default for MaskSection {
    fn default() -> Self {
        let d = ExtractConfig::default();
        Self {
            labels: vec![13],
            min_depth_m: d.min_depth_m,
            max_depth_m: d.max_depth_m,
            roi: None,
            depth_scale: d.depth_scale,
            segmenter: "auto".into(),
            geometric_max_step_m: 0.02,
            geometric_min_pixels: 2000,
            geometric_min_area_m2: 0.05,
            geometric_max_area_m2: 0.7,
            external_socket: "/run/strokerd/segmenter.sock".into(),
            external_tolerance_s: 0.05,
            external_wait_s: 0.15,
            external_connect_wait_s: 20.0,
            external_message_s: crate::camera::external_masks::DEFAULT_MESSAGE_S,
            external_stall_s: crate::camera::external_masks::DEFAULT_STALL_S,
        }
    }
}

/// `[model]`.
#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ModelSection {
    /// Voxel edge (m).
    pub voxel_size_m: Real,
    /// Capacity of the raw cloud.
    pub max_input_points: usize,
    /// Capacity of P.
    pub max_model_points: usize,
    /// `[model.normals]`.
    pub normals: NormalsSection,
    /// `[model.bpa]`.
    pub bpa: BpaSection,
    /// `[model.stroke]`.
    pub stroke: StrokeSection,
    /// `[model.path]`.
    pub path: PathSection,
    /// `[model.contact]`.
    pub contact: ContactSection,
}

impl Default for ModelSection {
    fn default() -> Self {
        let d = ModelConfig::default();
        Self {
            voxel_size_m: d.voxel.voxel_size,
            max_input_points: d.max_input_points,
            max_model_points: d.max_model_points,
            normals: NormalsSection::default(),
            bpa: BpaSection::default(),
            stroke: StrokeSection::default(),
            path: PathSection::default(),
            contact: ContactSection::default(),
        }
    }
}

/// `[model.normals]`.
#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct NormalsSection {
    /// "knn" or "hybrid".
    pub search: String,
    /// Neighbour count for "knn".
    pub k: usize,
    /// Radius for "hybrid" (m).
    pub radius_m: Real,
    /// Neighbour cap for "hybrid".
    pub max_nn: usize,
    /// Fewer neighbours → flagged.
    pub min_neighbours: usize,
    /// λ_min/λ_mid above this → flagged.
    pub max_flatness: Real,
}

impl Default for NormalsSection {
    fn default() -> Self {
        let d = NormalConfig::default();
        Self {
            search: "knn".into(),
            k: 30,
            radius_m: 0.02,
            max_nn: 30,
            min_neighbours: d.min_neighbours,
            max_flatness: d.max_flatness,
        }
    }
}

/// `[model.bpa]`.
#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct BpaSection {
    /// Ball radii as multiples of the voxel size (default [1, 2, 4], Open3D's usage).
    pub radii_voxels: Vec<Real>,
    /// Cap on one neighbour query.
    pub max_neighbours: usize,
}

impl Default for BpaSection {
    fn default() -> Self {
        Self { radii_voxels: vec![1.0, 2.0, 4.0], max_neighbours: BpaConfig::for_voxel(0.005).max_neighbours }
    }
}

/// `[model.stroke]`.
#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct StrokeSection {
    /// S below the top of the back, as a fraction of its height.
    pub start_fraction: Real,
    /// G above the bottom, as a fraction of its height.
    pub goal_fraction: Real,
    /// Explicit S in the camera frame (m); needs `goal` too.
    pub start: Option<[Real; 3]>,
    /// Explicit G in the camera frame (m).
    pub goal: Option<[Real; 3]>,
}

impl Default for StrokeSection {
    fn default() -> Self {
        Self { start_fraction: 0.15, goal_fraction: 0.15, start: None, goal: None }
    }
}

/// `[model.path]`.
#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct PathSection {
    /// Arc-length step (m).
    pub step_m: Real,
    /// Smoothing half-window (samples).
    pub smoothing_half_window: usize,
    /// Smoothing passes.
    pub smoothing_iterations: usize,
    /// Sample capacity.
    pub max_samples: usize,
}

impl Default for PathSection {
    fn default() -> Self {
        let d = PathConfig::default();
        Self {
            step_m: d.step_m,
            smoothing_half_window: d.smoothing_half_window,
            smoothing_iterations: d.smoothing_iterations,
            max_samples: d.max_samples,
        }
    }
}

/// `[model.contact]`.
#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ContactSection {
    /// Ball radius (m).
    pub ball_radius_m: Real,
    /// Press depth (m).
    pub press_depth_m: Real,
}

impl Default for ContactSection {
    fn default() -> Self {
        let d = ContactConfig::default();
        Self { ball_radius_m: d.ball_radius_m, press_depth_m: d.press_depth_m }
    }
}

/// The validated configuration, in the types the stages take.
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    /// Depth → cloud (the depth scale is replaced by the input's own when it states one).
    pub extract: ExtractConfig,
    /// The model pipeline.
    pub model: ModelConfig,
    /// The per-frame tracker (its extraction mirrors `extract`, its voxel size the model's).
    pub tracker: TrackerConfig,
    /// The safety gate.
    pub interlock: InterlockConfig,
    /// Motion along the path.
    pub stroke: StrokeConfig,
    /// The simulated world, as written (validated; `SimSection::to_config` builds it).
    pub sim: crate::sim_config::SimSection,
    /// The control loop, the robot's geometry and the stroke's phases.
    pub control: crate::control::ControlConfig,
    /// Joint limits of the command stream.
    pub motion: crate::motion::JointLimits,
    /// Real-time setup.
    pub rt: crate::rt::RtConfig,
    /// Robot self-filter margin (pixels); None = off.
    pub self_filter_margin_px: Option<Real>,
    /// Re-acquire from the last trusted pose after a transient (`[tracker] reacquire`).
    pub reacquire: bool,
    /// The telemetry socket.
    pub telemetry: crate::telemetry::TelemetryConfig,
    /// Where the part labels come from (`[mask] segmenter`).
    pub segmenter: crate::camera::segmenting::SegmenterConfig,
    /// The camera and robot backends.
    pub backends: crate::backend_config::BackendChoice,
}

impl Config {
    /// Reads, parses and validates a file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let p = path.display().to_string();
        let text =
            std::fs::read_to_string(path).map_err(|source| ConfigError::Read { path: p.clone(), source })?;
        Self::from_toml(&text, &p)
    }

    /// Parses and validates TOML text; `origin` names it in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let file: FileConfig = toml::from_str(text)
            .map_err(|e| ConfigError::Parse { path: origin.into(), message: parse_message(text, &e) })?;
        file.validate().map_err(|source| {
            let written = match source {
                rt_core::Error::InvalidConfig { key, value, .. } => crate::config_keys::raw_scalar(text, key)
                    .or_else(|| {
                        let t = toml::from_str::<toml::Table>(text).ok()?;
                        crate::config_keys::written_value_of(&t, key, value)
                    }),
                _ => None,
            };
            ConfigError::Invalid { path: origin.into(), source, written }
        })
    }

    /// The defaults (what an empty file gives).
    pub fn defaults() -> Self {
        FileConfig::default().validate().expect("built-in defaults are valid")
    }
}

/// A TOML error with the `[section] key` it is in, and for an integer that does not fit its
/// type (negative, too large, a float) the range the type allows.
fn parse_message(text: &str, e: &toml::de::Error) -> String {
    let entry = e.span().and_then(|s| crate::config_keys::entry_at(text, s.start));
    let range = crate::config_keys::integer_range(e.message());
    // The key's own range, where validation has a narrower one than the type.
    let range = match (e.span(), &entry, range) {
        (Some(span), Some(k), Some(_)) => key_range(text, span, k).or(range),
        _ => range,
    };
    match (entry, range) {
        (Some(k), Some(r)) => format!("in {k}: {} (allowed: {r})\n{e}", e.message().trim()),
        (Some(k), None) => format!("in {k}: {e}"),
        (None, Some(r)) => format!("{e} (allowed: {r})"),
        (None, None) => e.to_string(),
    }
}

/// The range validation gives `entry` (`[section] key`), found by writing in-type probes (0,
/// 1, a large whole number) in place of the value at `span` and loading again: the first that
/// validation refuses under that key names the range. None when every probe passes (the type's
/// range is the key's) or the key is not reached.
fn key_range(text: &str, span: std::ops::Range<usize>, entry: &str) -> Option<&'static str> {
    let key = entry.trim_start_matches('[').replacen("] ", ".", 1);
    ["0", "1", "65535"].into_iter().find_map(|probe| {
        let mut t = String::with_capacity(text.len());
        t.push_str(text.get(..span.start)?);
        t.push_str(probe);
        t.push_str(text.get(span.end..)?);
        let file: FileConfig = toml::from_str(&t).ok()?;
        match file.validate() {
            Err(rt_core::Error::InvalidConfig { key: k, allowed, .. }) if k == key => Some(allowed),
            _ => None,
        }
    })
}

impl FileConfig {
    /// Converts to stage configs and validates every value; errors name the key as the file
    /// spells it (rt_core's own names are translated, `config_keys`).
    pub fn validate(&self) -> Result<Config, rt_core::Error> {
        self.validate_stages().map_err(crate::config_keys::in_file_terms)
    }

    fn validate_stages(&self) -> Result<Config, rt_core::Error> {
        // The safety ceilings first: a value beyond one is reported with the ceiling's range,
        // not with the wider range the algorithm itself would take.
        crate::interlock_ceilings::check(&self.interlock)?;
        let m = &self.model;
        let search = match m.normals.search.as_str() {
            "knn" => NeighbourSearch::Knn { k: m.normals.k },
            "hybrid" => NeighbourSearch::Hybrid { radius: m.normals.radius_m, max_nn: m.normals.max_nn },
            _ => {
                return Err(rt_core::Error::InvalidConfig {
                    key: "model.normals.search",
                    value: f64::NAN,
                    allowed: "\"knn\" or \"hybrid\"",
                });
            }
        };
        let mut radii = heapless::Vec::new();
        if m.bpa.radii_voxels.len() > radii.capacity() {
            return Err(rt_core::Error::InvalidConfig {
                key: "model.bpa.radii_voxels",
                value: m.bpa.radii_voxels.len() as f64,
                allowed: "at most 8 radii",
            });
        }
        let mut prev = 0.0;
        for &r in &m.bpa.radii_voxels {
            if !(r.is_finite() && r > prev && r <= MAX_BPA_RADIUS_VOXELS) {
                return Err(rt_core::Error::InvalidConfig {
                    key: "model.bpa.radii_voxels",
                    value: r,
                    allowed: "each > 0, increasing, at most 20 (multiples of model.voxel_size_m)",
                });
            }
            prev = r;
            let _ = radii.push(r * m.voxel_size_m);
        }
        // Both neighbour searches and both ways of choosing S and G are checked, whichever is
        // chosen: a key the file sets is a key the file means (and may switch to).
        for search in [
            NeighbourSearch::Knn { k: m.normals.k },
            NeighbourSearch::Hybrid { radius: m.normals.radius_m, max_nn: m.normals.max_nn },
        ] {
            NormalConfig { search, ..NormalConfig::default() }.validate()?;
        }
        StrokeEnds::CentreLine {
            start_fraction: m.stroke.start_fraction,
            goal_fraction: m.stroke.goal_fraction,
        }
        .validate()?;
        for (keys, point) in [(STROKE_START_KEYS, m.stroke.start), (STROKE_GOAL_KEYS, m.stroke.goal)] {
            for (i, v) in point.into_iter().flatten().enumerate() {
                let (lo, hi, allowed) = if i < 2 {
                    (-2.0, 2.0, "-2..=2 m (camera frame, across the image)")
                } else {
                    (0.1, 5.0, "0.1..=5 m in front of the camera")
                };
                rt_core::error::check_range(keys[i], v, lo, hi, allowed)?;
            }
        }
        let ends = match (m.stroke.start, m.stroke.goal) {
            (None, None) => StrokeEnds::CentreLine {
                start_fraction: m.stroke.start_fraction,
                goal_fraction: m.stroke.goal_fraction,
            },
            (Some(s), Some(g)) => StrokeEnds::Points { start: s.into(), goal: g.into() },
            _ => {
                return Err(rt_core::Error::InvalidConfig {
                    key: "model.stroke.goal",
                    value: f64::NAN,
                    allowed: "start and goal given together, or neither",
                });
            }
        };
        let model = ModelConfig {
            max_input_points: m.max_input_points,
            max_model_points: m.max_model_points,
            voxel: VoxelConfig { voxel_size: m.voxel_size_m },
            normals: NormalConfig {
                search,
                min_neighbours: m.normals.min_neighbours,
                max_flatness: m.normals.max_flatness,
                ..NormalConfig::default()
            },
            bpa: BpaConfig {
                radii,
                max_neighbours: m.bpa.max_neighbours,
                ..BpaConfig::for_voxel(m.voxel_size_m)
            },
            ends,
            path: PathConfig {
                step_m: m.path.step_m,
                smoothing_half_window: m.path.smoothing_half_window,
                smoothing_iterations: m.path.smoothing_iterations,
                max_samples: m.path.max_samples,
            },
            contact: ContactConfig {
                ball_radius_m: m.contact.ball_radius_m,
                press_depth_m: m.contact.press_depth_m,
            },
        };
        model.validate()?;
        let k = &self.mask;
        let extract = ExtractConfig {
            depth_scale: k.depth_scale,
            min_depth_m: k.min_depth_m,
            max_depth_m: k.max_depth_m,
            roi: k.roi.map(|[x0, y0, x1, y1]| Roi { x0, y0, x1, y1 }),
            labels: LabelSet::from_ids(&k.labels)?,
        };
        // The ROI can only be checked against an image size once the input is known; the rest
        // of the extraction config is checked here against a permissive size.
        let probe = rt_core::camera::Intrinsics {
            width: 8192,
            height: 8192,
            ppx: 0.0,
            ppy: 0.0,
            fx: 1.0,
            fy: 1.0,
            model: rt_core::camera::Distortion::None,
            coeffs: [0.0; 5],
        };
        extract.validate(&probe)?;
        let t = &self.tracker;
        let bad = |key, allowed| rt_core::Error::InvalidConfig { key, value: f64::NAN, allowed };
        // In the file's unit (deg); rt_core checks the radians it is given again.
        rt_core::error::check_range(
            "tracker.motion_prior_deg_s",
            t.motion_prior_deg_s,
            0.0,
            45.0,
            "0..=45 deg/s (0 = off)",
        )?;
        let objective = match t.objective.as_str() {
            "point_to_point" => Objective::PointToPoint,
            "point_to_plane" => Objective::PointToPlane,
            _ => return Err(bad("tracker.objective", "\"point_to_point\" or \"point_to_plane\"")),
        };
        let kernel = match t.kernel.as_str() {
            "none" => Kernel::None,
            "huber" => Kernel::Huber { k: t.kernel_scale_m },
            "geman_mcclure" => Kernel::GemanMcClure { sigma: t.kernel_scale_m },
            _ => return Err(bad("tracker.kernel", "\"none\", \"huber\" or \"geman_mcclure\"")),
        };
        let icp = IcpConfig {
            index: IndexConfig {
                cell_m: t.index_cell_m,
                max_distance_m: t.max_correspondence_m,
                max_candidates: t.index_max_candidates,
                ..IndexConfig::default()
            },
            objective,
            kernel,
            max_iterations: t.max_iterations,
            relative_fitness: t.relative_fitness,
            relative_rmse: t.relative_rmse,
            delta_rotation_rad: t.delta_rotation_rad,
            delta_translation_m: t.delta_translation_m,
            min_correspondences: t.min_correspondences,
            max_points: t.max_points,
            prior: rt_core::icp::prior::MotionPrior {
                rad_s: t.motion_prior_deg_s.to_radians(),
                m_s: t.motion_prior_m_s,
            },
        };
        let visibility = VisibilityConfig {
            threshold_m: t.max_correspondence_m,
            window_px: t.visibility_window_px,
            min_visible_share: t.visibility_min_share,
            enabled: t.visibility,
        };
        let support = SupportConfig {
            enabled: t.model_support,
            margin_px: t.model_support_margin_px,
            depth_margin_m: t.model_support_depth_m,
            front_margin_m: t.model_support_front_m,
            front_sigmas: t.model_support_front_sigmas,
            banded: t.model_support_banded,
        };
        let segmented = SegmentedConfig {
            enabled: t.segmented,
            segments: t.segments,
            iterations: t.segment_iterations,
            smoothness: t.segment_smoothness,
            bend_smoothing: t.segment_bend_smoothing,
            outline_weight: t.segment_outline_weight,
            spine_tie: t.segment_spine_tie,
            spine_depth_m: t.segment_spine_depth_m,
            spatial_smoothing: t.segment_spatial_smoothing,
            photo_weight: t.segment_photo_weight,
            photo_min_gradient: t.segment_photo_min_gradient,
            photo_max_points: t.segment_photo_max_points,
            threshold_m: t.max_correspondence_m,
            max_points: t.max_points,
            ..SegmentedConfig::default()
        };
        let tracker = TrackerConfig {
            extract,
            voxel: model.voxel,
            max_points: t.max_points,
            icp,
            visibility,
            support,
            segmented,
            outline: rt_core::boundary::BoundaryConfig::default(),
        };
        tracker.validate()?;
        let i = &self.interlock;
        let fitness_gate = match i.fitness_gate.as_str() {
            "raw" => FitnessGate::Raw,
            "visible" => FitnessGate::Visible,
            _ => return Err(bad("interlock.fitness_gate", "\"raw\" or \"visible\"")),
        };
        let interlock = InterlockConfig {
            fitness_min: i.fitness_min,
            rmse_max_m: i.rmse_max_m,
            stale_max_s: i.stale_max_s,
            max_speed_m_s: i.max_speed_m_s,
            max_angular_speed_deg_s: i.max_angular_speed_deg_s,
            pose_noise_sigmas: i.pose_noise_sigmas,
            contact_force_max_n: i.contact_force_max_n,
            deadline_overrun_budget: i.deadline_overrun_budget,
            deadline_window: i.deadline_window,
            rearm_healthy_cycles: i.rearm_healthy_cycles,
            max_unconverged_frames: i.max_unconverged_frames,
            unconverged_step_m: i.unconverged_step_m,
            fitness_gate,
            front_share_max: i.front_share_max,
        };
        interlock.validate()?;
        let stroke = StrokeConfig { speed_m_s: self.stroke.speed_m_s, ramp_s: self.stroke.ramp_s };
        stroke.validate()?;
        self.sim.to_config()?;
        let control = crate::control::config::validate(&self.control, &self.robot)?;
        let motion = self.motion.to_limits()?;
        let rt = self.rt.validate()?;
        let margin = self.tracker.self_filter_margin_px;
        rt_core::error::check_range(
            "tracker.self_filter_margin_px",
            margin,
            0.0,
            100.0,
            "0..=100 px (0 = off)",
        )?;
        let self_filter_margin_px = (margin > 0.0).then_some(margin);
        let segmenter = self.mask.segmenter()?;
        let backends = crate::backend_config::validate(&self.camera, &self.robot.backend, &self.ros1)?;
        if backends.ros1.is_some() && (self.control.auto_arm || self.control.auto_start) {
            // Next to a person, arming and starting are an operator's (strokectl arm / start).
            let key = if self.control.auto_arm { "control.auto_arm" } else { "control.auto_start" };
            return Err(rt_core::Error::InvalidConfig {
                key,
                value: 1.0,
                allowed: "false with the real robot (robot.backend = \"ros1\")",
            });
        }
        Ok(Config {
            extract,
            model,
            tracker,
            interlock,
            stroke,
            sim: self.sim.clone(),
            control,
            motion,
            rt,
            self_filter_margin_px,
            reacquire: self.tracker.reacquire,
            telemetry: self.telemetry.validate()?,
            segmenter,
            backends,
        })
    }
}

impl MaskSection {
    /// The segmenter choice, validated.
    fn segmenter(&self) -> Result<crate::camera::segmenting::SegmenterConfig, rt_core::Error> {
        use crate::camera::geometric_mask::GeometricConfig;
        use crate::camera::segmenting::{SegmenterConfig, SegmenterMode};
        let mode = match self.segmenter.as_str() {
            "auto" => SegmenterMode::Auto,
            "geometric" => SegmenterMode::Geometric,
            "external" => SegmenterMode::External,
            _ => {
                return Err(rt_core::Error::InvalidConfig {
                    key: "mask.segmenter",
                    value: f64::NAN,
                    allowed: "\"auto\", \"geometric\" or \"external\"",
                });
            }
        };
        rt_core::error::check_range(
            "mask.external_tolerance_s",
            self.external_tolerance_s,
            0.0,
            1.0,
            "0..=1 s",
        )?;
        rt_core::error::check_range("mask.external_wait_s", self.external_wait_s, 0.0, 2.0, "0..=2 s")?;
        let connect = self.external_connect_wait_s;
        rt_core::error::check_range("mask.external_connect_wait_s", connect, 0.1, 600.0, "0.1..=600 s")?;
        let sock = &self.external_socket;
        if sock.is_empty() || sock.len() > 107 {
            return Err(rt_core::Error::InvalidConfig {
                key: "mask.external_socket",
                value: sock.len() as f64,
                allowed: "a socket path of 1..=107 bytes",
            });
        }
        let ns = |s: f64| (s * 1e9) as u64;
        let (message_ns, stall_ns) =
            crate::camera::external_masks::check_bounds(self.external_message_s, self.external_stall_s)?;
        let external = crate::camera::external_masks::ExternalConfig {
            socket_path: sock.into(),
            tolerance_ns: ns(self.external_tolerance_s),
            wait_ns: ns(self.external_wait_s),
            connect_wait_ns: ns(connect),
            message_ns,
            stall_ns,
        };
        let step = self.geometric_max_step_m as f64;
        rt_core::error::check_range("mask.geometric_max_step_m", step, 0.001, 0.5, "0.001..=0.5 m")?;
        let px = self.geometric_min_pixels as f64;
        rt_core::error::check_range("mask.geometric_min_pixels", px, 1.0, 1e7, "1..=10000000 pixels")?;
        let (lo, hi) = (self.geometric_min_area_m2 as f64, self.geometric_max_area_m2 as f64);
        rt_core::error::check_range("mask.geometric_min_area_m2", lo, 0.001, 10.0, "0.001..=10 m²")?;
        let above_min = "0.001..=10 m², above geometric_min_area_m2";
        rt_core::error::check_range("mask.geometric_max_area_m2", hi, lo.max(0.001), 10.0, above_min)?;
        // The first kept part id labels the region (validated with the labels above: 0..=23).
        let label = self.labels.first().copied().unwrap_or(13) as i8;
        Ok(SegmenterConfig {
            mode,
            geometric: GeometricConfig {
                max_step_m: self.geometric_max_step_m,
                min_pixels: self.geometric_min_pixels,
                min_area_m2: self.geometric_min_area_m2,
                max_area_m2: self.geometric_max_area_m2,
                label,
            },
            external,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_negative_whole_number_is_told_the_keys_own_range() {
        let msg = |t: &str| match Config::from_toml(t, "f.toml") {
            Err(ConfigError::Parse { message, .. }) => message,
            other => panic!("{other:?}"),
        };
        let m = msg("[control]\nframe_pool = -1\n");
        assert!(m.starts_with("in [control] frame_pool: ") && m.contains("(allowed: 2..=64)"), "{m}");
        let m = msg("[interlock]\ndeadline_window = -5\n");
        assert!(m.contains("(allowed: 1..=1024 cycles)"), "{m}");
        // A key whose range is its type's: the type's range.
        let m = msg("[sim]\nseed = -1\n");
        assert!(m.contains("(allowed: a whole number 0..=18446744073709551615)"), "{m}");
    }

    #[test]
    fn empty_file_gives_the_defaults() {
        let c = Config::from_toml("", "t").unwrap();
        assert_eq!(c, Config::defaults());
        assert_eq!(c.model.voxel.voxel_size, 0.005);
    }

    #[test]
    fn the_shipped_config_is_valid_and_equals_the_defaults() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/strokerd.toml");
        let c = Config::load(Path::new(path)).unwrap();
        assert_eq!(c, Config::defaults());
    }

    #[test]
    fn errors_name_the_key_value_and_range() {
        let e = Config::from_toml("[model]\nvoxel_size_m = -1.0\n", "f.toml").unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("model.voxel_size_m") && msg.contains("-1") && msg.contains("m"), "{msg}");
        assert_eq!(e.code(), 502);
        let e = Config::from_toml("[model]\nvoxel_sise_m = 0.01\n", "f.toml").unwrap_err();
        assert!(e.to_string().contains("voxel_sise_m"), "{e}");
        assert_eq!(e.code(), 501);
        let e = Config::from_toml("[mask]\nlabels = [13, 40]\n", "f.toml").unwrap_err();
        assert!(e.to_string().contains("mask.labels"), "{e}");
        let e = Config::from_toml("[robot]\nbackend = \"ros2\"\n", "f.toml").unwrap_err();
        assert!(e.to_string().contains("robot.backend"), "{e}");
        let e = Config::from_toml("[robot]\nbackend = \"ros1\"\n", "f.toml").unwrap_err();
        assert!(
            e.to_string().contains("camera.backend"),
            "the simulated camera needs the simulated HSR: {e}"
        );
        let real = "[camera]\nbackend = \"bag\"\nbag = \"/tmp/x.bag\"\n[robot]\nbackend = \"ros1\"\n";
        assert!(Config::from_toml(real, "f.toml").unwrap().backends.ros1.is_some());
        let e = Config::from_toml(&format!("{real}[ros1]\nbind_ip = \"0.0.0.0\"\n"), "f.toml").unwrap_err();
        assert!(e.to_string().contains("ros1.bind_ip"), "{e}");
        let e =
            Config::from_toml(&format!("{real}[ros1]\nmaster_uri = \"localhost\"\n"), "f.toml").unwrap_err();
        assert!(e.to_string().contains("ros1.master_uri"), "{e}");
        let e = Config::from_toml(&format!("{real}[control]\nauto_arm = true\n"), "f.toml").unwrap_err();
        assert!(e.to_string().contains("control.auto_arm"), "{e}");
        let e = Config::from_toml("[camera]\nbackend = \"bag\"\n", "f.toml").unwrap_err();
        assert!(e.to_string().contains("camera.bag"), "{e}");
        let e = Config::from_toml("[camera]\nbackend = \"realsense\"\nfps = 25\n", "f.toml").unwrap_err();
        assert!(e.to_string().contains("camera.fps"), "{e}");
        let e = Config::from_toml("[mask]\nsegmenter = \"bodypix\"\n", "f.toml").unwrap_err();
        assert!(e.to_string().contains("mask.segmenter"), "{e}");
        let e = Config::from_toml("[mask]\ngeometric_max_step_m = 0.0\n", "f.toml").unwrap_err();
        assert!(e.to_string().contains("mask.geometric_max_step_m"), "{e}");
        let e = Config::from_toml("[mask]\ngeometric_min_pixels = 0\n", "f.toml").unwrap_err();
        assert!(e.to_string().contains("mask.geometric_min_pixels"), "{e}");
        let e = Config::from_toml("[mask]\ngeometric_min_area_m2 = 0.0\n", "f.toml").unwrap_err();
        assert!(e.to_string().contains("mask.geometric_min_area_m2"), "{e}");
        let e = Config::from_toml("[mask]\ngeometric_max_area_m2 = 0.04\n", "f.toml").unwrap_err();
        assert!(e.to_string().contains("mask.geometric_max_area_m2"), "{e}");
        let c =
            Config::from_toml("[mask]\nlabels = [12, 13]\nsegmenter = \"geometric\"\n", "f.toml").unwrap();
        assert_eq!(c.segmenter.mode, crate::camera::segmenting::SegmenterMode::Geometric);
        assert_eq!(c.segmenter.geometric.label, 12, "the first kept part id labels the region");
        let e = Config::from_toml("[model.stroke]\nstart = [0.0, 0.0, 1.0]\n", "f.toml").unwrap_err();
        assert!(e.to_string().contains("model.stroke.goal"), "{e}");
        let e = Config::from_toml("[tracker]\nobjective = \"plane\"\n", "f.toml").unwrap_err();
        assert!(e.to_string().contains("tracker.objective"), "{e}");
        let e = Config::from_toml("[interlock]\nfitness_min = 1.5\n", "f.toml").unwrap_err();
        assert!(e.to_string().contains("interlock.fitness_min"), "{e}");
        let e = Config::from_toml("[interlock]\nfitness_gate = \"seen\"\n", "f.toml").unwrap_err();
        assert!(e.to_string().contains("interlock.fitness_gate"), "{e}");
        let e = Config::from_toml("[tracker]\nvisibility_window_px = 9\n", "f.toml").unwrap_err();
        assert!(e.to_string().contains("tracker.visibility_window_px"), "{e}");
        let e = Config::from_toml("[tracker]\nvisibility_min_share = 1.5\n", "f.toml").unwrap_err();
        assert!(e.to_string().contains("tracker.visibility_min_share"), "{e}");
        let e = Config::from_toml("[tracker]\nvisibility = \"yes\"\n", "f.toml").unwrap_err();
        assert!(e.to_string().contains("visibility"), "{e}");
        let c = Config::from_toml(
            "[tracker]\nvisibility = false\nvisibility_window_px = 2\nvisibility_min_share = 0.5\n\
             [interlock]\nfitness_gate = \"visible\"\n",
            "f.toml",
        )
        .unwrap();
        let v = c.tracker.visibility;
        assert_eq!((v.enabled, v.window_px, v.min_visible_share, v.threshold_m), (false, 2, 0.5, 0.025));
        assert_eq!(c.interlock.fitness_gate, FitnessGate::Visible);
        let e = Config::from_toml("[stroke]\nspeed_m_s = 0.5\n", "f.toml").unwrap_err();
        assert!(e.to_string().contains("stroke.speed_m_s"), "{e}");
        let e = Config::from_toml("[tracker]\nmax_correspondence_m = 0.0\n", "f.toml").unwrap_err();
        assert!(e.to_string().contains("tracker.max_correspondence_m = 0.0"), "the file's key: {e}");
        let e = Config::from_toml("[sim]\nfps = 25.0\n", "f.toml").unwrap_err();
        assert!(e.to_string().contains("sim.fps"), "{e}");
        let e = Config::from_toml("[sim]\nsudden = [[1.0, 45.0, 0.0]]\n", "f.toml").unwrap_err();
        assert!(e.to_string().contains("sim.sudden[].pitch_deg"), "{e}");
        let e = Config::from_toml("[sim]\ncapsules = [[0.0, 0.0, 0.8, 0.1, 0.0, 0.8, 0.0]]\n", "f.toml")
            .unwrap_err();
        assert!(e.to_string().contains("sim.capsules[].radius"), "{e}");
        let e =
            Config::from_toml("[sim]\nbody_pose = [0.0, 0.0, 1.0, 0.0, 90.0, 0.0]\n", "f.toml").unwrap_err();
        assert!(e.to_string().contains("sim.body_pose.pitch_deg"), "{e}");
        let ok = Config::from_toml(
            "[sim]\nbody_pose = [0.0, 0.1, 1.1, 0.0, -20.0, 0.0]\nspheres = [[0.0, 0.0, 0.8, 0.05]]\n",
            "f.toml",
        );
        assert_eq!(ok.unwrap().sim.to_config().unwrap().occluders.len(), 1);
        let e = Config::from_toml("[model.contact]\npress_depth_m = 0.06\n", "f.toml").unwrap_err();
        assert!(e.to_string().contains("model.contact.press_depth_m"), "{e}");
        let e = Config::from_toml("[robot]\nrate_axis_weight = 0.0\n", "f.toml").unwrap_err();
        assert!(e.to_string().contains("robot.rate_axis_weight"), "{e}");
        let e = Config::from_toml("[tracker]\nsegment_spatial_smoothing = 1.5\n", "f.toml").unwrap_err();
        assert!(e.to_string().contains("tracker.segment_spatial_smoothing = 1.5"), "{e}");
        let c = Config::from_toml("[tracker]\nsegment_spatial_smoothing = 0.5\n", "f.toml").unwrap();
        assert_eq!(c.tracker.segmented.spatial_smoothing, 0.5);
        for (toml, key) in [
            ("segment_photo_weight = -0.1", "tracker.segment_photo_weight"),
            ("segment_photo_min_gradient = 2.0", "tracker.segment_photo_min_gradient"),
            ("segment_photo_max_points = 0", "tracker.segment_photo_max_points"),
        ] {
            let e = Config::from_toml(&format!("[tracker]\n{toml}\n"), "f.toml").unwrap_err();
            assert!(e.to_string().contains(key), "{e}");
        }
        let c = Config::from_toml("[tracker]\nsegment_photo_weight = 0.0\n", "f.toml").unwrap();
        assert_eq!(c.tracker.segmented.photo_weight, 0.0);
    }

    #[test]
    fn errors_name_the_key_as_the_file_spells_it() {
        for (toml, shown) in [
            ("[mask]\ndepth_scale = -1", "mask.depth_scale = -1: "),
            ("[tracker]\nsegments = 1", "tracker.segments = 1: 2..=8"),
            ("[tracker]\nmax_iterations = 0", "tracker.max_iterations = 0: "),
            (
                "[robot]\nik_weights = [1, 1, 1, 1, 1, 1, 1, -1]",
                "robot.ik_weights = [1, 1, 1, 1, 1, 1, 1, -1] ([7] = -1): ",
            ),
            (
                "[model.bpa]\nradii_voxels = [1.0, 0.5]",
                "model.bpa.radii_voxels = [1.0, 0.5] ([1] = 0.5): each > 0",
            ),
            ("[model.normals]\nradius_m = nan", "model.normals.radius_m = nan: "),
        ] {
            let e = Config::from_toml(&format!("{toml}\n"), "f.toml").unwrap_err();
            assert!(e.to_string().contains(shown), "{toml}: {e}");
            for (internal, _) in crate::config_keys::FILE_KEYS {
                assert!(!e.to_string().contains(&format!(" {internal} ")), "{toml}: {e}");
            }
        }
        let e = Config::from_toml("[model.normals]\nk = -1\n", "f.toml").unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("[model.normals] k") && msg.contains("-1") && msg.contains("(allowed: 3..=256)"),
            "{msg}"
        );
        assert_eq!(e.code(), 501);
    }
}
