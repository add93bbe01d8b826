//! Recent timed values in a fixed ring, so a camera frame is placed where the camera was when it
//! was captured (the tracker's sample arrives tens of ms later, after the torso may have moved).

use rt_core::hsr_kinematics::HsrJoints;

/// A fixed ring of (time, value), newest last; no allocation.
#[derive(Debug, Clone)]
pub struct TimedRing<T: Copy, const N: usize> {
    t_ns: [u64; N],
    values: [T; N],
    len: usize,
    head: usize,
}

/// Joint states: 128 cycles = 1.28 s at 100 Hz, longer than any frame the interlock accepts.
pub type JointHistory = TimedRing<HsrJoints, 128>;

impl Default for JointHistory {
    fn default() -> Self {
        Self::new(HsrJoints::default())
    }
}

impl<T: Copy, const N: usize> TimedRing<T, N> {
    /// An empty ring (`fill` only initialises the storage).
    pub fn new(fill: T) -> Self {
        Self { t_ns: [0; N], values: [fill; N], len: 0, head: 0 }
    }

    /// Adds a value (times must not decrease; an older one is ignored).
    pub fn push(&mut self, t_ns: u64, v: T) {
        if self.len > 0 && t_ns < self.t_ns[(self.head + N - 1) % N] {
            return;
        }
        self.t_ns[self.head] = t_ns;
        self.values[self.head] = v;
        self.head = (self.head + 1) % N;
        self.len = (self.len + 1).min(N);
    }

    /// Whether `t_ns` lies within the ring's span (oldest ≤ t ≤ newest): a look-up then finds
    /// a value beside it, not one from far off.
    pub fn covers(&self, t_ns: u64) -> bool {
        self.len > 0
            && self.t_ns[(self.head + N - self.len) % N] <= t_ns
            && t_ns <= self.t_ns[(self.head + N - 1) % N]
    }

    /// The value nearest in time to `t_ns` (None when empty): O(N) worst case.
    pub fn at(&self, t_ns: u64) -> Option<T> {
        (0..self.len)
            .map(|k| (self.head + N - 1 - k) % N)
            .min_by_key(|&i| self.t_ns[i].abs_diff(t_ns))
            .map(|i| self.values[i])
    }
}
#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_nearest_and_wraps() {
        let mut h = JointHistory::default();
        assert!(h.at(5).is_none());
        for k in 0..300u64 {
            h.push(k * 10, HsrJoints { arm_lift: k as f64, ..Default::default() });
        }
        // Oldest kept is 300 − 128 = 172.
        assert_eq!(h.at(0).unwrap().arm_lift, 172.0);
        assert_eq!(h.at(2004).unwrap().arm_lift, 200.0);
        assert_eq!(h.at(2006).unwrap().arm_lift, 201.0);
        assert_eq!(h.at(u64::MAX).unwrap().arm_lift, 299.0);
        assert!(h.covers(1720) && h.covers(2990) && !h.covers(1719) && !h.covers(2991));
        assert!(!JointHistory::default().covers(0));
        h.push(5, HsrJoints::default());
        assert_eq!(h.at(u64::MAX).unwrap().arm_lift, 299.0);
    }
}
