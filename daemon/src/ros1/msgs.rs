//! The four ROS 1 message types the HSR backend exchanges, serialized by hand (ROS 1 layout:
//! little-endian, strings and arrays behind a `u32` length), with the type names and MD5 sums
//! Debian's message packages give (checked against rospy by the backend's test, whose node only
//! connects when they match).

use crate::input::ros_msg::{MsgReader, MsgResult};

/// One message type's identity on the wire.
#[derive(Debug, Clone, Copy)]
pub struct MsgType {
    /// `pkg/Name`.
    pub name: &'static str,
    /// The MD5 sum of its definition.
    pub md5: &'static str,
    /// Its full definition (what `rostopic` shows for a publisher).
    pub definition: &'static str,
}

/// trajectory_msgs/JointTrajectory.
pub const JOINT_TRAJECTORY: MsgType = MsgType {
    name: "trajectory_msgs/JointTrajectory",
    md5: "65b4f94a94d1ed67169da35a02f33d3f",
    definition: "Header header\nstring[] joint_names\nJointTrajectoryPoint[] points\n\n\
================================================================================\nMSG: std_msgs/Header\n\
uint32 seq\ntime stamp\nstring frame_id\n\n\
================================================================================\nMSG: trajectory_msgs/JointTrajectoryPoint\n\
float64[] positions\nfloat64[] velocities\nfloat64[] accelerations\nfloat64[] effort\nduration time_from_start\n",
};

/// sensor_msgs/JointState.
pub const JOINT_STATE: MsgType =
    MsgType { name: "sensor_msgs/JointState", md5: "3066dcd76a6cfaef579bd0f34173e9fd", definition: "" };

/// geometry_msgs/WrenchStamped.
pub const WRENCH_STAMPED: MsgType =
    MsgType { name: "geometry_msgs/WrenchStamped", md5: "d78d3cb249ce23087ade7e7d0c40cfa7", definition: "" };

/// nav_msgs/Odometry.
pub const ODOMETRY: MsgType =
    MsgType { name: "nav_msgs/Odometry", md5: "cd5e73d190d741a2f92e81eda573aca7", definition: "" };

fn put_u32(out: &mut Vec<u8>, v: u32) {
    out.extend_from_slice(&v.to_le_bytes());
}

fn put_str(out: &mut Vec<u8>, s: &str) {
    put_u32(out, s.len() as u32);
    out.extend_from_slice(s.as_bytes());
}

fn put_f64s(out: &mut Vec<u8>, v: &[f64]) {
    put_u32(out, v.len() as u32);
    v.iter().for_each(|x| out.extend_from_slice(&x.to_le_bytes()));
}

/// A single-point JointTrajectory: `names`, the point's positions and velocities, reached
/// `time_from_start_s` after the (zero = "now") header stamp. Written into `out` (cleared).
pub fn encode_single_point_trajectory(
    out: &mut Vec<u8>,
    seq: u32,
    names: &[&str],
    positions: &[f64],
    velocities: &[f64],
    time_from_start_s: f64,
) {
    out.clear();
    put_u32(out, seq);
    put_u32(out, 0);
    put_u32(out, 0);
    put_str(out, "");
    put_u32(out, names.len() as u32);
    names.iter().for_each(|n| put_str(out, n));
    put_u32(out, 1);
    put_f64s(out, positions);
    put_f64s(out, velocities);
    put_f64s(out, &[]);
    put_f64s(out, &[]);
    let secs = time_from_start_s.floor();
    out.extend_from_slice(&(secs as i32).to_le_bytes());
    out.extend_from_slice(&(((time_from_start_s - secs) * 1e9).round() as i32).to_le_bytes());
}

fn header(r: &mut MsgReader<'_>) -> MsgResult<()> {
    r.u32("header.seq")?;
    r.u32("header.stamp.sec")?;
    r.u32("header.stamp.nsec")?;
    r.byte_array("header.frame_id")?;
    Ok(())
}

/// A decoded sensor_msgs/JointState (names and positions; velocity and effort skipped).
#[derive(Debug, Clone, PartialEq)]
pub struct JointStateMsg {
    /// Joint names.
    pub names: Vec<String>,
    /// Positions, one per name.
    pub positions: Vec<f64>,
}

/// Decodes a sensor_msgs/JointState.
pub fn decode_joint_state(b: &[u8]) -> MsgResult<JointStateMsg> {
    let mut r = MsgReader::new(b);
    header(&mut r)?;
    let n = r.u32("name length")? as usize;
    if n > b.len() / 4 {
        return Err(format!("{n} joint names cannot fit in {} bytes", b.len()));
    }
    let names = (0..n).map(|_| r.string("name")).collect::<MsgResult<Vec<_>>>()?;
    let positions = r.f64_array("position")?;
    r.f64_array("velocity")?;
    r.f64_array("effort")?;
    r.finish("sensor_msgs/JointState")?;
    if positions.len() != names.len() {
        return Err(format!("{} names but {} positions", names.len(), positions.len()));
    }
    Ok(JointStateMsg { names, positions })
}

/// The force of a geometry_msgs/WrenchStamped (N).
pub fn decode_wrench_force(b: &[u8]) -> MsgResult<[f64; 3]> {
    let mut r = MsgReader::new(b);
    header(&mut r)?;
    let f = r.f64_fixed::<3>("wrench.force")?;
    r.f64_fixed::<3>("wrench.torque")?;
    r.finish("geometry_msgs/WrenchStamped")?;
    Ok(f)
}

/// The planar pose (x, y, yaw) of a nav_msgs/Odometry.
pub fn decode_odometry_planar(b: &[u8]) -> MsgResult<[f64; 3]> {
    let mut r = MsgReader::new(b);
    header(&mut r)?;
    r.byte_array("child_frame_id")?;
    let [x, y, _z] = r.f64_fixed::<3>("pose.position")?;
    let [qx, qy, qz, qw] = r.f64_fixed::<4>("pose.orientation")?;
    r.f64_fixed::<36>("pose.covariance")?;
    r.f64_fixed::<6>("twist.twist")?;
    r.f64_fixed::<36>("twist.covariance")?;
    r.finish("nav_msgs/Odometry")?;
    // REP 103 yaw of the quaternion.
    let yaw = (2.0 * (qw * qz + qx * qy)).atan2(1.0 - 2.0 * (qy * qy + qz * qz));
    Ok([x, y, yaw])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_trajectory_encodes_in_the_ros_layout_and_states_decode() {
        let mut out = Vec::new();
        encode_single_point_trajectory(&mut out, 7, &["a", "bc"], &[1.0, 2.0], &[0.5, -0.5], 0.1);
        // seq, stamp (2), frame_id "", 2 names, 1 point, 2 pos, 2 vel, 0 acc, 0 effort, duration.
        assert_eq!(out.len(), 4 + 8 + 4 + 4 + (4 + 1) + (4 + 2) + 4 + (4 + 16) * 2 + 4 + 4 + 8);
        assert_eq!(&out[out.len() - 8..], [0, 0, 0, 0, 0x00, 0xe1, 0xf5, 0x05], "0 s + 100000000 ns");
        let mut js = Vec::new();
        for v in [1u32, 0, 0, 0] {
            js.extend_from_slice(&v.to_le_bytes());
        }
        put_u32(&mut js, 2);
        put_str(&mut js, "arm_lift_joint");
        put_str(&mut js, "odom_x");
        put_f64s(&mut js, &[0.2, 1.5]);
        put_f64s(&mut js, &[]);
        put_f64s(&mut js, &[]);
        let m = decode_joint_state(&js).unwrap();
        assert_eq!(m.names, ["arm_lift_joint", "odom_x"]);
        assert_eq!(m.positions, [0.2, 1.5]);
        assert!(decode_joint_state(&js[..js.len() - 3]).is_err());
        let mut bad = js.clone();
        bad[16..20].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(decode_joint_state(&bad).is_err(), "a hostile name count is an error, not an allocation");
    }
}
