//! Why the telemetry server could not start or keep running. Codes are in the 800 block and are
//! part of the interface (exit statuses, logs): never renumber, only append.

use std::path::PathBuf;

/// A setup or OS failure of the telemetry socket.
#[derive(Debug, thiserror::Error)]
pub enum TelemetryError {
    /// The socket's directory does not exist (under systemd, `RuntimeDirectory=strokerd` makes it).
    #[error("{}: telemetry socket directory does not exist (systemd's RuntimeDirectory= creates it)", path.display())]
    NoDirectory {
        /// The socket path.
        path: PathBuf,
    },
    /// Something that is not a socket is in the way: it is never removed.
    #[error("{}: exists and is not a socket; refusing to remove it", path.display())]
    NotASocket {
        /// The socket path.
        path: PathBuf,
    },
    /// Binding, removing a stale socket or setting the socket options failed.
    #[error("{}: cannot bind telemetry socket: {source}", path.display())]
    Bind {
        /// The socket path.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// `poll` failed with something other than EINTR.
    #[error("telemetry poll failed: {source}")]
    Poll {
        /// The OS error.
        source: std::io::Error,
    },
}

impl TelemetryError {
    /// Stable numeric code.
    pub fn code(&self) -> u16 {
        match self {
            Self::NoDirectory { .. } => 800,
            Self::NotASocket { .. } => 801,
            Self::Bind { .. } => 802,
            Self::Poll { .. } => 803,
        }
    }
}
