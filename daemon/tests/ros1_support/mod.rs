//! Shared by the ROS 1 tests: child processes that are always reaped, a loopback-only ROS
//! environment, a free port, polling, and this process's listening sockets.
#![allow(dead_code)]

use std::net::TcpListener;
use std::path::Path;
use std::process::{Child, Command};
use std::time::{Duration, Instant};

/// Kills and reaps the child when dropped (also when the test panics).
pub struct Proc(pub Child, pub &'static str);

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

pub fn signal(p: &Proc, sig: i32) {
    // SAFETY: kill(2) on our own live child's pid.
    unsafe { libc::kill(p.0.id() as i32, sig) };
}

pub fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

pub fn ros_env(cmd: &mut Command, master: &str, home: &Path) {
    cmd.env("ROS_MASTER_URI", master)
        .env("ROS_IP", "127.0.0.1")
        .env("ROS_HOSTNAME", "127.0.0.1")
        .env("ROS_HOME", home)
        .env("ROS_LOG_DIR", home.join("log"))
        .env_remove("PYTHONPATH");
}

/// Polls `f` every 10 ms until it returns Some or `secs` pass.
pub fn wait_for<T>(secs: f64, mut f: impl FnMut() -> Option<T>) -> Option<T> {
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
pub fn listening_addresses() -> Vec<String> {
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

/// Local addresses (hex `ADDR:PORT`, as /proc/net/tcp writes them) of every listening TCP
/// socket on `port`, whichever process owns it.
pub fn listeners_on_port(port: u16) -> Vec<String> {
    let want = format!(":{port:04X}");
    let mut out = Vec::new();
    for table in ["/proc/net/tcp", "/proc/net/tcp6"] {
        let text = std::fs::read_to_string(table).unwrap_or_default();
        for line in text.lines().skip(1) {
            let f: Vec<&str> = line.split_whitespace().collect();
            if f.len() > 3 && f[3] == "0A" && f[1].ends_with(&want) {
                out.push(f[1].to_string());
            }
        }
    }
    out
}

/// Starts Debian's rosmaster on a free loopback port; returns it with its URI.
pub fn start_master(home: &Path) -> (Proc, String) {
    let rosmaster = Path::new("/usr/bin/rosmaster");
    assert!(rosmaster.exists(), "Debian's ROS 1 is missing: run scripts/ros1-setup.sh (the test setup does)");
    let port = free_port();
    let master = format!("http://127.0.0.1:{port}/");
    let mut cmd = Command::new("/usr/bin/python3");
    cmd.arg(rosmaster)
        .args(["--core", "-p", &port.to_string()])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null());
    ros_env(&mut cmd, &master, home);
    let p = Proc(cmd.spawn().unwrap(), "rosmaster");
    let call =
        strokerd::ros1::xmlrpc::encode_call("getUri", &[strokerd::ros1::xmlrpc::Value::Str("/t".into())]);
    let up = wait_for(15.0, || strokerd::ros1::http::post(&master, &call).ok());
    assert!(up.is_some(), "rosmaster on port {port} did not answer within 15 s");
    let l = listeners_on_port(port);
    assert!(
        !l.is_empty() && l.iter().all(|a| a.starts_with("0100007F:")),
        "rosmaster listens beyond 127.0.0.1: {l:?}"
    );
    (p, master)
}

/// Starts the stand-in HSR controllers (tests/ros1/fake_hsr.py) writing its report to `report`.
pub fn start_fake_hsr(home: &Path, master: &str, report: &Path) -> Proc {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/ros1/fake_hsr.py");
    let mut cmd = Command::new("/usr/bin/python3");
    cmd.arg(&script)
        .arg(report)
        .stdout(std::process::Stdio::null())
        .stderr(std::fs::File::create(home.join("fake_hsr.log")).unwrap());
    ros_env(&mut cmd, master, home);
    Proc(cmd.spawn().unwrap(), "fake_hsr.py")
}
