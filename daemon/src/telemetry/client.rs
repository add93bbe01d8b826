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

/// What reading produced.
#[derive(Debug, Default)]
pub struct ReadOutcome {
    /// Complete request lines (without newline), in order.
    pub lines: Vec<Vec<u8>>,
    /// A line exceeded the limit (reading stops; the rest of the input is ignored).
    pub too_long: bool,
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
    inbuf: Vec<u8>,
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
    ) -> Self {
        Self {
            stream,
            token,
            peer,
            sub: None,
            read_done: false,
            close_by: None,
            gone: Gone::No,
            inbuf: Vec::with_capacity(max_line + 1),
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

    /// Reads what is available (up to a budget) and splits it into lines.
    pub fn read(&mut self) -> ReadOutcome {
        let mut outcome = ReadOutcome::default();
        let mut chunk = [0u8; 4096];
        let mut budget = READ_BUDGET;
        while !self.read_done && self.gone == Gone::No && budget > 0 {
            match self.stream.read(&mut chunk) {
                Ok(0) => {
                    // EOF: a last line without its newline still counts.
                    self.read_done = true;
                    if !self.inbuf.is_empty() {
                        outcome.lines.push(std::mem::take(&mut self.inbuf));
                    }
                }
                Ok(n) => {
                    budget = budget.saturating_sub(n);
                    if self.split_lines(&chunk[..n], &mut outcome) {
                        outcome.too_long = true;
                        self.read_done = true;
                    }
                }
                Err(e) if e.kind() == ErrorKind::WouldBlock => break,
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(_) => self.gone = Gone::Closed,
            }
        }
        outcome
    }

    /// Appends bytes to the line buffer, moving complete lines out; true when a line is too long.
    fn split_lines(&mut self, mut bytes: &[u8], outcome: &mut ReadOutcome) -> bool {
        while let Some(pos) = bytes.iter().position(|&b| b == b'\n') {
            if self.inbuf.len() + pos > self.max_line {
                return true;
            }
            let mut line = std::mem::replace(&mut self.inbuf, Vec::with_capacity(self.max_line + 1));
            line.extend_from_slice(&bytes[..pos]);
            outcome.lines.push(line);
            bytes = &bytes[pos + 1..];
        }
        if self.inbuf.len() + bytes.len() > self.max_line {
            return true;
        }
        self.inbuf.extend_from_slice(bytes);
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn pair(max_line: usize, max_out: usize) -> (Client, UnixStream) {
        let (a, b) = UnixStream::pair().unwrap();
        a.set_nonblocking(true).unwrap();
        (Client::new(a, 1, None, max_line, max_out), b)
    }

    #[test]
    fn splits_lines_across_reads_and_detects_long_ones() {
        let (mut c, mut peer) = pair(16, 4096);
        peer.write_all(b"{\"a\":1}\n{\"b\"").unwrap();
        assert_eq!(c.read().lines, vec![b"{\"a\":1}".to_vec()]);
        peer.write_all(b":2}\n").unwrap();
        assert_eq!(c.read().lines, vec![b"{\"b\":2}".to_vec()]);
        peer.write_all(&[b'x'; 40]).unwrap();
        assert!(c.read().too_long);
        assert!(c.read_done);
    }

    #[test]
    fn exact_limit_is_accepted() {
        let (mut c, mut peer) = pair(4, 4096);
        peer.write_all(b"abcd\nabcde\n").unwrap();
        let o = c.read();
        assert_eq!(o.lines, vec![b"abcd".to_vec()]);
        assert!(o.too_long);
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
        let o = c.read();
        assert_eq!(o.lines, vec![b"{\"cmd\":\"status\"}".to_vec()]);
        assert!(c.read_done);
    }
}
