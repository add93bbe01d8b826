//! One connected client: nonblocking socket, a bounded line reader and a bounded output buffer.
//!
//! Nothing here ever blocks: reads and writes stop at `WouldBlock`. A client whose unsent output
//! would exceed its bound is marked `Slow` (the server drops it); it is never waited for.

use super::peercred::PeerCred;
use serde_json::Value;
use std::io::{ErrorKind, Read, Write};
use std::os::unix::net::UnixStream;
use std::time::Instant;

/// Bytes read from one client per server iteration at most (fairness between clients).
const READ_BUDGET: usize = 64 * 1024;

/// Room for one read beyond the longest line.
const READ_CHUNK: usize = 4096;

/// A `subscribe` in effect: decimation by the records' scheduled times.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Subscription {
    /// Sample period (ns).
    pub period_ns: u64,
    /// Scheduled time from which the next sample is due (ns).
    pub next_due_ns: u64,
    /// Arrival number (in the stats' recent ring) of the next record to look at.
    pub next_record: u64,
}

/// What [`Client::read_line_into`] found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LineStatus {
    /// A complete request line (without its newline) was copied out.
    Line,
    /// A line exceeded the limit: reading stops, the rest of the input is ignored.
    TooLong,
    /// No complete line now (nothing more to read this iteration, or the input ended).
    Pending,
}

/// Whether a client is going away, and why.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Gone {
    /// Still connected.
    No,
    /// Closed by the peer or an I/O error.
    Closed,
    /// Dropped: too much unsent output.
    Slow,
}

/// A connected client.
#[derive(Debug)]
pub struct Client {
    /// The socket (nonblocking).
    pub stream: UnixStream,
    /// Server-assigned id, so command replies reach the right client after others came and went.
    pub token: u64,
    /// SO_PEERCRED at accept (None if it could not be read).
    pub peer: Option<PeerCred>,
    /// Active subscription.
    pub sub: Option<Subscription>,
    /// No more reading: the peer closed its side, or a too-long line closes the connection.
    pub read_done: bool,
    /// Set when reading ends: the client is dropped after this instant even if not flushed.
    pub close_by: Option<Instant>,
    /// Whether it is going away.
    pub gone: Gone,
    /// Accepted over `max_clients` into a reserved slot: serves one request, and only `stop`.
    pub stop_only: bool,
    /// When it connected or last completed a request line: the idle bound counts from here.
    pub last_request: Instant,
    /// Fixed input buffer (`max_line` + 1 + one read), allocated once: `inbuf[start..filled]` is
    /// unread. Nothing a client sends makes the daemon allocate more for it.
    inbuf: Box<[u8]>,
    start: usize,
    filled: usize,
    budget: usize,
    out: Vec<u8>,
    out_start: usize,
    max_line: usize,
    max_out: usize,
}

impl Client {
    /// Wraps an accepted stream (already nonblocking).
    pub fn new(
        stream: UnixStream,
        token: u64,
        peer: Option<PeerCred>,
        max_line: usize,
        max_out: usize,
        now: Instant,
    ) -> Self {
        Self {
            stream,
            token,
            peer,
            sub: None,
            read_done: false,
            close_by: None,
            gone: Gone::No,
            stop_only: false,
            last_request: now,
            inbuf: vec![0; max_line + 1 + READ_CHUNK].into_boxed_slice(),
            start: 0,
            filled: 0,
            budget: READ_BUDGET,
            out: Vec::with_capacity(4096),
            out_start: 0,
            max_line,
            max_out,
        }
    }

    /// Unsent output bytes.
    pub fn pending_out(&self) -> usize {
        self.out.len() - self.out_start
    }

    /// Appends one JSON line; marks the client `Slow` when its unsent output exceeds the bound.
    pub fn send(&mut self, v: &Value) {
        if self.gone != Gone::No {
            return;
        }
        if serde_json::to_writer(&mut self.out, v).is_err() {
            self.gone = Gone::Closed;
            return;
        }
        self.out.push(b'\n');
        if self.pending_out() > self.max_out {
            self.gone = Gone::Slow;
            self.out.clear();
            self.out_start = 0;
        }
    }

    /// Writes as much as the socket takes now.
    pub fn flush(&mut self) {
        while self.gone == Gone::No && self.pending_out() > 0 {
            match self.stream.write(&self.out[self.out_start..]) {
                Ok(0) => self.gone = Gone::Closed,
                Ok(n) => self.out_start += n,
                Err(e) if e.kind() == ErrorKind::WouldBlock => break,
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(_) => self.gone = Gone::Closed,
            }
        }
        if self.out_start == self.out.len() {
            self.out.clear();
            self.out_start = 0;
        } else if self.out_start > self.out.len() / 2 {
            self.out.drain(..self.out_start);
            self.out_start = 0;
        }
    }

    /// Starts a server iteration: this client may be read [`READ_BUDGET`] bytes more.
    pub fn begin_iteration(&mut self) {
        self.budget = READ_BUDGET;
    }

    /// Copies the next complete request line into `line` (cleared first; it never needs more
    /// than `max_line` bytes), reading from the socket as needed within this iteration's budget.
    /// At EOF a last line without its newline still counts. No allocation: a flood of empty
    /// lines costs time, bounded by the budget, not memory.
    pub fn read_line_into(&mut self, line: &mut Vec<u8>, now: Instant) -> LineStatus {
        loop {
            let unread = &self.inbuf[self.start..self.filled];
            if let Some(pos) = unread.iter().position(|&b| b == b'\n') {
                if pos > self.max_line {
                    self.read_done = true;
                    return LineStatus::TooLong;
                }
                line.clear();
                line.extend_from_slice(&unread[..pos]);
                self.start += pos + 1;
                self.last_request = now;
                return LineStatus::Line;
            }
            if unread.len() > self.max_line {
                self.read_done = true;
                return LineStatus::TooLong;
            }
            if self.read_done {
                if unread.is_empty() {
                    return LineStatus::Pending;
                }
                line.clear();
                line.extend_from_slice(unread);
                self.start = self.filled;
                self.last_request = now;
                return LineStatus::Line;
            }
            if self.gone != Gone::No || self.budget == 0 || !self.fill() {
                return LineStatus::Pending;
            }
        }
    }

    /// One read into the buffer's free space (the unread part moved to the front first).
    /// Returns false when nothing more can be read now (would block, closed, an error).
    fn fill(&mut self) -> bool {
        if self.start > 0 {
            self.inbuf.copy_within(self.start..self.filled, 0);
            self.filled -= self.start;
            self.start = 0;
        }
        let room = (self.inbuf.len() - self.filled).min(self.budget);
        loop {
            match self.stream.read(&mut self.inbuf[self.filled..self.filled + room]) {
                Ok(0) => {
                    self.read_done = true;
                    return true; // the loop emits a last unterminated line
                }
                Ok(n) => {
                    self.filled += n;
                    self.budget -= n;
                    return true;
                }
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) if e.kind() == ErrorKind::WouldBlock => return false,
                Err(_) => {
                    self.gone = Gone::Closed;
                    return false;
                }
            }
        }
    }

    /// Bytes this client holds in its buffers (input buffer and unsent output's capacity):
    /// bounded by the limits set at accept, whatever it sends.
    pub fn buffered_capacity(&self) -> usize {
        self.inbuf.len() + self.out.capacity()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn pair(max_line: usize, max_out: usize) -> (Client, UnixStream) {
        let (a, b) = UnixStream::pair().unwrap();
        a.set_nonblocking(true).unwrap();
        (Client::new(a, 1, None, max_line, max_out, Instant::now()), b)
    }

    /// Every line available now, and whether one was too long.
    fn lines(c: &mut Client) -> (Vec<Vec<u8>>, bool) {
        c.begin_iteration();
        let mut out = Vec::new();
        let mut line = Vec::new();
        loop {
            match c.read_line_into(&mut line, Instant::now()) {
                LineStatus::Line => out.push(line.clone()),
                LineStatus::TooLong => return (out, true),
                LineStatus::Pending => return (out, false),
            }
        }
    }

    #[test]
    fn splits_lines_across_reads_and_detects_long_ones() {
        let (mut c, mut peer) = pair(16, 4096);
        peer.write_all(b"{\"a\":1}\n{\"b\"").unwrap();
        assert_eq!(lines(&mut c).0, vec![b"{\"a\":1}".to_vec()]);
        peer.write_all(b":2}\n").unwrap();
        assert_eq!(lines(&mut c).0, vec![b"{\"b\":2}".to_vec()]);
        peer.write_all(&[b'x'; 40]).unwrap();
        assert!(lines(&mut c).1);
        assert!(c.read_done);
    }

    #[test]
    fn exact_limit_is_accepted() {
        let (mut c, mut peer) = pair(4, 4096);
        peer.write_all(b"abcd\nabcde\n").unwrap();
        let (l, too_long) = lines(&mut c);
        assert_eq!(l, vec![b"abcd".to_vec()]);
        assert!(too_long);
    }

    #[test]
    fn a_newline_flood_keeps_every_buffer_at_its_size() {
        // Issue 24, hole 3: every line used to allocate a max_line + 1 buffer.
        let (mut c, mut peer) = pair(8192, 4096);
        let before = c.buffered_capacity();
        peer.write_all(&[b'\n'; 64 * 1024]).unwrap();
        let mut line = Vec::with_capacity(8192);
        let mut n = 0;
        c.begin_iteration();
        while c.read_line_into(&mut line, Instant::now()) == LineStatus::Line {
            n += 1;
        }
        assert_eq!(n, 64 * 1024, "every empty line read in one iteration's budget");
        assert_eq!((c.buffered_capacity(), line.capacity()), (before, 8192), "no buffer grew");
    }

    #[test]
    fn a_client_that_does_not_read_is_marked_slow() {
        let (mut c, _peer) = pair(64, 4096);
        let line = json!({"pad": "x".repeat(1000)});
        for _ in 0..100_000 {
            c.send(&line);
            c.flush();
            if c.gone != Gone::No {
                break;
            }
        }
        assert_eq!(c.gone, Gone::Slow);
    }

    #[test]
    fn eof_ends_reading_and_keeps_an_unterminated_last_line() {
        let (mut c, mut peer) = pair(64, 4096);
        peer.write_all(b"{\"cmd\":\"status\"}").unwrap();
        drop(peer);
        assert_eq!(lines(&mut c).0, vec![b"{\"cmd\":\"status\"}".to_vec()]);
        assert!(c.read_done);
    }
}
