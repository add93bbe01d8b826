//! Part-label masks from an external segmenter process (BodyPix on the robot), over the local
//! socket of [`super::mask_protocol`]: each colour frame goes out, masks come back, and a depth
//! frame leaves this backend labelled with the mask whose capture time is within the tolerance
//! of its own. A frame with no such mask within the wait is not delivered (as a stale frame:
//! the tracker gets nothing new, and if that lasts the interlock trips on the stale sample).
//!
//! The capture thread only moves preallocated buffers through lock-free queues and copies
//! pixels; the socket is served by threads of its own (an acceptor, a server, and a reader per
//! connected segmenter), which is where any blocking happens.
//!
//! One segmenter is served at a time, and it cannot hold the slot without answering: a mask
//! message must arrive whole within `message_ns` of its first byte, and a segmenter that leaves
//! the frames sent to it unanswered for `stall_ns` is dropped (errors 1706, 1707). A segmenter
//! connecting while another is served waits (the newest waiting one; an older waiting one is
//! closed) and is served as soon as the slot is free: at once when the served one leaves, at
//! most `stall_ns` + `message_ns` later when it has stalled. A healthy segmenter is never
//! interrupted by a newcomer.

use super::mask_protocol::{self as proto, Header, MaskError};
use super::{CameraBackend, CameraError, FrameInfo, FrameSlot};
use crate::rt::periodic::now_ns;
use crossbeam::queue::ArrayQueue;
use rt_core::camera::Intrinsics;
use std::io::{Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

/// Buffers in flight each way.
const BUFFERS: usize = 4;

/// `[mask] external_*`.
#[derive(Debug, Clone, PartialEq)]
pub struct ExternalConfig {
    /// The socket the daemon listens on.
    pub socket_path: PathBuf,
    /// Largest |t_mask − t_frame| accepted (ns).
    pub tolerance_ns: u64,
    /// How long a frame waits for its mask before it is not delivered (ns).
    pub wait_ns: u64,
    /// How long the first frame (the model's) waits for the segmenter (ns).
    pub connect_wait_ns: u64,
    /// Longest a mask message may take from its first byte to its last (ns).
    pub message_ns: u64,
    /// A segmenter that has answered none of the frames sent to it for this long is dropped (ns).
    pub stall_ns: u64,
}

/// Default of `[mask] external_message_s`.
pub const DEFAULT_MESSAGE_S: f64 = 0.5;
/// Default of `[mask] external_stall_s`: BodyPix on the robot's CPU answers in well under a
/// second; its first answer after connecting (tfjs initialising) may take a few.
pub const DEFAULT_STALL_S: f64 = 5.0;

/// `[mask] external_message_s` and `external_stall_s` checked and in ns: `(message_ns, stall_ns)`.
pub fn check_bounds(message_s: f64, stall_s: f64) -> Result<(u64, u64), rt_core::Error> {
    rt_core::error::check_range("mask.external_message_s", message_s, 0.01, 10.0, "0.01..=10 s")?;
    rt_core::error::check_range("mask.external_stall_s", stall_s, 0.1, 60.0, "0.1..=60 s")?;
    Ok(((message_s * 1e9) as u64, (stall_s * 1e9) as u64))
}

struct Buf {
    seq: u64,
    t_ns: u64,
    data: Vec<u8>,
}

struct Shared {
    out_free: ArrayQueue<Box<Buf>>,
    out_ready: ArrayQueue<Box<Buf>>,
    in_free: ArrayQueue<Box<Buf>>,
    in_ready: ArrayQueue<Box<Buf>>,
    stop: AtomicBool,
    width: u32,
    height: u32,
    /// A segmenter that connected while another was served (at most one waits).
    waiting: ArrayQueue<UnixStream>,
    message_ns: u64,
    stall_ns: u64,
    /// Segmenters dropped for a message too slow or frames unanswered.
    dropped: AtomicU64,
}

/// The wrapper.
pub struct ExternalMasks<C> {
    inner: C,
    cfg: ExternalConfig,
    shared: Arc<Shared>,
    /// The newest masks received (oldest first).
    recent: heapless::Vec<Box<Buf>, BUFFERS>,
    acceptor: Option<JoinHandle<()>>,
    server: Option<JoinHandle<()>>,
    delivered_any: bool,
}

impl<C: CameraBackend> ExternalMasks<C> {
    /// Listens on `cfg.socket_path` (a stale socket there is replaced; any other file is an
    /// error) and wraps `inner`, whose frames must carry aligned colour.
    pub fn new(inner: C, cfg: &ExternalConfig) -> Result<Self, String> {
        let p = &cfg.socket_path;
        match std::fs::symlink_metadata(p) {
            Ok(m) if std::os::unix::fs::FileTypeExt::is_socket(&m.file_type()) => {
                std::fs::remove_file(p)
                    .map_err(|e| format!("{}: cannot replace the stale socket: {e}", p.display()))?;
            }
            Ok(_) => return Err(format!("{}: exists and is not a socket", p.display())),
            Err(_) => {}
        }
        let listener = UnixListener::bind(p).map_err(|e| format!("{}: cannot listen: {e}", p.display()))?;
        // Connecting needs write permission: the segmenter runs as its own user in the daemon's
        // group (systemd/README.md), and the service's umask 0027 would leave the group out.
        std::fs::set_permissions(p, std::os::unix::fs::PermissionsExt::from_mode(0o660))
            .map_err(|e| format!("{}: cannot set mode 0660: {e}", p.display()))?;
        listener.set_nonblocking(true).map_err(|e| e.to_string())?;
        let i = inner.intrinsics();
        let n = i.width as usize * i.height as usize;
        let shared = Arc::new(Shared {
            out_free: ArrayQueue::new(BUFFERS),
            out_ready: ArrayQueue::new(BUFFERS),
            in_free: ArrayQueue::new(2 * BUFFERS),
            in_ready: ArrayQueue::new(2 * BUFFERS),
            stop: AtomicBool::new(false),
            width: i.width,
            height: i.height,
            waiting: ArrayQueue::new(1),
            message_ns: cfg.message_ns,
            stall_ns: cfg.stall_ns,
            dropped: AtomicU64::new(0),
        });
        for _ in 0..BUFFERS {
            let _ = shared.out_free.push(Box::new(Buf { seq: 0, t_ns: 0, data: vec![0; 3 * n] }));
        }
        for _ in 0..2 * BUFFERS {
            let _ = shared.in_free.push(Box::new(Buf { seq: 0, t_ns: 0, data: vec![0; n] }));
        }
        let sh = shared.clone();
        let acceptor = std::thread::Builder::new()
            .name("seg-accept".into())
            .spawn(move || accept_loop(&listener, &sh))
            .map_err(|e| format!("segmenter thread: {e}"))?;
        let sh = shared.clone();
        let server = std::thread::Builder::new()
            .name("seg-serve".into())
            .spawn(move || serve_loop(&sh))
            .map_err(|e| format!("segmenter thread: {e}"));
        let server = match server {
            Ok(t) => t,
            Err(e) => {
                shared.stop.store(true, Ordering::Release);
                let _ = acceptor.join();
                return Err(e);
            }
        };
        Ok(Self {
            inner,
            cfg: cfg.clone(),
            shared,
            recent: heapless::Vec::new(),
            acceptor: Some(acceptor),
            server: Some(server),
            delivered_any: false,
        })
    }

    /// Segmenters dropped so far for a mask message too slow or frames left unanswered.
    pub fn segmenters_dropped(&self) -> u64 {
        self.shared.dropped.load(Ordering::Relaxed)
    }

    /// Queues the frame's colour for the segmenter; a frame without colour, or with every
    /// buffer in flight, is not sent (its depth then finds no mask).
    fn send_colour(&self, slot: &FrameSlot, info: &FrameInfo) {
        let Some(mut b) = info.has_colour.then(|| self.shared.out_free.pop()).flatten() else { return };
        b.data.copy_from_slice(&slot.colour);
        (b.seq, b.t_ns) = (info.seq, info.t_capture_ns);
        if let Err(b) = self.shared.out_ready.push(b) {
            let _ = self.shared.out_free.push(b);
        }
    }

    /// Moves arrived masks into `recent`, the oldest going back to the free queue.
    fn collect(&mut self) {
        while let Some(m) = self.shared.in_ready.pop() {
            if self.recent.is_full() {
                let old = self.recent.remove(0);
                let _ = self.shared.in_free.push(old);
            }
            // Room was made above: push cannot fail; if it did, the buffer goes back.
            if let Err(m) = self.recent.push(m) {
                let _ = self.shared.in_free.push(m);
            }
        }
    }

    /// The recent mask nearest in time to `t_ns`, if within the tolerance.
    fn matching(&self, t_ns: u64) -> Option<&Buf> {
        let best = self.recent.iter().min_by_key(|m| m.t_ns.abs_diff(t_ns))?;
        (best.t_ns.abs_diff(t_ns) <= self.cfg.tolerance_ns).then_some(&**best)
    }
}

impl<C: CameraBackend> CameraBackend for ExternalMasks<C> {
    fn intrinsics(&self) -> Intrinsics {
        self.inner.intrinsics()
    }

    fn depth_scale(&self) -> f32 {
        self.inner.depth_scale()
    }

    fn lossless(&self) -> bool {
        self.inner.lossless()
    }

    fn startup_done(&mut self) {
        self.inner.startup_done();
    }

    fn next_frame(&mut self, slot: &mut FrameSlot) -> Result<FrameInfo, CameraError> {
        let mut info = self.inner.next_frame(slot)?;
        self.send_colour(slot, &info);
        let wait = if self.delivered_any { self.cfg.wait_ns } else { self.cfg.connect_wait_ns };
        let t0 = now_ns();
        loop {
            self.collect();
            if let Some(m) = self.matching(info.t_capture_ns) {
                for (l, &id) in slot.labels.iter_mut().zip(&m.data) {
                    *l = if id == proto::NO_PART { -1 } else { id as i8 };
                }
                info.has_labels = true;
                self.delivered_any = true;
                return Ok(info);
            }
            let waited = now_ns().saturating_sub(t0);
            if waited >= wait {
                return Err(CameraError::Timeout { after_ms: waited / 1_000_000 });
            }
            // The capture thread, not the control loop: poll the mask queue every 0.5 ms.
            std::thread::sleep(Duration::from_micros(500));
        }
    }
}

impl<C> Drop for ExternalMasks<C> {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Release);
        for t in [self.acceptor.take(), self.server.take()].into_iter().flatten() {
            let _ = t.join();
        }
    }
}

/// Accepts segmenters until stopped, never blocking on one: each waits for [`serve_loop`]
/// (a newer one replaces an older one still waiting, which is closed).
fn accept_loop(l: &UnixListener, sh: &Arc<Shared>) {
    while !sh.stop.load(Ordering::Acquire) {
        match l.accept() {
            Ok((s, _)) => {
                if sh.waiting.force_push(s).is_some() {
                    eprintln!(
                        "strokerd: segmenter: a newer segmenter connected; the older waiting one closed"
                    );
                }
            }
            Err(_) => std::thread::sleep(Duration::from_millis(5)),
        }
    }
}

/// Serves the waiting segmenters one at a time until stopped.
fn serve_loop(sh: &Arc<Shared>) {
    while !sh.stop.load(Ordering::Acquire) {
        match sh.waiting.pop() {
            Some(s) => serve(s, sh),
            None => std::thread::sleep(Duration::from_millis(5)),
        }
    }
}

/// One connection: a reader thread for masks, this thread writes frames; either side's error
/// (the segmenter left, a malformed or too slow mask, frames unanswered) ends it and the next
/// waiting segmenter is served.
fn serve(s: UnixStream, sh: &Arc<Shared>) {
    let _ = s.set_nonblocking(false);
    let _ = s.set_read_timeout(Some(Duration::from_millis(100)));
    let _ = s.set_write_timeout(Some(Duration::from_millis(500)));
    let Ok(rs) = s.try_clone() else { return };
    let done = Arc::new(AtomicBool::new(false));
    // When the oldest frame the segmenter has not answered yet went out (ns; 0 = none).
    let unanswered_since = Arc::new(AtomicU64::new(0));
    let (sh2, done2, since2) = (sh.clone(), done.clone(), unanswered_since.clone());
    let reader = std::thread::Builder::new().name("seg-read".into()).spawn(move || {
        let r = read_masks(&rs, &sh2, &done2, &since2);
        done2.store(true, Ordering::Release);
        // Unblocks the writer should it be inside a write to a segmenter that reads slowly.
        let _ = rs.shutdown(std::net::Shutdown::Both);
        r
    });
    let Ok(reader) = reader else { return };
    let mut w = s;
    while !sh.stop.load(Ordering::Acquire) && !done.load(Ordering::Acquire) {
        let Some(b) = sh.out_ready.pop() else {
            std::thread::sleep(Duration::from_micros(500));
            continue;
        };
        let h = Header {
            magic: proto::FRAME_MAGIC,
            format: proto::FORMAT_RGB8,
            seq: b.seq,
            t_capture_ns: b.t_ns,
            width: sh.width,
            height: sh.height,
            payload_len: b.data.len() as u32,
        };
        let ok = w.write_all(&proto::encode(&h)).and_then(|_| w.write_all(&b.data)).is_ok();
        let _ = sh.out_free.push(b);
        if !ok {
            break;
        }
        let _ = unanswered_since.compare_exchange(0, now_ns().max(1), Ordering::AcqRel, Ordering::Acquire);
    }
    done.store(true, Ordering::Release);
    let _ = w.shutdown(std::net::Shutdown::Both);
    if let Ok(Err(e)) = reader.join() {
        if matches!(e, MaskError::MessageTimeout { .. } | MaskError::Stalled { .. }) {
            sh.dropped.fetch_add(1, Ordering::Relaxed);
        }
        eprintln!("strokerd: segmenter: error {}: {e}; connection closed", e.code());
    }
}

/// How a read of one message ended.
enum Got {
    /// The buffer is full.
    Full,
    /// The segmenter closed the connection, or the daemon is stopping.
    Closed,
}

/// Why the connection is given up while reading.
struct Bounds<'a> {
    sh: &'a Shared,
    done: &'a AtomicBool,
    unanswered_since: &'a AtomicU64,
}

impl Bounds<'_> {
    /// The segmenter has left frames unanswered for longer than the stall bound.
    fn stalled(&self) -> Result<(), MaskError> {
        let since = self.unanswered_since.load(Ordering::Acquire);
        let waited = now_ns().saturating_sub(since);
        if since != 0 && waited > self.sh.stall_ns {
            return Err(MaskError::Stalled { after_ms: waited / 1_000_000 });
        }
        Ok(())
    }
}

/// Fills `buf` from `s`, retrying read timeouts until closed or stopped. `started_ns` is when
/// the message's first byte came (None = not yet: the wait for it is bounded by the stall
/// bound only, the rest of the message by the message bound from its first byte on).
fn read_full(
    mut s: &UnixStream,
    buf: &mut [u8],
    started_ns: &mut Option<u64>,
    b: &Bounds<'_>,
) -> Result<Got, MaskError> {
    let mut got = 0;
    while got < buf.len() {
        if b.sh.stop.load(Ordering::Acquire) || b.done.load(Ordering::Acquire) {
            return Ok(Got::Closed);
        }
        match started_ns {
            Some(t0) => {
                let took = now_ns().saturating_sub(*t0);
                if took > b.sh.message_ns {
                    return Err(MaskError::MessageTimeout { after_ms: took / 1_000_000 });
                }
            }
            None => b.stalled()?,
        }
        match s.read(&mut buf[got..]) {
            Ok(0) => return Ok(Got::Closed),
            Ok(n) => {
                got += n;
                started_ns.get_or_insert_with(now_ns);
            }
            Err(e) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {}
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(_) => return Ok(Got::Closed),
        }
    }
    Ok(Got::Full)
}

fn read_masks(
    s: &UnixStream,
    sh: &Shared,
    done: &AtomicBool,
    unanswered_since: &AtomicU64,
) -> Result<(), MaskError> {
    let b = Bounds { sh, done, unanswered_since };
    let mut head = [0u8; proto::HEADER_LEN];
    let mut scratch = vec![0u8; sh.width as usize * sh.height as usize];
    loop {
        let mut started = None;
        if let Got::Closed = read_full(s, &mut head, &mut started, &b)? {
            return Ok(());
        }
        let h = proto::decode_mask_header(&head, sh.width, sh.height)?;
        if let Got::Closed = read_full(s, &mut scratch, &mut started, &b)? {
            return Ok(());
        }
        proto::check_ids(&scratch, sh.width)?;
        // Answered: whatever was sent before this mask counts as answered (the segmenter
        // skips to the newest frame it has).
        unanswered_since.store(0, Ordering::Release);
        // No free buffer (the capture thread holds them all): this mask is dropped.
        if let Some(mut m) = sh.in_free.pop() {
            m.data.copy_from_slice(&scratch);
            (m.seq, m.t_ns) = (h.seq, h.t_capture_ns);
            if let Err(m) = sh.in_ready.push(m) {
                let _ = sh.in_free.push(m);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rt_core::camera::Distortion;
    use std::time::Instant;

    const W: u32 = 8;
    const H: u32 = 6;

    /// Only so that a broken server cannot hang the run; never a pass/fail criterion.
    const HANG_GUARD: Duration = Duration::from_secs(30);

    /// A camera whose frames carry colour, every 10 ms.
    struct Colour(u64);

    impl CameraBackend for Colour {
        fn intrinsics(&self) -> Intrinsics {
            Intrinsics {
                width: W,
                height: H,
                ppx: 4.0,
                ppy: 3.0,
                fx: 10.0,
                fy: 10.0,
                model: Distortion::None,
                coeffs: [0.0; 5],
            }
        }
        fn depth_scale(&self) -> f32 {
            0.001
        }
        fn next_frame(&mut self, slot: &mut FrameSlot) -> Result<FrameInfo, CameraError> {
            std::thread::sleep(Duration::from_millis(10));
            self.0 += 1;
            slot.colour.fill(7);
            Ok(FrameInfo { seq: self.0, t_capture_ns: now_ns(), has_labels: false, has_colour: true })
        }
    }

    fn masks(dir: &str) -> ExternalMasks<Colour> {
        let d = std::env::temp_dir().join(format!("strokerd-extmask-{dir}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let cfg = ExternalConfig {
            socket_path: d.join("seg.sock"),
            tolerance_ns: 1_000_000_000,
            wait_ns: 20_000_000,
            connect_wait_ns: 20_000_000,
            message_ns: 300_000_000,
            // 3 s: a bound the silent segmenter must cross, with room for the real one's
            // thread to be descheduled on a loaded machine (at 0.6 s it was dropped once while
            // a campaign shared the two cores).
            stall_ns: 3_000_000_000,
        };
        ExternalMasks::new(Colour(0), &cfg).unwrap()
    }

    /// Reads one frame message; false when the daemon closed the connection.
    fn read_frame(s: &mut UnixStream, head: &mut [u8; proto::HEADER_LEN], rgb: &mut [u8]) -> bool {
        s.read_exact(head).is_ok() && s.read_exact(rgb).is_ok()
    }

    /// A segmenter that reads every frame and does what `answer` says with the connection;
    /// sets `closed` when the daemon closes it.
    fn client(
        path: &std::path::Path,
        closed: Arc<AtomicBool>,
        got_frame: Arc<AtomicBool>,
        mut answer: impl FnMut(&mut UnixStream, &[u8; proto::HEADER_LEN]) + Send + 'static,
    ) -> JoinHandle<()> {
        let mut s = UnixStream::connect(path).unwrap();
        std::thread::spawn(move || {
            let (mut head, mut rgb) = ([0u8; proto::HEADER_LEN], vec![0u8; (3 * W * H) as usize]);
            while read_frame(&mut s, &mut head, &mut rgb) {
                got_frame.store(true, Ordering::Release);
                answer(&mut s, &head);
            }
            closed.store(true, Ordering::Release);
        })
    }

    /// The real segmenter: answers each frame with a mask of torso_back (13).
    fn answers(s: &mut impl Write, frame: &[u8; proto::HEADER_LEN]) {
        let mut h = [0u8; proto::HEADER_LEN];
        h.copy_from_slice(frame);
        let seq = u64::from_le_bytes(std::array::from_fn(|k| h[8 + k]));
        let t = u64::from_le_bytes(std::array::from_fn(|k| h[16 + k]));
        let m = Header {
            magic: proto::MASK_MAGIC,
            format: proto::FORMAT_PART_IDS,
            seq,
            t_capture_ns: t,
            width: W,
            height: H,
            payload_len: W * H,
        };
        let _ = s.write_all(&proto::encode(&m)).and_then(|_| s.write_all(&[13u8; (W * H) as usize]));
    }

    /// `slow` holds the slot first; a real segmenter connects while it does. The real one's
    /// masks reach the frames, and the slow one was disconnected by the daemon.
    fn a_waiting_segmenter_is_served_after(
        name: &str,
        slow: impl FnMut(&mut UnixStream, &[u8; 40]) + Send + 'static,
    ) {
        let mut ext = masks(name);
        let path = ext.cfg.socket_path.clone();
        let mut slot = FrameSlot::new(W, H);
        let (slow_closed, slow_got) = (Arc::new(AtomicBool::new(false)), Arc::new(AtomicBool::new(false)));
        let slow = client(&path, slow_closed.clone(), slow_got.clone(), slow);
        // The slow one is being served (it gets frames) before the real one connects.
        let t0 = Instant::now();
        while !slow_got.load(Ordering::Acquire) && t0.elapsed() < HANG_GUARD {
            assert!(ext.next_frame(&mut slot).is_err(), "no mask from a segmenter that answers none");
        }
        assert!(slow_got.load(Ordering::Acquire), "the first segmenter was served frames");
        let (real_closed, real_got) = (Arc::new(AtomicBool::new(false)), Arc::new(AtomicBool::new(false)));
        let _real = client(&path, real_closed.clone(), real_got, answers);
        let mut labelled = None;
        while labelled.is_none() && t0.elapsed() < HANG_GUARD {
            labelled = ext.next_frame(&mut slot).ok();
        }
        let info = labelled.expect("the segmenter connecting while the slot was held is served");
        assert!(info.has_labels);
        assert!(slot.labels.iter().all(|&l| l == 13), "labelled by the real segmenter's mask");
        // The slow one reads what was sent before the daemon closed it, then sees the end.
        while !slow_closed.load(Ordering::Acquire) && t0.elapsed() < HANG_GUARD {
            std::thread::sleep(Duration::from_millis(10));
        }
        assert!(slow_closed.load(Ordering::Acquire), "the slow segmenter was disconnected");
        assert!(!real_closed.load(Ordering::Acquire), "the real one is still served");
        assert_eq!(ext.segmenters_dropped(), 1);
        drop(ext);
        let _ = slow.join();
    }

    #[test]
    fn a_segmenter_trickling_a_mask_byte_by_byte_is_dropped_and_the_next_served() {
        // Valid masks, one byte every 100 ms, one after the other: each would take 8.8 s (and
        // be stale when whole), the bound is 0.3 s from a message's first byte.
        let mut pending = std::collections::VecDeque::new();
        a_waiting_segmenter_is_served_after("trickle", move |s, frame| {
            if pending.is_empty() {
                let mut m = Vec::new();
                answers(&mut m, frame);
                pending.extend(m);
            }
            if let Some(b) = pending.pop_front() {
                let _ = s.write_all(&[b]);
            }
            std::thread::sleep(Duration::from_millis(100));
        });
    }

    #[test]
    fn a_segmenter_answering_nothing_is_dropped_and_the_next_served() {
        a_waiting_segmenter_is_served_after("silent", |_, _| {});
    }

    #[test]
    fn bounds_out_of_range_name_the_key() {
        assert_eq!(check_bounds(0.5, 2.0), Ok((500_000_000, 2_000_000_000)));
        let e = check_bounds(0.0, 2.0).unwrap_err().to_string();
        assert!(e.contains("mask.external_message_s"), "{e}");
        let e = check_bounds(0.5, f64::NAN).unwrap_err().to_string();
        assert!(e.contains("mask.external_stall_s"), "{e}");
    }
}
