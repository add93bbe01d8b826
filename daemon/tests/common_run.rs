//! Shared by the daemon end-to-end tests: a config for a temp directory, and the recorded
//! command stream parsed back.

#![allow(dead_code)]

use std::path::{Path, PathBuf};

/// config/sim.toml with the telemetry socket moved into `dir` and each `(table, line)` of
/// `extra` added to its table (the table is created when sim.toml has none); a line for a key
/// sim.toml already sets in that table replaces it (TOML refuses a key given twice).
///
/// Every run gets [`LOADED_MACHINE`]'s deadline budget first (a test that is about deadlines
/// sets its own after it): these tests run a simulator, a tracker and sometimes a Node.js
/// segmenter beside other test binaries on a shared 2-core VM, whose stalls count as misses.
pub fn sim_config(dir: &Path, extra: &[(&str, &str)]) -> PathBuf {
    let base = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../config/sim.toml")).unwrap();
    let sock = dir.join("telemetry.sock");
    let mut text = base.replace("/tmp/strokerd-sim.sock", sock.to_str().unwrap());
    for (table, line) in std::iter::once(&LOADED_MACHINE).chain(extra) {
        let header = format!("[{table}]\n");
        if let Some(i) = text.find(&header) {
            let start = i + header.len();
            let end = text[start..].find("\n[").map_or(text.len(), |e| start + e + 1);
            let keys: Vec<&str> = line.lines().filter_map(|l| l.split('=').next()).map(str::trim).collect();
            let kept: Vec<&str> = text[start..end]
                .lines()
                .filter(|l| !keys.contains(&l.split('=').next().unwrap_or("").trim()))
                .collect();
            text = format!("{}{}\n{}", &text[..start], kept.join("\n"), &text[end..]);
        }
        text = match text.find(&header) {
            Some(i) => format!("{}{line}\n{}", &text[..i + header.len()], &text[i + header.len()..]),
            None => format!("{text}\n{header}{line}\n"),
        };
    }
    let p = dir.join("sim.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// A `key=value` line of the test data's READY file (what `scripts/test-setup.sh` set up).
pub fn testdata_value(key: &str) -> String {
    let dir = std::env::var_os("STROKERD_TESTDATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/testdata"));
    let text = std::fs::read_to_string(dir.join("READY"))
        .expect("run scripts/test-setup.sh (the README's test command does)");
    text.lines().find_map(|l| l.strip_prefix(key)?.strip_prefix('=').map(str::to_string)).expect(key)
}

/// A fresh temp directory for one test.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("strokerd-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// One row of the record CSV.
#[derive(Debug, Clone)]
pub struct Row {
    pub cycle: u64,
    pub phase: String,
    /// The interlock's state name ("disarmed", "armed", "tripped").
    pub arm: String,
    pub trip_code: u16,
    pub tripped_now: bool,
    /// The gates failing this cycle (bit `code − 1` per trip reason).
    pub failing: u32,
    pub q: [f64; 8],
    pub v: [f64; 8],
    pub a: [f64; 8],
}

/// Parses the file `strokerd run --record` wrote.
pub fn read_rows(p: &Path) -> Vec<Row> {
    let text = std::fs::read_to_string(p).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (ci, cp, ct, cn, cq) = (col("cycle"), col("phase"), col("trip_code"), col("tripped_now"), col("q0"));
    let (cf, ca) = (col("failing"), col("arm"));
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let arr = |o: usize| std::array::from_fn(|k| f[cq + o + k].parse::<f64>().unwrap());
            Row {
                cycle: f[ci].parse().unwrap(),
                phase: f[cp].to_string(),
                arm: f[ca].to_string(),
                trip_code: f[ct].parse().unwrap(),
                tripped_now: f[cn] == "1",
                failing: f[cf].parse().unwrap(),
                q: arr(0),
                v: arr(8),
                a: arr(16),
            }
        })
        .collect()
}

/// The shipped motion limits (config/strokerd.toml's [motion] = the defaults).
pub fn limits() -> strokerd::motion::JointLimits {
    strokerd::motion::JointLimits::default()
}

/// The record has every cycle from 0, in order: no check below can skip a gap (the record
/// queues drop their oldest entries when full, which would hide a jump in the stream).
pub fn assert_contiguous(rows: &[Row]) {
    assert!(!rows.is_empty(), "an empty record");
    assert_eq!(rows[0].cycle, 0, "the record starts at cycle 0");
    let gaps: Vec<(u64, u64)> =
        rows.windows(2).filter(|w| w[1].cycle != w[0].cycle + 1).map(|w| (w[0].cycle, w[1].cycle)).collect();
    assert!(gaps.is_empty(), "{} gaps in the record (after, next): {gaps:?}", gaps.len());
}

/// Every row within the velocity, acceleration and finite-difference jerk limits, on a
/// contiguous record ([`assert_contiguous`]).
pub fn assert_within_limits(rows: &[Row], dt: f64) {
    assert_contiguous(rows);
    let l = limits();
    for w in rows.windows(2) {
        let (p, r) = (&w[0], &w[1]);
        for k in 0..8 {
            assert!(
                r.v[k].abs() <= l.velocity[k] * (1.0 + 1e-6) + 1e-9,
                "cycle {} joint {k} v {}",
                r.cycle,
                r.v[k]
            );
            assert!(r.a[k].abs() <= l.acceleration[k] * (1.0 + 1e-6) + 1e-9, "cycle {} joint {k} a", r.cycle);
            let j = (r.a[k] - p.a[k]) / dt;
            assert!(j.abs() <= l.jerk[k] * (1.0 + 1e-6) + 1e-6, "cycle {} joint {k} jerk {j}", r.cycle);
        }
    }
}

/// Some joint of `r` moving faster than 1 mm/s (or mrad/s).
pub fn moving(r: &Row) -> bool {
    r.v.iter().any(|v| v.abs() > 1e-3)
}

fn state_of(r: &Row) -> strokerd::motion::MotionState {
    strokerd::motion::MotionState { position: r.q, velocity: r.v, acceleration: r.a }
}

fn at_rest(r: &Row) -> bool {
    r.v.iter().chain(&r.a).all(|x| x.abs() <= 1e-9)
}

/// The stream brakes from row `trip` on, as `daemon/src/control/tests/brake.rs` defines it:
/// every row from `trip` until rest is the time-optimal jerk-limited stop's next sample from
/// the row before (`strokerd::motion::fallback_stop`, within 1e-6), so the trip's own row
/// already brakes as hard as the jerk limit lets the acceleration turn; no joint's speed ever
/// exceeds |v₀| + max(a₀·sign v₀, 0)²/(2j) of the row before the trip, nor grows once its
/// acceleration no longer speeds it up (a swing back past zero at most a₀²/(2j)). Returns the
/// index of the first row at rest (velocity and acceleration zero to 1e-9). Needs a contiguous
/// record.
pub fn assert_stops_from(rows: &[Row], trip: usize, dt: f64) -> usize {
    assert_contiguous(rows);
    assert!(trip >= 1, "no row before the trip");
    let l = limits();
    let rest = (trip..rows.len()).find(|&i| at_rest(&rows[i])).expect("comes to rest");
    for i in trip..=rest {
        let want = strokerd::motion::fallback_stop::step(&state_of(&rows[i - 1]), &l, dt);
        let got = state_of(&rows[i]);
        for k in 0..8 {
            assert!(
                strokerd::motion::fallback_stop::joint_deviation(&got, &want, k) <= 1e-6,
                "cycle {} joint {k}: recorded {got:?}, the time-optimal stop {want:?}",
                rows[i].cycle
            );
        }
    }
    let start = &rows[trip - 1];
    for k in 0..8 {
        let (v0, a0, j) = (start.v[k], start.a[k], l.jerk[k]);
        let sign = if v0 != 0.0 { v0.signum() } else { -a0.signum() };
        let speeding = (a0 * sign).max(0.0);
        let envelope = v0.abs() + speeding * speeding / (2.0 * j);
        let swing = if a0 * sign < 0.0 { a0 * a0 / (2.0 * j) } else { 0.0 };
        let mut turned = a0 * sign <= 0.0;
        for i in trip..=rest {
            let (v, pv) = (rows[i].v[k], rows[i - 1].v[k]);
            let cycle = rows[i].cycle;
            if v * sign >= 0.0 {
                assert!(v.abs() <= envelope + 1e-9, "cycle {cycle} joint {k}: speed {v} above {envelope}");
                if turned && pv * sign >= 0.0 {
                    assert!(v.abs() <= pv.abs() + 1e-9, "cycle {cycle} joint {k}: speed grew {pv} → {v}");
                }
            } else {
                assert!(v.abs() <= swing + 1e-9, "cycle {cycle} joint {k}: reversed to {v}");
            }
            turned |= rows[i].a[k] * sign <= 0.0;
        }
    }
    rest
}

/// From row `trip` to the end the trip stays latched with its code, the interlock tripped, and
/// the phase stopping or holding; from row `rest` on the command never moves.
pub fn assert_latched(rows: &[Row], trip: usize, rest: usize) {
    let code = rows[trip].trip_code;
    for r in &rows[trip..] {
        assert_eq!((r.trip_code, r.arm.as_str()), (code, "tripped"), "latched at cycle {}: {r:?}", r.cycle);
        assert!(r.phase == "stopping" || r.phase == "hold", "cycle {}: phase {}", r.cycle, r.phase);
    }
    let q = rows[rest].q;
    for r in &rows[rest..] {
        let moved = r.q.iter().zip(q).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(moved <= 1e-12 && at_rest(r), "moved {moved} while latched at cycle {}", r.cycle);
    }
}

/// The trip row already brakes: each moving joint's acceleration opposes its velocity or turns
/// towards it; no joint's speed leaves |v| + a²/(2j) afterwards. (The weaker check of the
/// hardware-backend tests; [`assert_stops_from`] is the exact one.)
pub fn assert_brakes_from(rows: &[Row], trip: usize, dt: f64) {
    let l = limits();
    let (before, first) = (&rows[trip - 1], &rows[trip]);
    for k in 0..8 {
        let v = before.v[k];
        if v.abs() < 1e-4 {
            continue;
        }
        let jerk = (first.a[k] - before.a[k]) / dt;
        assert!(
            first.a[k] * v.signum() < 0.0 || jerk * v.signum() < 0.0,
            "joint {k}: v {v}, a {}, jerk {jerk} in the trip's cycle",
            first.a[k]
        );
        let a = before.a[k].abs();
        let peak = rows[trip..].iter().map(|r| r.v[k].abs()).fold(0.0, f64::max);
        assert!(peak <= v.abs() + a * a / (2.0 * l.jerk[k]) + 1e-9, "joint {k}: {v} → {peak}");
    }
}

/// `strokectl --socket S ARGS…`: whether it succeeded, and what it printed.
pub fn ctl(socket: &Path, args: &[&str]) -> (bool, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_strokectl"))
        .arg("--socket")
        .arg(socket)
        .args(args)
        .output();
    match out {
        Ok(o) => (o.status.success(), String::from_utf8_lossy(&o.stdout).to_string()),
        Err(_) => (false, String::new()),
    }
}

/// The daemon's `status` (strokectl --json status), or Null while it does not answer.
pub fn daemon_status(socket: &Path) -> serde_json::Value {
    let (ok, out) = ctl(socket, &["--json", "status"]);
    if ok { serde_json::from_str(&out).unwrap_or(serde_json::Value::Null) } else { serde_json::Value::Null }
}

/// Polls `f` every 50 ms until it returns Some, for at most `secs` (a hang guard only: how long
/// it took is never asserted).
pub fn poll_until<T>(secs: f64, mut f: impl FnMut() -> Option<T>) -> Option<T> {
    let t0 = std::time::Instant::now();
    while t0.elapsed().as_secs_f64() < secs {
        if let Some(x) = f() {
            return Some(x);
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    None
}

/// The deadline budget of the test runs ([`sim_config`] gives it to every run): widened from 5
/// misses in 100 cycles to 100 in 1000 (the most the config's ceiling, a tenth of the window,
/// allows), so that only the fault a test injects stops the robot on this shared machine (a
/// stall of k periods counts k misses; runs here have tripped on 11 in a retreat and in a
/// descent at load averages of 5 to 13).
pub const LOADED_MACHINE: (&str, &str) =
    ("interlock", "deadline_window = 1000\ndeadline_overrun_budget = 100");

/// The daemon under test; killed if the test fails before it exits.
struct Daemon(Option<std::process::Child>);

impl Drop for Daemon {
    fn drop(&mut self) {
        if let Some(c) = self.0.as_mut() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// What an outage run left: exit code, summary, the recorded stream, the daemon's log.
pub struct OutageRun {
    pub code: Option<i32>,
    pub summary: serde_json::Value,
    pub rows: Vec<Row>,
    pub log: String,
}

/// `strokerd run --config cfg` (telemetry socket `dir/telemetry.sock`, as [`sim_config`] sets
/// it) with an outage: `outage(telemetry)` injects it (or waits for the one the config
/// scripts) and returns once it is over. The stop must then have latched (interlock tripped),
/// and the operator re-arms as soon as the interlock allows it and starts the stroke again.
pub fn outage_then_rearm(dir: &Path, cfg: &Path, outage: impl FnOnce(&Path)) -> OutageRun {
    let telemetry = dir.join("telemetry.sock");
    let (csv, log) = (dir.join("rec.csv"), dir.join("strokerd.log"));
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_strokerd"))
        .args([
            "run",
            "--config",
            cfg.to_str().unwrap(),
            "--max-seconds",
            "55",
            "--record",
            csv.to_str().unwrap(),
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::fs::File::create(&log).unwrap())
        .spawn()
        .unwrap();
    let mut daemon = Daemon(Some(child));
    let text = |p: &Path| std::fs::read_to_string(p).unwrap_or_default();
    outage(&telemetry);
    let during = daemon_status(&telemetry);
    println!("after the outage: {during}");
    assert_eq!(during["interlock"], "tripped", "the outage tripped the interlock: {during}\n{}", text(&log));
    let armed = poll_until(30.0, || ctl(&telemetry, &["arm"]).0.then_some(()));
    let after = daemon_status(&telemetry);
    println!("re-armed: {after}");
    assert!(armed.is_some(), "re-arm never accepted after the outage: {after}\n{}", text(&log));
    // Accepted = nothing failing for the interlock's healthy streak, the fitness gate included.
    assert_eq!(after["failing"], serde_json::json!([]), "tracking recovered: {after}");
    assert!(ctl(&telemetry, &["start"]).0, "start refused after the re-arm");
    let out = daemon.0.take().unwrap().wait_with_output().unwrap();
    let log = text(&log);
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{e}: {}\n{log}", String::from_utf8_lossy(&out.stdout)));
    println!("summary: {summary}");
    OutageRun { code: out.status.code(), summary, rows: read_rows(&csv), log }
}

/// The outage run stopped once during the approach (`trip_codes`), braked, held, and after the
/// re-arm a whole stroke followed the back within the limits.
pub fn assert_recovered_stroke(r: &OutageRun, trip_codes: &[u16], dt: f64) {
    assert_eq!(r.code, Some(0), "the restarted stroke completes: {}\n{}", r.summary, r.log);
    let rows = &r.rows;
    let trip = rows.iter().position(|r| r.tripped_now).expect("the interlock tripped");
    assert!(
        trip_codes.contains(&rows[trip].trip_code),
        "trip {:?}, expected one of {trip_codes:?}",
        rows[trip]
    );
    assert!(rows[..trip].iter().any(|r| r.phase == "approach"), "the outage came during the approach");
    assert!(!rows[..trip].iter().any(|r| r.phase == "descend"), "… before the descent");
    // The stop (up to the hold), not the restarted stroke after it, brakes.
    let hold = trip + rows[trip..].iter().position(|r| r.phase == "hold").expect("held after the trip");
    assert_brakes_from(&rows[..=hold], trip, dt);
    assert!(rows[hold..].iter().any(|r| r.phase == "follow"), "the ball followed the back after re-arming");
    assert_within_limits(rows, dt);
    assert_eq!(
        r.summary["trips"].as_array().unwrap().len(),
        1,
        "one trip, then a clean stroke: {}",
        r.summary
    );
}
