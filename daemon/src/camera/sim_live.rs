//! The simulator as the daemon's live camera: frames paced to the monotonic clock at the
//! configured rate, the view following the robot's head, the robot's arm and ball drawn where
//! the simulated HSR last was, and scripted objects dropped into view (fault injection).

use super::sim::scene::SimCamera;
use super::sim::{MAX_ROBOT_PRIMITIVES, Primitive};
use super::{CameraBackend, CameraError, FrameInfo, FrameSlot};
use crate::rt::periodic::now_ns;
use crate::sim_world::{RobotView, SimWorld};
use rt_core::camera::Intrinsics;
use rt_core::{Point, Real};

/// An object that enters the view for a while (a hand, a towel, a cup held in front of the
/// back). Its label is what the segmenter gives it: a segmenter that takes an object held in
/// front of the torso for the torso (BodyPix does) puts it into Q.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DropObject {
    /// Simulated time it appears (s).
    pub at_s: Real,
    /// How long it stays (s).
    pub for_s: Real,
    /// Centre in the scene's frame (the camera at start, m).
    pub centre: Point,
    /// Radius (m).
    pub radius_m: Real,
    /// BodyPix id the segmenter gives its pixels (13 = torso_back, −1 = not a person).
    pub label: i8,
}

/// The simulated camera, live.
pub struct LiveSimCamera {
    cam: SimCamera,
    world: SimWorld,
    fps: Real,
    paced: bool,
    view: Option<RobotView>,
    drop: Option<DropObject>,
    prims: heapless::Vec<Primitive, 4>,
    all: heapless::Vec<Primitive, MAX_ROBOT_PRIMITIVES>,
    colour_from_labels: bool,
    outage: Option<CameraOutage>,
    started_ns: Option<u64>,
}

/// What a [`LiveSimCamera`] carries from one frame to the next (see
/// [`super::sim::scene::SimCameraState`]; the primitive lists are rebuilt every frame).
#[derive(Debug, Clone, PartialEq)]
pub struct LiveSimState {
    cam: super::sim::scene::SimCameraState,
    view: Option<RobotView>,
    started_ns: Option<u64>,
}

/// A stretch of time the camera delivers nothing (a USB reset, a driver hiccup): every frame
/// due in it times out (fault injection).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraOutage {
    /// When it starts, seconds after start-up (the model built, [`CameraBackend::startup_done`]).
    pub at_s: Real,
    /// How long it lasts (s).
    pub for_s: Real,
}

impl LiveSimCamera {
    /// Wraps `cam` (frame k is captured at `world.t0_ns + k / fps`); `paced` = false renders as
    /// fast as it is asked (tests), true waits for each frame's capture time (the daemon).
    pub fn new(cam: SimCamera, world: SimWorld, fps: Real, paced: bool, drop: Option<DropObject>) -> Self {
        Self {
            cam,
            world,
            fps,
            paced,
            view: None,
            drop,
            prims: heapless::Vec::new(),
            all: heapless::Vec::new(),
            colour_from_labels: false,
            outage: None,
            started_ns: None,
        }
    }

    /// Frames due within `outage` (timed from start-up) are not delivered.
    pub fn with_outage(mut self, outage: Option<CameraOutage>) -> Self {
        self.outage = outage;
        self
    }

    /// Whether the frame captured at `t_ns` falls into the outage.
    fn in_outage(&self, t_ns: u64) -> bool {
        match (self.outage, self.started_ns) {
            (Some(o), Some(s0)) => {
                let t = t_ns.saturating_sub(s0) as Real * 1e-9;
                (o.at_s..o.at_s + o.for_s).contains(&t)
            }
            _ => false,
        }
    }

    /// The colour image carries the true part labels painted in the code of
    /// [`super::sim::label_colour`] instead of the gown, for an external segmenter (the test's
    /// stand-in) to read.
    pub fn with_colour_from_labels(mut self) -> Self {
        self.colour_from_labels = true;
        self
    }

    /// Whether frames carry the colour image ([`SimCamera::set_colour`]).
    pub fn set_colour(&mut self, on: bool) {
        self.cam.set_colour(on);
    }

    /// Capture time of frame `seq` (ns).
    pub fn capture_ns(&self, seq: u64) -> u64 {
        self.world.t0_ns + (seq as Real * 1e9 / self.fps) as u64
    }

    /// The scene (ground truth).
    pub fn scene(&self) -> &SimCamera {
        &self.cam
    }

    /// Passes over the next frame without rendering it: a frame nobody receives (the fault
    /// campaign's dropped frames). The robot's pose stays queued for the next rendered frame,
    /// which takes the newest anyway, so later frames are what they would have been.
    pub fn skip_frame(&mut self) {
        self.cam.skip_to(self.cam.next_seq() + 1);
    }

    /// Its state, to go back to with [`LiveSimCamera::restore`] (a fork of the simulation; the
    /// robot pose queued in the shared [`SimWorld`] is the world's to save).
    pub fn state(&self) -> LiveSimState {
        LiveSimState { cam: self.cam.state(), view: self.view, started_ns: self.started_ns }
    }

    /// Puts back a state from [`LiveSimCamera::state`].
    pub fn restore(&mut self, s: &LiveSimState) {
        self.cam.restore(&s.cam);
        self.view = s.view;
        self.started_ns = s.started_ns;
    }
}

impl CameraBackend for LiveSimCamera {
    fn intrinsics(&self) -> Intrinsics {
        self.cam.intrinsics()
    }

    fn depth_scale(&self) -> f32 {
        self.cam.depth_scale()
    }

    fn startup_done(&mut self) {
        self.started_ns = Some(now_ns());
    }

    fn next_frame(&mut self, slot: &mut FrameSlot) -> Result<FrameInfo, CameraError> {
        let mut seq = self.cam.next_seq();
        let now = now_ns();
        if self.paced && now > self.capture_ns(seq + 1) {
            // Behind real time (nobody read the camera for a while, or the renderer is slow):
            // a real camera would have dropped those frames; skip to the one being exposed now.
            let behind = (now - self.world.t0_ns) as Real * 1e-9 * self.fps;
            self.cam.skip_to(behind.floor() as u64);
            seq = self.cam.next_seq();
        }
        let t_ns = self.capture_ns(seq);
        if self.paced && now_ns() < t_ns {
            // The capture thread is not the control loop: a relative sleep is precise enough.
            std::thread::sleep(std::time::Duration::from_nanos(t_ns.saturating_sub(now_ns())));
        }
        if self.in_outage(t_ns) {
            // This frame is lost: the next call waits for the one after it.
            self.cam.skip_to(seq + 1);
            return Err(CameraError::Timeout { after_ms: (1e3 / self.fps) as u64 });
        }
        while let Some(v) = self.world.view.pop() {
            self.view = Some(v);
        }
        self.all.clear();
        if let Some(v) = self.view {
            self.cam.set_view(&self.world.cam_from_cam0(&v.joints));
            self.world.robot_primitives(&v.joints, &mut self.prims);
            for p in &self.prims {
                let _ = self.all.push(*p);
            }
        }
        let t_s = self.world.sim_time_s(t_ns);
        if let (Some(d), Some(v)) = (self.drop, self.view)
            && (d.at_s..d.at_s + d.for_s).contains(&t_s)
        {
            let obj = Primitive::Sphere { centre: d.centre, radius: d.radius_m, label: d.label };
            let _ = self.all.push(obj.transformed(&self.world.cam_from_cam0(&v.joints)));
        }
        self.cam.set_robot_primitives(&self.all);
        let info = self.cam.next_frame(slot)?;
        if self.colour_from_labels {
            super::sim::label_colour::paint(&slot.labels, &mut slot.colour);
        }
        Ok(FrameInfo { t_capture_ns: t_ns, ..info })
    }
}
