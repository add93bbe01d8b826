//! Operating-system real-time plumbing: memory locking, scheduling, the absolute-time periodic
//! timer, signals and the systemd notification protocol.

pub mod config;
pub mod cpu;
pub mod error;
pub mod notify;
pub mod periodic;
pub mod sched;
pub mod signals;
pub mod watchdog;

pub use config::{RtConfig, RtSection, ThreadPlan};
pub use error::RtError;
pub use notify::{Notifier, watchdog_interval};
pub use periodic::{PeriodicTimer, Wake, now_ns};
pub use sched::{
    ProcessRt, Role, ThreadRt, apply_process, apply_thread, lock_memory, set_affinity, set_fifo,
};
pub use watchdog::{ControlHealth, Tick, Watchdog};
