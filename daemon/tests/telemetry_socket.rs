//! The telemetry socket end to end: a real server on a temporary socket, synthetic cycle records,
//! a fake control thread answering commands, and real clients (including the strokectl binary).
//!
//! No timed assertions: every wait is for a behaviour (a reply, a counter), with a generous
//! timeout only so that a bug cannot hang the test run.

use crossbeam::queue::ArrayQueue;
use serde_json::{Value, json};
use std::io::{BufRead, BufReader, Read, Write};
use std::os::unix::net::UnixStream;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use strokerd::telemetry::record::{
    ArmState, CommandReply, CommandRequest, CycleRecord, FrameRecord, OperatorCommand, Phase, RtStatus,
    TripRecord,
};
use strokerd::telemetry::server::STOP_SLOTS;
use strokerd::telemetry::{TelemetryConfig, TelemetryServer};

#[global_allocator]
static GLOBAL: alloc_counter::Counting = alloc_counter::Counting;

/// Only to keep a broken server from hanging the run; never a pass/fail criterion.
const HANG_GUARD: Duration = Duration::from_secs(60);

static NEXT: AtomicUsize = AtomicUsize::new(0);

fn socket_path() -> PathBuf {
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    std::env::temp_dir().join(format!("strokerd-tel-{}-{n}.sock", std::process::id()))
}

fn own_uid() -> u32 {
    // The test's own uid, as the kernel reports it for a socket pair (no unsafe needed).
    let (a, _b) = UnixStream::pair().unwrap();
    strokerd::telemetry::peercred::peer_cred(&a).unwrap().uid
}

const RT: RtStatus = RtStatus {
    memory_locked: true,
    control_fifo: false,
    tracker_fifo: true,
    capture_fifo: false,
    affinity_applied: true,
};

fn live_rt() -> Arc<strokerd::telemetry::rt_status::LiveRtStatus> {
    Arc::new(strokerd::telemetry::rt_status::LiveRtStatus::fixed(RT))
}

/// A running server, a fake control thread, and the queues between them and the test.
struct Harness {
    path: PathBuf,
    records: Arc<ArrayQueue<CycleRecord>>,
    forwarded: Arc<Mutex<Vec<OperatorCommand>>>,
    stop: Arc<AtomicBool>,
    server: Option<JoinHandle<TelemetryServer>>,
    control: Option<JoinHandle<()>>,
}

impl Harness {
    /// `answer`: whether the fake control thread answers commands at all.
    fn start(tweak: impl FnOnce(&mut TelemetryConfig), answer: bool) -> Self {
        let path = socket_path();
        let mut cfg = TelemetryConfig { socket_path: path.clone(), ..TelemetryConfig::default() };
        tweak(&mut cfg);
        let records = Arc::new(ArrayQueue::new(4096));
        let commands = Arc::new(ArrayQueue::<CommandRequest>::new(16));
        let replies = Arc::new(ArrayQueue::<CommandReply>::new(16));
        let mut server =
            TelemetryServer::new(&cfg, live_rt(), records.clone(), commands.clone(), replies.clone())
                .unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let forwarded = Arc::new(Mutex::new(Vec::new()));
        let s = stop.clone();
        let server = std::thread::spawn(move || {
            server.run(&s).unwrap();
            server
        });
        let (s, log) = (stop.clone(), forwarded.clone());
        let control = std::thread::spawn(move || {
            while !s.load(Ordering::Acquire) {
                match commands.pop() {
                    Some(req) if answer => {
                        log.lock().unwrap().push(req.command);
                        // Start is refused (as a control thread does when not armed and idle).
                        let reply = match req.command {
                            OperatorCommand::Start => {
                                CommandReply { id: req.id, ok: false, code: 7, message: "not idle" }
                            }
                            _ => CommandReply { id: req.id, ok: true, code: 0, message: "accepted" },
                        };
                        let _ = replies.push(reply);
                    }
                    Some(req) => log.lock().unwrap().push(req.command),
                    None => std::thread::sleep(Duration::from_millis(1)),
                }
            }
        });
        Harness { path, records, forwarded, stop, server: Some(server), control: Some(control) }
    }

    fn connect(&self) -> Client {
        Client::connect(&self.path)
    }

    fn push(&self, r: CycleRecord) {
        let t0 = Instant::now();
        let mut r = r;
        while let Err(back) = self.records.push(r) {
            assert!(t0.elapsed() < HANG_GUARD, "records queue never drained");
            r = back;
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    fn forwarded(&self) -> Vec<OperatorCommand> {
        self.forwarded.lock().unwrap().clone()
    }

    /// Stops both threads and returns the server (dropping it removes the socket).
    fn finish(mut self) -> TelemetryServer {
        self.stop.store(true, Ordering::Release);
        let _ = self.control.take().map(|h| h.join());
        self.server.take().unwrap().join().unwrap()
    }
}

impl Drop for Harness {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
        let _ = self.control.take().map(|h| h.join());
        let _ = self.server.take().map(|h| h.join());
    }
}

struct Client {
    reader: BufReader<UnixStream>,
}

impl Client {
    fn connect(path: &PathBuf) -> Self {
        let s = UnixStream::connect(path).unwrap();
        s.set_read_timeout(Some(HANG_GUARD)).unwrap();
        Client { reader: BufReader::new(s) }
    }

    fn send_raw(&mut self, bytes: &[u8]) {
        self.reader.get_mut().write_all(bytes).unwrap();
    }

    /// The next reply line, or None at EOF or on a connection error (reset, hang guard).
    fn line(&mut self) -> Option<Value> {
        let mut s = String::new();
        let n = self.reader.read_line(&mut s).ok()?;
        (n > 0).then(|| serde_json::from_str(&s).unwrap())
    }

    /// A request that may meet a closed connection: None then.
    fn try_request(&mut self, req: Value) -> Option<Value> {
        self.reader.get_mut().write_all(format!("{req}\n").as_bytes()).ok()?;
        self.line()
    }

    fn request(&mut self, req: Value) -> Value {
        self.send_raw(format!("{req}\n").as_bytes());
        self.line().expect("connection closed instead of a reply")
    }

    fn at_eof(&mut self) -> bool {
        let mut buf = [0u8; 64];
        matches!(self.reader.read(&mut buf), Ok(0) | Err(_))
    }
}

fn error_code(v: &Value) -> u64 {
    assert_eq!(v["ok"], json!(false), "{v}");
    v["error"]["code"].as_u64().unwrap()
}

fn close(got: &Value, want: f64) -> bool {
    got.as_f64().is_some_and(|g| (g - want).abs() <= want.abs() * 0.01 + 1e-9)
}

/// 200 cycles: idle then following, a frame every third cycle, tripped on fitness at the end.
fn synthetic(i: u64) -> CycleRecord {
    let mut r = CycleRecord {
        cycle: i,
        scheduled_ns: 1_000_000_000 + i * 10_000_000,
        wake_latency_ns: 10_000 + (i % 100) as i64 * 1000,
        compute_ns: 200_000,
        deadline_misses_total: i / 50,
        phase: if i < 100 { Phase::Idle } else { Phase::Follow },
        arm: if i < 100 { ArmState::Disarmed } else { ArmState::Armed },
        frames_captured_total: i / 3 + 1,
        frames_dropped_total: 2,
        s_m: 0.001 * i as f64,
        length_m: 0.4,
        ..Default::default()
    };
    if i.is_multiple_of(3) {
        let fitness = if i == 198 { 0.35 } else { 0.9 };
        r.frame = Some(FrameRecord {
            seq: i / 3,
            latency_ns: 30_000_000,
            extract_ns: 2_000_000,
            voxel_ns: 1_000_000,
            icp_ns: 5_000_000,
            fitness,
            ..Default::default()
        });
    }
    if i == 199 {
        r.arm = ArmState::Tripped;
        r.phase = Phase::Stopping;
        r.failing = 1; // fitness_low
        r.trip = TripRecord { reason_code: 1, value: 0.35, limit: 0.4, cycle: 199, seq: 66 };
        r.tripped_now = true;
    }
    r
}

#[test]
fn status_and_stats_match_the_records_pushed() {
    let h = Harness::start(|_| {}, true);
    for i in 0..200 {
        h.push(synthetic(i));
    }
    let mut c = h.connect();
    let s = c.request(json!({"cmd": "status", "id": 42}));
    assert_eq!(s["ok"], json!(true), "{s}");
    assert_eq!(s["id"], json!(42));
    assert_eq!(s["type"], "status");
    assert_eq!(s["records"], json!(200));
    assert_eq!(s["cycle"], json!(199));
    assert_eq!(s["phase"], "stopping");
    assert_eq!(s["interlock"], "tripped");
    assert_eq!(s["failing"], json!(["fitness_low"]));
    assert_eq!(s["trip"]["reason"], "fitness_low");
    assert_eq!(s["trip"]["code"], json!(1));
    assert_eq!(s["trip"]["value"], json!(0.35));
    assert_eq!(s["trip"]["limit"], json!(0.4));
    assert_eq!(s["trip"]["cycle"], json!(199));
    assert_eq!(s["trip"]["seq"], json!(66));
    assert_eq!(s["trip_history"].as_array().unwrap().len(), 1);
    assert_eq!(
        s["rt"],
        json!({"memory_locked": true, "control_fifo": false, "tracker_fifo": true,
        "capture_fifo": false, "affinity_applied": true})
    );
    assert_eq!(s["version"], env!("CARGO_PKG_VERSION"));
    assert!(s["uptime_s"].as_f64().unwrap() >= 0.0);
    use std::os::unix::fs::PermissionsExt;
    assert_eq!(std::fs::metadata(&h.path).unwrap().permissions().mode() & 0o777, 0o666);

    let st = c.request(json!({"cmd": "stats"}));
    assert_eq!(st["ok"], json!(true), "{st}");
    let wake = &st["histograms_us"]["wake_latency"];
    assert_eq!(wake["count"], json!(200));
    // Each of 10..=109 µs twice: median is the 100th value, 59 µs; p99 the 198th, 108 µs.
    assert!(close(&wake["median"], 59.0), "{wake}");
    assert!(close(&wake["p99"], 108.0), "{wake}");
    assert!(close(&wake["max"], 109.0), "{wake}");
    assert!(close(&wake["min"], 10.0), "{wake}");
    assert!(close(&wake["mean"], 59.5), "{wake}");
    assert!(close(&st["histograms_us"]["compute"]["p999"], 200.0));
    let icp = &st["histograms_us"]["icp"];
    assert_eq!(icp["count"], json!(67));
    assert!(close(&icp["median"], 5000.0), "{icp}");
    assert!(close(&st["histograms_us"]["frame_latency"]["max"], 30_000.0));
    assert_eq!(st["deadline_misses"], json!(3));
    assert_eq!(st["frames"], json!({"captured": 67, "dropped": 2, "tracked": 67}));
    assert_eq!(st["fitness"]["min"], json!(0.35));
    assert_eq!(st["fitness"]["last"], json!(0.35));
    assert!(close(&st["fitness"]["mean"], (66.0 * 0.9 + 0.35) / 67.0));
    assert_eq!(st["phase_cycles"]["idle"], json!(100));
    assert_eq!(st["phase_cycles"]["follow"], json!(99));
    assert_eq!(st["phase_cycles"]["stopping"], json!(1));
    assert_eq!(st["records_missed"], json!(0));

    drop(c);
    let path = h.path.clone();
    let server = h.finish();
    let summary = server.summary();
    assert!(summary.contains("wake latency") && summary.contains("fitness_low"), "{summary}");
    assert_eq!(server.stats_snapshot_json()["records"], json!(200));
    drop(server);
    assert!(!path.exists(), "socket file left behind");
}

#[test]
fn bad_requests_get_their_codes_and_others_are_still_served() {
    let h = Harness::start(|c| c.max_request_bytes = 128, true);
    let mut a = h.connect();
    assert_eq!(error_code(&a.request(json!("not an object"))), 811);
    a.send_raw(b"{\"cmd\": \"status\"\n");
    assert_eq!(error_code(&a.line().unwrap()), 810);
    let r = a.request(json!({"cmd": "fly", "id": "x"}));
    assert_eq!(error_code(&r), 812);
    assert_eq!(r["id"], "x");
    assert!(r["error"]["message"].as_str().unwrap().contains("fly"));
    assert_eq!(error_code(&a.request(json!({"cmd": "subscribe", "hz": 1e6}))), 815);
    assert_eq!(error_code(&a.request(json!({"cmd": "subscribe", "hz": -1}))), 815);
    // Still connected and served after all that.
    assert_eq!(a.request(json!({"cmd": "status"}))["ok"], json!(true));

    let mut b = h.connect();
    let mut long = vec![b'x'; 300];
    long.push(b'\n');
    a.send_raw(&long);
    let r = a.line().unwrap();
    assert_eq!(error_code(&r), 813);
    assert_eq!(r["error"]["name"], "request_too_long");
    assert!(a.line().is_none(), "connection should close after an oversized line");
    assert_eq!(b.request(json!({"cmd": "stats"}))["ok"], json!(true));
}

#[test]
fn authorised_commands_are_forwarded_and_answered() {
    let h = Harness::start(|_| {}, true); // default: the daemon's own uid (ours) may command
    let mut c = h.connect();
    let r = c.request(json!({"cmd": "arm", "id": 1}));
    assert_eq!(r["ok"], json!(true), "{r}");
    assert_eq!(r["id"], json!(1));
    assert_eq!(r["type"], "arm");
    let r = c.request(json!({"cmd": "start", "id": 2}));
    assert_eq!(error_code(&r), 819);
    assert_eq!(r["error"]["control_code"], json!(7));
    assert_eq!(r["id"], json!(2));
    assert_eq!(c.request(json!({"cmd": "stop"}))["ok"], json!(true));
    assert_eq!(h.forwarded(), vec![OperatorCommand::Arm, OperatorCommand::Start, OperatorCommand::Stop]);
}

#[test]
fn unauthorised_arm_and_start_are_refused_and_not_forwarded_but_stop_works() {
    let other = own_uid().wrapping_add(1);
    let h = Harness::start(
        |c| {
            c.allow_daemon_uid = false;
            c.command_uids = vec![other];
        },
        true,
    );
    let mut c = h.connect();
    let r = c.request(json!({"cmd": "arm"}));
    assert_eq!(error_code(&r), 814);
    assert_eq!(r["error"]["name"], "not_authorised");
    assert_eq!(error_code(&c.request(json!({"cmd": "start"}))), 814);
    assert_eq!(c.request(json!({"cmd": "stop"}))["ok"], json!(true));
    // The stop's reply came back after the control thread logged it, so the log is complete.
    assert_eq!(h.forwarded(), vec![OperatorCommand::Stop]);
    let st = c.request(json!({"cmd": "stats"}));
    assert_eq!(st["server"]["commands_unauthorised"], json!(2));
    assert_eq!(st["server"]["commands_forwarded"], json!(1));
}

#[test]
fn a_command_the_control_thread_never_answers_times_out() {
    let h = Harness::start(|c| c.command_timeout_ms = 50, false);
    let mut c = h.connect();
    let mut other = h.connect();
    c.send_raw(b"{\"cmd\":\"stop\",\"id\":9}\n");
    // Meanwhile others are served.
    assert_eq!(other.request(json!({"cmd": "status"}))["ok"], json!(true));
    let r = c.line().unwrap();
    assert_eq!(error_code(&r), 816);
    assert_eq!(r["id"], json!(9));
    assert_eq!(h.forwarded(), vec![OperatorCommand::Stop]);
}

#[test]
fn beyond_max_clients_only_stop_is_served_and_the_reserve_is_bounded() {
    let h = Harness::start(|c| c.max_clients = 2, true);
    let mut a = h.connect();
    let mut b = h.connect();
    assert_eq!(a.request(json!({"cmd": "status"}))["ok"], json!(true));
    assert_eq!(b.request(json!({"cmd": "status"}))["ok"], json!(true));
    // A third connection lands in a reserved stop slot: anything but stop is refused and closed.
    let mut c = h.connect();
    assert_eq!(error_code(&c.request(json!({"cmd": "status"}))), 817);
    assert!(c.at_eof());
    // The reserve is bounded too: with every stop slot held, one more is told and closed.
    let held: Vec<Client> = (0..STOP_SLOTS).map(|_| h.connect()).collect();
    let t0 = Instant::now();
    loop {
        let mut d = h.connect();
        let r = d.line().unwrap();
        if error_code(&r) == 817 {
            assert!(d.at_eof());
            break;
        }
        // The server had not yet seen c go: its slot served d, which waited out its line bound.
        assert_eq!(error_code(&r), 820, "{r}");
        assert!(t0.elapsed() < HANG_GUARD, "the reserve never filled");
    }
    drop(held);
    assert!(a.request(json!({"cmd": "stats"}))["server"]["rejected_too_many"].as_u64().unwrap() >= 1);
    drop(b);
    // A slot is free again once the server has seen b go.
    let t0 = Instant::now();
    loop {
        let mut d = h.connect();
        if d.try_request(json!({"cmd": "status"})).is_some_and(|r| r["ok"] == json!(true)) {
            break;
        }
        assert!(t0.elapsed() < HANG_GUARD, "slot never freed");
    }
}

#[test]
fn idle_clients_holding_every_slot_cannot_lock_out_stop() {
    // Issue 24, hole 2: max_clients connections that send nothing made strokectl stop fail with
    // error 817 for as long as they stayed open.
    let h = Harness::start(|c| c.idle_timeout_s = 0.5, true);
    // A subscriber is not idle: it keeps its slot however long it sends nothing more.
    let mut sub = h.connect();
    assert_eq!(sub.request(json!({"cmd": "subscribe", "hz": 10}))["ok"], json!(true));
    let max = TelemetryConfig::default().max_clients;
    let mut squatters: Vec<Client> = (1..max).map(|_| h.connect()).collect();
    // Every slot is taken before the operator comes (the subscriber's replies say so).
    let t0 = Instant::now();
    while sub.request(json!({"cmd": "stats"}))["server"]["accepted"] != json!(max) {
        assert!(t0.elapsed() < HANG_GUARD, "the squatters were never accepted");
    }
    let bin = env!("CARGO_BIN_EXE_strokectl");
    let out = std::process::Command::new(bin).arg("--socket").arg(&h.path).arg("stop").output().unwrap();
    assert!(out.status.success(), "{out:?}");
    assert_eq!(h.forwarded(), vec![OperatorCommand::Stop]);
    // The squatters are told and closed once idle past the bound; the subscriber still streams.
    for s in &mut squatters {
        assert_eq!(error_code(&s.line().expect("an idle client is told why")), 820);
        assert!(s.at_eof());
    }
    h.push(synthetic(1));
    let t0 = Instant::now();
    loop {
        let r = sub.line().expect("the subscriber was dropped");
        if r["type"] == json!("sample") {
            break;
        }
        assert!(t0.elapsed() < HANG_GUARD, "no sample");
    }
    let stats = h.connect().request(json!({"cmd": "stats"}));
    assert_eq!(stats["server"]["dropped_idle"].as_u64(), Some(squatters.len() as u64), "{stats}");
}

#[test]
fn a_newline_flood_costs_the_server_no_memory() {
    // Issue 24, hole 3: 64 KiB of newlines made every line allocate a max_request_bytes + 1
    // buffer (RSS 106 -> 598 MB at max_request_bytes = 8192, locked by mlockall).
    let path = socket_path();
    let cfg =
        TelemetryConfig { socket_path: path.clone(), max_request_bytes: 8192, ..TelemetryConfig::default() };
    fn q<T>() -> Arc<ArrayQueue<T>> {
        Arc::new(ArrayQueue::new(16))
    }
    let mut server = TelemetryServer::new(&cfg, live_rt(), q(), q(), q()).unwrap();
    let mut c = Client::connect(&path);
    for _ in 0..5 {
        server.run_once(0).unwrap();
    }
    assert_eq!(server.counters().accepted, 1);
    let flood = vec![b'\n'; 64 * 1024];
    let mut allocs = 0;
    for _ in 0..4 {
        c.send_raw(&flood);
        let ((), n) = alloc_counter::count_in(|| {
            for _ in 0..20 {
                server.run_once(0).unwrap();
            }
        });
        allocs += n;
    }
    assert_eq!(allocs, 0, "the server allocated while reading 256 KiB of empty lines");
    // The connection is still served afterwards.
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let t = std::thread::spawn(move || server.run(&s).unwrap());
    assert_eq!(c.request(json!({"cmd": "status"}))["ok"], json!(true));
    stop.store(true, Ordering::Release);
    t.join().unwrap();
}

#[test]
fn subscribers_get_decimated_samples() {
    let h = Harness::start(|_| {}, true);
    let mut c = h.connect();
    let r = c.request(json!({"cmd": "subscribe", "hz": 50, "id": "s"}));
    assert_eq!(r["ok"], json!(true), "{r}");
    assert_eq!(r["type"], "subscribe");
    for i in 0..10 {
        h.push(synthetic(i)); // 100 Hz records: every other one at 50 Hz
    }
    let mut cycles = Vec::new();
    while cycles.len() < 5 {
        let s = c.line().unwrap();
        assert_eq!(s["type"], "sample", "{s}");
        cycles.push(s["cycle"].as_u64().unwrap());
        if s["cycle"] == json!(0) {
            assert_eq!(s["phase"], "idle");
            assert_eq!(s["arm"], "disarmed");
            assert_eq!(s["fitness"], json!(0.9));
            assert_eq!(s["length_m"], json!(0.4));
            assert_eq!(s["q_cmd"].as_array().unwrap().len(), 8);
            assert_eq!(s["v_cmd"].as_array().unwrap().len(), 8);
            for k in ["t_s", "s_m", "contact_force_n", "tracking_error_m"] {
                assert!(s[k].is_number(), "{k} in {s}");
            }
        }
    }
    assert_eq!(cycles, vec![0, 2, 4, 6, 8]);
    assert_eq!(c.request(json!({"cmd": "unsubscribe"}))["type"], "unsubscribe");
}

#[test]
fn a_subscriber_that_never_reads_is_dropped_and_others_are_served() {
    let h = Harness::start(|c| c.max_pending_output_bytes = 4096, true);
    let mut slow = h.connect();
    slow.send_raw(b"{\"cmd\":\"subscribe\",\"hz\":100}\n");
    let mut watcher = h.connect();
    let t0 = Instant::now();
    let mut i = 0;
    loop {
        for _ in 0..500 {
            let mut r = synthetic(i % 150); // no trip
            r.cycle = i;
            r.scheduled_ns = 1_000_000_000 + i * 10_000_000;
            h.push(r);
            i += 1;
        }
        let st = watcher.request(json!({"cmd": "stats"}));
        if st["server"]["dropped_slow"] == json!(1) {
            break;
        }
        assert!(t0.elapsed() < HANG_GUARD, "slow subscriber never dropped after {i} records");
    }
    assert_eq!(watcher.request(json!({"cmd": "status"}))["ok"], json!(true));
    let mut fresh = h.connect();
    assert_eq!(fresh.request(json!({"cmd": "status"}))["ok"], json!(true));
    // The slow one was cut off: after whatever was already in flight, its stream ends.
    let mut sink = Vec::new();
    let _ = slow.reader.read_to_end(&mut sink);
}

#[test]
fn strokectl_prints_status_and_fails_cleanly_without_a_socket() {
    let h = Harness::start(|_| {}, true);
    for i in 0..200 {
        h.push(synthetic(i));
    }
    let bin = env!("CARGO_BIN_EXE_strokectl");
    let out = std::process::Command::new(bin).arg("--socket").arg(&h.path).arg("status").output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{out:?}");
    assert!(
        stdout.contains("stopping") && stdout.contains("tripped") && stdout.contains("fitness_low"),
        "{stdout}"
    );

    let out = std::process::Command::new(bin)
        .args(["--json", "--socket"])
        .arg(&h.path)
        .arg("stats")
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["histograms_us"]["wake_latency"]["count"], json!(200));

    let out = std::process::Command::new(bin).arg("--socket").arg(&h.path).arg("stats").output().unwrap();
    assert!(out.status.success() && String::from_utf8_lossy(&out.stdout).contains("wake_latency"), "{out:?}");

    let missing = socket_path();
    let out = std::process::Command::new(bin).arg("--socket").arg(&missing).arg("status").output().unwrap();
    assert!(!out.status.success());
    assert_eq!(out.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot connect"), "{out:?}");
}

#[test]
fn strokectl_exits_nonzero_on_an_error_reply() {
    let h = Harness::start(|c| c.allow_daemon_uid = false, true);
    let bin = env!("CARGO_BIN_EXE_strokectl");
    let out = std::process::Command::new(bin).arg("--socket").arg(&h.path).arg("arm").output().unwrap();
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    assert!(String::from_utf8_lossy(&out.stderr).contains("not_authorised"), "{out:?}");
    assert!(h.forwarded().is_empty());
}

#[test]
fn setup_errors_are_clear() {
    fn q<T>() -> Arc<ArrayQueue<T>> {
        Arc::new(ArrayQueue::new(4))
    }
    let cfg = |p: PathBuf| TelemetryConfig { socket_path: p, ..TelemetryConfig::default() };
    let new = |p: PathBuf| TelemetryServer::new(&cfg(p), live_rt(), q(), q(), q()).err().map(|e| e.code());
    assert_eq!(new(PathBuf::from("/nonexistent-dir-strokerd/t.sock")), Some(800));
    let file = socket_path();
    std::fs::write(&file, b"precious").unwrap();
    assert_eq!(new(file.clone()), Some(801));
    assert_eq!(std::fs::read(&file).unwrap(), b"precious");
    std::fs::remove_file(&file).unwrap();
    // A live server's socket is not stolen; a stale one is replaced.
    let h = Harness::start(|_| {}, true);
    assert_eq!(new(h.path.clone()), Some(802));
    let stale = socket_path();
    drop(std::os::unix::net::UnixListener::bind(&stale).unwrap());
    assert!(stale.exists());
    let s = TelemetryServer::new(&cfg(stale.clone()), live_rt(), q(), q(), q()).unwrap();
    drop(s);
    assert!(!stale.exists());
}

#[test]
fn strokectl_watch_streams_samples() {
    let h = Harness::start(|_| {}, true);
    let bin = env!("CARGO_BIN_EXE_strokectl");
    let mut child = std::process::Command::new(bin)
        .args(["--json", "--socket"])
        .arg(&h.path)
        .args(["watch", "--hz", "100"])
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut out = BufReader::new(child.stdout.take().unwrap());
    let mut first = String::new();
    out.read_line(&mut first).unwrap();
    let ack: Value = serde_json::from_str(&first).unwrap();
    assert_eq!(ack["type"], "subscribe", "{ack}");
    for i in 0..5 {
        h.push(synthetic(i));
    }
    let mut line = String::new();
    out.read_line(&mut line).unwrap();
    let sample: Value = serde_json::from_str(&line).unwrap();
    assert_eq!(sample["type"], "sample", "{sample}");
    assert_eq!(sample["cycle"], json!(0));
    let _ = child.kill();
    let _ = child.wait();
}

#[test]
fn ingesting_records_allocates_nothing_after_construction() {
    let mut stats = strokerd::telemetry::stats::Stats::new();
    let mut h = strokerd::telemetry::histogram::LatencyHistogram::new();
    let records: Vec<CycleRecord> = (0..5000).map(synthetic).collect();
    let before = alloc_counter::this_thread();
    for r in &records {
        stats.ingest(r);
        h.record(r.compute_ns);
        h.record_signed(r.wake_latency_ns);
    }
    assert_eq!(alloc_counter::this_thread() - before, 0);
    assert_eq!(stats.records, 5000);
}
