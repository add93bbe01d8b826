//! `strokerd run`: the daemon. Builds the model from the first frame, then runs the capture,
//! tracker, control and telemetry threads until the stroke is done (or, as a service, until
//! stopped), and always ends through the jerk-limited stop.
//!
//! Start-up allocates (model, tracker, pools, queues); after `READY=1` the capture, tracker and
//! control threads do not.

pub mod backends;
pub mod control_loop;
pub mod model_init;
pub mod record_csv;
pub mod sim_setup;
pub mod stack;
pub mod stack_cache;
pub mod summary;

use crate::camera::FrameSlot;
use crate::config::Config;
use crate::pipeline::recovery::Recovery;
use crate::pipeline::track::{TrackerCounters, TrackerLinks, run_tracker};
use crate::pipeline::{FramePool, capture::run_capture};
use crate::rt::watchdog::{ControlHealth, Watchdog};
use crate::rt::{Notifier, Role, apply_process, apply_thread, now_ns, watchdog_interval};
use crate::telemetry::TelemetryServer;
use crate::telemetry::record::{CommandReply, CommandRequest, CycleRecord, RtStatus};
use crate::telemetry::rt_status::{LiveRtStatus, RtThread};
use control_loop::{ControlLinks, LoopExit, LoopParams, run_control};
use crossbeam::queue::ArrayQueue;
use record_csv::RecordCsv;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
pub use summary::RunSummary;

/// Capacity of the control → telemetry record queue: 10 s at 100 Hz before the oldest drop.
pub const RECORD_QUEUE: usize = 1024;

/// Allocations made so far by the calling thread (a test's counting allocator provides it).
pub type AllocProbe = fn() -> usize;

/// How `run` behaves.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Keep running after a stroke (the service). Default: exit after one stroke.
    pub continuous: bool,
    /// Stop (jerk-limited) and exit after this many seconds.
    pub max_seconds: Option<f64>,
    /// Write every control cycle's record as a CSV line here (the command stream, for tests
    /// and offline analysis; written by the main thread, not the control thread).
    pub record_csv: Option<std::path::PathBuf>,
    /// Counts the control and tracker threads' allocations after warm-up (reported in the
    /// summary), when a counting allocator is installed.
    pub alloc_probe: Option<AllocProbe>,
}

/// Why `run` could not start. Codes in the 1200 block.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The simulated backends rejected the config.
    #[error("simulator: {0}")]
    Sim(rt_core::Error),
    /// The model could not be built from the first frame.
    #[error(transparent)]
    Model(#[from] model_init::ModelInitError),
    /// The tracker rejected its config or the model (a capacity error says what it likely
    /// means and which file keys change it).
    #[error("tracker: {}", crate::capacity_hints::explained(.0))]
    Tracker(rt_core::Error),
    /// The controller could not be built.
    #[error(transparent)]
    Control(#[from] crate::control::ControlError),
    /// Real-time setup failed and `rt.require` is set, or a signal handler could not be installed.
    #[error("real-time setup: {0}")]
    Rt(#[from] crate::rt::RtError),
    /// A thread could not be started.
    #[error("cannot start the {0} thread: {1}")]
    Thread(&'static str, std::io::Error),
    /// The telemetry socket could not be served.
    #[error("telemetry: {0}")]
    Telemetry(#[from] crate::telemetry::TelemetryError),
    /// A camera or robot backend could not be started (the message names which and why).
    #[error("backend: {0}")]
    Backend(String),
    /// The record file could not be written.
    #[error("record file {0}: {1}")]
    Record(std::path::PathBuf, std::io::Error),
    /// A thread panicked (a bug): the robot was left to its controllers' own timeout.
    #[error("the {0} thread panicked")]
    Panicked(&'static str),
}

impl RunError {
    /// Stable numeric code.
    pub fn code(&self) -> u16 {
        match self {
            RunError::Sim(_) => 1200,
            // The segmenter's own code says which (610-612): nothing looked like a back.
            RunError::Model(model_init::ModelInitError::NoBack(e)) => e.code(),
            RunError::Model(_) => 1201,
            RunError::Tracker(_) => 1202,
            RunError::Control(_) => 1203,
            RunError::Rt(_) => 1204,
            RunError::Thread(..) => 1205,
            RunError::Panicked(_) => 1206,
            RunError::Telemetry(e) => e.code(),
            RunError::Record(..) => 1207,
            RunError::Backend(_) => 1208,
        }
    }
}

/// Runs the daemon on the backends `[camera]` and `[robot]` name (the simulator by default).
pub fn run(cfg: &Config, opts: &RunOptions) -> Result<RunSummary, RunError> {
    let shutdown = crate::rt::signals::install()?;
    let notifier = Arc::new(Notifier::from_env());
    let process_rt = apply_process(&cfg.rt)?;
    let mut rt_status = RtStatus { memory_locked: process_rt.memory_locked, ..RtStatus::default() };
    let live_rt = Arc::new(LiveRtStatus::new(process_rt.memory_locked));
    if let Some(e) = &process_rt.memory_error {
        eprintln!("strokerd: warning: memory not locked ({e}); running without mlockall");
    }

    let backends::Backends { mut camera, mut robot, start, world_from_cam0, world, capture_rt } =
        backends::build(cfg)?;
    let intr = camera.intrinsics();
    let mut slot = FrameSlot::new(intr.width, intr.height);
    let start = stack::StartPose { joints: start, world_from_cam0, world: world.as_ref(), cache: None };
    let stack = stack::build_stack(cfg, camera.as_mut(), &start, &mut slot)?;
    camera.startup_done();
    let disabled_terms = stack.tracker.disabled_terms().to_vec();
    let stack::Stack {
        init,
        mut tracker,
        mut controller,
        truth,
        stroke_length_m: stroke_length,
        self_filter,
        ..
    } = stack;
    let c = &cfg.control;

    let pool = Arc::new(FramePool::new(c.control.frame_pool, intr.width, intr.height));
    pool.last_frame_ns.store(init.t_capture_ns, Ordering::Release);
    let samples = Arc::new(ArrayQueue::new(4));
    let camera_poses = Arc::new(ArrayQueue::new(64));
    let records = Arc::new(ArrayQueue::<CycleRecord>::new(RECORD_QUEUE));
    let commands = Arc::new(ArrayQueue::<CommandRequest>::new(16));
    let replies = Arc::new(ArrayQueue::<CommandReply>::new(16));
    let health = Arc::new(ControlHealth::new());
    let stop = Arc::new(AtomicBool::new(false));
    let counters = Arc::new(TrackerCounters::default());
    let rt_cfg = cfg.rt;

    let mut server = TelemetryServer::new(
        &cfg.telemetry,
        live_rt.clone(),
        records.clone(),
        commands.clone(),
        replies.clone(),
    )?;
    server.set_disabled_terms(&disabled_terms);
    let mut csv = match &opts.record_csv {
        Some(p) => Some(RecordCsv::create(p).map_err(|e| RunError::Record(p.clone(), e))?),
        None => None,
    };
    let probe = opts.alloc_probe;
    let spawn = |name: &'static str| std::thread::Builder::new().name(name.into());
    let capture = {
        let (pool, stop, live_rt) = (pool.clone(), stop.clone(), live_rt.clone());
        spawn("capture")
            .spawn(move || {
                // The simulated camera's capture thread renders the scene: that is the
                // simulator's cost, not the daemon's, and at SCHED_FIFO it would starve the
                // tracker (and hit the kernel's RT throttling). A real camera's capture thread,
                // which mostly waits for the device, gets its priority.
                let rt: Result<crate::rt::ThreadRt, crate::rt::RtError> =
                    if capture_rt { apply_thread(Role::Capture, &rt_cfg) } else { Ok(Default::default()) };
                publish(&live_rt, RtThread::Capture, &rt);
                (run_capture(camera.as_mut(), &pool, &stop), rt)
            })
            .map_err(|e| RunError::Thread("capture", e))?
    };
    let tracking = {
        let (pool, stop, samples, counters) = (pool.clone(), stop.clone(), samples.clone(), counters.clone());
        let poses = camera_poses.clone();
        let mut recovery = Recovery::for_config(cfg);
        let live_rt = live_rt.clone();
        spawn("tracker")
            .spawn(move || {
                let rt = apply_thread(Role::Tracker, &rt_cfg);
                publish(&live_rt, RtThread::Tracker, &rt);
                let links = TrackerLinks {
                    pool: &pool,
                    out: &samples,
                    camera_poses: &poses,
                    stop: &stop,
                    counters: &counters,
                };
                run_tracker(&mut tracker, &links, self_filter.as_ref(), &mut recovery, probe);
                rt
            })
            .map_err(|e| RunError::Thread("tracker", e))?
    };
    let limits = cfg.motion;
    let trip_exit_s = (c.control.trip_exit_s > 0.0).then_some(c.control.trip_exit_s);
    let exit = LoopExit { continuous: opts.continuous, max_seconds: opts.max_seconds, trip_exit_s };
    let (period, cam_timeout) = (c.period_ns(), c.control.camera_timeout_s);
    let control = {
        let (pool, samples, records, commands, replies, health) = (
            pool.clone(),
            samples.clone(),
            records.clone(),
            commands.clone(),
            replies.clone(),
            health.clone(),
        );
        let poses = camera_poses.clone();
        let live_rt = live_rt.clone();
        spawn("control")
            .spawn(move || {
                let rt = apply_thread(Role::Control, &rt_cfg);
                publish(&live_rt, RtThread::Control, &rt);
                let links = ControlLinks {
                    samples: &samples,
                    pool: &pool,
                    records: &records,
                    commands: &commands,
                    replies: &replies,
                    shutdown,
                    health: &health,
                    camera_poses: &poses,
                };
                let params = LoopParams {
                    period_ns: period,
                    camera_timeout_s: cam_timeout,
                    limits,
                    exit,
                    alloc_probe: probe,
                };
                let stats = run_control(&mut controller, robot.as_mut(), &links, &params, truth.as_ref());
                (stats, rt)
            })
            .map_err(|e| RunError::Thread("control", e))?
    };

    // The telemetry thread is the only consumer of the record queue; it hands each record on
    // to the main thread (summary, CSV) through a second bounded queue.
    let tap = Arc::new(ArrayQueue::<CycleRecord>::new(RECORD_QUEUE));
    server.set_tap(tap.clone());
    let telemetry_stop = Arc::new(AtomicBool::new(false));
    let telemetry = {
        let stop = telemetry_stop.clone();
        spawn("telemetry")
            .spawn(move || {
                let r = server.run(&stop);
                (server, r)
            })
            .map_err(|e| RunError::Thread("telemetry", e))?
    };
    let _ = notifier.ready();
    let mut watchdog = Watchdog::new(notifier.clone(), health.clone(), watchdog_interval());
    let mut collector = summary::Collector::default();
    let drain = |collector: &mut summary::Collector, csv: &mut Option<RecordCsv>| {
        while let Some(r) = tap.pop() {
            collector.add(&r);
            if let Some(c) = csv.as_mut() {
                c.write(&r);
            }
        }
    };
    while !control.is_finished() {
        std::thread::sleep(std::time::Duration::from_millis(20));
        let _ = watchdog.tick(now_ns());
        drain(&mut collector, &mut csv);
    }
    let _ = notifier.stopping();
    let (stats, control_rt) = match control.join() {
        Ok(v) => v,
        Err(_) => {
            stop.store(true, Ordering::Release);
            return Err(RunError::Panicked("control"));
        }
    };
    stop.store(true, Ordering::Release);
    telemetry_stop.store(true, Ordering::Release);
    let telemetry_summary = match telemetry.join() {
        Ok((server, result)) => {
            if let Err(e) = result {
                eprintln!("strokerd: error {}: telemetry: {e}", e.code());
            }
            server.summary()
        }
        Err(_) => String::from("telemetry thread panicked"),
    };
    drain(&mut collector, &mut csv);
    if let Some(c) = csv.as_mut() {
        c.flush().map_err(|e| RunError::Record(opts.record_csv.clone().unwrap_or_default(), e))?;
    }
    eprintln!("{telemetry_summary}");
    let capture_end = capture.join().ok();
    let tracker_rt = tracking.join().ok();
    let fifo = |r: Option<&Result<crate::rt::ThreadRt, crate::rt::RtError>>| {
        r.is_some_and(|r| r.as_ref().is_ok_and(|t| t.fifo))
    };
    rt_status.control_fifo = fifo(Some(&control_rt));
    rt_status.tracker_fifo = fifo(tracker_rt.as_ref());
    rt_status.capture_fifo = fifo(capture_end.as_ref().map(|(_, rt)| rt));
    rt_status.affinity_applied = live_rt.snapshot().affinity_applied;
    Ok(summary::RunSummary::new(
        &stats,
        &collector,
        rt_status,
        stroke_length,
        counters.tracked.load(Ordering::Relaxed),
        counters.errors.load(Ordering::Relaxed),
        shutdown.load(Ordering::Acquire),
        opts.alloc_probe.map(|_| counters.allocations_after_warm_up.load(Ordering::Relaxed)),
        &disabled_terms,
    ))
}

/// Publishes what a thread obtained from [`apply_thread`] for `status` (an error: not FIFO, and
/// its affinity not applied).
fn publish(live: &LiveRtStatus, thread: RtThread, rt: &Result<crate::rt::ThreadRt, crate::rt::RtError>) {
    match rt {
        Ok(t) => live.publish(thread, t.fifo, t.affinity_error.is_none()),
        Err(_) => live.publish(thread, false, false),
    }
}
