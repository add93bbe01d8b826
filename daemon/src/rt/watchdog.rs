//! The systemd watchdog, fed only while the control loop is healthy.
//!
//! The control thread publishes its health as one atomic timestamp ([`ControlHealth`]), written
//! only in a cycle that met its deadline with the deadline-miss window within budget: one
//! relaxed store, no syscall, no lock. A non-RT thread (main or telemetry) calls
//! [`Watchdog::tick`], which sends `WATCHDOG=1` only if that timestamp is recent. A stalled loop
//! (a hang, a livelock, a priority inversion) or one that keeps missing deadlines therefore stops
//! the feeding, and systemd kills and restarts the service; the restarted daemon comes up
//! disarmed, so the robot does not move again until an operator re-arms it.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use super::error::RtError;
use super::notify::Notifier;

/// The control loop's health, shared between the control thread (writer) and the watchdog.
#[derive(Debug, Default)]
pub struct ControlHealth {
    last_healthy_ns: AtomicU64,
}

impl ControlHealth {
    /// No healthy cycle yet: the watchdog is not fed until the loop runs one.
    pub fn new() -> Self {
        Self::default()
    }

    /// Called by the control thread once per cycle: records `now_ns` (CLOCK_MONOTONIC) as the
    /// last healthy instant if this cycle met its deadline and the miss window is within budget.
    #[inline]
    pub fn record(&self, now_ns: u64, deadline_met: bool, misses_within_budget: bool) {
        if deadline_met && misses_within_budget {
            self.last_healthy_ns.store(now_ns, Ordering::Relaxed);
        }
    }

    /// The last healthy instant (CLOCK_MONOTONIC ns), 0 when there was none.
    pub fn last_healthy_ns(&self) -> u64 {
        self.last_healthy_ns.load(Ordering::Relaxed)
    }
}

/// What one [`Watchdog::tick`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tick {
    /// `WATCHDOG=1` was sent.
    Fed,
    /// Healthy, but fed less than half a feeding period ago: nothing sent.
    NotDue,
    /// The control loop has not been healthy for `age_ns` (or never, `age_ns == u64::MAX`):
    /// nothing sent, so systemd will restart the service if this lasts.
    Stale {
        /// Time since the last healthy cycle.
        age_ns: u64,
    },
    /// systemd has no watchdog for this service (`WATCHDOG_USEC` unset).
    Disabled,
}

/// Feeds systemd's watchdog from a non-RT thread while [`ControlHealth`] is recent.
#[derive(Debug)]
pub struct Watchdog {
    notifier: Arc<Notifier>,
    health: Arc<ControlHealth>,
    feed_period_ns: Option<u64>,
    last_fed_ns: Option<u64>,
}

impl Watchdog {
    /// A watchdog for systemd's timeout `WATCHDOG_USEC` (pass [`super::notify::watchdog_interval`]
    /// as it is); it feeds every half of it, the period systemd recommends. None disables it.
    pub fn new(notifier: Arc<Notifier>, health: Arc<ControlHealth>, timeout: Option<Duration>) -> Self {
        let feed_period_ns = timeout.map(|d| (u64::try_from(d.as_nanos()).unwrap_or(u64::MAX) / 2).max(1));
        Self { notifier, health, feed_period_ns, last_fed_ns: None }
    }

    /// The feeding period (half the timeout), if systemd watches this service.
    pub fn feed_period(&self) -> Option<Duration> {
        self.feed_period_ns.map(Duration::from_nanos)
    }

    /// Sends `WATCHDOG=1` if the control loop was healthy within the last feeding period and the
    /// previous feed is at least half a period old. Call at least every half feeding period.
    pub fn tick(&mut self, now_ns: u64) -> Result<Tick, RtError> {
        let Some(period) = self.feed_period_ns else { return Ok(Tick::Disabled) };
        let last = self.health.last_healthy_ns();
        let age_ns = if last == 0 { u64::MAX } else { now_ns.saturating_sub(last) };
        if age_ns > period {
            return Ok(Tick::Stale { age_ns });
        }
        if let Some(fed) = self.last_fed_ns
            && now_ns.saturating_sub(fed) < period / 2
        {
            return Ok(Tick::NotDue);
        }
        self.notifier.watchdog()?;
        self.last_fed_ns = Some(now_ns);
        Ok(Tick::Fed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::ffi::OsStr;
    use std::os::unix::net::UnixDatagram;

    const MS: u64 = 1_000_000;

    fn setup(tag: &str) -> (std::path::PathBuf, UnixDatagram, Watchdog, Arc<ControlHealth>) {
        let dir = std::env::temp_dir().join(format!("strokerd-wd-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("notify.sock");
        let _ = std::fs::remove_file(&path);
        let rx = UnixDatagram::bind(&path).unwrap();
        rx.set_nonblocking(true).unwrap();
        let notifier = Arc::new(Notifier::for_socket(Some(OsStr::new(&path))));
        let health = Arc::new(ControlHealth::new());
        let wd = Watchdog::new(notifier, Arc::clone(&health), Some(Duration::from_secs(2)));
        (dir, rx, wd, health)
    }

    fn received(rx: &UnixDatagram) -> Vec<String> {
        let mut buf = [0u8; 64];
        let mut out = Vec::new();
        while let Ok(k) = rx.recv(&mut buf) {
            out.push(String::from_utf8_lossy(&buf[..k]).into_owned());
        }
        out
    }

    #[test]
    fn fed_only_while_healthy() {
        let (dir, rx, mut wd, health) = setup("healthy");
        let t0 = 10_000 * MS;
        assert_eq!(wd.feed_period(), Some(Duration::from_secs(1)));
        assert_eq!(wd.tick(t0).unwrap(), Tick::Stale { age_ns: u64::MAX });
        health.record(t0, true, true);
        assert_eq!(wd.tick(t0 + 100 * MS).unwrap(), Tick::Fed);
        assert_eq!(wd.tick(t0 + 200 * MS).unwrap(), Tick::NotDue);
        health.record(t0 + 600 * MS, true, true);
        assert_eq!(wd.tick(t0 + 700 * MS).unwrap(), Tick::Fed);
        assert_eq!(received(&rx), ["WATCHDOG=1", "WATCHDOG=1"]);
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn a_stale_or_unhealthy_loop_sends_nothing() {
        let (dir, rx, mut wd, health) = setup("stale");
        let t0 = 10_000 * MS;
        health.record(t0, true, true);
        // Later cycles missed their deadline or broke the budget: the timestamp stays at t0.
        health.record(t0 + 500 * MS, false, true);
        health.record(t0 + 900 * MS, true, false);
        assert_eq!(wd.tick(t0 + 1_500 * MS).unwrap(), Tick::Stale { age_ns: 1_500 * MS });
        assert!(received(&rx).is_empty());
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn disabled_without_a_watchdog() {
        let mut wd = Watchdog::new(Arc::new(Notifier::inert()), Arc::new(ControlHealth::new()), None);
        assert_eq!(wd.tick(1).unwrap(), Tick::Disabled);
        assert_eq!(wd.feed_period(), None);
    }
}
