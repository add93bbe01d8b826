//! Shutdown signals: SIGTERM (systemd's `KillSignal=`) and SIGINT (Ctrl-C) set one process-wide
//! flag that the control loop polls each cycle, so that it can bring the arm to a jerk-limited
//! stop before the process exits instead of dying mid-motion. SIGPIPE is ignored so that a client
//! that hangs up on the telemetry socket turns into an EPIPE error, not a dead daemon.
//!
//! The handlers are `signal-hook`'s `flag::register`: async-signal-safe (one atomic store).

use std::sync::atomic::AtomicBool;
use std::sync::{Arc, OnceLock};

use super::error::{RtError, last_errno};

static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
static INSTALLED: OnceLock<Result<(), RtError>> = OnceLock::new();

/// The signals that request an orderly shutdown.
pub const SHUTDOWN_SIGNALS: [i32; 2] = [libc::SIGTERM, libc::SIGINT];

/// The process-wide shutdown flag (false until a shutdown signal arrives; installed or not).
pub fn shutdown_flag() -> &'static AtomicBool {
    FLAG.get_or_init(|| Arc::new(AtomicBool::new(false)))
}

/// Installs the SIGTERM/SIGINT handlers and ignores SIGPIPE; returns the flag they set.
/// Idempotent: a second call returns the first call's outcome.
pub fn install() -> Result<&'static AtomicBool, RtError> {
    let flag = FLAG.get_or_init(|| Arc::new(AtomicBool::new(false)));
    let installed = INSTALLED.get_or_init(|| {
        ignore_sigpipe()?;
        for sig in SHUTDOWN_SIGNALS {
            signal_hook::flag::register(sig, Arc::clone(flag)).map_err(|e| RtError::Signal {
                signal: sig,
                errno: e.raw_os_error().unwrap_or(libc::EINVAL),
            })?;
        }
        Ok(())
    });
    installed.map(|()| &**flag)
}

fn ignore_sigpipe() -> Result<(), RtError> {
    // SAFETY: an all-zero sigaction is a valid value (empty mask, no flags) and SIG_IGN needs
    // no handler function; `sa` outlives the call and the old action is not requested.
    let rc = unsafe {
        let mut sa: libc::sigaction = std::mem::zeroed();
        sa.sa_sigaction = libc::SIG_IGN;
        libc::sigemptyset(&mut sa.sa_mask);
        libc::sigaction(libc::SIGPIPE, &sa, std::ptr::null_mut())
    };
    if rc == 0 { Ok(()) } else { Err(RtError::Signal { signal: libc::SIGPIPE, errno: last_errno() }) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::Ordering;

    #[test]
    fn sigterm_sets_the_flag_and_sigpipe_is_harmless() {
        let flag = install().unwrap();
        assert!(std::ptr::eq(flag, install().unwrap()));
        // SAFETY: raise only delivers signals whose handlers were installed above (or ignored).
        assert_eq!(unsafe { libc::raise(libc::SIGPIPE) }, 0);
        // SAFETY: as above; SIGTERM now only sets the flag.
        assert_eq!(unsafe { libc::raise(libc::SIGTERM) }, 0);
        // raise() returns after the handler ran on this thread.
        assert!(flag.load(Ordering::SeqCst));
        assert!(shutdown_flag().load(Ordering::SeqCst));
    }
}
