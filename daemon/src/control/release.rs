//! The compliant release: after a stop, a ball pressed into the person harder than the
//! interlock allows is backed off along the palm's approach axis, away from the back.
//!
//! A stop holds where it came to rest (DESIGN.md's "then holds"). Held in contact, the person
//! can still lean or sway into the ball, and a held arm then presses with whatever force the
//! back's own motion makes: the fault campaign found a stop that left the ball above the
//! force limit for good (a swaying back, every re-arm refused). ISO 10218-1's means of freeing
//! a clamped person is the model: the only motion allowed under a latched stop is away from
//! the contact, slow, bounded, within every joint limit, and it never clears the latch.
//!
//! Rule (one free function per step): while the measured force is above the limit, the
//! target moves away at `release_speed_m_s`; once the force is at or below it, a further
//! `release_clearance_m` (the back's breathing and sway) and the release ends. The distance
//! over one latched trip is at most `release_max_m`; a new trip (after a re-arm) has it again.
//! Nothing here allocates.

use super::targets::BallTarget;
use rt_core::{Point, Real};

/// The release's settings (`[control] release_*` and the interlock's force limit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReleaseConfig {
    /// Above this measured force (N) the ball is backed off: the interlock's
    /// `contact_force_max_n`, so that the release answers exactly the harm the gate names.
    pub force_limit_n: Real,
    /// Speed of the ball's target away from the back (m/s).
    pub speed_m_s: Real,
    /// Distance moved on after the force fell to the limit (m).
    pub clearance_m: Real,
    /// Longest distance over one latched trip (m); 0 = no release.
    pub max_m: Real,
}

/// What one release cycle asks of the controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ReleaseStep {
    /// Move toward this target.
    Move(BallTarget),
    /// The release is over: stop (the jerk-limited stop) and hold.
    Done,
}

/// How far the target may run ahead of the commanded ball (m): the clearance is measured on
/// the ball (the force is where the ball is), and a target far ahead would carry the ball on
/// past it by the rate law's lag (12 mm measured at 5 cm/s without this bound).
pub const LEASH_M: Real = 0.01;

/// The release's state over one latched trip.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Release {
    cfg: ReleaseConfig,
    /// Where the ball was when this release began.
    from: Option<BallTarget>,
    /// Distance of the target from `from` (m).
    moved_m: Real,
    /// The ball's distance from `from` when the force last fell to the limit (m), or None
    /// while it is above.
    freed_at_m: Option<Real>,
    /// Distance used by earlier releases in this trip (m).
    used_m: Real,
}

impl Release {
    /// A release that has moved nothing yet.
    pub fn new(cfg: ReleaseConfig) -> Self {
        Self { cfg, from: None, moved_m: 0.0, freed_at_m: None, used_m: 0.0 }
    }

    /// Whether a release should begin now: the force (finite: a NaN reading says nothing
    /// about where the back is) is above the limit and distance is left in this trip.
    pub fn wanted(&self, force_n: Real) -> bool {
        force_n.is_finite() && force_n > self.cfg.force_limit_n && self.left_m() > 1e-9
    }

    /// Begins a release from the ball's commanded pose `from` (at rest).
    pub fn begin(&mut self, from: BallTarget) {
        self.from = Some(from);
        self.moved_m = 0.0;
        self.freed_at_m = None;
    }

    /// One cycle of `dt` s, with the measured force and the commanded ball centre: where the
    /// target goes next.
    pub fn step(&mut self, force_n: Real, ball: &Point, dt: Real) -> ReleaseStep {
        let Some(from) = self.from else { return ReleaseStep::Done };
        let ball_m = along(&from, ball);
        let above = !force_n.is_finite() || force_n > self.cfg.force_limit_n;
        self.freed_at_m = if above { None } else { self.freed_at_m.or(Some(ball_m)) };
        let cleared = self.freed_at_m.is_some_and(|d| ball_m - d >= self.cfg.clearance_m);
        let left = self.left_m();
        if cleared || self.moved_m >= left - 1e-12 {
            return ReleaseStep::Done;
        }
        self.moved_m += advance(self.cfg.speed_m_s, dt, left - self.moved_m, ball_m + LEASH_M - self.moved_m);
        ReleaseStep::Move(backed_off(&from, self.moved_m))
    }

    /// Ends the current release (arrived, or aborted), keeping the distance it used.
    pub fn end(&mut self) {
        if self.from.take().is_some() {
            self.used_m += self.moved_m;
        }
        self.moved_m = 0.0;
    }

    /// A new trip may use the whole distance again (called on a re-arm).
    pub fn reset(&mut self) {
        self.end();
        self.used_m = 0.0;
    }

    /// Distance left in this trip (m).
    fn left_m(&self) -> Real {
        (self.cfg.max_m - self.used_m).max(0.0)
    }
}

/// The target's advance in one cycle: `speed·dt`, never beyond the distance `left_m` nor
/// `ahead_m` (what the leash leaves), never back.
fn advance(speed_m_s: Real, dt: Real, left_m: Real, ahead_m: Real) -> Real {
    (speed_m_s * dt).min(left_m).min(ahead_m).max(0.0)
}

/// How far `p` is from `from` against its approach axis (m, > 0 = away from the back).
fn along(from: &BallTarget, p: &Point) -> Real {
    (from.centre - p).dot(&from.axis)
}

/// `from` moved `d` m against its approach axis (the axis points into the back).
fn backed_off(from: &BallTarget, d: Real) -> BallTarget {
    BallTarget { centre: from.centre - from.axis * d, axis: from.axis }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rt_core::{Point, Vector};

    fn cfg() -> ReleaseConfig {
        ReleaseConfig { force_limit_n: 20.0, speed_m_s: 0.05, clearance_m: 0.02, max_m: 0.1 }
    }

    fn from() -> BallTarget {
        BallTarget { centre: Point::new(1.0, 0.0, 0.5), axis: Vector::x() }
    }

    /// Steps until Done with the force `f(distance moved)`, the ball one cycle behind the
    /// target; returns the ball's distance.
    fn run(r: &mut Release, f: impl Fn(Real) -> Real) -> Real {
        let mut ball = from().centre;
        for _ in 0..10_000 {
            let d = (from().centre - ball).dot(&from().axis);
            match r.step(f(d), &ball, 0.01) {
                ReleaseStep::Move(t) => {
                    let nd = (from().centre - t.centre).dot(&from().axis);
                    assert!(nd >= d - 1e-15, "the target only ever moves away");
                    assert!(nd <= d + LEASH_M + 1e-12, "on its leash");
                    assert!((t.centre - from().centre).cross(&from().axis).norm() < 1e-12, "along the axis");
                    ball = t.centre;
                }
                ReleaseStep::Done => return d,
            }
        }
        panic!("never done")
    }

    #[test]
    fn backs_off_while_pressed_then_the_clearance_then_stops() {
        let mut r = Release::new(cfg());
        assert!(!r.wanted(20.0) && r.wanted(20.5) && !r.wanted(Real::NAN));
        r.begin(from());
        // 30 N at rest, falling 300 N/m as the ball backs off: at the limit after 3.33 cm.
        let d = run(&mut r, |d| 30.0 - 300.0 * d);
        assert!((d - (0.1 / 3.0 + 0.02)).abs() < 0.0006, "force released + clearance: {d}");
    }

    #[test]
    fn the_distance_is_bounded_over_a_trip_and_a_reset_restores_it() {
        let mut r = Release::new(cfg());
        r.begin(from());
        let d = run(&mut r, |_| 50.0);
        assert!((d - 0.1).abs() < 1e-12, "pressed for good: stops at release_max_m, {d}");
        r.end();
        assert!(!r.wanted(50.0), "no distance left in this trip");
        r.reset();
        assert!(r.wanted(50.0));
        r.begin(from());
        let first = run(&mut r, |d| if d < 0.03 { 50.0 } else { 0.0 });
        r.end();
        r.begin(from());
        let second = run(&mut r, |_| 50.0);
        assert!((first + second - 0.1).abs() < 1e-12, "two releases share one trip's distance");
    }

    #[test]
    fn off_at_zero_and_a_nan_force_keeps_backing_off() {
        let off = Release::new(ReleaseConfig { max_m: 0.0, ..cfg() });
        assert!(!off.wanted(100.0));
        let mut r = Release::new(cfg());
        r.begin(from());
        let at = from().centre;
        assert!(
            matches!(r.step(Real::NAN, &at, 0.01), ReleaseStep::Move(_)),
            "a NaN mid-release: go on away"
        );
        assert!(matches!(Release::new(cfg()).step(30.0, &at, 0.01), ReleaseStep::Done), "not begun");
    }
}
