//! sd_notify without libsystemd: datagrams to the socket systemd names in `NOTIFY_SOCKET`.
//!
//! `Type=notify` makes systemd wait for `READY=1` (the daemon is up, disarmed and its control loop
//! running) and `WatchdogSec=` makes it restart the service unless `WATCHDOG=1` keeps arriving.
//! The socket is nonblocking: a full manager queue is an EAGAIN error, never a stall. With
//! `NOTIFY_SOCKET` unset (a shell, a test) the notifier is inert and every send is a no-op.
//! Both a filesystem path and an abstract `@name` are accepted, as systemd does.

use std::ffi::OsStr;
use std::os::linux::net::SocketAddrExt;
use std::os::unix::ffi::OsStrExt;
use std::os::unix::net::{SocketAddr, UnixDatagram};
use std::time::Duration;

use super::error::RtError;

/// Longest STATUS= text sent; longer text is cut (at a UTF-8 boundary) rather than allocated.
pub const MAX_STATUS: usize = 240;

/// Sends service-state notifications to systemd, or nothing when not run under it.
#[derive(Debug)]
pub struct Notifier {
    target: Option<(UnixDatagram, SocketAddr)>,
    setup_error: Option<RtError>,
}

impl Notifier {
    /// The notifier for `NOTIFY_SOCKET` from the environment; inert when it is unset or empty,
    /// and when it is unusable (then [`Notifier::setup_error`] says why).
    pub fn from_env() -> Notifier {
        Self::for_socket(std::env::var_os("NOTIFY_SOCKET").as_deref())
    }

    /// The notifier for a `NOTIFY_SOCKET` value (an absolute path or `@abstract`); None is inert.
    pub fn for_socket(value: Option<&OsStr>) -> Notifier {
        let inert = |e| Notifier { target: None, setup_error: e };
        let Some(value) = value.filter(|v| !v.is_empty()) else { return inert(None) };
        match Self::connect(value.as_bytes()) {
            Ok(target) => Notifier { target: Some(target), setup_error: None },
            Err(e) => inert(Some(e)),
        }
    }

    /// An inert notifier (no socket): every send succeeds and does nothing.
    pub fn inert() -> Notifier {
        Notifier { target: None, setup_error: None }
    }

    fn connect(value: &[u8]) -> Result<(UnixDatagram, SocketAddr), RtError> {
        let bad =
            |e: std::io::Error| RtError::NotifyAddress { errno: e.raw_os_error().unwrap_or(libc::EINVAL) };
        let addr = match value {
            [b'@', name @ ..] => SocketAddr::from_abstract_name(name).map_err(bad)?,
            [b'/', ..] => SocketAddr::from_pathname(OsStr::from_bytes(value)).map_err(bad)?,
            _ => return Err(RtError::NotifyAddress { errno: libc::EINVAL }),
        };
        let sock = UnixDatagram::unbound().map_err(bad)?;
        sock.set_nonblocking(true).map_err(bad)?;
        Ok((sock, addr))
    }

    /// True when notifications go somewhere (running under systemd with `Type=notify`).
    pub fn is_active(&self) -> bool {
        self.target.is_some()
    }

    /// Why `NOTIFY_SOCKET` was set but could not be used, for the startup warning.
    pub fn setup_error(&self) -> Option<RtError> {
        self.setup_error
    }

    /// Sends one raw state datagram (e.g. `b"READY=1"`); Ok without doing anything when inert.
    pub fn send_state(&self, state: &[u8]) -> Result<(), RtError> {
        let Some((sock, addr)) = &self.target else { return Ok(()) };
        match sock.send_to_addr(state, addr) {
            Ok(_) => Ok(()),
            Err(e) => Err(RtError::NotifySend { errno: e.raw_os_error().unwrap_or(libc::EIO) }),
        }
    }

    /// `READY=1`: startup finished (config valid, threads running, robot disarmed).
    pub fn ready(&self) -> Result<(), RtError> {
        self.send_state(b"READY=1")
    }

    /// `WATCHDOG=1`: the service is alive (send only while the control loop is healthy).
    pub fn watchdog(&self) -> Result<(), RtError> {
        self.send_state(b"WATCHDOG=1")
    }

    /// `STOPPING=1`: an orderly shutdown began (the arm is being brought to a stop).
    pub fn stopping(&self) -> Result<(), RtError> {
        self.send_state(b"STOPPING=1")
    }

    /// `STATUS=text` for `systemctl status`; newlines end the text and at most [`MAX_STATUS`]
    /// bytes are sent, from a stack buffer.
    pub fn status(&self, text: &str) -> Result<(), RtError> {
        const PREFIX: &[u8] = b"STATUS=";
        let mut buf = [0u8; PREFIX.len() + MAX_STATUS];
        buf[..PREFIX.len()].copy_from_slice(PREFIX);
        let line = text.split('\n').next().unwrap_or("");
        let mut n = line.len().min(MAX_STATUS);
        while !line.is_char_boundary(n) {
            n -= 1;
        }
        buf[PREFIX.len()..PREFIX.len() + n].copy_from_slice(&line.as_bytes()[..n]);
        self.send_state(&buf[..PREFIX.len() + n])
    }
}

/// The watchdog timeout systemd enforces (`WATCHDOG_USEC`), if it applies to this process
/// (`WATCHDOG_PID` unset or equal to our pid). Feed it every half of this.
pub fn watchdog_interval() -> Option<Duration> {
    let usec = std::env::var("WATCHDOG_USEC").ok();
    let pid = std::env::var("WATCHDOG_PID").ok();
    parse_watchdog(usec.as_deref(), pid.as_deref(), std::process::id())
}

/// [`watchdog_interval`] on explicit values: None when unset, malformed, zero or meant for
/// another pid.
pub fn parse_watchdog(usec: Option<&str>, pid: Option<&str>, our_pid: u32) -> Option<Duration> {
    if let Some(pid) = pid
        && pid.trim().parse::<u32>().ok() != Some(our_pid)
    {
        return None;
    }
    let usec = usec?.trim().parse::<u64>().ok().filter(|&u| u > 0)?;
    Some(Duration::from_micros(usec))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn watchdog_environment_parsing() {
        assert_eq!(parse_watchdog(Some("2000000"), None, 7), Some(Duration::from_secs(2)));
        assert_eq!(parse_watchdog(Some("2000000"), Some("7"), 7), Some(Duration::from_secs(2)));
        assert_eq!(parse_watchdog(Some("2000000"), Some("8"), 7), None);
        assert_eq!(parse_watchdog(Some("2000000"), Some("x"), 7), None);
        assert_eq!(parse_watchdog(Some("0"), None, 7), None);
        assert_eq!(parse_watchdog(Some("-5"), None, 7), None);
        assert_eq!(parse_watchdog(None, None, 7), None);
    }

    #[test]
    fn unset_or_bad_socket_is_inert() {
        let n = Notifier::for_socket(None);
        assert!(!n.is_active() && n.setup_error().is_none());
        assert_eq!(n.ready(), Ok(()));
        let n = Notifier::for_socket(Some(OsStr::new("relative/path")));
        assert!(!n.is_active());
        assert_eq!(n.setup_error().map(|e| e.code()), Some(907));
        let long = format!("/{}", "x".repeat(200));
        assert!(!Notifier::for_socket(Some(OsStr::new(&long))).is_active());
    }

    #[test]
    fn states_arrive_at_a_path_and_an_abstract_socket() {
        let dir = std::env::temp_dir().join(format!("strokerd-notify-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("notify.sock");
        let _ = std::fs::remove_file(&path);
        let rx = UnixDatagram::bind(&path).unwrap();
        let n = Notifier::for_socket(Some(path.as_os_str()));
        assert!(n.is_active());
        n.ready().unwrap();
        n.status("tracking — fitness 0.93\nsecond line").unwrap();
        n.stopping().unwrap();
        n.status(&"é".repeat(500)).unwrap();
        let mut buf = [0u8; 512];
        let mut got = Vec::new();
        for _ in 0..4 {
            let k = rx.recv(&mut buf).unwrap();
            got.push(String::from_utf8(buf[..k].to_vec()).unwrap());
        }
        let long = format!("STATUS={}", "é".repeat(MAX_STATUS / 2));
        assert_eq!(got, ["READY=1", "STATUS=tracking — fitness 0.93", "STOPPING=1", long.as_str()]);
        std::fs::remove_dir_all(&dir).unwrap();

        let name = format!("@strokerd-notify-test-{}", std::process::id());
        let rx =
            UnixDatagram::bind_addr(&SocketAddr::from_abstract_name(&name.as_bytes()[1..]).unwrap()).unwrap();
        Notifier::for_socket(Some(OsStr::new(&name))).watchdog().unwrap();
        let k = rx.recv(&mut buf).unwrap();
        assert_eq!(&buf[..k], b"WATCHDOG=1");
    }
}
