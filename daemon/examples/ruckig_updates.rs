//! Runs N jerk-limiter updates (our `Ruckig<8>` shim) with changing targets, for valgrind's
//! allocation count: `ruckig_updates N`. Used by `scripts/ruckig_alloc_check.sh`.

use std::process::ExitCode;

use strokerd::motion::{JerkLimiter, JointLimits, MotionState};

fn main() -> ExitCode {
    let Some(n) = std::env::args().nth(1).and_then(|a| a.parse::<usize>().ok()) else {
        eprintln!("usage: ruckig_updates N   (N = number of updates, a non-negative integer)");
        return ExitCode::from(2);
    };
    let limits = JointLimits::default();
    let mut lim = match JerkLimiter::new(&limits, 0.01) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("error {}: {e}", e.code());
            return ExitCode::FAILURE;
        }
    };
    let mut target = MotionState::default();
    let mut failures = 0usize;
    let mut checksum = 0.0;
    for i in 0..n {
        let t = i as f64 * 0.01;
        for j in 0..8 {
            target.position[j] = 0.3 * (0.5 * t + j as f64).sin();
            target.velocity[j] = 0.4 * limits.velocity[j] * (0.5 * t).cos();
        }
        // Every 500th cycle, 50 cycles of the jerk-limited stop: both modes are exercised.
        let step = if i % 500 < 50 { lim.step_stop() } else { lim.step_position(&target) };
        match step {
            Ok(r) => checksum += r.state.position[4],
            Err(_) => failures += 1,
        }
    }
    println!("updates {n} failures {failures} checksum {checksum:.6}");
    if failures == 0 { ExitCode::SUCCESS } else { ExitCode::FAILURE }
}
