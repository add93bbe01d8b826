//! Memory locking, SCHED_FIFO and CPU affinity: the OS half of the real-time rules.
//!
//! Each call reports the errno instead of failing the process: on a developer laptop or CI the
//! daemon starts anyway (EPERM is expected there), says so once, and reports it in telemetry.
//! Only `[rt] require = true` turns a refusal into a startup error ([`apply_thread`],
//! [`apply_process`]).

use super::config::{RtConfig, ThreadPlan};
use super::error::{RtError, last_errno};

/// Locks every current and future page of the process in RAM, so that no page fault (swap-in,
/// first touch of a lazily mapped page) can stall the control loop.
pub fn lock_memory() -> Result<(), RtError> {
    // SAFETY: mlockall takes only flags and touches no memory of ours.
    let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    if rc == 0 { Ok(()) } else { Err(RtError::MemoryLock { errno: last_errno() }) }
}

/// Puts the calling thread under SCHED_FIFO at `priority` (1..=99), so that it preempts every
/// normal thread as soon as its timer fires.
pub fn set_fifo(priority: i32) -> Result<(), RtError> {
    if !(1..=99).contains(&priority) {
        return Err(RtError::SchedFifo { priority, errno: libc::EINVAL });
    }
    let param = libc::sched_param { sched_priority: priority };
    // SAFETY: pthread_self() is always a valid handle for the calling thread, and `param` is a
    // valid sched_param that outlives the call.
    let rc = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
    if rc == 0 { Ok(()) } else { Err(RtError::SchedFifo { priority, errno: rc }) }
}

/// Pins the calling thread to `cpus`, so that the control loop keeps its cache and does not
/// share a core with the tracker's bursts.
pub fn set_affinity(cpus: &[usize]) -> Result<(), RtError> {
    let max = libc::CPU_SETSIZE as usize;
    let first = *cpus.first().ok_or(RtError::CpuIndex { cpu: 0, max })?;
    if let Some(&bad) = cpus.iter().find(|&&c| c >= max) {
        return Err(RtError::CpuIndex { cpu: bad, max });
    }
    // SAFETY: cpu_set_t is a plain bit array; all-zero is the empty set.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    for &c in cpus {
        // SAFETY: `c < CPU_SETSIZE` was checked above, so the bit lies inside `set`.
        unsafe { libc::CPU_SET(c, &mut set) };
    }
    // SAFETY: pid 0 is the calling thread; `set` is a valid cpu_set_t of the size passed.
    let rc = unsafe { libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) };
    if rc == 0 { Ok(()) } else { Err(RtError::Affinity { cpu: first, errno: last_errno() }) }
}

/// Which daemon thread is asking, so that [`apply_thread`] picks its priority and CPU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The fixed-rate control loop (highest priority).
    Control,
    /// The ICP tracker.
    Tracker,
    /// The camera capture thread.
    Capture,
    /// Telemetry and the main thread: never real-time (they serve clients and may block).
    Telemetry,
}

/// What a thread obtained; the errors say why not, for the one startup warning and telemetry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ThreadRt {
    /// The thread runs under SCHED_FIFO.
    pub fifo: bool,
    /// The thread is pinned to its configured CPU.
    pub affinity: bool,
    /// Why SCHED_FIFO was refused (None when granted or not wanted).
    pub fifo_error: Option<RtError>,
    /// Why the affinity was refused (None when granted or no CPU configured).
    pub affinity_error: Option<RtError>,
}

/// What the process obtained from [`apply_process`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ProcessRt {
    /// All pages are locked in RAM.
    pub memory_locked: bool,
    /// Why `mlockall` was refused (None when granted or `lock_memory = false`).
    pub memory_error: Option<RtError>,
}

/// The plan for `role`, or None for a thread that is never real-time.
pub fn plan_for(role: Role, cfg: &RtConfig) -> Option<ThreadPlan> {
    match role {
        Role::Control => Some(cfg.control),
        Role::Tracker => Some(cfg.tracker),
        Role::Capture => Some(cfg.capture),
        Role::Telemetry => None,
    }
}

/// Applies SCHED_FIFO and the CPU of `role` to the calling thread. A refusal is reported in the
/// result, and is an error only when `cfg.require` is set.
pub fn apply_thread(role: Role, cfg: &RtConfig) -> Result<ThreadRt, RtError> {
    let mut out = ThreadRt::default();
    let Some(plan) = plan_for(role, cfg) else { return Ok(out) };
    match set_fifo(plan.priority) {
        Ok(()) => out.fifo = true,
        Err(e) if cfg.require => return Err(e),
        Err(e) => out.fifo_error = Some(e),
    }
    if let Some(cpu) = plan.cpu {
        match set_affinity(&[cpu]) {
            Ok(()) => out.affinity = true,
            Err(e) if cfg.require => return Err(e),
            Err(e) => out.affinity_error = Some(e),
        }
    }
    Ok(out)
}

/// Locks memory if configured. A refusal is reported, and is an error only when `cfg.require`.
pub fn apply_process(cfg: &RtConfig) -> Result<ProcessRt, RtError> {
    let mut out = ProcessRt::default();
    if !cfg.lock_memory {
        return Ok(out);
    }
    match lock_memory() {
        Ok(()) => out.memory_locked = true,
        Err(e) if cfg.require => return Err(e),
        Err(e) => out.memory_error = Some(e),
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rt::config::RtSection;

    #[test]
    fn bad_arguments_are_errors_not_panics() {
        assert_eq!(set_fifo(0), Err(RtError::SchedFifo { priority: 0, errno: libc::EINVAL }));
        assert_eq!(set_fifo(100).unwrap_err().code(), 903);
        assert_eq!(set_affinity(&[]).unwrap_err().code(), 905);
        assert_eq!(set_affinity(&[0, 1 << 20]), Err(RtError::CpuIndex { cpu: 1 << 20, max: 1024 }));
    }

    #[test]
    fn telemetry_never_becomes_real_time() {
        let cfg = RtSection { require: true, ..Default::default() }.validate().unwrap();
        assert_eq!(apply_thread(Role::Telemetry, &cfg), Ok(ThreadRt::default()));
    }

    #[test]
    fn a_refusal_is_reported_or_fatal_as_configured() {
        // Run on a thread of its own: if the host grants SCHED_FIFO, only this thread gets it.
        std::thread::spawn(|| {
            let soft = RtSection { control_cpu: Some(0), ..Default::default() }.validate().unwrap();
            let got = apply_thread(Role::Control, &soft).unwrap();
            assert_eq!(got.fifo, got.fifo_error.is_none());
            assert_eq!(got.affinity, got.affinity_error.is_none());
            if let Some(e) = got.fifo_error {
                assert_eq!(e.code(), 903);
                let hard = RtConfig { require: true, ..soft };
                assert_eq!(apply_thread(Role::Control, &hard), Err(e));
            }
        })
        .join()
        .unwrap();
    }
}
