//! The telemetry socket's input side: the request parser (telemetry/protocol.rs) on one line,
//! and the bounded line reader (telemetry/client.rs, `Client::read`) on a real Unix socket pair
//! fed in chunks, each line it yields then parsed as the server does. The reader is checked
//! against a plain split of the bytes: same lines, none longer than the limit.

use crate::engine::Target;
use crate::outcome::{self, Outcome};
use std::io::Write as _;
use std::os::unix::net::UnixStream;
use std::time::Instant;
use strokerd::telemetry::client::{Client, LineStatus};
use strokerd::telemetry::protocol::{RequestKind, parse_request};

/// The two telemetry targets.
pub const TARGETS: &[Target] = &[
    Target {
        name: "telemetry_request",
        about: "parse_request on one line",
        run: request,
        max_len: 4096,
        structured: None,
        seeds: request_seeds,
    },
    Target {
        name: "telemetry_lines",
        about: "Client::read over a socket pair (limit and chunking from the first bytes), then parse_request",
        run: lines,
        max_len: 8192,
        structured: None,
        seeds: line_seeds,
    },
];

fn request_outcome(line: &[u8]) -> Outcome {
    match parse_request(line) {
        Ok(r) => outcome::ok(match r.kind {
            RequestKind::Status => "status",
            RequestKind::Stats => "stats",
            RequestKind::Subscribe(_) => "subscribe",
            RequestKind::Unsubscribe => "unsubscribe",
            RequestKind::Command(_) => "command",
        }),
        Err((_, e)) => outcome::err(e.code().into(), e.name()),
    }
}

fn request(input: &[u8]) -> Outcome {
    request_outcome(input)
}

/// What the reader must produce for `data` with no line over the limit: the `\n`-separated
/// lines, the unterminated last one included when not empty.
fn expected_lines(data: &[u8]) -> Vec<Vec<u8>> {
    let mut v: Vec<Vec<u8>> = data.split(|&b| b == b'\n').map(<[u8]>::to_vec).collect();
    if v.last().is_some_and(Vec::is_empty) {
        v.pop();
    }
    v
}

/// One server iteration of the reader: every complete line into `got`; true on a too-long one.
fn read_lines(c: &mut Client, got: &mut Vec<Vec<u8>>) -> bool {
    c.begin_iteration();
    let mut line = Vec::new();
    loop {
        match c.read_line_into(&mut line, Instant::now()) {
            LineStatus::Line => got.push(line.clone()),
            LineStatus::TooLong => return true,
            LineStatus::Pending => return false,
        }
    }
}

fn lines(input: &[u8]) -> Outcome {
    let [a, b, data @ ..] = input else { return outcome::ok("no parameters") };
    let max_line = 1 + usize::from(*a);
    let chunk = 1 + usize::from(b % 64);
    let Ok((ours, mut peer)) = UnixStream::pair() else { return outcome::ok("no socket pair") };
    if ours.set_nonblocking(true).is_err() || peer.set_nonblocking(true).is_err() {
        return outcome::ok("no socket pair");
    }
    let mut c = Client::new(ours, 1, None, max_line, 1 << 16, Instant::now());
    let (mut got, mut too_long) = (Vec::new(), false);
    // Both ends nonblocking: a write the socket cannot take now waits for a read, and writing
    // stops once the reader has stopped (as the server then closes the connection).
    'feed: for mut part in data.chunks(chunk) {
        while !part.is_empty() && !c.read_done {
            match peer.write(part) {
                Ok(n) => part = &part[n..],
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {}
                Err(_) => break 'feed,
            }
            too_long |= read_lines(&mut c, &mut got);
        }
    }
    drop(peer);
    for _ in 0..4 {
        if c.read_done {
            break;
        }
        too_long |= read_lines(&mut c, &mut got);
    }
    assert!(c.read_done, "the reader stops at EOF");
    assert!(got.iter().all(|l| l.len() <= max_line), "a line longer than {max_line} bytes passed the reader");
    let want = expected_lines(data);
    if too_long {
        assert!(want.iter().any(|l| l.len() > max_line), "too_long without a line over {max_line} bytes");
        assert!(want.starts_with(&got), "the lines before a too-long one are the input's");
    } else {
        assert_eq!(got, want, "the reader's lines are the input's lines");
    }
    let mut key = format!("{}/{}", too_long, got.len().min(3));
    for l in got.iter().take(3) {
        key.push_str(&format!("/{:?}", request_outcome(l)));
    }
    outcome::ok(&key)
}

/// Request lines as strokectl and scripts send them, and malformed ones.
const REQUESTS: &[&str] = &[
    r#"{"cmd":"status"}"#,
    r#"{"cmd":"stats","id":7}"#,
    r#"{"cmd":"subscribe","hz":20,"id":"s1"}"#,
    r#"{"cmd":"subscribe"}"#,
    r#"{"cmd":"subscribe","hz":"fast"}"#,
    r#"{"cmd":"unsubscribe","id":[1,2]}"#,
    r#"{"cmd":"arm","id":{"who":"op"}}"#,
    r#"{"cmd":"start"}"#,
    r#"{"cmd":"stop","id":null}"#,
    r#"{"cmd":"reboot"}"#,
    r#"{"cmd":5}"#,
    r#"{"id":1}"#,
    r#"["status"]"#,
    r#"{"cmd":"status""#,
    r#"{"cmd":"subscribe","hz":1e400}"#,
    "\u{feff}{\"cmd\":\"status\"}",
];

fn request_seeds() -> Vec<Vec<u8>> {
    REQUESTS.iter().map(|r| r.as_bytes().to_vec()).collect()
}

fn line_seeds() -> Vec<Vec<u8>> {
    let mut all = vec![255u8, 7];
    for r in REQUESTS {
        all.extend_from_slice(r.as_bytes());
        all.push(b'\n');
    }
    let mut short = vec![20u8, 0];
    short.extend_from_slice(b"{\"cmd\":\"status\"}\n{\"cmd\":\"subscribe\",\"hz\":5}\n{\"cmd\":\"stop\"}");
    let mut crlf = vec![64u8, 3];
    crlf.extend_from_slice(b"{\"cmd\":\"stats\"}\r\n\n\n{\"cmd\":\"arm\"}\n");
    vec![all, short, crlf]
}
