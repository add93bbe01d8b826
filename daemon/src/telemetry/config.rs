//! `[telemetry]`: the Unix socket's path, its bounds, and who may send motion commands.

use rt_core::Error;
use rt_core::error::check_range;
use serde::Deserialize;
use std::path::PathBuf;

/// Longest socket path the kernel accepts (`sockaddr_un.sun_path` is 108 bytes with the NUL).
const MAX_SOCKET_PATH: usize = 107;

/// The permission bits a socket's mode may have: read and write for owner, group and others.
/// Connecting needs write permission, so these decide who may read telemetry and send `stop`
/// (arm and start are gated by SO_PEERCRED). Execute, setuid, setgid and sticky mean nothing on
/// a socket: a mode with them (0o777, 0o1777) is a directory's mode copied by mistake.
pub const SOCKET_MODE_BITS: u32 = 0o666;

/// `[telemetry]` as written in the TOML file; every key defaulted.
#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct TelemetrySection {
    /// Where the socket is bound. Under systemd its directory comes from `RuntimeDirectory=`.
    pub socket_path: String,
    /// Permission bits of the socket file (connecting needs write permission): who may read.
    pub socket_mode: u32,
    /// Clients served at once; one more is told "too many clients" and closed.
    pub max_clients: u32,
    /// Longest request line (bytes, without the newline); longer → error, then closed.
    pub max_request_bytes: u32,
    /// Unsent output a client may accumulate (bytes); beyond it the client is dropped.
    pub max_pending_output_bytes: u32,
    /// Peer uids (SO_PEERCRED) allowed to `arm` and `start`, besides the daemon's own uid.
    pub command_uids: Vec<u32>,
    /// Peer primary gids allowed to `arm` and `start`.
    pub command_gids: Vec<u32>,
    /// Whether a peer with the daemon's own effective uid may `arm` and `start`.
    pub allow_daemon_uid: bool,
    /// Highest `subscribe` rate (Hz).
    pub subscribe_max_hz: f64,
    /// How long to wait for the control thread to answer a command (ms).
    pub command_timeout_ms: u32,
    /// A client that completes no request line for this long is closed, unless subscribed (s).
    pub idle_timeout_s: f64,
}

impl Default for TelemetrySection {
    fn default() -> Self {
        Self {
            socket_path: "/run/strokerd/telemetry.sock".into(),
            socket_mode: 0o666,
            max_clients: 8,
            max_request_bytes: 1024,
            max_pending_output_bytes: 262_144,
            command_uids: Vec::new(),
            command_gids: Vec::new(),
            allow_daemon_uid: true,
            subscribe_max_hz: 100.0,
            command_timeout_ms: 1000,
            idle_timeout_s: 10.0,
        }
    }
}

/// The validated settings the server runs with.
#[derive(Debug, Clone, PartialEq)]
pub struct TelemetryConfig {
    /// Socket path.
    pub socket_path: PathBuf,
    /// Socket file permission bits (within [`SOCKET_MODE_BITS`]).
    pub socket_mode: u32,
    /// Clients served at once (1..=64).
    pub max_clients: usize,
    /// Longest request line (64..=65536 bytes).
    pub max_request_bytes: usize,
    /// Per-client output bound (4096..=16 MiB bytes).
    pub max_pending_output_bytes: usize,
    /// Uids allowed to arm/start.
    pub command_uids: Vec<u32>,
    /// Gids allowed to arm/start.
    pub command_gids: Vec<u32>,
    /// The daemon's own euid may arm/start.
    pub allow_daemon_uid: bool,
    /// Highest subscribe rate (Hz, 0.1..=1000).
    pub subscribe_max_hz: f64,
    /// Command answer timeout (ms, 10..=10000).
    pub command_timeout_ms: u64,
    /// Idle bound of a client that is not subscribed (s, 0.5..=3600).
    pub idle_timeout_s: f64,
}

impl Default for TelemetryConfig {
    fn default() -> Self {
        let s = TelemetrySection::default();
        Self {
            socket_path: PathBuf::from(&s.socket_path),
            socket_mode: s.socket_mode,
            max_clients: s.max_clients as usize,
            max_request_bytes: s.max_request_bytes as usize,
            max_pending_output_bytes: s.max_pending_output_bytes as usize,
            command_uids: s.command_uids,
            command_gids: s.command_gids,
            allow_daemon_uid: s.allow_daemon_uid,
            subscribe_max_hz: s.subscribe_max_hz,
            command_timeout_ms: u64::from(s.command_timeout_ms),
            idle_timeout_s: s.idle_timeout_s,
        }
    }
}

impl TelemetrySection {
    /// Checks every value, naming the first bad key.
    pub fn validate(&self) -> Result<TelemetryConfig, Error> {
        let len = self.socket_path.len();
        if len == 0 || len > MAX_SOCKET_PATH || self.socket_path.contains('\0') {
            return Err(Error::InvalidConfig {
                key: "telemetry.socket_path",
                value: len as f64,
                allowed: "a path of 1..=107 bytes without NUL (the value shown is its length)",
            });
        }
        if self.socket_mode & !SOCKET_MODE_BITS != 0 {
            return Err(Error::InvalidConfig {
                key: "telemetry.socket_mode",
                value: f64::from(self.socket_mode),
                allowed: "read/write bits only, within 0o666 (e.g. 0o660; execute, setuid, setgid and \
                          sticky mean nothing on a socket)",
            });
        }
        check_range("telemetry.max_clients", f64::from(self.max_clients), 1.0, 64.0, "1..=64")?;
        check_range(
            "telemetry.max_request_bytes",
            f64::from(self.max_request_bytes),
            64.0,
            65_536.0,
            "64..=65536 bytes",
        )?;
        check_range(
            "telemetry.max_pending_output_bytes",
            f64::from(self.max_pending_output_bytes),
            4096.0,
            16_777_216.0,
            "4096..=16777216 bytes",
        )?;
        check_range("telemetry.subscribe_max_hz", self.subscribe_max_hz, 0.1, 1000.0, "0.1..=1000 Hz")?;
        check_range(
            "telemetry.command_timeout_ms",
            f64::from(self.command_timeout_ms),
            10.0,
            10_000.0,
            "10..=10000 ms",
        )?;
        check_range("telemetry.idle_timeout_s", self.idle_timeout_s, 0.5, 3600.0, "0.5..=3600 s")?;
        for (key, list) in
            [("telemetry.command_uids", &self.command_uids), ("telemetry.command_gids", &self.command_gids)]
        {
            if list.len() > 64 {
                return Err(Error::InvalidConfig {
                    key,
                    value: list.len() as f64,
                    allowed: "at most 64 entries (the value shown is the count)",
                });
            }
        }
        Ok(TelemetryConfig {
            socket_path: PathBuf::from(&self.socket_path),
            socket_mode: self.socket_mode,
            max_clients: self.max_clients as usize,
            max_request_bytes: self.max_request_bytes as usize,
            max_pending_output_bytes: self.max_pending_output_bytes as usize,
            command_uids: self.command_uids.clone(),
            command_gids: self.command_gids.clone(),
            allow_daemon_uid: self.allow_daemon_uid,
            subscribe_max_hz: self.subscribe_max_hz,
            command_timeout_ms: u64::from(self.command_timeout_ms),
            idle_timeout_s: self.idle_timeout_s,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key_of(e: Error) -> &'static str {
        match e {
            Error::InvalidConfig { key, .. } => key,
            _ => "other",
        }
    }

    #[test]
    fn defaults_are_valid() {
        let c = TelemetrySection::default().validate().unwrap();
        assert_eq!(c.socket_path, PathBuf::from("/run/strokerd/telemetry.sock"));
        assert_eq!(c.max_clients, 8);
        assert_eq!(c, TelemetryConfig::default());
    }

    #[test]
    fn out_of_range_names_the_key() {
        let bad = |f: fn(&mut TelemetrySection)| {
            let mut s = TelemetrySection::default();
            f(&mut s);
            key_of(s.validate().unwrap_err())
        };
        assert_eq!(bad(|s| s.socket_mode = 0o1777), "telemetry.socket_mode");
        assert_eq!(bad(|s| s.socket_mode = 0o777), "telemetry.socket_mode");
        assert_eq!(bad(|s| s.socket_mode = 0o667), "telemetry.socket_mode");
        assert_eq!(bad(|s| s.socket_mode = 0o4666), "telemetry.socket_mode");
        for ok in [0o666, 0o660, 0o600, 0o644, 0o0] {
            let s = TelemetrySection { socket_mode: ok, ..TelemetrySection::default() };
            assert_eq!(s.validate().map(|c| c.socket_mode), Ok(ok), "{ok:o}");
        }
        assert_eq!(bad(|s| s.max_clients = 0), "telemetry.max_clients");
        assert_eq!(bad(|s| s.max_clients = 65), "telemetry.max_clients");
        assert_eq!(bad(|s| s.max_request_bytes = 63), "telemetry.max_request_bytes");
        assert_eq!(bad(|s| s.max_request_bytes = 65_537), "telemetry.max_request_bytes");
        assert_eq!(bad(|s| s.max_pending_output_bytes = 10), "telemetry.max_pending_output_bytes");
        assert_eq!(bad(|s| s.subscribe_max_hz = f64::NAN), "telemetry.subscribe_max_hz");
        assert_eq!(bad(|s| s.subscribe_max_hz = 0.0), "telemetry.subscribe_max_hz");
        assert_eq!(bad(|s| s.command_timeout_ms = 5), "telemetry.command_timeout_ms");
        assert_eq!(bad(|s| s.idle_timeout_s = f64::NAN), "telemetry.idle_timeout_s");
        assert_eq!(bad(|s| s.idle_timeout_s = 0.1), "telemetry.idle_timeout_s");
        assert_eq!(bad(|s| s.socket_path = String::new()), "telemetry.socket_path");
        assert_eq!(bad(|s| s.socket_path = "x".repeat(200)), "telemetry.socket_path");
        assert_eq!(bad(|s| s.command_gids = vec![1; 65]), "telemetry.command_gids");
    }

    #[test]
    fn parses_toml_and_rejects_unknown_keys() {
        let s: TelemetrySection =
            toml::from_str("max_clients = 3\ncommand_uids = [1000]\nsocket_mode = 0o660").unwrap();
        assert_eq!(s.socket_mode, 0o660);
        assert_eq!(s.max_clients, 3);
        assert_eq!(s.command_uids, vec![1000]);
        assert_eq!(s.max_request_bytes, 1024);
        assert!(toml::from_str::<TelemetrySection>("max_client = 3").is_err());
    }
}
