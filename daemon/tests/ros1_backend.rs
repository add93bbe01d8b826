//! The ros1 robot backend against real ROS 1: Debian's rosmaster (bound to 127.0.0.1) and a
//! rospy node standing in for the HSR's controllers (`tests/ros1/fake_hsr.py`), which checks
//! every command message (joint names, limits, timing) and publishes joint states, odometry
//! and the wrist wrench back. `scripts/ros1-setup.sh` (run by the test setup) installs them.
#![cfg(feature = "ros1")]

use std::net::{IpAddr, Ipv4Addr, TcpListener};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use strokerd::robot::ros1::{Ros1Config, Ros1Robot};
use strokerd::robot::{JointCommand, RobotBackend, RobotError};
use strokerd::ros1::{http, xmlrpc};
use strokerd::rt::periodic::now_ns;

/// Kills and reaps the child when dropped (also when the test panics).
struct Proc(Child, &'static str);

impl Drop for Proc {
    fn drop(&mut self) {
        // SAFETY: kill(2) on our own child's pid; the child is not reaped yet (wait below).
        unsafe { libc::kill(self.0.id() as i32, libc::SIGTERM) };
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_secs(3) {
            if let Ok(Some(_)) = self.0.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.0.kill();
        let _ = self.0.wait();
        eprintln!("{} did not stop on SIGTERM; killed", self.1);
    }
}

fn signal(p: &Proc, sig: i32) {
    // SAFETY: kill(2) on our own live child's pid.
    unsafe { libc::kill(p.0.id() as i32, sig) };
}

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

fn ros_env(cmd: &mut Command, master: &str, home: &Path) {
    cmd.env("ROS_MASTER_URI", master)
        .env("ROS_IP", "127.0.0.1")
        .env("ROS_HOSTNAME", "127.0.0.1")
        .env("ROS_HOME", home)
        .env("ROS_LOG_DIR", home.join("log"))
        .env_remove("PYTHONPATH");
}

/// Polls `f` every 10 ms until it returns Some or `secs` pass.
fn wait_for<T>(secs: f64, mut f: impl FnMut() -> Option<T>) -> Option<T> {
    let t0 = Instant::now();
    while t0.elapsed().as_secs_f64() < secs {
        if let Some(x) = f() {
            return Some(x);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    None
}

/// Local addresses of this process's listening TCP sockets (from /proc).
fn listening_addresses() -> Vec<String> {
    let mut inodes = Vec::new();
    for e in std::fs::read_dir("/proc/self/fd").unwrap().flatten() {
        if let Ok(t) = std::fs::read_link(e.path())
            && let Some(i) = t.to_string_lossy().strip_prefix("socket:[").and_then(|s| s.strip_suffix(']'))
        {
            inodes.push(i.to_string());
        }
    }
    let mut out = Vec::new();
    for table in ["/proc/self/net/tcp", "/proc/self/net/tcp6"] {
        let text = std::fs::read_to_string(table).unwrap_or_default();
        for line in text.lines().skip(1) {
            let f: Vec<&str> = line.split_whitespace().collect();
            if f.len() > 9 && f[3] == "0A" && inodes.iter().any(|i| i == f[9]) {
                out.push(f[1].to_string());
            }
        }
    }
    out
}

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
    let rosmaster = Path::new("/usr/bin/rosmaster");
    assert!(rosmaster.exists(), "Debian's ROS 1 is missing: run scripts/ros1-setup.sh (the test setup does)");
    let home = std::env::temp_dir().join(format!("strokerd-ros1-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&home);
    std::fs::create_dir_all(home.join("log")).unwrap();
    let port = free_port();
    let master = format!("http://127.0.0.1:{port}/");
    let mut cmd = Command::new("/usr/bin/python3");
    cmd.arg(rosmaster).args(["--core", "-p", &port.to_string()]).stdout(Stdio::null()).stderr(Stdio::null());
    ros_env(&mut cmd, &master, &home);
    let _master_proc = Proc(cmd.spawn().unwrap(), "rosmaster");
    let up = wait_for(15.0, || {
        http::post(&master, &xmlrpc::encode_call("getUri", &[xmlrpc::Value::Str("/t".into())])).ok()
    });
    assert!(up.is_some(), "rosmaster on port {port} did not answer within 15 s");

    let report = home.join("report.json");
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/ros1/fake_hsr.py");
    let mut cmd = Command::new("/usr/bin/python3");
    cmd.arg(&script)
        .arg(&report)
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(home.join("fake_hsr.log")).unwrap());
    ros_env(&mut cmd, &master, &home);
    let fake = Proc(cmd.spawn().unwrap(), "fake_hsr.py");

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
    for k in 0..cycles {
        let due = Duration::from_millis(10 * k);
        if let Some(d) = due.checked_sub(t0.elapsed()) {
            std::thread::sleep(d);
        }
        robot.send(now_ns(), &command_at(k as f64 * 0.01)).unwrap();
        if robot.read_state(now_ns()).is_err() {
            lost_while_streaming += 1;
        }
    }
    let last = command_at((cycles - 1) as f64 * 0.01);
    let tfs = 0.1;
    let point = |i: usize| last.position[i] + last.velocity[i] * tfs + 0.5 * last.acceleration[i] * tfs * tfs;
    let s = wait_for(3.0, || {
        let s = robot.read_state(now_ns()).ok()?;
        ((s.joints.arm_flex - point(4)).abs() < 1e-9).then_some(s)
    })
    .expect("the fake HSR's joints reach the last commanded point");
    assert!((s.joints.wrist_flex - point(6)).abs() < 1e-9);
    assert!(
        (s.joints.odom_x - point(0)).abs() < 1e-9 && (s.joints.odom_t - point(2)).abs() < 1e-9,
        "{:?}",
        s.joints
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
