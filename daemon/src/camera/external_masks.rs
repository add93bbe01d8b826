//! Part-label masks from an external segmenter process (BodyPix on the robot), over the local
//! socket of [`super::mask_protocol`]: each colour frame goes out, masks come back, and a depth
//! frame leaves this backend labelled with the mask whose capture time is within the tolerance
//! of its own. A frame with no such mask within the wait is not delivered (as a stale frame:
//! the tracker gets nothing new, and if that lasts the interlock trips on the stale sample).
//!
//! The capture thread only moves preallocated buffers through lock-free queues and copies
//! pixels; the socket is served by threads of its own (an acceptor, and a reader and a writer
//! per connected segmenter), which is where any blocking happens.

use super::mask_protocol::{self as proto, Header, MaskError};
use super::{CameraBackend, CameraError, FrameInfo, FrameSlot};
use crate::rt::periodic::now_ns;
use crossbeam::queue::ArrayQueue;
use rt_core::camera::Intrinsics;
use std::io::{Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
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
}

/// The wrapper.
pub struct ExternalMasks<C> {
    inner: C,
    cfg: ExternalConfig,
    shared: Arc<Shared>,
    /// The newest masks received (oldest first).
    recent: heapless::Vec<Box<Buf>, BUFFERS>,
    acceptor: Option<JoinHandle<()>>,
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
        Ok(Self {
            inner,
            cfg: cfg.clone(),
            shared,
            recent: heapless::Vec::new(),
            acceptor: Some(acceptor),
            delivered_any: false,
        })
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
        if let Some(t) = self.acceptor.take() {
            let _ = t.join();
        }
    }
}

/// Serves one segmenter at a time until stopped.
fn accept_loop(l: &UnixListener, sh: &Arc<Shared>) {
    while !sh.stop.load(Ordering::Acquire) {
        match l.accept() {
            Ok((s, _)) => serve(s, sh),
            Err(_) => std::thread::sleep(Duration::from_millis(5)),
        }
    }
}

/// One connection: a reader thread for masks, this thread writes frames; either side's error
/// (the segmenter left, a malformed mask) ends it and the acceptor waits for the next.
fn serve(s: UnixStream, sh: &Arc<Shared>) {
    let _ = s.set_nonblocking(false);
    let _ = s.set_read_timeout(Some(Duration::from_millis(100)));
    let _ = s.set_write_timeout(Some(Duration::from_millis(500)));
    let Ok(rs) = s.try_clone() else { return };
    let done = Arc::new(AtomicBool::new(false));
    let (sh2, done2) = (sh.clone(), done.clone());
    let reader = std::thread::Builder::new().name("seg-read".into()).spawn(move || {
        let r = read_masks(rs, &sh2, &done2);
        done2.store(true, Ordering::Release);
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
    }
    done.store(true, Ordering::Release);
    let _ = w.shutdown(std::net::Shutdown::Both);
    if let Ok(Err(e)) = reader.join() {
        eprintln!("strokerd: segmenter: error {}: {e}; connection closed", e.code());
    }
}

/// Reads exactly `buf`, retrying read timeouts until `done`/stop; false = closed or stopped.
fn read_full(s: &mut UnixStream, buf: &mut [u8], sh: &Shared, done: &AtomicBool) -> bool {
    let mut got = 0;
    while got < buf.len() {
        if sh.stop.load(Ordering::Acquire) || done.load(Ordering::Acquire) {
            return false;
        }
        match s.read(&mut buf[got..]) {
            Ok(0) => return false,
            Ok(n) => got += n,
            Err(e) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {}
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(_) => return false,
        }
    }
    true
}

fn read_masks(mut s: UnixStream, sh: &Shared, done: &AtomicBool) -> Result<(), MaskError> {
    let mut head = [0u8; proto::HEADER_LEN];
    let mut scratch = vec![0u8; sh.width as usize * sh.height as usize];
    loop {
        if !read_full(&mut s, &mut head, sh, done) {
            return Ok(());
        }
        let h = proto::decode_mask_header(&head, sh.width, sh.height)?;
        if !read_full(&mut s, &mut scratch, sh, done) {
            return Ok(());
        }
        proto::check_ids(&scratch, sh.width)?;
        // No free buffer (the capture thread holds them all): this mask is dropped.
        if let Some(mut b) = sh.in_free.pop() {
            b.data.copy_from_slice(&scratch);
            (b.seq, b.t_ns) = (h.seq, h.t_capture_ns);
            if let Err(b) = sh.in_ready.push(b) {
                let _ = sh.in_free.push(b);
            }
        }
    }
}
