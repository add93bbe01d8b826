//! Proves the jerk limiter makes no heap allocation per step on the calling thread (Rust side).
//!
//! The C++ side allocates through libc malloc, which this allocator cannot see: that half of the
//! proof is `scripts/ruckig_alloc_check.sh` (valgrind).

use strokerd::motion::{JerkLimiter, JointLimits, MotionState};

#[global_allocator]
static A: alloc_counter::Counting = alloc_counter::Counting;

fn target(cycle: usize, limits: &JointLimits) -> MotionState {
    let t = cycle as f64 * 0.01;
    let mut s = MotionState::default();
    for j in 0..8 {
        s.position[j] = 0.3 * (0.4 * t + j as f64).sin();
        s.velocity[j] = 0.3 * limits.velocity[j] * (0.4 * t).cos();
    }
    s
}

#[test]
fn step_position_and_step_stop_allocate_nothing_after_warm_up() {
    let limits = JointLimits::default();
    let mut lim = match JerkLimiter::new(&limits, 0.01) {
        Ok(l) => l,
        Err(e) => panic!("{e}"),
    };
    for cycle in 0..5 {
        assert!(lim.step_position(&target(cycle, &limits)).is_ok());
        assert!(lim.step_stop().is_ok());
    }
    let targets: Vec<MotionState> = (0..5000).map(|c| target(c + 5, &limits)).collect();

    let (ok, allocs) = alloc_counter::count_in(|| {
        let mut ok = 0usize;
        for t in &targets {
            ok += usize::from(lim.step_position(t).is_ok());
        }
        for _ in 0..1000 {
            ok += usize::from(lim.step_stop().is_ok());
        }
        ok
    });
    assert_eq!(ok, 6000, "some steps failed");
    assert_eq!(allocs, 0, "{allocs} allocations in 5000 step_position + 1000 step_stop");
}

#[test]
fn the_closed_form_fallback_stop_allocates_nothing() {
    use strokerd::motion::fallback_stop;
    let limits = JointLimits::default();
    // Every joint moving near full speed, some still speeding up: a stop of ~2 s.
    let mut s = MotionState::default();
    for j in 0..8 {
        s.velocity[j] = 0.8 * limits.velocity[j] * if j % 2 == 0 { 1.0 } else { -1.0 };
        s.acceleration[j] = 0.3 * limits.acceleration[j] * if j % 3 == 0 { 1.0 } else { -1.0 };
    }
    let ((cycles, rest), allocs) = alloc_counter::count_in(|| {
        let mut cycles = 0;
        while !fallback_stop::at_rest(&s) && cycles < 1000 {
            s = fallback_stop::step(&s, &limits, 0.01);
            cycles += 1;
        }
        (cycles, fallback_stop::at_rest(&s))
    });
    assert!(rest && cycles > 50, "a real stop: {cycles} cycles, at rest {rest}");
    assert_eq!(allocs, 0, "allocations in {cycles} fallback-stop cycles");
}
