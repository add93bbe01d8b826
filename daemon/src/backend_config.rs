//! `[camera]`, `[robot] backend` and `[ros1]`: which backends the daemon runs on. The simulator
//! is the default for both; on the robot, a RealSense (or a recording) and the HSR over ROS 1.

use crate::camera::bag_replay::ReplaySpeed;
use rt_core::error::check_range;
use serde::Deserialize;
use std::net::IpAddr;
use std::path::PathBuf;

/// `[camera]`.
#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct CameraSection {
    /// "sim", "bag" or "realsense".
    pub backend: String,
    /// The recording, for "bag".
    pub bag: String,
    /// "recorded" or "fast", for "bag".
    pub bag_speed: String,
    /// The camera's serial number, for "realsense" ("" = the first one found).
    pub serial: String,
    /// Depth (and aligned colour) stream size and rate, for "realsense".
    pub width: u32,
    /// See `width`.
    pub height: u32,
    /// See `width`.
    pub fps: u32,
}

impl Default for CameraSection {
    fn default() -> Self {
        Self {
            backend: "sim".into(),
            bag: String::new(),
            bag_speed: "recorded".into(),
            serial: String::new(),
            width: 848,
            height: 480,
            fps: 30,
        }
    }
}

/// `[ros1]`.
#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Ros1Section {
    /// The master.
    pub master_uri: String,
    /// The one address the node's servers listen on.
    pub bind_ip: String,
    /// Node name.
    pub node_name: String,
    /// Command topics (trajectory_msgs/JointTrajectory).
    pub arm_command_topic: String,
    /// See `arm_command_topic`.
    pub base_command_topic: String,
    /// sensor_msgs/JointState.
    pub joint_states_topic: String,
    /// geometry_msgs/WrenchStamped.
    pub wrench_topic: String,
    /// nav_msgs/Odometry ("" = odom_x/odom_y/odom_t in the joint states).
    pub odom_topic: String,
    /// time_from_start of each streamed point (s).
    pub time_from_start_s: f64,
    /// How long start-up waits for the first joint state (s).
    pub connect_timeout_s: f64,
}

impl Default for Ros1Section {
    fn default() -> Self {
        Self {
            master_uri: "http://127.0.0.1:11311/".into(),
            bind_ip: "127.0.0.1".into(),
            node_name: "strokerd".into(),
            arm_command_topic: "/hsrb/arm_trajectory_controller/command".into(),
            base_command_topic: "/hsrb/omni_base_controller/command".into(),
            joint_states_topic: "/hsrb/joint_states".into(),
            wrench_topic: "/hsrb/wrist_wrench/raw".into(),
            odom_topic: "/hsrb/odom".into(),
            time_from_start_s: 0.1,
            connect_timeout_s: 5.0,
        }
    }
}

/// The camera to run on.
#[derive(Debug, Clone, PartialEq)]
pub enum CameraChoice {
    /// The simulated D435 in the simulated world.
    Sim,
    /// A recording.
    Bag {
        /// The file.
        path: PathBuf,
        /// Its pacing.
        speed: ReplaySpeed,
    },
    /// A live D435 (cargo feature `realsense`).
    RealSense {
        /// Serial number ("" = first found).
        serial: String,
        /// Stream size and rate.
        width: u32,
        /// See `width`.
        height: u32,
        /// See `width`.
        fps: u32,
    },
}

/// The ROS 1 robot's settings, validated (the link timeout comes from `[robot]`).
#[derive(Debug, Clone, PartialEq)]
pub struct Ros1Choice {
    /// The bind address, parsed from `section.bind_ip`.
    pub bind_ip: IpAddr,
    /// The rest of `[ros1]` as written.
    pub section: Ros1Section,
}

/// Both backends.
#[derive(Debug, Clone, PartialEq)]
pub struct BackendChoice {
    /// The camera.
    pub camera: CameraChoice,
    /// `None` = the simulated HSR; `Some` = the HSR over ROS 1.
    pub ros1: Option<Ros1Choice>,
}

/// Validates the three sections together.
pub fn validate(
    cam: &CameraSection,
    robot_backend: &str,
    ros: &Ros1Section,
) -> Result<BackendChoice, rt_core::Error> {
    let bad = |key, allowed| rt_core::Error::InvalidConfig { key, value: f64::NAN, allowed };
    // The recording's pacing and the RealSense's mode are checked whatever camera is chosen.
    let speed =
        ReplaySpeed::parse(&cam.bag_speed).ok_or(bad("camera.bag_speed", "\"recorded\" or \"fast\""))?;
    if !matches!((cam.width, cam.height), (848, 480) | (640, 480) | (1280, 720) | (424, 240)) {
        let key = if [848, 640, 1280, 424].contains(&cam.width) { "camera.height" } else { "camera.width" };
        return Err(bad(key, "a D435 depth mode: 848x480, 640x480, 1280x720 or 424x240"));
    }
    if ![6, 15, 30, 60, 90].contains(&cam.fps) {
        return Err(bad("camera.fps", "6, 15, 30, 60 or 90"));
    }
    let camera = match cam.backend.as_str() {
        "sim" => CameraChoice::Sim,
        "bag" => {
            if cam.bag.is_empty() {
                return Err(bad("camera.bag", "the recording's path (camera.backend = \"bag\")"));
            }
            CameraChoice::Bag { path: cam.bag.clone().into(), speed }
        }
        "realsense" => {
            let (serial, width, height, fps) = (cam.serial.clone(), cam.width, cam.height, cam.fps);
            CameraChoice::RealSense { serial, width, height, fps }
        }
        _ => return Err(bad("camera.backend", "\"sim\", \"bag\" or \"realsense\"")),
    };
    // Every section is checked whatever backend is chosen: a value that would be dangerous on
    // the day the backend is switched must not wait until then to be found.
    let bind_ip = validate_ros1(ros)?;
    let ros1 = match robot_backend {
        "sim" => None,
        "ros1" if !cfg!(feature = "ros1") => {
            return Err(bad("robot.backend", "\"sim\" (built without the ros1 feature)"));
        }
        "ros1" => Some(Ros1Choice { bind_ip, section: ros.clone() }),
        _ => return Err(bad("robot.backend", "\"sim\" or \"ros1\"")),
    };
    if camera == CameraChoice::Sim && ros1.is_some() {
        return Err(bad(
            "camera.backend",
            "a real camera with the ROS 1 robot (the simulated camera needs the simulated HSR)",
        ));
    }
    Ok(BackendChoice { camera, ros1 })
}

/// Checks `[ros1]` (whichever robot backend is chosen) and parses its bind address.
fn validate_ros1(ros: &Ros1Section) -> Result<IpAddr, rt_core::Error> {
    let bad = |key, allowed| rt_core::Error::InvalidConfig { key, value: f64::NAN, allowed };
    let bind_ip = crate::bind_ip::parse(&ros.bind_ip).map_err(|why| bad("ros1.bind_ip", why))?;
    let hostport = ros.master_uri.strip_prefix("http://").map(|r| r.split('/').next().unwrap_or(""));
    if !hostport
        .and_then(|h| h.rsplit_once(':'))
        .is_some_and(|(h, p)| !h.is_empty() && p.parse::<u16>().is_ok())
    {
        return Err(bad("ros1.master_uri", "http://host:port/"));
    }
    for (key, t) in [
        ("ros1.arm_command_topic", &ros.arm_command_topic),
        ("ros1.base_command_topic", &ros.base_command_topic),
        ("ros1.joint_states_topic", &ros.joint_states_topic),
        ("ros1.wrench_topic", &ros.wrench_topic),
    ] {
        if !t.starts_with('/') || t.contains(char::is_whitespace) {
            return Err(bad(key, "a global topic name (/ns/name)"));
        }
    }
    if !ros.odom_topic.is_empty() && !ros.odom_topic.starts_with('/') {
        return Err(bad("ros1.odom_topic", "a global topic name, or \"\" (odom joints in the joint states)"));
    }
    if ros.node_name.is_empty() || ros.node_name.contains(['/', ' ']) {
        return Err(bad("ros1.node_name", "a node name without '/' or spaces"));
    }
    check_range("ros1.time_from_start_s", ros.time_from_start_s, 0.01, 0.5, "0.01..=0.5 s")?;
    check_range("ros1.connect_timeout_s", ros.connect_timeout_s, 0.1, 60.0, "0.1..=60 s")?;
    Ok(bind_ip)
}
