//! The `[rt]` config section: memory locking, per-thread SCHED_FIFO priorities and CPUs, and
//! whether failing to get them is fatal. Validated into [`RtConfig`] before any thread starts.

use serde::Deserialize;

/// `[rt]` as written in the TOML file. Integers are signed so that a negative or oversized
/// value reaches [`RtSection::validate`] and is reported with its key, not as a type error.
#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RtSection {
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)` at start (default true).
    pub lock_memory: bool,
    /// SCHED_FIFO priority of the control loop, 1..=99 (default 80).
    pub control_priority: i64,
    /// SCHED_FIFO priority of the tracker, 1..=99 (default 60).
    pub tracker_priority: i64,
    /// SCHED_FIFO priority of the camera capture thread, 1..=99 (default 70).
    pub capture_priority: i64,
    /// CPU the control loop is pinned to (default: not pinned).
    pub control_cpu: Option<i64>,
    /// CPU the tracker is pinned to (default: not pinned).
    pub tracker_cpu: Option<i64>,
    /// CPU the capture thread is pinned to (default: not pinned).
    pub capture_cpu: Option<i64>,
    /// When true, failing to get any of the above is a startup error instead of a warning
    /// (default false, so that a laptop or CI runs without privileges).
    pub require: bool,
}

impl Default for RtSection {
    fn default() -> Self {
        Self {
            lock_memory: true,
            control_priority: 80,
            tracker_priority: 60,
            capture_priority: 70,
            control_cpu: None,
            tracker_cpu: None,
            capture_cpu: None,
            require: false,
        }
    }
}

/// Largest CPU index accepted (`cpu_set_t` holds 1024 CPUs).
pub const MAX_CPU: i64 = 1023;

/// One real-time thread's validated plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ThreadPlan {
    /// SCHED_FIFO priority, 1..=99.
    pub priority: i32,
    /// CPU to pin to, if any.
    pub cpu: Option<usize>,
}

/// `[rt]` after validation: what `apply_process` and `apply_thread` use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RtConfig {
    /// Lock all memory at start.
    pub lock_memory: bool,
    /// The control loop.
    pub control: ThreadPlan,
    /// The tracker.
    pub tracker: ThreadPlan,
    /// The camera capture thread.
    pub capture: ThreadPlan,
    /// A refusal is fatal.
    pub require: bool,
}

fn priority(key: &'static str, value: i64) -> Result<i32, rt_core::Error> {
    match i32::try_from(value) {
        Ok(p) if (1..=99).contains(&p) => Ok(p),
        _ => Err(rt_core::Error::InvalidConfig { key, value: value as f64, allowed: "1..=99" }),
    }
}

fn cpu(key: &'static str, value: Option<i64>) -> Result<Option<usize>, rt_core::Error> {
    match value {
        None => Ok(None),
        Some(c) if (0..=MAX_CPU).contains(&c) => Ok(Some(c as usize)),
        Some(c) => Err(rt_core::Error::InvalidConfig { key, value: c as f64, allowed: "0..=1023" }),
    }
}

impl RtSection {
    /// Checks every value against its range; the error names the key, the value and the range.
    pub fn validate(&self) -> Result<RtConfig, rt_core::Error> {
        Ok(RtConfig {
            lock_memory: self.lock_memory,
            control: ThreadPlan {
                priority: priority("rt.control_priority", self.control_priority)?,
                cpu: cpu("rt.control_cpu", self.control_cpu)?,
            },
            tracker: ThreadPlan {
                priority: priority("rt.tracker_priority", self.tracker_priority)?,
                cpu: cpu("rt.tracker_cpu", self.tracker_cpu)?,
            },
            capture: ThreadPlan {
                priority: priority("rt.capture_priority", self.capture_priority)?,
                cpu: cpu("rt.capture_cpu", self.capture_cpu)?,
            },
            require: self.require,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate() {
        let c = RtSection::default().validate().unwrap();
        assert!(c.lock_memory && !c.require);
        assert_eq!(c.control, ThreadPlan { priority: 80, cpu: None });
        assert_eq!(c.tracker.priority, 60);
        assert_eq!(c.capture.priority, 70);
    }

    #[test]
    fn toml_round_trip_and_unknown_keys() {
        let s: RtSection = toml::from_str("control_priority = 90\ncontrol_cpu = 1\nrequire = true").unwrap();
        assert_eq!(
            s,
            RtSection { control_priority: 90, control_cpu: Some(1), require: true, ..Default::default() }
        );
        assert!(toml::from_str::<RtSection>("telemetry_priority = 10").is_err());
    }

    #[test]
    fn out_of_range_values_name_the_key() {
        let bad = |s: RtSection| s.validate().unwrap_err();
        let e = bad(RtSection { control_priority: 0, ..Default::default() });
        assert_eq!(
            e,
            rt_core::Error::InvalidConfig { key: "rt.control_priority", value: 0.0, allowed: "1..=99" }
        );
        let e = bad(RtSection { tracker_priority: i64::MAX, ..Default::default() });
        assert!(matches!(e, rt_core::Error::InvalidConfig { key: "rt.tracker_priority", .. }));
        let e = bad(RtSection { capture_cpu: Some(-1), ..Default::default() });
        assert!(matches!(e, rt_core::Error::InvalidConfig { key: "rt.capture_cpu", .. }));
        assert!(e.to_string().contains("rt.capture_cpu = -1"), "{e}");
    }
}
