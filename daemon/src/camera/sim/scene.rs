//! The simulated camera backend: the moving body plus the person's arms and head, the wall
//! behind, optional occluders (the robot's arm and ball, later fed from the HSR kinematics),
//! imaged by the simulated D435 at a fixed frame rate in simulated time.

use super::{Body, BodyConfig, BodyPose, DepthRenderer, Primitive, RenderConfig};
use crate::camera::{CameraBackend, CameraError, FrameInfo, FrameSlot};
use nalgebra::{Isometry3, Vector3};
use rt_core::camera::Intrinsics;
use rt_core::{Point, Real};

/// Most primitives one frame can carry (arms, head, wall, occluders).
pub const MAX_PRIMITIVES: usize = 20;

/// Everything the simulated world needs.
#[derive(Debug, Clone)]
pub struct SimConfig {
    /// The body, its motion and where it stands.
    pub body: BodyConfig,
    /// The D435 image model.
    pub render: RenderConfig,
    /// Frames per second (30 default; 60 and 90 are D435 modes too).
    pub fps: Real,
    /// Seed of the per-frame sensor noise (the body has its own).
    pub noise_seed: u64,
    /// Distance of the wall behind the person (m).
    pub wall_m: Real,
    /// Extra occluders, in the camera frame (e.g. the robot's arm links).
    pub occluders: heapless::Vec<Primitive, 8>,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            body: BodyConfig::default(),
            render: RenderConfig::default(),
            fps: 30.0,
            noise_seed: 1,
            wall_m: 2.5,
            occluders: heapless::Vec::new(),
        }
    }
}

/// Ground truth of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundTruth {
    /// Frame number.
    pub seq: u64,
    /// Simulated time (s).
    pub t_s: Real,
    /// Waist pitch and yaw (rad).
    pub pitch_rad: Real,
    /// See `pitch_rad`.
    pub yaw_rad: Real,
    /// The marker patch's pose in the camera frame.
    pub marker: Isometry3<Real>,
}

/// The simulator as a camera backend.
pub struct SimCamera {
    cfg: SimConfig,
    body: Body,
    renderer: DepthRenderer,
    prims: heapless::Vec<Primitive, MAX_PRIMITIVES>,
    view: Isometry3<Real>,
    robot: heapless::Vec<Primitive, MAX_ROBOT_PRIMITIVES>,
    seq: u64,
    colour: bool,
}

/// What a [`SimCamera`] carries from one frame to the next (the body, the renderer's tables and
/// its per-frame buffers are not state: every frame is drawn afresh from these and its seed).
#[derive(Debug, Clone, PartialEq)]
pub struct SimCameraState {
    seq: u64,
    view: Isometry3<Real>,
    robot: heapless::Vec<Primitive, MAX_ROBOT_PRIMITIVES>,
    colour: bool,
}

/// Most primitives the robot (arm links, hand, ball, a dropped object) adds to one frame.
pub const MAX_ROBOT_PRIMITIVES: usize = 6;

impl SimCamera {
    /// Builds the body and the renderer (all image buffers are allocated here).
    pub fn new(cfg: &SimConfig) -> Self {
        Self {
            cfg: cfg.clone(),
            body: Body::new(&cfg.body),
            renderer: DepthRenderer::new(&cfg.render),
            prims: heapless::Vec::new(),
            view: Isometry3::identity(),
            robot: heapless::Vec::new(),
            seq: 0,
            colour: true,
        }
    }

    /// Whether frames carry the colour image (on by default, as a D435's). A consumer that
    /// reads no colour (the evaluation's `paper` mode) turns it off: it is a tenth of a
    /// frame's render.
    pub fn set_colour(&mut self, on: bool) {
        self.colour = on;
        self.renderer.set_colour(on);
    }

    /// Where the camera is for the next frames: `cam_from_cam0` maps the frame the scene was
    /// configured in (the camera's pose when the robot started) into the current camera frame,
    /// so the torso lifting or the base driving moves the image as it would on the robot.
    pub fn set_view(&mut self, cam_from_cam0: &Isometry3<Real>) {
        self.view = *cam_from_cam0;
    }

    /// Replaces the robot's own primitives (current camera frame): extras beyond
    /// [`MAX_ROBOT_PRIMITIVES`] are dropped and counted in the return value.
    pub fn set_robot_primitives(&mut self, prims: &[Primitive]) -> usize {
        self.robot.clear();
        prims.iter().filter(|p| self.robot.push(**p).is_err()).count()
    }

    /// Skips ahead so that the next frame is `seq` (a camera that was not read for a while
    /// has dropped the frames in between; never goes back).
    pub fn skip_to(&mut self, seq: u64) {
        self.seq = self.seq.max(seq);
    }

    /// Its state, to go back to with [`SimCamera::restore`] (a fork of the simulation).
    pub fn state(&self) -> SimCameraState {
        SimCameraState { seq: self.seq, view: self.view, robot: self.robot.clone(), colour: self.colour }
    }

    /// Puts back a state from [`SimCamera::state`]: the next frames are those that followed it.
    pub fn restore(&mut self, s: &SimCameraState) {
        self.seq = s.seq;
        self.view = s.view;
        self.robot.clone_from(&s.robot);
        self.set_colour(s.colour);
    }

    /// The frame number the next [`CameraBackend::next_frame`] will produce.
    pub fn next_seq(&self) -> u64 {
        self.seq
    }

    /// The body (for ground truth and contact queries).
    pub fn body(&self) -> &Body {
        &self.body
    }

    /// Simulated capture time of frame `seq` (s).
    pub fn time_of(&self, seq: u64) -> Real {
        seq as Real / self.cfg.fps
    }

    /// Ground truth of frame `seq`.
    pub fn ground_truth(&self, seq: u64) -> GroundTruth {
        let t = self.time_of(seq);
        let (pitch_rad, yaw_rad) = self.body.waist_angles(t);
        GroundTruth { seq, t_s: t, pitch_rad, yaw_rad, marker: self.body.marker_pose(t) }
    }
}

/// The person's arms (capsules beside the back, moving with it) and head (a sphere above the
/// neck) from the body's surface `pose`, then the wall and the configured occluders (both given
/// in the scene's frame, moved into the current camera frame by `view`), then the robot's own.
fn body_parts(
    body: &Body,
    pose: &BodyPose,
    cfg: &SimConfig,
    view: &Isometry3<Real>,
    robot: &[Primitive],
    prims: &mut heapless::Vec<Primitive, MAX_PRIMITIVES>,
) {
    prims.clear();
    let ([u0, u1], [v0, v1]) = body.shape.uv_bounds();
    let h = v1 - v0;
    // Camera x is the person's left (they face away): left arms carry the left ids.
    for (u, side, label) in [(u0, -1.0, 3i8), (u1, 1.0, 5i8)] {
        let a = pose.point(u, v0 + 0.08 * h) + Vector3::new(side * 0.05, 0.0, -0.01);
        let b = pose.point(u, v0 + 0.55 * h) + Vector3::new(side * 0.06, 0.0, -0.02);
        let _ = prims.push(Primitive::Capsule { a, b, radius: 0.045, label });
    }
    let neck = pose.point(0.5 * (u0 + u1), v0);
    let head = Point::new(neck.x, neck.y - 0.13, neck.z + 0.03);
    let _ = prims.push(Primitive::Sphere { centre: head, radius: 0.10, label: 0 });
    let _ = prims.push(Primitive::wall(cfg.wall_m).transformed(view));
    for o in &cfg.occluders {
        let _ = prims.push(o.transformed(view));
    }
    for o in robot {
        let _ = prims.push(*o);
    }
}

impl CameraBackend for SimCamera {
    fn intrinsics(&self) -> Intrinsics {
        self.cfg.render.intrinsics
    }

    fn depth_scale(&self) -> f32 {
        super::noise::DEPTH_UNIT_M
    }

    fn next_frame(&mut self, slot: &mut FrameSlot) -> Result<FrameInfo, CameraError> {
        let i = self.cfg.render.intrinsics;
        slot.check_size(i.width, i.height)?;
        let seq = self.seq;
        let t = self.time_of(seq);
        // One surface per frame, shared by the body parts and the renderer.
        let pose = self.body.surface_at(t).viewed_from(&self.view);
        body_parts(&self.body, &pose, &self.cfg, &self.view, &self.robot, &mut self.prims);
        let seed = self.cfg.noise_seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ seq;
        self.renderer.render_images(&[&pose], &self.prims, seed, &mut slot.depth, &mut slot.labels);
        if self.colour {
            self.renderer.colour(seed, &mut slot.colour);
        }
        self.seq += 1;
        Ok(FrameInfo { seq, t_capture_ns: (t * 1e9) as u64, has_labels: true, has_colour: self.colour })
    }
}

#[cfg(test)]
#[path = "colour_tests.rs"]
mod colour_tests;
