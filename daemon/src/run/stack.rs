//! The daemon's processing stack built at start-up, shared by `strokerd run` (threads, real
//! time) and `strokerd eval` (lockstep, simulated time): the model from the first frame, the
//! warmed-up tracker, the controller with the stroke in the world frame, and the ground truth.

use super::RunError;
use super::model_init::{InitialModel, capture_model_frame, model_from_frame};
use super::stack_cache::StackCache;
use crate::camera::{CameraBackend, FrameSlot};
use crate::config::Config;
use crate::control::{Controller, WorldModel};
use crate::pipeline::self_filter::SelfFilterConfig;
use crate::pipeline::track::MonotonicClock;
use crate::sim_world::{PathTruth, SimWorld};
use nalgebra::Isometry3;
use rt_core::Real;
use rt_core::extract::DepthFrame;
use rt_core::hsr_kinematics::HsrJoints;
use rt_core::segmented::Axis;
use rt_core::tracker::{Tracker, TrackerConfig};

/// Everything start-up builds (it allocates; nothing after it does).
pub struct Stack {
    /// The model and the frame it came from.
    pub init: InitialModel,
    /// The tracker, warmed up on the model frame, warm start at identity.
    pub tracker: Tracker,
    /// The controller, with the stroke moved into `odom`.
    pub controller: Controller,
    /// Where the stroke path really is on the simulated back (the simulator's camera only).
    pub truth: Option<PathTruth>,
    /// Length of the stroke path (m).
    pub stroke_length_m: Real,
    /// The robot self-filter, when configured.
    pub self_filter: Option<SelfFilterConfig>,
    /// The spine axis of the model (its camera frame): the tracker's bands lie along it.
    pub spine: Axis,
    /// The stroke in `odom` the controller was built with: what a second, identical
    /// controller is built from (the fault campaign's forks replay one).
    pub world_model: WorldModel,
}

/// Where the robot and its camera are at start, and the simulated world when there is one.
pub struct StartPose<'a> {
    /// The joints (the command stream starts here; the model frame is self-filtered with them).
    pub joints: HsrJoints,
    /// The head camera in odom.
    pub world_from_cam0: Isometry3<Real>,
    /// The simulated world, for the ground truth of the path.
    pub world: Option<&'a SimWorld>,
    /// Builds to reuse when the model frame is one seen before (the evaluation's trials).
    pub cache: Option<&'a StackCache>,
}

/// Builds the stack from the camera's first frame (captured into `slot`).
pub fn build_stack(
    cfg: &Config,
    camera: &mut dyn CameraBackend,
    start: &StartPose<'_>,
    slot: &mut FrameSlot,
) -> Result<Stack, RunError> {
    let intr = camera.intrinsics();
    let c = &cfg.control;
    let self_filter = cfg.self_filter_margin_px.map(|margin_px| SelfFilterConfig {
        margin_px,
        ball_in_hand: c.ik.ball_in_hand,
        ball_radius_m: cfg.model.contact.ball_radius_m,
        depth_scale: Real::from(camera.depth_scale()),
    });
    // The model frame is self-filtered too: the arm at its home pose must not become part of P.
    let filter = self_filter.map(|f| (f, start.joints, start.world_from_cam0));
    let info = capture_model_frame(camera, slot, filter.as_ref())?;
    let depth_scale = camera.depth_scale();
    let build = || -> Result<_, RunError> {
        let init = model_from_frame(cfg, &intr, depth_scale, slot, &info)?;
        let (tracker, spine) = tracker_for_model(cfg, &intr, depth_scale, &init, slot)?;
        Ok((init, tracker, spine))
    };
    let (init, tracker, spine) = match start.cache {
        Some(cache) => cache.get_or_build(cfg, &intr, depth_scale, slot, &info, build)?,
        None => build()?,
    };
    let m = &init.model;
    let model = WorldModel::from_camera(&m.path, &m.poses, &init.centroid, &start.world_from_cam0, &spine)
        .map_err(RunError::Tracker)?;
    let offset = cfg.model.contact.ball_radius_m - cfg.model.contact.press_depth_m;
    let path_points: Vec<_> = model.path.iter().map(|s| s.position).collect();
    let step = rt_core::trajectory::uniform_step(&model.path).map_err(RunError::Tracker)?;
    let truth =
        start.world.map(|w| PathTruth::new(w, &path_points, step, w.sim_time_s(init.t_capture_ns), offset));
    let stroke_length_m = model.path.last().map_or(0.0, |s| s.arc_length);
    let world_model = model.clone();
    let controller = Controller::new(c, &cfg.interlock, &cfg.stroke, &cfg.motion, model, &start.joints)?;
    Ok(Stack { init, tracker, controller, truth, stroke_length_m, self_filter, spine, world_model })
}

/// The tracker for `init`'s model, with its model support, spine, outline and appearance from
/// the model frame in `slot`, warmed up on that frame (its first real frame allocates nothing)
/// and reset to identity; and the spine axis its bands lie along. An optional term the frame
/// has no data for is switched off and logged ([`Tracker::disabled_terms`]).
pub fn tracker_for_model(
    cfg: &Config,
    intr: &rt_core::camera::Intrinsics,
    depth_scale: f32,
    init: &InitialModel,
    slot: &FrameSlot,
) -> Result<(Tracker, Axis), RunError> {
    let m = &init.model;
    let tcfg = TrackerConfig {
        extract: rt_core::extract::ExtractConfig { depth_scale, ..cfg.tracker.extract },
        ..cfg.tracker
    };
    let mut tracker =
        Tracker::new(&tcfg, Some(intr), m.points.points(), &m.normals).map_err(RunError::Tracker)?;
    let labels = init.has_labels.then_some(slot.labels.as_slice());
    if cfg.tracker.support.enabled {
        tracker.set_support(&DepthFrame { depth: &slot.depth, labels }).map_err(RunError::Tracker)?;
    }
    let spine = Axis::of_path(&m.path).map_err(RunError::Tracker)?;
    tracker.set_spine(&spine).map_err(RunError::Tracker)?;
    let frame = DepthFrame { depth: &slot.depth, labels };
    tracker.set_outline(&frame).map_err(RunError::Tracker)?;
    let colour = init.has_colour.then_some(slot.colour.as_slice());
    tracker.set_appearance(&frame, colour).map_err(RunError::Tracker)?;
    // Degrade, never refuse: a term the model frame has no data for is off; say so (the
    // summary and `status` list it too), and track with the rest.
    for d in tracker.disabled_terms() {
        eprintln!("strokerd: warning: tracker: {d}; tracking goes on without it");
    }
    tracker.step_coloured(&frame, colour, &MonotonicClock).map_err(RunError::Tracker)?;
    tracker.reset(nalgebra::Isometry3::identity());
    Ok((tracker, spine))
}
