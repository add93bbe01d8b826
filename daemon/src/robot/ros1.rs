//! The HSR-B over ROS 1: the whole-body command stream published to the arm and omni-base
//! trajectory controllers, joint states, odometry and the wrist wrench subscribed.
//!
//! The command stream goes out the way the HSR's own pseudo_velocity_controller streams: each
//! control cycle one single-point JointTrajectory per controller, header stamp zero ("start
//! now"), reached `time_from_start` later. The point is the jerk-limited sample extrapolated by
//! that time (q + v·t + ½·a·t², v + a·t), so the controller's interpolation toward it tracks the
//! stream instead of lagging it by `time_from_start`.
//!
//! The control thread never touches ROS: `send` and `read_state` only push to and pop from
//! lock-free queues (crossbeam `ArrayQueue`, fixed size); a publisher thread serializes and
//! sends, and the node's reader threads decode what arrives.

use super::{DOF, JointCommand, JointState, RobotBackend, RobotError};
use crate::ros1::Node;
use crate::ros1::msgs::{self, JOINT_STATE, JOINT_TRAJECTORY, ODOMETRY, WRENCH_STAMPED};
use crate::rt::periodic::now_ns;
use crossbeam::queue::ArrayQueue;
use rt_core::hsr_kinematics::HsrJoints;
use std::net::IpAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;

/// Arm trajectory controller joints, in the HSR's order (command indices 3..8).
pub const ARM_JOINTS: [&str; 5] =
    ["arm_lift_joint", "arm_flex_joint", "arm_roll_joint", "wrist_flex_joint", "wrist_roll_joint"];
/// Omni-base trajectory controller joints (command indices 0..3).
pub const BASE_JOINTS: [&str; 3] = ["odom_x", "odom_y", "odom_t"];
/// Head joints read from the joint states (never commanded here).
pub const HEAD_JOINTS: [&str; 2] = ["head_pan_joint", "head_tilt_joint"];

/// `[ros1]`: where the master and the HSR's topics are.
#[derive(Debug, Clone, PartialEq)]
pub struct Ros1Config {
    /// The master, `http://host:port/`.
    pub master_uri: String,
    /// The one address this node's servers listen on (the robot's network is shared).
    pub bind_ip: IpAddr,
    /// Node name.
    pub node_name: String,
    /// trajectory_msgs/JointTrajectory for the arm.
    pub arm_command_topic: String,
    /// trajectory_msgs/JointTrajectory for the base.
    pub base_command_topic: String,
    /// sensor_msgs/JointState.
    pub joint_states_topic: String,
    /// geometry_msgs/WrenchStamped of the wrist force sensor.
    pub wrench_topic: String,
    /// nav_msgs/Odometry of the base; `None` = odom_x/odom_y/odom_t come in the joint states.
    pub odom_topic: Option<String>,
    /// Each point's time_from_start (s).
    pub time_from_start_s: f64,
    /// No joint state, odometry or wrench for this long = robot link lost (ns).
    pub timeout_ns: u64,
}

/// Counters of what went over the wire (for the test and telemetry).
#[derive(Debug, Default)]
pub struct Ros1Counters {
    /// Command cycles published (one message per controller each).
    pub commands_sent: AtomicU64,
    /// Messages that did not decode or lacked a joint (dropped).
    pub bad_messages: AtomicU64,
}

struct Shared {
    states: ArrayQueue<(u64, HsrJoints)>,
    odom: ArrayQueue<(u64, [f64; 3])>,
    force: ArrayQueue<(u64, f64)>,
    commands: ArrayQueue<JointCommand>,
    stop: AtomicBool,
    counters: Ros1Counters,
}

/// The backend.
pub struct Ros1Robot {
    node: Arc<Node>,
    shared: Arc<Shared>,
    publisher: Option<JoinHandle<()>>,
    timeout_ns: u64,
    started_ns: u64,
    joints: Option<(u64, HsrJoints)>,
    odom: Option<(u64, [f64; 3])>,
    force: Option<(u64, f64)>,
    uses_odom: bool,
}

/// Joints of a JointState by name; `None` when one the backend needs is missing.
fn joints_of(m: &msgs::JointStateMsg, with_odom: bool) -> Option<HsrJoints> {
    let get = |n: &str| m.names.iter().position(|x| x == n).map(|i| m.positions[i]);
    let mut j = HsrJoints {
        arm_lift: get(ARM_JOINTS[0])?,
        arm_flex: get(ARM_JOINTS[1])?,
        arm_roll: get(ARM_JOINTS[2])?,
        wrist_flex: get(ARM_JOINTS[3])?,
        wrist_roll: get(ARM_JOINTS[4])?,
        head_pan: get(HEAD_JOINTS[0])?,
        head_tilt: get(HEAD_JOINTS[1])?,
        ..Default::default()
    };
    if with_odom {
        (j.odom_x, j.odom_y, j.odom_t) = (get(BASE_JOINTS[0])?, get(BASE_JOINTS[1])?, get(BASE_JOINTS[2])?);
    }
    let mut all = j.whole_body().into_iter().chain([j.head_pan, j.head_tilt]);
    all.all(f64::is_finite).then_some(j)
}

impl Ros1Robot {
    /// Starts the node, advertises the command topics and subscribes to the state topics.
    pub fn new(cfg: &Ros1Config) -> Result<Self, String> {
        let node = Arc::new(Node::start(&cfg.master_uri, cfg.bind_ip, &cfg.node_name)?);
        let shared = Arc::new(Shared {
            states: ArrayQueue::new(4),
            odom: ArrayQueue::new(4),
            force: ArrayQueue::new(4),
            commands: ArrayQueue::new(8),
            stop: AtomicBool::new(false),
            counters: Ros1Counters::default(),
        });
        let arm = node.advertise(&cfg.arm_command_topic, JOINT_TRAJECTORY)?;
        let base = node.advertise(&cfg.base_command_topic, JOINT_TRAJECTORY)?;
        let uses_odom = cfg.odom_topic.is_some();
        let sh = shared.clone();
        node.subscribe(
            &cfg.joint_states_topic,
            JOINT_STATE,
            Arc::new(move |b| {
                match msgs::decode_joint_state(b).ok().and_then(|m| joints_of(&m, !uses_odom)) {
                    Some(j) => {
                        sh.states.force_push((now_ns(), j));
                    }
                    None => {
                        sh.counters.bad_messages.fetch_add(1, Ordering::Relaxed);
                    }
                }
            }),
        )?;
        let sh = shared.clone();
        node.subscribe(
            &cfg.wrench_topic,
            WRENCH_STAMPED,
            Arc::new(move |b| match msgs::decode_wrench_force(b) {
                Ok(f) if f.iter().all(|v| v.is_finite()) => {
                    sh.force.force_push((now_ns(), f.iter().map(|v| v * v).sum::<f64>().sqrt()));
                }
                _ => {
                    sh.counters.bad_messages.fetch_add(1, Ordering::Relaxed);
                }
            }),
        )?;
        if let Some(t) = &cfg.odom_topic {
            let sh = shared.clone();
            node.subscribe(
                t,
                ODOMETRY,
                Arc::new(move |b| match msgs::decode_odometry_planar(b) {
                    Ok(p) if p.iter().all(|v| v.is_finite()) => {
                        sh.odom.force_push((now_ns(), p));
                    }
                    _ => {
                        sh.counters.bad_messages.fetch_add(1, Ordering::Relaxed);
                    }
                }),
            )?;
        }
        let (n, sh, tfs) = (node.clone(), shared.clone(), cfg.time_from_start_s);
        let publisher = std::thread::Builder::new()
            .name("ros-commands".into())
            .spawn(move || publish_loop(&n, &sh, arm, base, tfs))
            .map_err(|e| format!("publisher thread: {e}"))?;
        Ok(Self {
            node,
            shared,
            publisher: Some(publisher),
            timeout_ns: cfg.timeout_ns,
            started_ns: now_ns(),
            joints: None,
            odom: None,
            force: None,
            uses_odom,
        })
    }

    /// What went over the wire so far.
    pub fn counters(&self) -> &Ros1Counters {
        &self.shared.counters
    }

    /// The node (its URI, whether the master asked it to shut down).
    pub fn node(&self) -> &Node {
        &self.node
    }
}

/// Publishes the newest queued command to both controllers until stopped.
fn publish_loop(node: &Node, sh: &Shared, arm: usize, base: usize, tfs: f64) {
    let (mut buf, mut seq) = (Vec::with_capacity(512), 0u32);
    while !sh.stop.load(Ordering::Acquire) {
        let mut newest = None;
        while let Some(c) = sh.commands.pop() {
            newest = Some(c);
        }
        let Some(c) = newest else {
            std::thread::sleep(std::time::Duration::from_micros(500));
            continue;
        };
        let mut q = [0.0; DOF];
        let mut v = [0.0; DOF];
        for k in 0..DOF {
            let (p, vel, a) = (c.position[k], c.velocity[k], c.acceleration[k]);
            q[k] = p + vel * tfs + 0.5 * a * tfs * tfs;
            v[k] = vel + a * tfs;
        }
        msgs::encode_single_point_trajectory(&mut buf, seq, &ARM_JOINTS, &q[3..], &v[3..], tfs);
        node.publish(arm, &buf);
        msgs::encode_single_point_trajectory(&mut buf, seq, &BASE_JOINTS, &q[..3], &v[..3], tfs);
        node.publish(base, &buf);
        seq = seq.wrapping_add(1);
        sh.counters.commands_sent.fetch_add(1, Ordering::Relaxed);
    }
}

fn newest<T: Copy>(q: &ArrayQueue<(u64, T)>, keep: &mut Option<(u64, T)>) {
    while let Some(x) = q.pop() {
        *keep = Some(x);
    }
}

impl RobotBackend for Ros1Robot {
    fn read_state(&mut self, now_ns: u64) -> Result<JointState, RobotError> {
        newest(&self.shared.states, &mut self.joints);
        newest(&self.shared.odom, &mut self.odom);
        newest(&self.shared.force, &mut self.force);
        // The oldest of the streams the interlock relies on decides.
        let age = |t: Option<u64>| now_ns.saturating_sub(t.unwrap_or(self.started_ns));
        let mut oldest = age(self.joints.map(|x| x.0)).max(age(self.force.map(|x| x.0)));
        if self.uses_odom {
            oldest = oldest.max(age(self.odom.map(|x| x.0)));
        }
        let (Some((t_ns, mut joints)), Some((_, force))) = (self.joints, self.force) else {
            return Err(RobotError::LinkLost { since_ms: oldest / 1_000_000 });
        };
        if oldest > self.timeout_ns {
            return Err(RobotError::LinkLost { since_ms: oldest / 1_000_000 });
        }
        if let Some((_, [x, y, t])) = self.odom {
            (joints.odom_x, joints.odom_y, joints.odom_t) = (x, y, t);
        } else if self.uses_odom {
            return Err(RobotError::LinkLost { since_ms: oldest / 1_000_000 });
        }
        Ok(JointState { t_ns, joints, contact_force_n: force })
    }

    fn send(&mut self, _now_ns: u64, cmd: &JointCommand) -> Result<(), RobotError> {
        let all = cmd.position.iter().chain(&cmd.velocity).chain(&cmd.acceleration);
        if !all.into_iter().all(|v| v.is_finite()) {
            return Err(RobotError::Rejected("non-finite command"));
        }
        self.shared.commands.force_push(*cmd);
        Ok(())
    }
}

impl Drop for Ros1Robot {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Release);
        if let Some(t) = self.publisher.take() {
            let _ = t.join();
        }
    }
}
