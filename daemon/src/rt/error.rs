//! Errors of the OS real-time plumbing, with the errno named so that a log line says why
//! (EPERM on a laptop or CI is expected and only a warning, unless `[rt] require = true`).
//!
//! Codes are part of the interface (the 900 block): never renumber, only append.

use thiserror::Error;

/// What an OS real-time call refused. Every variant names the call and the errno.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum RtError {
    /// `clock_gettime(CLOCK_MONOTONIC)` failed (cannot happen on Linux; kept for completeness).
    #[error("clock_gettime(CLOCK_MONOTONIC) failed: {} (errno {errno})", errno_name(*.errno))]
    Clock {
        /// The errno.
        errno: i32,
    },
    /// The periodic timer's period is outside 1 µs ..= 60 s.
    #[error("timer period {period_ns} ns is outside 1000 ..= 60000000000 ns")]
    Period {
        /// The rejected period.
        period_ns: u64,
    },
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)` failed (EPERM or ENOMEM without `LimitMEMLOCK`).
    #[error("mlockall(MCL_CURRENT | MCL_FUTURE) failed: {} (errno {errno})", errno_name(*.errno))]
    MemoryLock {
        /// The errno.
        errno: i32,
    },
    /// `pthread_setschedparam(SCHED_FIFO)` failed (EPERM without `LimitRTPRIO` or CAP_SYS_NICE).
    #[error("SCHED_FIFO priority {priority} refused: {} (errno {errno})", errno_name(*.errno))]
    SchedFifo {
        /// The priority asked for.
        priority: i32,
        /// The error number returned.
        errno: i32,
    },
    /// `sched_setaffinity` failed (EINVAL: no such CPU online; EPERM: confined by a cpuset).
    #[error("CPU affinity {cpu} refused: {} (errno {errno})", errno_name(*.errno))]
    Affinity {
        /// The first CPU of the requested set.
        cpu: usize,
        /// The errno.
        errno: i32,
    },
    /// A CPU index beyond what a `cpu_set_t` holds, or an empty CPU list.
    #[error("CPU index {cpu} is outside 0..{max} (or the CPU list is empty)")]
    CpuIndex {
        /// The rejected index (0 for an empty list).
        cpu: usize,
        /// The size of a `cpu_set_t`.
        max: usize,
    },
    /// Installing a signal handler failed.
    #[error("cannot install the handler for signal {signal}: {} (errno {errno})", errno_name(*.errno))]
    Signal {
        /// The signal number.
        signal: i32,
        /// The errno.
        errno: i32,
    },
    /// `NOTIFY_SOCKET` is set but unusable (not absolute, not `@abstract`, too long).
    #[error("NOTIFY_SOCKET is not a usable socket address: {} (errno {errno})", errno_name(*.errno))]
    NotifyAddress {
        /// The errno (EINVAL for a malformed value).
        errno: i32,
    },
    /// A notification datagram could not be sent (EAGAIN: the manager's queue is full; never
    /// waited for).
    #[error("sd_notify send failed: {} (errno {errno})", errno_name(*.errno))]
    NotifySend {
        /// The errno.
        errno: i32,
    },
}

impl RtError {
    /// Stable numeric code, for telemetry, logs and exit statuses (900 block).
    pub fn code(&self) -> u16 {
        match self {
            Self::Clock { .. } => 900,
            Self::Period { .. } => 901,
            Self::MemoryLock { .. } => 902,
            Self::SchedFifo { .. } => 903,
            Self::Affinity { .. } => 904,
            Self::CpuIndex { .. } => 905,
            Self::Signal { .. } => 906,
            Self::NotifyAddress { .. } => 907,
            Self::NotifySend { .. } => 908,
        }
    }

    /// The errno behind the failure, if the OS returned one (EPERM = 1 is the usual one).
    pub fn errno(&self) -> Option<i32> {
        match *self {
            Self::Clock { errno }
            | Self::MemoryLock { errno }
            | Self::SchedFifo { errno, .. }
            | Self::Affinity { errno, .. }
            | Self::Signal { errno, .. }
            | Self::NotifyAddress { errno }
            | Self::NotifySend { errno } => Some(errno),
            Self::Period { .. } | Self::CpuIndex { .. } => None,
        }
    }
}

/// The symbolic name of an errno, so a log line reads "EPERM" rather than a bare number.
pub fn errno_name(errno: i32) -> &'static str {
    match errno {
        libc::EPERM => "EPERM",
        libc::ENOENT => "ENOENT",
        libc::ESRCH => "ESRCH",
        libc::EINTR => "EINTR",
        libc::EAGAIN => "EAGAIN",
        libc::ENOMEM => "ENOMEM",
        libc::EACCES => "EACCES",
        libc::EFAULT => "EFAULT",
        libc::EINVAL => "EINVAL",
        libc::ENOSYS => "ENOSYS",
        libc::ENOTSUP => "ENOTSUP",
        libc::ECONNREFUSED => "ECONNREFUSED",
        libc::ENOBUFS => "ENOBUFS",
        libc::EMSGSIZE => "EMSGSIZE",
        libc::ENAMETOOLONG => "ENAMETOOLONG",
        _ => "errno",
    }
}

/// The calling thread's last errno (after a libc call that reports through it).
pub(crate) fn last_errno() -> i32 {
    std::io::Error::last_os_error().raw_os_error().unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_are_distinct_and_in_the_900_block() {
        let all = [
            RtError::Clock { errno: libc::EINVAL },
            RtError::Period { period_ns: 0 },
            RtError::MemoryLock { errno: libc::EPERM },
            RtError::SchedFifo { priority: 80, errno: libc::EPERM },
            RtError::Affinity { cpu: 3, errno: libc::EINVAL },
            RtError::CpuIndex { cpu: 5000, max: 1024 },
            RtError::Signal { signal: libc::SIGTERM, errno: libc::EINVAL },
            RtError::NotifyAddress { errno: libc::EINVAL },
            RtError::NotifySend { errno: libc::EAGAIN },
        ];
        let mut codes: Vec<u16> = all.iter().map(RtError::code).collect();
        assert!(codes.iter().all(|c| (900..1000).contains(c)));
        codes.sort_unstable();
        codes.dedup();
        assert_eq!(codes.len(), all.len());
    }

    #[test]
    fn messages_name_the_errno() {
        let e = RtError::SchedFifo { priority: 80, errno: libc::EPERM };
        assert_eq!(e.to_string(), "SCHED_FIFO priority 80 refused: EPERM (errno 1)");
        assert_eq!(e.errno(), Some(libc::EPERM));
        assert_eq!(errno_name(12345), "errno");
    }
}
