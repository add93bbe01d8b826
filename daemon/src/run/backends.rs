//! The backends `strokerd run` drives, from `[camera]` and `[robot]`: the simulator (camera and
//! HSR in one simulated world, with its ground truth), or a real camera (a recording, a
//! RealSense) with the simulated HSR (a dry run) or the HSR over ROS 1.

use super::RunError;
use super::sim_setup;
use crate::backend_config::CameraChoice;
use crate::camera::CameraBackend;
use crate::camera::bag_replay::BagReplay;
use crate::camera::external_masks::ExternalMasks;
use crate::camera::segmenting::{SegmenterMode, Segmenting};
use crate::config::Config;
use crate::robot::RobotBackend;
use crate::sim_world::SimWorld;
use nalgebra::Isometry3;
use rt_core::Real;
use rt_core::hsr_kinematics::{HsrJoints, head_camera_pose};

/// What `run` drives.
pub struct Backends {
    /// The depth camera (frames always leave it labelled: its own labels or the segmenter's).
    pub camera: Box<dyn CameraBackend>,
    /// The robot.
    pub robot: Box<dyn RobotBackend>,
    /// Where the robot is at start (the command stream starts there).
    pub start: HsrJoints,
    /// The head camera's pose in odom at start.
    pub world_from_cam0: Isometry3<Real>,
    /// The simulated world, when the camera is the simulator's: the ground truth of the path.
    pub world: Option<SimWorld>,
    /// A real camera's capture thread mostly waits for the device and gets its RT priority;
    /// the simulator's renders and does not.
    pub capture_rt: bool,
}

/// Builds the backends `cfg` names.
pub fn build(cfg: &Config) -> Result<Backends, RunError> {
    let c = &cfg.control;
    let external = cfg.segmenter.mode == SegmenterMode::External;
    let ext_err = |e: String| RunError::Backend(format!("segmenter socket: {e}"));
    if cfg.backends.camera == CameraChoice::Sim {
        let sim = sim_setup::build(cfg).map_err(RunError::Sim)?;
        let camera: Box<dyn CameraBackend> = if external {
            let cam = sim.camera.with_colour_from_labels();
            Box::new(ExternalMasks::new(cam, &cfg.segmenter.external).map_err(ext_err)?)
        } else {
            Box::new(sim.camera)
        };
        return Ok(Backends {
            camera,
            robot: Box::new(sim.robot),
            start: c.home,
            world_from_cam0: sim.world.world_from_cam0,
            world: Some(sim.world),
            capture_rt: false,
        });
    }
    let (robot, start): (Box<dyn RobotBackend>, HsrJoints) = match &cfg.backends.ros1 {
        None => (Box::new(sim_setup::build(cfg).map_err(RunError::Sim)?.robot), c.home),
        Some(r) => ros1_robot(cfg, r)?,
    };
    let camera: Box<dyn CameraBackend> = match &cfg.backends.camera {
        // Validation pairs the simulated camera with the simulated HSR, handled above.
        CameraChoice::Sim => {
            return Err(RunError::Backend("the simulated camera runs only with the simulated HSR".into()));
        }
        CameraChoice::Bag { path, speed } => {
            let bag = BagReplay::open(path, *speed).map_err(|e| RunError::Backend(e.to_string()))?;
            if external {
                Box::new(ExternalMasks::new(bag, &cfg.segmenter.external).map_err(ext_err)?)
            } else {
                Box::new(Segmenting::new(bag, &cfg.segmenter, &cfg.extract))
            }
        }
        CameraChoice::RealSense { serial, width, height, fps } => {
            let cam = realsense(serial, *width, *height, *fps)?;
            if external {
                Box::new(ExternalMasks::new(cam, &cfg.segmenter.external).map_err(ext_err)?)
            } else {
                Box::new(Segmenting::new(cam, &cfg.segmenter, &cfg.extract))
            }
        }
    };
    let world_from_cam0 = head_camera_pose(&start, &c.mount);
    Ok(Backends { camera, robot, start, world_from_cam0, world: None, capture_rt: true })
}

#[cfg(feature = "realsense")]
fn realsense(
    serial: &str,
    width: u32,
    height: u32,
    fps: u32,
) -> Result<crate::camera::realsense_live::RealSenseCamera, RunError> {
    use crate::camera::realsense_live::{RealSenseCamera, RealSenseSettings, RealSenseSource};
    let s =
        RealSenseSettings { source: RealSenseSource::Device { serial: serial.into() }, width, height, fps };
    RealSenseCamera::open(&s).map_err(|e| RunError::Backend(format!("realsense: {e}")))
}

/// Without the feature there is no RealSense backend; the error says how to get one.
#[cfg(not(feature = "realsense"))]
fn realsense(_: &str, _: u32, _: u32, _: u32) -> Result<crate::camera::bag_replay::BagReplay, RunError> {
    Err(RunError::Backend(
        "camera.backend = \"realsense\" needs a build with --features realsense (librealsense2)".into(),
    ))
}

#[cfg(feature = "ros1")]
fn ros1_robot(
    cfg: &Config,
    r: &crate::backend_config::Ros1Choice,
) -> Result<(Box<dyn RobotBackend>, HsrJoints), RunError> {
    use crate::robot::ros1::{Ros1Config, Ros1Robot};
    let s = &r.section;
    let rc = Ros1Config {
        master_uri: s.master_uri.clone(),
        bind_ip: r.bind_ip,
        node_name: s.node_name.clone(),
        arm_command_topic: s.arm_command_topic.clone(),
        base_command_topic: s.base_command_topic.clone(),
        joint_states_topic: s.joint_states_topic.clone(),
        wrench_topic: s.wrench_topic.clone(),
        odom_topic: (!s.odom_topic.is_empty()).then(|| s.odom_topic.clone()),
        time_from_start_s: s.time_from_start_s,
        timeout_ns: (cfg.control.joint_state_timeout_s * 1e9) as u64,
    };
    let mut robot = Ros1Robot::new(&rc).map_err(|e| RunError::Backend(format!("ros1: {e}")))?;
    // The command stream starts where the robot is: wait for its first complete state.
    let t0 = std::time::Instant::now();
    loop {
        match robot.read_state(crate::rt::periodic::now_ns()) {
            Ok(s) => return Ok((Box::new(robot), s.joints)),
            Err(e) if t0.elapsed().as_secs_f64() > s.connect_timeout_s => {
                return Err(RunError::Backend(format!(
                    "ros1: no complete robot state within {} s: {e}",
                    s.connect_timeout_s
                )));
            }
            Err(_) => std::thread::sleep(std::time::Duration::from_millis(10)),
        }
    }
}

#[cfg(not(feature = "ros1"))]
fn ros1_robot(
    _: &Config,
    _: &crate::backend_config::Ros1Choice,
) -> Result<(Box<dyn RobotBackend>, HsrJoints), RunError> {
    Err(RunError::Backend("robot.backend = \"ros1\" needs a build with the ros1 feature".into()))
}
