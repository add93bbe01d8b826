//! Runs N updates through the `ruckig` crate's own Rust wrapper (`Ruckig<0>`, `Vec`s), for
//! comparison with our shim under valgrind: `ruckig_crate_wrapper N`.

use std::process::ExitCode;

use ruckig::{InputParameter, OutputParameter, Result as RuckigResult, Ruckig};

/// Velocity, acceleration and jerk limits as in `strokerd::motion::JointLimits::default()`.
const VELOCITY: [f64; 8] = [0.1, 0.1, 0.3, 0.1, 0.3, 0.5, 0.5, 0.5];
const ACCELERATION: [f64; 8] = [0.05, 0.05, 0.2, 0.1, 0.4, 0.5, 0.6, 0.6];
const JERK: [f64; 8] = [0.2, 0.2, 0.8, 0.4, 1.6, 2.0, 2.4, 2.4];

fn main() -> ExitCode {
    let Some(n) = std::env::args().nth(1).and_then(|a| a.parse::<usize>().ok()) else {
        eprintln!("usage: ruckig_crate_wrapper N   (N = number of updates, a non-negative integer)");
        return ExitCode::from(2);
    };
    let mut otg = Ruckig::new_direct(8, 0.01);
    let mut input = InputParameter::new(8);
    let mut output = OutputParameter::new_direct(8);
    input.max_velocity = VELOCITY.to_vec();
    input.max_acceleration = ACCELERATION.to_vec();
    input.max_jerk = JERK.to_vec();
    let mut failures = 0usize;
    let mut checksum = 0.0;
    for i in 0..n {
        let t = i as f64 * 0.01;
        for (j, vmax) in VELOCITY.iter().enumerate() {
            input.target_position[j] = 0.3 * (0.5 * t + j as f64).sin();
            input.target_velocity[j] = 0.4 * vmax * (0.5 * t).cos();
        }
        match otg.update(&mut input, &mut output) {
            RuckigResult::Working | RuckigResult::Finished => {
                output.pass_to_input(&mut input);
                checksum += output.new_position[4];
            }
            _ => failures += 1,
        }
    }
    println!("updates {n} failures {failures} checksum {checksum:.6}");
    if failures == 0 { ExitCode::SUCCESS } else { ExitCode::FAILURE }
}
