//! The daemon's real-time behaviour as a process (issue 24, holes 4 and 5): what `status` says
//! about scheduling against what the kernel says, and a real stall (SIGSTOP) of the whole
//! process mid-stroke, checked on the command stream it records.

mod common_run;

use common_run::*;
use serde_json::Value;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const DT: f64 = 0.01;

/// Only so that a broken daemon cannot hang the run; never a pass/fail criterion.
const HANG_GUARD: Duration = Duration::from_secs(120);

fn spawn(cfg: &Path, csv: &Path, max_s: &str) -> Child {
    Command::new(env!("CARGO_BIN_EXE_strokerd"))
        .args(["run", "--config", cfg.to_str().unwrap(), "--record", csv.to_str().unwrap()])
        .args(["--max-seconds", max_s])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

/// `strokectl status --json`, or None while the daemon is not answering yet.
fn status(sock: &Path) -> Option<Value> {
    let out = Command::new(env!("CARGO_BIN_EXE_strokectl"))
        .arg("--socket")
        .arg(sock)
        .args(["--json", "status"])
        .output()
        .ok()?;
    let text = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str::<Value>(text.lines().next()?).ok().filter(|v| v["ok"] == Value::Bool(true))
}

/// The scheduling policy of each of `pid`'s threads by name, as the kernel reports it
/// (/proc/PID/task/TID/stat field 41: 1 = SCHED_FIFO).
fn policies(pid: u32) -> Vec<(String, u32)> {
    let mut out = Vec::new();
    let Ok(tasks) = std::fs::read_dir(format!("/proc/{pid}/task")) else { return out };
    for t in tasks.flatten() {
        let comm = std::fs::read_to_string(t.path().join("comm")).unwrap_or_default();
        let stat = std::fs::read_to_string(t.path().join("stat")).unwrap_or_default();
        let Some((_, rest)) = stat.rsplit_once(')') else { continue };
        // Fields from 3 (state) on; the policy is field 41.
        if let Some(p) = rest.split_whitespace().nth(41 - 3).and_then(|f| f.parse().ok()) {
            out.push((comm.trim().to_string(), p));
        }
    }
    out
}

fn is_fifo(policies: &[(String, u32)], name: &str) -> Option<bool> {
    policies.iter().find(|(n, _)| n == name).map(|(_, p)| *p == 1)
}

#[test]
fn status_reports_the_scheduling_the_threads_run_with() {
    let dir = temp_dir("rt-status");
    let cfg = sim_config(&dir, &[]);
    let sock = dir.join("telemetry.sock");
    let mut child = spawn(&cfg, &dir.join("rec.csv"), "60");
    let t0 = Instant::now();
    // Wait until the kernel shows the control and tracker threads with their final policy
    // (SCHED_FIFO where granted), then ask the daemon.
    let (kernel, reported) = loop {
        assert!(t0.elapsed() < HANG_GUARD, "the daemon never came up");
        std::thread::sleep(Duration::from_millis(100));
        let p = policies(child.id());
        let (Some(control), Some(tracker)) = (is_fifo(&p, "control"), is_fifo(&p, "tracker")) else {
            continue;
        };
        if !(control && tracker) {
            continue; // still setting up (this test runs as root, which is granted FIFO)
        }
        if let Some(s) = status(&sock) {
            break ((control, tracker, is_fifo(&p, "capture").unwrap_or(false)), s);
        }
    };
    let _ = child.kill();
    let _ = child.wait();
    let rt = &reported["rt"];
    println!("kernel (control, tracker, capture) FIFO = {kernel:?}; status rt = {rt}");
    assert_eq!(rt["control_fifo"], Value::Bool(kernel.0), "{reported}");
    assert_eq!(rt["tracker_fifo"], Value::Bool(kernel.1), "{reported}");
    assert_eq!(rt["capture_fifo"], Value::Bool(kernel.2), "{reported}");
    assert_eq!(rt["affinity_applied"], Value::Bool(true), "no CPU is configured: {reported}");
}

/// One column of the record CSV by name, for every row.
fn column(csv: &Path, name: &str) -> Vec<i64> {
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lines = text.lines();
    let col = lines.next().unwrap().split(',').position(|h| h == name).unwrap();
    lines.map(|l| l.split(',').nth(col).unwrap().parse().unwrap()).collect()
}

#[test]
fn a_150_ms_stall_mid_stroke_is_a_deadline_overrun_and_the_stream_brakes() {
    let dir = temp_dir("rt-stall");
    // The shipped deadline budget (5 misses in 100 cycles), not the test runs' wider one.
    let cfg = sim_config(&dir, &[("interlock", "deadline_window = 100\ndeadline_overrun_budget = 5")]);
    let sock = dir.join("telemetry.sock");
    let csv = dir.join("rec.csv");
    // Stall while the ball strokes the back (auto-arm and auto-start in sim.toml): the arm moves.
    // With the shipped budget a stall of this shared machine itself can trip the interlock
    // before the test's own (the stroke then never reaches Follow): that run is not the test's,
    // and it starts again, at most 3 times.
    let mut attempts = Vec::new();
    let child = loop {
        assert!(attempts.len() < 3, "no run reached Follow untripped: {attempts:?}");
        let _ = std::fs::remove_file(&csv);
        let mut child = spawn(&cfg, &csv, "90");
        let t0 = Instant::now();
        let outcome = loop {
            std::thread::sleep(Duration::from_millis(50));
            if t0.elapsed() > HANG_GUARD {
                break "never reached Follow".to_string();
            }
            let Some(s) = status(&sock) else { continue };
            if !s["trip"].is_null() {
                break format!("tripped before the injection: {}", s["trip"]);
            }
            if s["phase"].as_str() == Some("follow") {
                break String::new();
            }
        };
        if outcome.is_empty() {
            break child;
        }
        println!("attempt {}: {outcome}", attempts.len() + 1);
        let _ = child.kill();
        let _ = child.wait();
        attempts.push(outcome);
    };
    let pid = child.id() as i32;
    // SAFETY: kill(2) on our own child's pid with valid signal numbers.
    unsafe { libc::kill(pid, libc::SIGSTOP) };
    std::thread::sleep(Duration::from_millis(150));
    // SAFETY: as above.
    unsafe { libc::kill(pid, libc::SIGCONT) };
    // Long enough to come to rest and show the latch (an arm_flex stop takes about 1 s), then
    // the operator's SIGTERM ends the run.
    std::thread::sleep(Duration::from_secs(4));
    // SAFETY: as above.
    unsafe { libc::kill(pid, libc::SIGTERM) };
    let out = child.wait_with_output().unwrap();
    println!("exit status {:?}", out.status.code());
    let rows = read_rows(&csv);
    let latency = column(&csv, "wake_latency_ns");
    let missed = column(&csv, "deadline_missed");
    // The deadline falls in the first period of the stall: 140-150 ms late (130: slack for the
    // signals' delivery).
    let stall = latency.iter().position(|&l| l >= 130_000_000).expect("the stall shows as a late wake-up");
    println!("stall at cycle {}: woke {} ms late", rows[stall].cycle, latency[stall] as f64 * 1e-6);
    assert_eq!(missed[stall], 1, "the stalled cycle is a missed deadline");
    let trip = rows.iter().position(|r| r.tripped_now).expect("the interlock tripped");
    assert_eq!(trip, stall, "the trip is in the cycle that woke after the stall: {:?}", rows[trip]);
    assert_eq!(rows[trip].trip_code, 11, "deadline_overrun: {:?}", rows[trip]);
    assert!(moving(&rows[trip - 1]), "the arm was moving at the trip: {:?}", rows[trip - 1]);
    assert_within_limits(&rows, DT);
    let rest = assert_stops_from(&rows, trip, DT);
    assert_latched(&rows, trip, rest);
    println!("stopped {} cycles after the trip, then {} cycles latched", rest - trip, rows.len() - rest);
}
