//! The wire protocol: one JSON object per line each way.
//!
//! Requests: `{"cmd": "status" | "stats" | "subscribe" | "unsubscribe" | "arm" | "start" | "stop"}`,
//! with an optional `"id"` (any JSON value, echoed in the reply) and, for `subscribe`, an
//! optional `"hz"` (default [`DEFAULT_SUBSCRIBE_HZ`]). Every reply line has `"ok"` and `"type"`
//! (or, on failure, `"error": {"code", "name", "message"}` with a stable [`RequestError::code`]).

use super::record::OperatorCommand;
use serde_json::{Map, Value, json};

/// Rate of a `subscribe` without `"hz"`.
pub const DEFAULT_SUBSCRIBE_HZ: f64 = 10.0;

/// What a client asked for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RequestKind {
    /// Phase, interlock state, trips, RT permissions, uptime, version.
    Status,
    /// Histograms and counters.
    Stats,
    /// Stream samples at this rate (Hz, checked against the config by the server).
    Subscribe(f64),
    /// Stop streaming.
    Unsubscribe,
    /// A command for the control thread.
    Command(OperatorCommand),
}

/// A parsed request line.
#[derive(Debug, Clone, PartialEq)]
pub struct Request {
    /// The client's `"id"`, echoed back (Null when absent).
    pub id: Value,
    /// What to do.
    pub kind: RequestKind,
}

/// Why a request was not served. Codes are stable (800 block, after the setup errors).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RequestError {
    /// The line is not JSON.
    #[error("malformed JSON: {0}")]
    MalformedJson(String),
    /// JSON, but not a request object (no string "cmd", a field of the wrong type).
    #[error("invalid request: {0}")]
    InvalidRequest(&'static str),
    /// "cmd" names no command.
    #[error("unknown cmd {0:?} (expected status, stats, subscribe, unsubscribe, arm, start, stop)")]
    UnknownCommand(String),
    /// The line is longer than `telemetry.max_request_bytes`; the connection is closed.
    #[error("request longer than {limit} bytes (telemetry.max_request_bytes); closing")]
    RequestTooLong {
        /// The limit.
        limit: usize,
    },
    /// The peer may not arm or start (telemetry.command_uids / command_gids).
    #[error("not authorised: uid {uid} may not {cmd} (see telemetry.command_uids / command_gids)")]
    NotAuthorised {
        /// The command.
        cmd: &'static str,
        /// The peer's uid as text ("unknown" when SO_PEERCRED failed).
        uid: String,
    },
    /// `subscribe` rate outside 0 < hz <= telemetry.subscribe_max_hz.
    #[error("hz {hz} out of range: 0 < hz <= {max} (telemetry.subscribe_max_hz)")]
    HzOutOfRange {
        /// The requested rate.
        hz: f64,
        /// The configured maximum.
        max: f64,
    },
    /// The control thread did not answer in time.
    #[error("control thread did not answer {cmd} within {ms} ms")]
    ControlTimeout {
        /// The command.
        cmd: &'static str,
        /// The timeout.
        ms: u64,
    },
    /// Connection refused: `telemetry.max_clients` are connected.
    #[error("too many clients ({max} connected, telemetry.max_clients); closing")]
    TooManyClients {
        /// The limit.
        max: usize,
    },
    /// The command queue to the control thread is full, or too many commands await an answer.
    #[error("command queue full: {cmd} not forwarded")]
    CommandQueueFull {
        /// The command.
        cmd: &'static str,
    },
    /// The connection completed no request line within its bound (`telemetry.idle_timeout_s`,
    /// or a reserved stop slot's); closing.
    #[error("no request for {secs} s (telemetry.idle_timeout_s); closing")]
    IdleTimeout {
        /// The bound (s).
        secs: f64,
    },
    /// The control thread refused the command.
    #[error("control thread refused {cmd}: {message} (control code {control_code})")]
    CommandRefused {
        /// The command.
        cmd: &'static str,
        /// The control thread's code.
        control_code: u16,
        /// Its reason.
        message: &'static str,
    },
}

impl RequestError {
    /// Stable numeric code.
    pub fn code(&self) -> u16 {
        match self {
            Self::MalformedJson(_) => 810,
            Self::InvalidRequest(_) => 811,
            Self::UnknownCommand(_) => 812,
            Self::RequestTooLong { .. } => 813,
            Self::NotAuthorised { .. } => 814,
            Self::HzOutOfRange { .. } => 815,
            Self::ControlTimeout { .. } => 816,
            Self::TooManyClients { .. } => 817,
            Self::CommandQueueFull { .. } => 818,
            Self::CommandRefused { .. } => 819,
            Self::IdleTimeout { .. } => 820,
        }
    }

    /// Stable snake_case name, so scripts need not remember numbers.
    pub fn name(&self) -> &'static str {
        match self {
            Self::MalformedJson(_) => "malformed_json",
            Self::InvalidRequest(_) => "invalid_request",
            Self::UnknownCommand(_) => "unknown_cmd",
            Self::RequestTooLong { .. } => "request_too_long",
            Self::NotAuthorised { .. } => "not_authorised",
            Self::HzOutOfRange { .. } => "hz_out_of_range",
            Self::ControlTimeout { .. } => "control_timeout",
            Self::TooManyClients { .. } => "too_many_clients",
            Self::CommandQueueFull { .. } => "command_queue_full",
            Self::CommandRefused { .. } => "command_refused",
            Self::IdleTimeout { .. } => "idle_timeout",
        }
    }
}

/// Longest part of a bad value quoted back in an error message.
const QUOTE_MAX: usize = 64;

/// Parses one request line (without its newline). The id is returned even for a bad request
/// when it could be read, so that the error reply can carry it.
pub fn parse_request(line: &[u8]) -> Result<Request, (Value, RequestError)> {
    let v: Value = serde_json::from_slice(line)
        .map_err(|e| (Value::Null, RequestError::MalformedJson(e.to_string())))?;
    let Value::Object(obj) = v else {
        return Err((Value::Null, RequestError::InvalidRequest("a request is a JSON object")));
    };
    let id = obj.get("id").cloned().unwrap_or(Value::Null);
    let fail = |e| Err((id.clone(), e));
    let cmd = match obj.get("cmd") {
        Some(Value::String(s)) => s.as_str(),
        Some(_) => return fail(RequestError::InvalidRequest("\"cmd\" must be a string")),
        None => return fail(RequestError::InvalidRequest("missing \"cmd\"")),
    };
    let kind = match cmd {
        "status" => RequestKind::Status,
        "stats" => RequestKind::Stats,
        "subscribe" => match obj.get("hz").map(Value::as_f64) {
            None => RequestKind::Subscribe(DEFAULT_SUBSCRIBE_HZ),
            Some(Some(hz)) => RequestKind::Subscribe(hz),
            Some(None) => return fail(RequestError::InvalidRequest("\"hz\" must be a number")),
        },
        "unsubscribe" => RequestKind::Unsubscribe,
        "arm" => RequestKind::Command(OperatorCommand::Arm),
        "start" => RequestKind::Command(OperatorCommand::Start),
        "stop" => RequestKind::Command(OperatorCommand::Stop),
        other => return fail(RequestError::UnknownCommand(other.chars().take(QUOTE_MAX).collect())),
    };
    Ok(Request { id, kind })
}

fn envelope(ok: bool, id: &Value) -> Map<String, Value> {
    let mut m = Map::new();
    m.insert("ok".into(), Value::Bool(ok));
    if !id.is_null() {
        m.insert("id".into(), id.clone());
    }
    m
}

/// A success reply: `{"ok": true, "id": .., "type": kind, ..body}`.
pub fn ok_reply(id: &Value, kind: &str, body: Value) -> Value {
    let mut m = envelope(true, id);
    m.insert("type".into(), Value::String(kind.into()));
    if let Value::Object(b) = body {
        m.extend(b);
    }
    Value::Object(m)
}

/// An error reply: `{"ok": false, "id": .., "error": {"code", "name", "message"}}`.
pub fn error_reply(id: &Value, e: &RequestError) -> Value {
    let mut err = json!({ "code": e.code(), "name": e.name(), "message": e.to_string() });
    if let RequestError::CommandRefused { control_code, .. } = e {
        err["control_code"] = json!(control_code);
    }
    let mut m = envelope(false, id);
    m.insert("error".into(), err);
    Value::Object(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err_code(line: &str) -> u16 {
        parse_request(line.as_bytes()).unwrap_err().1.code()
    }

    #[test]
    fn parses_every_command_and_the_id() {
        let r = parse_request(br#"{"cmd":"subscribe","hz":25,"id":7}"#).unwrap();
        assert_eq!(r, Request { id: json!(7), kind: RequestKind::Subscribe(25.0) });
        let r = parse_request(br#"{"cmd":"arm","id":"a"}"#).unwrap();
        assert_eq!(r.kind, RequestKind::Command(OperatorCommand::Arm));
        assert_eq!(parse_request(br#"{"cmd":"status"}"#).unwrap().id, Value::Null);
        assert_eq!(
            parse_request(br#"{"cmd":"subscribe"}"#).unwrap().kind,
            RequestKind::Subscribe(DEFAULT_SUBSCRIBE_HZ)
        );
    }

    #[test]
    fn bad_requests_get_their_codes() {
        assert_eq!(err_code("{nope"), 810);
        assert_eq!(parse_request(&[0xff, 0xfe, b'{']).unwrap_err().1.code(), 810);
        assert_eq!(err_code("[1,2]"), 811);
        assert_eq!(err_code(r#"{"cmd":5}"#), 811);
        assert_eq!(err_code(r#"{"id":1}"#), 811);
        assert_eq!(err_code(r#"{"cmd":"subscribe","hz":"fast"}"#), 811);
        assert_eq!(err_code(r#"{"cmd":"dance"}"#), 812);
        let (id, _) = parse_request(br#"{"cmd":"dance","id":3}"#).unwrap_err();
        assert_eq!(id, json!(3));
    }

    #[test]
    fn replies_carry_ok_id_and_error() {
        let r = error_reply(&json!(4), &RequestError::UnknownCommand("x".into()));
        assert_eq!(r["ok"], json!(false));
        assert_eq!(r["id"], json!(4));
        assert_eq!(r["error"]["code"], json!(812));
        assert!(r["error"]["message"].as_str().unwrap().contains("\"x\""));
        let r = ok_reply(&Value::Null, "status", json!({"phase": "idle"}));
        assert_eq!(r, json!({"ok": true, "type": "status", "phase": "idle"}));
    }
}
