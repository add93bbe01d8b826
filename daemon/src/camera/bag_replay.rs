//! A RealSense `.bag` recording as the daemon's camera, without librealsense: the pure-Rust
//! reader ([`crate::input`]) decodes the file in a decoder thread of its own (decompressing a
//! chunk allocates, so it stays off the capture path), into a few preallocated frames that move
//! to [`CameraBackend::next_frame`] through lock-free queues; `next_frame` only copies pixels.
//!
//! Frames are played at recorded speed (each delivered when its recorded time since the first
//! frame has passed) or as fast as the tracker takes them ([`CameraBackend::lossless`]: the
//! capture thread then waits for the tracker instead of overwriting an untracked frame). Either
//! way a frame's capture time is the first frame's delivery time plus its recorded offset, so
//! speeds between frames are the recorded ones. Colour is delivered with a depth frame when the
//! file's colour stream was recorded aligned to depth (same intrinsics) and a colour frame
//! stamped within [`COLOUR_MATCH_S`] of it exists.

use super::{CameraBackend, CameraError, FrameInfo, FrameSlot};
use crate::input::{BagImage, BagStreams, InputError, probe_bag, stream_bag_images};
use crate::rt::periodic::now_ns;
use crossbeam::queue::ArrayQueue;
use rt_core::camera::Intrinsics;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;

/// Largest stamp difference between a depth frame and the colour frame delivered with it (s):
/// under half a frame period at the D435's fastest 90 fps.
pub const COLOUR_MATCH_S: f64 = 0.005;

/// Decoded frames in flight between the decoder thread and `next_frame`.
const IN_FLIGHT: usize = 3;

/// How a recording is paced.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReplaySpeed {
    /// Each frame when its recorded time has come (frames the tracker misses are dropped, as live).
    Recorded,
    /// Each frame as soon as the tracker has taken the previous one: none dropped.
    Fast,
}

impl ReplaySpeed {
    /// `"recorded"` or `"fast"`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "recorded" => Some(Self::Recorded),
            "fast" => Some(Self::Fast),
            _ => None,
        }
    }
}

/// One decoded frame, reused.
struct Decoded {
    depth: Vec<u16>,
    colour: Vec<u8>,
    has_colour: bool,
    stamp_s: f64,
    seq: u64,
}

/// Queues shared with the decoder thread.
struct Shared {
    filled: ArrayQueue<Box<Decoded>>,
    empty: ArrayQueue<Box<Decoded>>,
    /// The decoder's end: Ok at the end of the file, or the error that stopped it.
    end: ArrayQueue<Result<(), InputError>>,
    stop: AtomicBool,
}

/// The replay camera.
pub struct BagReplay {
    path: PathBuf,
    streams: BagStreams,
    speed: ReplaySpeed,
    colour_aligned: bool,
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
    /// Delivery time of the first frame (ns) and its recorded stamp (s).
    origin: Option<(u64, f64)>,
    last_stamp_s: Option<f64>,
    /// The last frame's capture time (ns): a restarted clock's origin comes after it.
    last_t_ns: u64,
    /// The end, once seen (reported on every later call).
    ended: Option<CameraError>,
    timeout_ms: u64,
}

impl BagReplay {
    /// Opens `path` (one pass to find the streams, then the decoder thread starts); a file that
    /// is not a readable recording is an error here, before any frame.
    pub fn open(path: &Path, speed: ReplaySpeed) -> Result<Self, InputError> {
        let streams = probe_bag(path)?;
        let colour_aligned = streams.colour.as_ref().is_some_and(|c| c.intrinsics == streams.intrinsics);
        let n = streams.intrinsics.width as usize * streams.intrinsics.height as usize;
        let shared = Arc::new(Shared {
            filled: ArrayQueue::new(IN_FLIGHT),
            empty: ArrayQueue::new(IN_FLIGHT),
            end: ArrayQueue::new(1),
            stop: AtomicBool::new(false),
        });
        for _ in 0..IN_FLIGHT {
            let colour = if colour_aligned { vec![0; 3 * n] } else { Vec::new() };
            let d = Decoded { depth: vec![0; n], colour, has_colour: false, stamp_s: 0.0, seq: 0 };
            let _ = shared.empty.push(Box::new(d));
        }
        let (p, s, sh) = (path.to_path_buf(), streams.clone(), Arc::clone(&shared));
        let thread = std::thread::Builder::new()
            .name("bag-decoder".into())
            .spawn(move || {
                let r = decode_all(&p, &s, colour_aligned, &sh);
                let _ = sh.end.push(r);
            })
            .map_err(|e| InputError::BagReplay { path: path.into(), what: format!("decoder thread: {e}") })?;
        Ok(Self {
            path: path.into(),
            streams,
            speed,
            colour_aligned,
            shared,
            thread: Some(thread),
            origin: None,
            last_stamp_s: None,
            last_t_ns: 0,
            ended: None,
            timeout_ms: 2000,
        })
    }

    /// What the file holds.
    pub fn streams(&self) -> &BagStreams {
        &self.streams
    }

    /// Whether frames come with colour (the file's colour was recorded aligned to depth).
    pub fn colour_aligned(&self) -> bool {
        self.colour_aligned
    }

    /// Re-anchors the recorded-speed clock: the next frame is delivered at once and later ones
    /// at their recorded offsets from it (after the model is built from the first frame, so
    /// that start-up does not make the frames after it late and dropped).
    pub fn restart_clock(&mut self) {
        self.origin = None;
    }

    /// The next decoded frame, the decoder's end, or a timeout.
    fn next_decoded(&mut self) -> Result<Box<Decoded>, CameraError> {
        let t0 = now_ns();
        loop {
            if let Some(d) = self.shared.filled.pop() {
                return Ok(d);
            }
            if let Some(end) = self.shared.end.pop() {
                // Frames decoded before the end are still queued: take them first.
                let e = match end {
                    Ok(()) => CameraError::EndOfStream,
                    Err(e) => CameraError::Device(e.to_string()),
                };
                self.ended = Some(e);
                if let Some(d) = self.shared.filled.pop() {
                    return Ok(d);
                }
                return Err(self.ended.clone().unwrap_or(CameraError::EndOfStream));
            }
            if let Some(e) = &self.ended {
                return Err(e.clone());
            }
            let waited_ms = now_ns().saturating_sub(t0) / 1_000_000;
            if waited_ms >= self.timeout_ms {
                return Err(CameraError::Timeout { after_ms: waited_ms });
            }
            // Not the control loop: a short sleep while the decoder works.
            std::thread::sleep(std::time::Duration::from_micros(500));
        }
    }
}

impl CameraBackend for BagReplay {
    fn intrinsics(&self) -> Intrinsics {
        self.streams.intrinsics
    }

    fn depth_scale(&self) -> f32 {
        self.streams.depth_scale
    }

    fn lossless(&self) -> bool {
        self.speed == ReplaySpeed::Fast
    }

    fn startup_done(&mut self) {
        self.restart_clock();
    }

    fn next_frame(&mut self, slot: &mut FrameSlot) -> Result<FrameInfo, CameraError> {
        let i = self.streams.intrinsics;
        slot.check_size(i.width, i.height)?;
        let d = self.next_decoded()?;
        if let Some(prev) = self.last_stamp_s
            && d.stamp_s < prev
        {
            let _ = self.shared.empty.push(d);
            let what =
                format!("{}: depth timestamps go backwards ({prev} s, then later)", self.path.display());
            self.ended = Some(CameraError::Device(what));
            return Err(self.ended.clone().unwrap_or(CameraError::EndOfStream));
        }
        self.last_stamp_s = Some(d.stamp_s);
        let (t0_ns, stamp0) = *self.origin.get_or_insert((now_ns().max(self.last_t_ns + 1), d.stamp_s));
        let t_ns = t0_ns + ((d.stamp_s - stamp0).max(0.0) * 1e9) as u64;
        self.last_t_ns = t_ns;
        if self.speed == ReplaySpeed::Recorded {
            std::thread::sleep(std::time::Duration::from_nanos(t_ns.saturating_sub(now_ns())));
        }
        slot.depth.copy_from_slice(&d.depth);
        let has_colour = d.has_colour && self.colour_aligned;
        if has_colour {
            slot.colour.copy_from_slice(&d.colour);
        }
        let info = FrameInfo { seq: d.seq, t_capture_ns: t_ns, has_labels: false, has_colour };
        let _ = self.shared.empty.push(d);
        Ok(info)
    }
}

impl Drop for BagReplay {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Release);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The decoder thread: every depth frame in file order, each with the colour frame stamped
/// within [`COLOUR_MATCH_S`] of it (before or after it in the file) when there is one.
fn decode_all(path: &Path, streams: &BagStreams, colour: bool, sh: &Shared) -> Result<(), InputError> {
    let n = streams.intrinsics.width as usize * streams.intrinsics.height as usize;
    let mut depth = vec![0u16; n];
    let mut rgb = if colour { vec![0u8; 3 * n] } else { Vec::new() };
    let mut last_rgb: Option<(f64, Vec<u8>)> = None;
    let mut pending: Option<Box<Decoded>> = None;
    let mut stopped = false;
    let emit = |d: Box<Decoded>, stopped: &mut bool| {
        let mut d = d;
        loop {
            match sh.filled.push(d) {
                Ok(()) => return,
                Err(back) if sh.stop.load(Ordering::Acquire) => {
                    let _ = sh.empty.push(back);
                    *stopped = true;
                    return;
                }
                Err(back) => {
                    d = back;
                    std::thread::sleep(std::time::Duration::from_micros(500));
                }
            }
        }
    };
    stream_bag_images(path, streams, &mut depth, colour.then_some(rgb.as_mut_slice()), |img| {
        match img {
            BagImage::Depth { depth, stamp_s, seq } => {
                if let Some(p) = pending.take() {
                    emit(p, &mut stopped);
                }
                let mut d = loop {
                    if let Some(d) = sh.empty.pop() {
                        break d;
                    }
                    if sh.stop.load(Ordering::Acquire) {
                        return ControlFlow::Break(());
                    }
                    std::thread::sleep(std::time::Duration::from_micros(500));
                };
                d.depth.copy_from_slice(depth);
                (d.stamp_s, d.seq, d.has_colour) = (stamp_s, seq, false);
                if let Some((t, c)) = &last_rgb
                    && (t - stamp_s).abs() <= COLOUR_MATCH_S
                {
                    d.colour.copy_from_slice(c);
                    d.has_colour = true;
                }
                pending = Some(d);
            }
            BagImage::Colour { rgb, stamp_s, .. } => match &mut pending {
                // The depth frame waiting for it takes it...
                Some(p) if !p.has_colour && (p.stamp_s - stamp_s).abs() <= COLOUR_MATCH_S => {
                    p.colour.copy_from_slice(rgb);
                    p.has_colour = true;
                }
                // ... else it is kept for the depth frame that may follow it.
                _ => {
                    let (t, c) = last_rgb.get_or_insert_with(|| (stamp_s, vec![0; rgb.len()]));
                    *t = stamp_s;
                    c.copy_from_slice(rgb);
                }
            },
        }
        if stopped || sh.stop.load(Ordering::Acquire) {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })?;
    if let Some(p) = pending.take() {
        emit(p, &mut stopped);
    }
    Ok(())
}
