//! `strokerd replay`: the daemon's camera and tracker threads on a RealSense `.bag` recording,
//! without a robot. The model is built from the first frame as at start-up, then every later
//! frame goes through the same capture → pool → tracker path as live (`run_capture`,
//! `run_tracker`), and each tracked frame's health and timing is written as one CSV line.
//!
//! A recording has no part labels: with `[mask] segmenter = "auto"` (or "geometric") the
//! geometric fallback segmenter labels each frame in the capture thread.

use crate::camera::bag_replay::{BagReplay, ReplaySpeed};
use crate::camera::segmenting::Segmenting;
use crate::camera::{CameraBackend, FrameSlot};
use crate::config::Config;
use crate::input::InputError;
use crate::pipeline::recovery::Recovery;
use crate::pipeline::track::{TrackerCounters, TrackerLinks, run_tracker};
use crate::pipeline::{FramePool, SampleQueue, TrackedFrame, capture::CaptureEnd, capture::run_capture};
use crate::run::RunError;
use crate::run::model_init::build_initial_model;
use crate::run::stack::tracker_for_model;
use crossbeam::queue::ArrayQueue;
use rt_core::degraded::DegradedTerm;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Why a replay could not run. Codes in the 1500 block.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The recording could not be opened.
    #[error(transparent)]
    Input(#[from] InputError),
    /// The model, the tracker or a thread failed to start.
    #[error(transparent)]
    Start(#[from] RunError),
    /// The recording stopped with an error part way (a corrupt message or chunk).
    #[error("replay stopped after {frames} frames: {what}")]
    Stream {
        /// Frames delivered before the error.
        frames: u64,
        /// What the camera backend reported.
        what: String,
    },
    /// The per-frame CSV could not be written.
    #[error("{}: {source}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
}

impl ReplayError {
    /// Stable numeric code.
    pub fn code(&self) -> u16 {
        match self {
            ReplayError::Input(e) => e.code(),
            ReplayError::Start(e) => e.code(),
            ReplayError::Stream { .. } => 1500,
            ReplayError::Csv { .. } => 1501,
        }
    }
}

/// What a replay did.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplaySummary {
    /// The device that made the recording, when it says.
    pub device_name: Option<String>,
    /// Depth frames in the file.
    pub frames_in_file: usize,
    /// Frames the camera delivered after the model frame.
    pub delivered: u64,
    /// Frames tracked.
    pub tracked: u64,
    /// Frames dropped before the tracker got them (0 at fast speed).
    pub dropped: u64,
    /// Samples received (each tracked frame's health).
    pub samples: Vec<TrackedFrame>,
    /// Whether frames came with aligned colour.
    pub colour: bool,
    /// Wall time of the replay after the model (s).
    pub wall_s: f64,
    /// The tracker terms switched off at start-up for want of data in the model frame.
    pub disabled_terms: Vec<DegradedTerm>,
}

impl ReplaySummary {
    /// Lowest Eq. (2) and visibility-aware fitness over the tracked frames.
    pub fn fitness_min(&self) -> (f64, f64) {
        self.samples.iter().fold((f64::INFINITY, f64::INFINITY), |(a, b), s| {
            (a.min(s.sample.fitness), b.min(s.sample.fitness_visible))
        })
    }

    /// The terms switched off, as `outline (no_outline), …`, or `none`.
    pub fn disabled_text(&self) -> String {
        if self.disabled_terms.is_empty() {
            return "none".into();
        }
        let off: Vec<String> =
            self.disabled_terms.iter().map(|d| format!("{} ({})", d.term.name(), d.reason.name())).collect();
        off.join(", ")
    }

    /// Median and largest tracker step (ms).
    pub fn track_ms(&self) -> (f64, f64) {
        let mut t: Vec<f64> = self.samples.iter().map(|s| s.record.track_ns as f64 / 1e6).collect();
        t.sort_by(f64::total_cmp);
        (t.get(t.len() / 2).copied().unwrap_or(f64::NAN), t.last().copied().unwrap_or(f64::NAN))
    }
}

/// Replays `bag` through the model and tracker of `cfg`; with `csv`, writes one line a frame.
pub fn run_replay(
    cfg: &Config,
    bag: &Path,
    speed: ReplaySpeed,
    csv: Option<&Path>,
) -> Result<ReplaySummary, ReplayError> {
    if cfg.segmenter.mode == crate::camera::segmenting::SegmenterMode::External {
        // The replay labels frames itself; the external segmenter runs with `strokerd run`
        // ([camera] backend = "bag").
        return Err(ReplayError::Start(RunError::Backend(
            "strokerd replay uses the geometric segmenter: [mask] segmenter must be \"auto\" or \"geometric\"".into(),
        )));
    }
    let replay = BagReplay::open(bag, speed)?;
    let (streams, colour) = (replay.streams().clone(), replay.colour_aligned());
    let mut cam = Segmenting::new(replay, &cfg.segmenter, &cfg.extract);
    let intr = cam.intrinsics();
    let mut slot = FrameSlot::new(intr.width, intr.height);
    let init = build_initial_model(cfg, &mut cam, &mut slot, None).map_err(RunError::from)?;
    let (mut tracker, _) = tracker_for_model(cfg, &intr, cam.depth_scale(), &init, &slot)?;
    let disabled_terms = tracker.disabled_terms().to_vec();
    cam.startup_done();

    let pool = Arc::new(FramePool::new(cfg.control.control.frame_pool, intr.width, intr.height));
    let samples: Arc<SampleQueue> = Arc::new(ArrayQueue::new(64));
    let poses = Arc::new(ArrayQueue::new(1));
    let stop = Arc::new(AtomicBool::new(false));
    let counters = Arc::new(TrackerCounters::default());
    let t0 = std::time::Instant::now();
    let mut capture = Some({
        let (pool, stop) = (pool.clone(), stop.clone());
        std::thread::Builder::new()
            .name("capture".into())
            .spawn(move || run_capture(&mut cam, &pool, &stop))
            .map_err(|e| RunError::Thread("capture", e))?
    });
    let tracking = {
        let (pool, stop, samples, counters) = (pool.clone(), stop.clone(), samples.clone(), counters.clone());
        let mut recovery = Recovery::for_config(cfg);
        std::thread::Builder::new()
            .name("tracker".into())
            .spawn(move || {
                let links = TrackerLinks {
                    pool: &pool,
                    out: &samples,
                    camera_poses: &poses,
                    stop: &stop,
                    counters: &counters,
                };
                run_tracker(&mut tracker, &links, None, &mut recovery, None);
            })
            .map_err(|e| RunError::Thread("tracker", e))?
    };

    let mut got = Vec::new();
    let mut end = None;
    loop {
        while let Some(s) = samples.pop() {
            got.push(s);
        }
        if let Some(c) = capture.take_if(|c| c.is_finished()) {
            end = Some(c.join().map_err(|_| RunError::Panicked("capture"))?);
        }
        // Done when the camera has ended and every frame it delivered was tracked or dropped.
        let (captured, dropped) =
            (pool.captured.load(Ordering::Acquire), pool.dropped.load(Ordering::Acquire));
        let handled = counters.tracked.load(Ordering::Acquire) + counters.errors.load(Ordering::Acquire);
        if end.is_some() && handled + dropped >= captured && samples.is_empty() {
            break;
        }
        // A tracker thread that ended early (it panicked) would never catch up: stop waiting.
        if tracking.is_finished() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    stop.store(true, Ordering::Release);
    tracking.join().map_err(|_| RunError::Panicked("tracker"))?;
    let wall_s = t0.elapsed().as_secs_f64();
    let delivered = pool.captured.load(Ordering::Acquire);
    if let Some(CaptureEnd::Failed(e)) = end {
        return Err(ReplayError::Stream { frames: delivered, what: e.to_string() });
    }
    if let Some(p) = csv {
        write_csv(p, &got).map_err(|source| ReplayError::Csv { path: p.into(), source })?;
    }
    Ok(ReplaySummary {
        device_name: streams.device_name,
        frames_in_file: streams.frame_count,
        delivered,
        tracked: counters.tracked.load(Ordering::Acquire),
        dropped: pool.dropped.load(Ordering::Acquire),
        samples: got,
        colour,
        wall_s,
        disabled_terms,
    })
}

/// One line a tracked frame: its health, timing and the whole pose T (model frame → this
/// frame's camera frame: translation in m and the unit quaternion w, x, y, z), so a user can
/// score the tracked pose against a marker or motion-capture truth.
fn write_csv(path: &Path, frames: &[TrackedFrame]) -> std::io::Result<()> {
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(
        out,
        "seq,t_capture_s,fitness,fitness_visible,rmse_m,iterations,converged,q_points,track_ms,tx,ty,tz,qw,qx,qy,qz"
    )?;
    for f in frames {
        let (s, r) = (&f.sample, &f.record);
        let t = s.transform.translation.vector;
        let q = s.transform.rotation.into_inner();
        writeln!(
            out,
            "{},{:.6},{:.6},{:.6},{:.6},{},{},{},{:.3},{:.6},{:.6},{:.6},{:.9},{:.9},{:.9},{:.9}",
            s.seq,
            s.t_capture_ns as f64 / 1e9,
            s.fitness,
            s.fitness_visible,
            s.rmse_m,
            r.iterations,
            s.converged,
            r.points,
            r.track_ns as f64 / 1e6,
            t.x,
            t.y,
            t.z,
            q.w,
            q.i,
            q.j,
            q.k
        )?;
    }
    out.flush()
}
