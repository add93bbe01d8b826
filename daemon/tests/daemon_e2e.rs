//! The whole daemon against the simulator, as a process: faults injected through the config or
//! a signal, checked on the command stream it records and on what systemd would see.

mod common_run;

use common_run::*;
use std::io::{BufRead, BufReader, Write};
use std::os::unix::net::{UnixDatagram, UnixStream};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const DT: f64 = 0.01;

fn strokerd() -> Command {
    Command::new(env!("CARGO_BIN_EXE_strokerd"))
}

/// A telemetry-socket client asking for `status`.
struct TelemetryClient {
    reader: BufReader<UnixStream>,
}

impl TelemetryClient {
    /// None while the daemon has not bound its socket yet.
    fn connect(path: &std::path::Path) -> Option<Self> {
        let s = UnixStream::connect(path).ok()?;
        s.set_read_timeout(Some(Duration::from_secs(2))).ok()?;
        Some(Self { reader: BufReader::new(s) })
    }

    /// The stroke phase `status` reports (None on an error or a closed socket).
    fn phase(&mut self) -> Option<String> {
        self.reader.get_mut().write_all(b"{\"cmd\": \"status\"}\n").ok()?;
        let mut line = String::new();
        self.reader.read_line(&mut line).ok().filter(|n| *n > 0)?;
        let v: serde_json::Value = serde_json::from_str(&line).ok()?;
        v["phase"].as_str().map(str::to_string)
    }
}

#[test]
fn an_object_dropped_in_front_of_the_back_trips_and_the_stream_brakes_and_latches() {
    let dir = temp_dir("drop");
    // An object the segmenter takes for the back (a towel held up), 35 cm in front of it and
    // wider than it, from 8 s for 4 s: after start-up (model, auto-arm, ~4 s of simulated time
    // on an idle machine; once seen to take over 6 s on a loaded one, when the towel came and
    // went before the interlock was armed and nothing tripped).
    let cfg = sim_config(&dir, &[("sim", "drop_object = [8.0, 4.0, 0.0, 0.0, 0.65, 0.3, 13.0]")]);
    let csv = dir.join("rec.csv");
    let out = strokerd()
        .args([
            "run",
            "--config",
            cfg.to_str().unwrap(),
            "--max-seconds",
            "40",
            "--record",
            csv.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "{e}: stdout {} stderr {}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        )
    });
    println!("summary: {summary}");
    assert_eq!(out.status.code(), Some(3), "a stopped stroke exits 3");
    let rows = read_rows(&csv);
    let trip = rows.iter().position(|r| r.tripped_now).expect("the interlock tripped");
    let t_trip = trip as f64 * DT;
    println!(
        "tripped at cycle {} (~{t_trip:.2} s) with reason code {}",
        rows[trip].cycle, rows[trip].trip_code
    );
    // The object hides the back: the visibility-aware fitness falls below its gate in the first
    // frame that shows it. The same frame may also pull the pose by more than the pose-jump gate
    // allows (the object's edge is the back's outline now), and the target that pose gives may
    // lie outside the workspace or the IK's reach; those gates come first in the trip's priority
    // order, so the trip names one of them. Either way fitness_low fails in the trip's cycle: the
    // lost track is what stopped the stroke.
    let fitness_low = 1u32 << 0;
    assert!(
        rows[trip].failing & fitness_low != 0,
        "fitness_low failing in the trip's cycle: {:?}",
        rows[trip]
    );
    // fitness_low, pose_jump, ik_infeasible, workspace_limit: each failing in that cycle.
    let code = rows[trip].trip_code;
    assert!(
        [1u16, 4, 7, 9].contains(&code) && rows[trip].failing & (1u32 << (code - 1)) != 0,
        "fitness_low, or a gate the lost track failed in the same cycle: {:?}",
        rows[trip]
    );
    assert!(rows[..trip].iter().any(|r| r.phase == "approach"), "the stroke had started");
    assert_eq!(rows[trip].phase, "stopping", "{:?}", rows[trip]);
    // The brake is tested only if the arm is moving when the object comes: it must be (a
    // failure here means the towel came before the stroke did; see the timing above).
    assert!(moving(&rows[trip - 1]), "the arm must be moving at the trip: {:?}", rows[trip - 1]);
    assert_within_limits(&rows, DT);
    let rest = assert_stops_from(&rows, trip, DT);
    // Latched, on the record itself: the trip's code and the tripped interlock to the end, and
    // once at rest the command never moves again.
    assert_latched(&rows, trip, rest);
    println!(
        "{} rows, contiguous; stop {} cycles from the trip to rest, then {} cycles latched at rest",
        rows.len(),
        rest - trip,
        rows.len() - rest
    );
    assert!(rows.len() - rest >= 100, "the record shows the latch for at least 1 s");
    // Nobody re-arms: the one-shot run ends by itself after `control.trip_exit_s` (3 s in
    // config/sim.toml) at rest, well before --max-seconds.
    assert_eq!(summary["ended_by"], "trip_not_rearmed", "{summary}");
    assert!(summary["trips"].as_array().unwrap().len() == 1, "one trip, latched");
    // The tracker thread's CPU time per step is measured for every frame (a positive figure,
    // never more than the frame's whole capture → sample latency).
    let (cpu, latency) = (&summary["track_cpu_time"], &summary["frame_latency"]);
    assert_eq!(cpu["count"], summary["track_time"]["count"], "{cpu}");
    let (cpu_med, cpu_max) = (cpu["median_us"].as_f64().unwrap(), cpu["max_us"].as_f64().unwrap());
    assert!(cpu_med > 0.0 && cpu_max <= latency["max_us"].as_f64().unwrap(), "{cpu} {latency}");
}

#[test]
fn systemd_sees_ready_watchdog_and_stopping_and_sigterm_stops_through_the_brake() {
    let dir = temp_dir("notify");
    let cfg = sim_config(&dir, &[]);
    let sock_path = dir.join("notify.sock");
    let sock = UnixDatagram::bind(&sock_path).unwrap();
    sock.set_read_timeout(Some(Duration::from_millis(200))).unwrap();
    let csv = dir.join("rec.csv");
    let mut child = strokerd()
        .args([
            "run",
            "--config",
            cfg.to_str().unwrap(),
            "--record",
            csv.to_str().unwrap(),
            "--max-seconds",
            "120",
        ])
        .env("NOTIFY_SOCKET", &sock_path)
        .env("WATCHDOG_USEC", "1000000")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut got: Vec<String> = Vec::new();
    let mut buf = [0u8; 512];
    let start = Instant::now();
    let mut ready_at = None;
    let mut signalled = false;
    let mut status = None;
    let mut phases: Vec<String> = Vec::new();
    while start.elapsed() < Duration::from_secs(90) {
        if let Ok(n) = sock.recv(&mut buf) {
            let m = String::from_utf8_lossy(&buf[..n]).to_string();
            if m.contains("READY=1") {
                ready_at = Some(Instant::now());
            }
            let stopping = m.contains("STOPPING=1");
            got.push(m);
            if stopping {
                break;
            }
        }
        // SIGTERM once the telemetry socket reports the stroke's Follow phase: the ball is
        // moving along the back (0.2 m at 5 cm/s: seconds of it), so the stop brakes a moving
        // arm; the record shows whether it was.
        if !signalled && ready_at.is_some() {
            if status.is_none() {
                status = TelemetryClient::connect(&dir.join("telemetry.sock"));
            }
            let phase = status.as_mut().and_then(TelemetryClient::phase);
            if let Some(p) = phase {
                if phases.last() != Some(&p) {
                    phases.push(p.clone());
                }
                if p == "follow" {
                    // SAFETY: kill(2) on our own child's pid with a valid signal number.
                    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
                    signalled = true;
                }
            }
        }
    }
    let exit = child.wait().unwrap();
    println!("notifications: {got:?}; phases seen on the socket before the signal: {phases:?}");
    assert!(got.iter().any(|m| m.contains("READY=1")), "READY=1");
    assert!(got.iter().any(|m| m.contains("WATCHDOG=1")), "WATCHDOG=1 while the loop is healthy");
    assert!(got.iter().any(|m| m.contains("STOPPING=1")), "STOPPING=1");
    assert!(signalled, "the stroke never reached Follow: {phases:?}");
    assert!(exit.success(), "a signalled stop exits 0: {exit:?}");
    let rows = read_rows(&csv);
    let trip = rows.iter().position(|r| r.tripped_now).expect("the shutdown trips the interlock");
    assert_eq!(rows[trip].trip_code, 15, "the first trip is the shutdown: {:?}", rows[trip]);
    assert_eq!(rows[trip - 1].phase, "follow", "signalled in Follow");
    assert!(moving(&rows[trip - 1]), "the arm is moving at the trip: {:?}", rows[trip - 1]);
    assert_within_limits(&rows, DT);
    let rest = assert_stops_from(&rows, trip, DT);
    assert_latched(&rows, trip, rest);
    let last = rows.last().unwrap();
    assert!(last.v.iter().chain(&last.a).all(|x| x.abs() < 1e-9), "at rest before exit: {last:?}");
    println!(
        "{} rows, contiguous; SIGTERM in Follow, at rest {} cycles after the trip",
        rows.len(),
        rest - trip
    );
}
