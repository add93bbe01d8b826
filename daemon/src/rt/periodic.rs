//! The control loop's clock: an absolute-time periodic timer on CLOCK_MONOTONIC.
//!
//! Sleeping to an absolute deadline (`clock_nanosleep(TIMER_ABSTIME)`) keeps the schedule on a fixed
//! grid `start + k·period`: a late wake-up does not shift the cycles after it, as a relative sleep
//! would. When the loop overruns by more than a period it does not catch up with a burst of
//! back-to-back cycles (each of which would command the robot with stale timing): the missed grid
//! points are skipped and counted, and the wake-up is attributed to the latest grid point not in the
//! future. Every grid point that passed without a cycle is a missed deadline ([`Wake::missed`]): a
//! stall of the process (SIGSTOP, a hypervisor pause, a long preemption) of k periods is k misses
//! for the interlock's budget, not a late wake-up that hides them. `wait` makes no allocation and
//! no call other than `clock_nanosleep` and `clock_gettime`.

use super::error::{RtError, last_errno};

/// Shortest accepted period (1 µs): below it the timer measures only its own overhead.
pub const MIN_PERIOD_NS: u64 = 1_000;
/// Longest accepted period (60 s): far beyond any control rate, small enough to never overflow.
pub const MAX_PERIOD_NS: u64 = 60_000_000_000;

const NS_PER_S: u64 = 1_000_000_000;

/// One wake-up of the periodic timer, as the control loop and its telemetry need it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Wake {
    /// Number of this wake-up, from 0, +1 per `wait` (skipped grid points are not counted here).
    pub cycle: u64,
    /// The grid point this wake-up serves (CLOCK_MONOTONIC ns).
    pub scheduled_ns: u64,
    /// When the thread actually ran again (CLOCK_MONOTONIC ns).
    pub woke_ns: u64,
    /// `woke_ns - scheduled_ns`: the wake-up latency (jitter); in `0..period` after a skip.
    pub latency_ns: i64,
    /// Grid points skipped just before this wake-up (the previous cycle overran, or the thread
    /// was stalled past them).
    pub skipped: u64,
    /// Deadlines missed since the previous wake-up: the grid points that passed without a cycle
    /// (`skipped`, which includes the one slept to), or 1 when the previous cycle finished after
    /// its deadline ([`PeriodicTimer::finish`]) and no grid point was skipped.
    pub missed: u32,
}

/// Where the timer reads the time and sleeps: the real CLOCK_MONOTONIC in the daemon, a fake
/// clock in tests (stalls injected without sleeping).
pub trait TimerClock {
    /// Now (ns).
    fn now_ns(&mut self) -> u64;
    /// Sleeps until `deadline_ns` (absolute); Err(errno) on a failure other than EINTR.
    fn sleep_until(&mut self, deadline_ns: u64) -> Result<(), i32>;
}

/// CLOCK_MONOTONIC with `clock_nanosleep(TIMER_ABSTIME)`.
#[derive(Debug, Clone, Copy, Default)]
pub struct Monotonic;

impl TimerClock for Monotonic {
    fn now_ns(&mut self) -> u64 {
        now_ns()
    }

    fn sleep_until(&mut self, deadline_ns: u64) -> Result<(), i32> {
        let ts = libc::timespec {
            tv_sec: (deadline_ns / NS_PER_S) as libc::time_t,
            tv_nsec: (deadline_ns % NS_PER_S) as libc::c_long,
        };
        loop {
            // SAFETY: `ts` is a valid timespec (tv_nsec < 1e9); with TIMER_ABSTIME the remainder
            // pointer is unused and may be null.
            let rc = unsafe {
                libc::clock_nanosleep(libc::CLOCK_MONOTONIC, libc::TIMER_ABSTIME, &ts, std::ptr::null_mut())
            };
            match rc {
                0 => return Ok(()),
                libc::EINTR => continue,
                e => return Err(e),
            }
        }
    }
}

/// An absolute-time periodic timer on CLOCK_MONOTONIC (see the module documentation).
#[derive(Debug, Clone)]
pub struct PeriodicTimer<C: TimerClock = Monotonic> {
    clock: C,
    period_ns: u64,
    next_ns: u64,
    cycle: u64,
    skipped_total: u64,
    sleep_errors: u64,
    overran: bool,
}

/// CLOCK_MONOTONIC now, in nanoseconds: the one time base of the timer, the watchdog health and
/// telemetry timestamps. Returns 0 only if the clock is unavailable (never on Linux).
pub fn now_ns() -> u64 {
    try_now_ns().unwrap_or(0)
}

/// CPU time this thread has consumed (CLOCK_THREAD_CPUTIME_ID, ns; 0 if unreadable). A step's
/// CPU-time delta is its own work, without the time other threads and processes preempted it
/// for, which tells a slow step from a preempted one (a hypervisor's stall of the vCPU still
/// counts as the thread's time). One clock read, a non-blocking syscall, before and after each
/// tracker step.
pub fn thread_cpu_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid, writable timespec for the duration of the call.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return 0;
    }
    (ts.tv_sec as u64).saturating_mul(1_000_000_000).saturating_add(ts.tv_nsec as u64)
}

/// CLOCK_MONOTONIC now, or the errno if the clock cannot be read.
pub fn try_now_ns() -> Result<u64, RtError> {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid, writable timespec for the duration of the call.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    if rc != 0 {
        return Err(RtError::Clock { errno: last_errno() });
    }
    // CLOCK_MONOTONIC is non-negative; the casts cannot lose anything for ~584 years of uptime.
    Ok((ts.tv_sec as u64).saturating_mul(NS_PER_S).saturating_add(ts.tv_nsec as u64))
}

/// Where the next wake-up lands on the grid: given the deadline slept to (`next_ns`) and when
/// the thread woke, returns the grid point served and how many grid points were skipped.
///
/// The served point is the latest `next_ns + k·period` that is not after `woke_ns` (k ≥ 0), so
/// a wake-up is never attributed to a future point and never more than a period late.
pub fn grid_point(next_ns: u64, period_ns: u64, woke_ns: u64) -> (u64, u64) {
    if woke_ns <= next_ns || period_ns == 0 {
        return (next_ns, 0);
    }
    let k = (woke_ns - next_ns) / period_ns;
    (next_ns.saturating_add(k.saturating_mul(period_ns)), k)
}

impl PeriodicTimer<Monotonic> {
    /// A timer whose first wake-up is one period from now; `period_ns` in 1 µs ..= 60 s.
    pub fn new(period_ns: u64) -> Result<Self, RtError> {
        let now = try_now_ns()?;
        Self::with_clock(period_ns, Monotonic, now)
    }
}

impl<C: TimerClock> PeriodicTimer<C> {
    /// A timer on `clock` whose first wake-up is one period after `now_ns`.
    pub fn with_clock(period_ns: u64, clock: C, now_ns: u64) -> Result<Self, RtError> {
        if !(MIN_PERIOD_NS..=MAX_PERIOD_NS).contains(&period_ns) {
            return Err(RtError::Period { period_ns });
        }
        Ok(Self {
            clock,
            period_ns,
            next_ns: now_ns + period_ns,
            cycle: 0,
            skipped_total: 0,
            sleep_errors: 0,
            overran: false,
        })
    }

    /// The clock (tests read and stall their fake one through it).
    pub fn clock_mut(&mut self) -> &mut C {
        &mut self.clock
    }

    /// The period (ns).
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// The grid point the next `wait` will sleep to (CLOCK_MONOTONIC ns).
    pub fn next_deadline_ns(&self) -> u64 {
        self.next_ns
    }

    /// Grid points skipped since construction (overruns longer than a period).
    pub fn skipped_total(&self) -> u64 {
        self.skipped_total
    }

    /// `clock_nanosleep` failures other than EINTR (impossible with a valid deadline; counted so
    /// that one would show in telemetry instead of going unnoticed).
    pub fn sleep_errors(&self) -> u64 {
        self.sleep_errors
    }

    /// Sleeps until the next grid point (EINTR resumes the same absolute deadline), then
    /// schedules the one after it, skipping grid points that already passed.
    pub fn wait(&mut self) -> Wake {
        if self.clock.sleep_until(self.next_ns).is_err() {
            self.sleep_errors = self.sleep_errors.saturating_add(1);
        }
        let woke_ns = self.clock.now_ns();
        let (scheduled_ns, skipped) = grid_point(self.next_ns, self.period_ns, woke_ns);
        self.next_ns = scheduled_ns.saturating_add(self.period_ns);
        self.skipped_total = self.skipped_total.saturating_add(skipped);
        // The skipped points include the deadline an overrunning cycle missed: never both.
        let missed = u32::try_from(skipped).unwrap_or(u32::MAX).max(u32::from(self.overran));
        self.overran = false;
        let wake = Wake {
            cycle: self.cycle,
            scheduled_ns,
            woke_ns,
            latency_ns: woke_ns.wrapping_sub(scheduled_ns) as i64,
            skipped,
            missed,
        };
        self.cycle = self.cycle.wrapping_add(1);
        wake
    }

    /// True when work that finished at `done_ns` ran past the next scheduled wake-up, i.e. the
    /// cycle missed its deadline.
    pub fn deadline_missed(&self, done_ns: u64) -> bool {
        done_ns > self.next_ns
    }

    /// Marks the cycle's work done at `done_ns`; returns [`Self::deadline_missed`]. An overrun
    /// is counted in the next [`Wake::missed`].
    pub fn finish(&mut self, done_ns: u64) -> bool {
        self.overran = self.deadline_missed(done_ns);
        self.overran
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_point_on_time_and_late_within_a_period() {
        assert_eq!(grid_point(1_000, 100, 900), (1_000, 0));
        assert_eq!(grid_point(1_000, 100, 1_000), (1_000, 0));
        assert_eq!(grid_point(1_000, 100, 1_099), (1_000, 0));
    }

    #[test]
    fn grid_point_skips_whole_missed_periods() {
        assert_eq!(grid_point(1_000, 100, 1_100), (1_100, 1));
        assert_eq!(grid_point(1_000, 100, 1_350), (1_300, 3));
        assert_eq!(grid_point(u64::MAX - 10, 100, u64::MAX), (u64::MAX - 10, 0));
    }

    #[test]
    fn bad_periods_are_rejected() {
        assert_eq!(PeriodicTimer::new(0).unwrap_err(), RtError::Period { period_ns: 0 });
        assert!(PeriodicTimer::new(MAX_PERIOD_NS + 1).is_err());
        assert!(PeriodicTimer::new(MIN_PERIOD_NS).is_ok());
    }

    #[test]
    fn wakes_are_on_the_grid_and_never_early() {
        let mut t = PeriodicTimer::new(200_000).unwrap();
        let first = t.next_deadline_ns();
        for i in 0..20 {
            let w = t.wait();
            assert_eq!(w.cycle, i);
            assert!(w.woke_ns >= w.scheduled_ns);
            assert_eq!((w.scheduled_ns - first) % 200_000, 0);
            assert_eq!(w.latency_ns, (w.woke_ns - w.scheduled_ns) as i64);
            assert_eq!(t.next_deadline_ns(), w.scheduled_ns + 200_000);
        }
        assert_eq!(t.sleep_errors(), 0);
    }

    /// A clock that advances only when slept on or told to (a compute time, a stall).
    struct FakeClock {
        now: u64,
    }

    impl TimerClock for FakeClock {
        fn now_ns(&mut self) -> u64 {
            self.now
        }
        fn sleep_until(&mut self, deadline_ns: u64) -> Result<(), i32> {
            self.now = self.now.max(deadline_ns);
            Ok(())
        }
    }

    /// 100 Hz with 1 ms of work per cycle; a stall of `stall_ms` while sleeping before cycle 10.
    /// Returns each wake-up's missed deadlines.
    fn misses_with_stall(stall_ms: u64) -> Vec<u32> {
        let period = 10_000_000;
        let mut t = PeriodicTimer::with_clock(period, FakeClock { now: 5 }, 5).unwrap();
        let mut missed = Vec::new();
        for k in 0..20 {
            if k == 10 {
                // SIGSTOP during the sleep: the thread runs again stall_ms after its deadline.
                let d = t.next_deadline_ns();
                t.clock_mut().now = d + stall_ms * 1_000_000;
            }
            let w = t.wait();
            missed.push(w.missed);
            t.clock_mut().now += 1_000_000;
            let done = t.clock_mut().now;
            t.finish(done);
        }
        missed
    }

    #[test]
    fn a_stall_counts_every_skipped_deadline() {
        for (stall_ms, expect) in [(20, 2), (50, 5), (150, 15)] {
            let m = misses_with_stall(stall_ms);
            assert_eq!(m[10], expect, "{stall_ms} ms stall: {m:?}");
            assert_eq!(m.iter().sum::<u32>(), expect, "only the stalled wake-up misses: {m:?}");
        }
        // A stall shorter than a period is a late wake-up, not a miss.
        assert_eq!(misses_with_stall(9).iter().sum::<u32>(), 0);
    }

    #[test]
    fn an_overrun_is_one_miss_not_two() {
        let period = 10_000_000;
        let mut t = PeriodicTimer::with_clock(period, FakeClock { now: 0 }, 0).unwrap();
        let w = t.wait();
        assert_eq!(w.missed, 0);
        // The work overruns its deadline by half a period: one miss, nothing skipped.
        t.clock_mut().now = w.scheduled_ns + period * 3 / 2;
        let done = t.clock_mut().now;
        assert!(t.finish(done));
        let w = t.wait();
        assert_eq!((w.skipped, w.missed), (0, 1), "{w:?}");
        // By 2.5 periods: two grid points passed without a cycle.
        t.clock_mut().now = w.scheduled_ns + period * 7 / 2;
        let done = t.clock_mut().now;
        assert!(t.finish(done));
        let w = t.wait();
        assert_eq!(w.missed, 2, "{w:?}");
        t.finish(w.woke_ns + 1);
        assert_eq!(t.wait().missed, 0);
    }

    #[test]
    fn an_overrun_skips_instead_of_bursting() {
        let period = 2_000_000;
        let mut t = PeriodicTimer::new(period).unwrap();
        let w0 = t.wait();
        // Overrun by at least 3.5 periods: at least 2 grid points have certainly passed.
        std::thread::sleep(std::time::Duration::from_nanos(period * 7 / 2));
        let done = now_ns();
        assert!(t.deadline_missed(done));
        let w1 = t.wait();
        assert!(w1.skipped >= 2, "{w1:?}");
        assert_eq!(w1.cycle, 1);
        assert_eq!(u64::from(w1.missed), w1.skipped);
        assert!(w1.latency_ns >= 0 && (w1.latency_ns as u64) < period, "{w1:?}");
        assert_eq!(w1.scheduled_ns, w0.scheduled_ns + (1 + w1.skipped) * period);
        // The total counts the first wait's skips too (a loaded machine can wake it a period
        // late).
        assert_eq!(t.skipped_total(), w0.skipped + w1.skipped);
        assert!(!t.deadline_missed(w1.woke_ns));
    }
}
