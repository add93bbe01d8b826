//! The ros1 robot backend against real ROS 1: Debian's rosmaster (bound to 127.0.0.1) and a
//! rospy node standing in for the HSR's controllers (`tests/ros1/fake_hsr.py`), which checks
//! every command message (joint names, limits, timing) and publishes joint states, odometry
//! and the wrist wrench back. `scripts/ros1-setup.sh` (run by the test setup) installs them.
#![cfg(feature = "ros1")]

#[global_allocator]
static ALLOC: alloc_counter::Counting = alloc_counter::Counting;

mod ros1_support;

use ros1_support::*;
use rt_core::hsr_kinematics::HsrJoints;
use std::net::{IpAddr, Ipv4Addr};
use std::time::{Duration, Instant};
use strokerd::robot::ros1::{Ros1Config, Ros1Robot};
use strokerd::robot::{JointCommand, RobotBackend, RobotError};
use strokerd::rt::periodic::now_ns;

fn command_at(t: f64) -> JointCommand {
    // A slow, smooth motion well inside the limits: arm_flex and wrist_flex swing, the base
    // creeps forward and turns a little.
    let w = 2.0 * std::f64::consts::PI * 0.5;
    let (s, co) = ((w * t).sin(), (w * t).cos());
    JointCommand {
        position: [0.01 * t, 0.0, 0.02 * t, 0.25, -0.6 - 0.1 * s, 0.0, -0.97 + 0.05 * s, 0.0],
        velocity: [0.01, 0.0, 0.02, 0.0, -0.1 * w * co, 0.0, 0.05 * w * co, 0.0],
        acceleration: [0.0, 0.0, 0.0, 0.0, 0.1 * w * w * s, 0.0, -0.05 * w * w * s, 0.0],
    }
}

#[test]
fn the_hsr_backend_streams_commands_and_reads_states_over_real_ros1() {
    let home = std::env::temp_dir().join(format!("strokerd-ros1-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&home);
    std::fs::create_dir_all(home.join("log")).unwrap();
    let (_master_proc, master) = start_master(&home);
    let report = home.join("report.json");
    let fake = start_fake_hsr(&home, &master, &report);

    let cfg = Ros1Config {
        master_uri: master.clone(),
        bind_ip: IpAddr::V4(Ipv4Addr::LOCALHOST),
        node_name: "strokerd".into(),
        arm_command_topic: "/hsrb/arm_trajectory_controller/command".into(),
        base_command_topic: "/hsrb/omni_base_controller/command".into(),
        joint_states_topic: "/hsrb/joint_states".into(),
        wrench_topic: "/hsrb/wrist_wrench/raw".into(),
        odom_topic: Some("/hsrb/odom".into()),
        time_from_start_s: 0.1,
        timeout_ns: 300_000_000,
    };
    let mut robot = Ros1Robot::new(&cfg).unwrap();

    // The servers listen on 127.0.0.1 only.
    let listening = listening_addresses();
    assert!(listening.len() >= 2, "the slave API and TCPROS listen: {listening:?}");
    assert!(listening.iter().all(|a| a.starts_with("0100007F:")), "bound beyond 127.0.0.1: {listening:?}");
    assert!(robot.node().api_uri().starts_with("http://127.0.0.1:"), "{}", robot.node().api_uri());

    // States arrive once the fake HSR has found us.
    let first = wait_for(20.0, || robot.read_state(now_ns()).ok());
    let first = first.unwrap_or_else(|| {
        panic!(
            "no joint state within 20 s: {}",
            std::fs::read_to_string(home.join("fake_hsr.log")).unwrap_or_default()
        )
    });
    assert_eq!((first.joints.arm_lift, first.joints.arm_flex, first.joints.head_tilt), (0.25, -0.6, -0.35));
    assert!((first.contact_force_n - 3.0).abs() < 1e-9, "{}", first.contact_force_n);
    // Both controllers have subscribed before the stream starts (their TCPROS links are up).
    assert!(wait_for(20.0, || (std::fs::read_to_string(&report).is_ok()).then_some(())).is_some());
    std::thread::sleep(Duration::from_millis(500));

    let cycles = 300;
    let t0 = Instant::now();
    let mut lost_while_streaming = 0;
    let mut allocs = 0;
    for k in 0..cycles {
        let due = Duration::from_millis(10 * k);
        if let Some(d) = due.checked_sub(t0.elapsed()) {
            std::thread::sleep(d);
        }
        let cmd = command_at(k as f64 * 0.01);
        let before = alloc_counter::this_thread();
        let sent = robot.send(now_ns(), &cmd);
        let state = robot.read_state(now_ns());
        allocs += alloc_counter::this_thread() - before;
        sent.unwrap();
        if state.is_err() {
            lost_while_streaming += 1;
        }
    }
    // What the control thread calls every cycle allocates nothing (the node's threads do the I/O).
    assert_eq!(allocs, 0, "send + read_state allocated {allocs} times over {cycles} cycles");
    let last = command_at((cycles - 1) as f64 * 0.01);
    let tfs = 0.1;
    let point = |i: usize| last.position[i] + last.velocity[i] * tfs + 0.5 * last.acceleration[i] * tfs * tfs;
    // The joints and the base's odometry come on two topics, in no fixed order: wait for both.
    let reached = |j: &HsrJoints| {
        [(j.arm_flex, 4), (j.wrist_flex, 6), (j.odom_x, 0), (j.odom_t, 2)]
            .iter()
            .all(|&(v, i)| (v - point(i)).abs() < 1e-9)
    };
    let s = wait_for(3.0, || robot.read_state(now_ns()).ok().filter(|s| reached(&s.joints)));
    assert!(
        s.is_some(),
        "the fake HSR's joints and odometry reach the last commanded point: {:?}",
        robot.read_state(now_ns()).map(|s| s.joints)
    );
    let nan = JointCommand { position: [f64::NAN; 8], ..JointCommand::default() };
    assert_eq!(robot.send(now_ns(), &nan), Err(RobotError::Rejected("non-finite command")));

    // The joint-state stream stops: the backend reports the robot link lost; it comes back.
    signal(&fake, libc::SIGUSR1);
    let lost = wait_for(5.0, || match robot.read_state(now_ns()) {
        Err(RobotError::LinkLost { since_ms }) => Some(since_ms),
        _ => None,
    });
    let lost = lost.expect("link lost within 5 s of the joint states stopping");
    assert!(lost >= 300, "{lost} ms");
    signal(&fake, libc::SIGUSR2);
    assert!(wait_for(5.0, || robot.read_state(now_ns()).ok()).is_some(), "states resume");

    let sent = robot.counters().commands_sent.load(std::sync::atomic::Ordering::Relaxed);
    let bad = robot.counters().bad_messages.load(std::sync::atomic::Ordering::Relaxed);
    drop(robot);
    drop(fake);
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    for kind in ["arm", "base"] {
        let k = &r[kind];
        let count = k["count"].as_u64().unwrap();
        assert!(k["violations"].as_array().unwrap().is_empty(), "{kind}: {}", k["violations"]);
        assert!(count as f64 >= 0.95 * sent as f64, "{kind}: {count} messages of {sent} sent");
        let iv = &k["interval_ms"];
        eprintln!(
            "{kind} commands seen by the rospy node: {count} (backend sent {sent}), {:.1} Hz, interval median {:.2} ms, \
             p95 {:.2} ms, max {:.2} ms, SD {:.2} ms",
            k["rate_hz"].as_f64().unwrap(),
            iv["median"].as_f64().unwrap(),
            iv["p95"].as_f64().unwrap(),
            iv["max"].as_f64().unwrap(),
            iv["sd"].as_f64().unwrap()
        );
    }
    assert_eq!(bad, 0, "every state message decoded");
    eprintln!(
        "joint-state stream lost while streaming in {lost_while_streaming} of {cycles} cycles; link lost reported after {lost} ms"
    );
}
