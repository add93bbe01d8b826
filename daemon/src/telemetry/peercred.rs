//! Who is on the other end of a Unix socket (SO_PEERCRED), and whether they may move the robot.
//!
//! The kernel records the peer's credentials at `connect` time; they cannot be forged by the
//! client. Only the peer's uid and primary gid count: supplementary groups are not consulted.

use std::os::fd::AsRawFd;
use std::os::unix::net::UnixStream;

/// The peer's process id, user id and group id as the kernel recorded them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PeerCred {
    /// Peer process id (at connect time).
    pub pid: i32,
    /// Peer effective uid.
    pub uid: u32,
    /// Peer effective (primary) gid.
    pub gid: u32,
}

/// Reads SO_PEERCRED of a connected Unix stream socket.
pub fn peer_cred(stream: &UnixStream) -> std::io::Result<PeerCred> {
    let mut cred = libc::ucred { pid: 0, uid: 0, gid: 0 };
    let mut len = std::mem::size_of::<libc::ucred>() as libc::socklen_t;
    // SAFETY: the fd is a valid open socket owned by `stream` for the duration of the call;
    // `cred` is a properly aligned, writable `ucred` and `len` holds its exact size, which is what
    // SO_PEERCRED writes (the kernel never writes more than `len` bytes).
    let rc = unsafe {
        libc::getsockopt(
            stream.as_raw_fd(),
            libc::SOL_SOCKET,
            libc::SO_PEERCRED,
            (&mut cred as *mut libc::ucred).cast::<libc::c_void>(),
            &mut len,
        )
    };
    if rc != 0 {
        return Err(std::io::Error::last_os_error());
    }
    if len as usize != std::mem::size_of::<libc::ucred>() {
        return Err(std::io::Error::new(std::io::ErrorKind::InvalidData, "short SO_PEERCRED reply"));
    }
    Ok(PeerCred { pid: cred.pid, uid: cred.uid, gid: cred.gid })
}

/// The daemon's own effective uid (the default identity allowed to arm and start).
pub fn own_euid() -> u32 {
    // SAFETY: geteuid has no preconditions, cannot fail and touches no memory.
    unsafe { libc::geteuid() }
}

/// Who may `arm` and `start` (anyone connected may `stop` and read).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CommandPolicy {
    /// Allowed peer uids.
    pub uids: Vec<u32>,
    /// Allowed peer primary gids.
    pub gids: Vec<u32>,
    /// The daemon's own euid, when it is allowed too.
    pub daemon_uid: Option<u32>,
}

impl CommandPolicy {
    /// Whether a peer with these credentials may arm and start. Unknown credentials: no.
    pub fn allows(&self, peer: Option<PeerCred>) -> bool {
        match peer {
            None => false,
            Some(p) => {
                self.daemon_uid == Some(p.uid) || self.uids.contains(&p.uid) || self.gids.contains(&p.gid)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_own_credentials_from_a_socket_pair() {
        let (a, _b) = UnixStream::pair().unwrap();
        let c = peer_cred(&a).unwrap();
        assert_eq!(c.uid, own_euid());
        assert_eq!(c.pid, std::process::id() as i32);
    }

    #[test]
    fn policy_by_uid_gid_or_daemon_uid() {
        let me = PeerCred { pid: 1, uid: 1000, gid: 100 };
        let none = CommandPolicy { uids: vec![], gids: vec![], daemon_uid: None };
        assert!(!none.allows(Some(me)));
        assert!(!none.allows(None));
        assert!(CommandPolicy { daemon_uid: Some(1000), ..none.clone() }.allows(Some(me)));
        assert!(CommandPolicy { uids: vec![7, 1000], ..none.clone() }.allows(Some(me)));
        assert!(CommandPolicy { gids: vec![100], ..none.clone() }.allows(Some(me)));
        assert!(!CommandPolicy { uids: vec![7], gids: vec![8], daemon_uid: Some(9) }.allows(Some(me)));
    }
}
