//! Jerk-limited streaming of the HSR's 8 whole-body joints: a safe owner of the ruckig shim handle.
//!
//! Every call after `new` is allocation-free: fixed-size arrays cross the FFI boundary, and the
//! C++ side is `ruckig::Ruckig<8>` (compile-time DOF, no `std::vector`).

use std::ptr::NonNull;

use thiserror::Error;

use super::ffi::{self, DOFS, RuckigHandle, RuckigOutput};
use super::limits::{JOINT_NAMES, JointLimits};

/// Why a jerk-limited step could not be computed. Codes (700 block) are stable: append only.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum MotionError {
    /// A limit is NaN, infinite, zero or negative: ruckig would produce no (or an unbounded) profile.
    #[error("invalid {quantity} limit for {joint}: {value} (must be finite and > 0)")]
    InvalidLimit {
        /// Joint name.
        joint: &'static str,
        /// "velocity", "acceleration" or "jerk".
        quantity: &'static str,
        /// The rejected value.
        value: f64,
    },
    /// A target or state value is non-finite or outside the limits; rejected before reaching ruckig.
    #[error("invalid {quantity} for {joint}: {value}")]
    InvalidInput {
        /// Joint name.
        joint: &'static str,
        /// Which value, e.g. "target position".
        quantity: &'static str,
        /// The rejected value.
        value: f64,
    },
    /// ruckig found no trajectory (`result` is its negative `ruckig::Result`, e.g. -110, -111).
    #[error("ruckig calculation failed with result {result}")]
    Calculation {
        /// ruckig's result code.
        result: i32,
    },
    /// The C++ shim caught an exception (or saw a null pointer) and returned instead of unwinding.
    #[error("ruckig shim failed with code {code}")]
    Shim {
        /// The shim's code (-1000 null, -1001 exception, -1002 argument).
        code: i32,
    },
    /// ruckig rejected an input our own checks accepted (`ErrorInvalidInput`, e.g. an unreachable
    /// target velocity/acceleration combination).
    #[error("ruckig rejected the input (result {result})")]
    RejectedInput {
        /// ruckig's result code (-100).
        result: i32,
    },
    /// The control cycle is not a finite positive number of seconds.
    #[error("invalid control cycle {value} s (must be finite and > 0)")]
    InvalidCycle {
        /// The rejected cycle time (s).
        value: f64,
    },
    /// The C++ handle could not be created (out of memory).
    #[error("ruckig handle could not be created")]
    CreateFailed,
}

impl MotionError {
    /// Stable numeric code, for telemetry and the interlock's trip log.
    pub fn code(&self) -> u16 {
        match self {
            MotionError::InvalidLimit { .. } => 700,
            MotionError::InvalidInput { .. } => 701,
            MotionError::Calculation { .. } => 702,
            MotionError::Shim { .. } => 703,
            MotionError::RejectedInput { .. } => 704,
            MotionError::InvalidCycle { .. } => 705,
            MotionError::CreateFailed => 706,
        }
    }
}

/// Kinematic state of all joints (m or rad, per s, per s²), in `JOINT_NAMES` order.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotionState {
    /// Position per joint.
    pub position: [f64; DOFS],
    /// Velocity per joint.
    pub velocity: [f64; DOFS],
    /// Acceleration per joint.
    pub acceleration: [f64; DOFS],
}

/// Whether the trajectory is still running after a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepStatus {
    /// The target has not been reached yet (ruckig `Working`).
    Working,
    /// The target state has been reached (ruckig `Finished`): the caller may stop stepping.
    Finished,
}

/// The outcome of one control-cycle step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    /// Working or finished.
    pub status: StepStatus,
    /// Duration of the whole current profile (s), from its last recalculation.
    pub duration_s: f64,
    /// The new state, to command this cycle.
    pub state: MotionState,
}

/// Streams jerk-limited setpoints for the 8 joints, one control cycle per call.
pub struct JerkLimiter {
    handle: NonNull<RuckigHandle>,
    limits: JointLimits,
    state: MotionState,
    /// Test hook ([`JerkLimiter::inject_failure`]): every step and reset fails with this.
    #[cfg(test)]
    injected: Option<MotionError>,
}

// SAFETY: the handle is owned exclusively by this value (created in `new`, destroyed in `drop`,
// never shared or aliased), and the C++ object has no thread affinity: no thread-locals, no
// globals, no locks. Moving it to another thread is therefore sound; it is not `Sync` (every
// mutating call takes `&mut self`).
unsafe impl Send for JerkLimiter {}

impl JerkLimiter {
    /// Creates the limiter at rest at the origin; call `reset` with the robot's measured state.
    pub fn new(limits: &JointLimits, cycle_s: f64) -> Result<Self, MotionError> {
        validate_limits(limits)?;
        if !(cycle_s.is_finite() && cycle_s > 0.0) {
            return Err(MotionError::InvalidCycle { value: cycle_s });
        }
        // SAFETY: plain call with a validated f64; returns an owned pointer or null.
        let raw = unsafe { ffi::strokerd_ruckig_create(cycle_s) };
        let handle = NonNull::new(raw).ok_or(MotionError::CreateFailed)?;
        let limiter = Self {
            handle,
            limits: *limits,
            state: MotionState::default(),
            #[cfg(test)]
            injected: None,
        };
        // SAFETY: the handle is live, and each pointer is to an 8-element array borrowed for the call;
        // null position limits mean "unbounded" in the shim.
        let code = unsafe {
            ffi::strokerd_ruckig_set_limits(
                limiter.handle.as_ptr(),
                limits.velocity.as_ptr(),
                limits.acceleration.as_ptr(),
                limits.jerk.as_ptr(),
                std::ptr::null(),
                std::ptr::null(),
            )
        };
        check(code)?;
        Ok(limiter)
    }

    /// Sets the current state (e.g. the measured joint state) and drops the current trajectory.
    pub fn reset(&mut self, state: &MotionState) -> Result<(), MotionError> {
        self.injected()?;
        finite(&state.position, "current position")?;
        finite(&state.velocity, "current velocity")?;
        finite(&state.acceleration, "current acceleration")?;
        // SAFETY: live handle; three borrowed 8-element arrays, read during the call only.
        let code = unsafe {
            ffi::strokerd_ruckig_reset_state(
                self.handle.as_ptr(),
                state.position.as_ptr(),
                state.velocity.as_ptr(),
                state.acceleration.as_ptr(),
            )
        };
        check(code)?;
        self.state = *state;
        Ok(())
    }

    /// One cycle towards `target` (position, velocity, acceleration), time-synchronised over
    /// joints: for one large move (all joints arrive together).
    pub fn step_position(&mut self, target: &MotionState) -> Result<StepReport, MotionError> {
        self.injected()?;
        finite(&target.position, "target position")?;
        within(&target.velocity, &self.limits.velocity, "target velocity")?;
        within(&target.acceleration, &self.limits.acceleration, "target acceleration")?;
        let mut out = RuckigOutput::default();
        // SAFETY: live handle; borrowed 8-element input arrays and an exclusive output struct, all
        // valid for the duration of the call, which does not retain them.
        let code = unsafe {
            ffi::strokerd_ruckig_update_position(
                self.handle.as_ptr(),
                target.position.as_ptr(),
                target.velocity.as_ptr(),
                target.acceleration.as_ptr(),
                1,
                &mut out,
            )
        };
        self.finish(code, &out)
    }

    /// One cycle towards joint velocities `velocity` (each joint on its own, reaching it as fast
    /// as its acceleration and jerk limits allow): for a rate controller that decides the
    /// velocities itself every cycle.
    pub fn step_velocity(&mut self, velocity: &[f64; DOFS]) -> Result<StepReport, MotionError> {
        self.injected()?;
        within(velocity, &self.limits.velocity, "target velocity")?;
        let zero = [0.0; DOFS];
        let mut out = RuckigOutput::default();
        // SAFETY: as in `step_position`.
        let code = unsafe {
            ffi::strokerd_ruckig_update_velocity(
                self.handle.as_ptr(),
                velocity.as_ptr(),
                zero.as_ptr(),
                &mut out,
            )
        };
        self.finish(code, &out)
    }

    /// One cycle of the jerk-limited stop: velocity mode to zero velocity and acceleration, every
    /// joint braking as fast as its own limits allow. Call every cycle until it reports `Finished`.
    pub fn step_stop(&mut self) -> Result<StepReport, MotionError> {
        self.step_velocity(&[0.0; DOFS])
    }

    /// The state after the last step (or reset).
    pub fn state(&self) -> MotionState {
        self.state
    }

    /// The limits the limiter was built with.
    pub fn limits(&self) -> &JointLimits {
        &self.limits
    }

    /// Test hook: from now on every step and reset fails with `error`, leaving the state alone,
    /// as a broken ruckig would (None: it works again, from the state it had).
    #[cfg(test)]
    pub(crate) fn inject_failure(&mut self, error: Option<MotionError>) {
        self.injected = error;
    }

    /// The injected failure, if any (always Ok outside the unit tests).
    fn injected(&self) -> Result<(), MotionError> {
        #[cfg(test)]
        if let Some(e) = self.injected {
            return Err(e);
        }
        Ok(())
    }

    fn finish(&mut self, code: i32, out: &RuckigOutput) -> Result<StepReport, MotionError> {
        let status = match code {
            ffi::WORKING => StepStatus::Working,
            ffi::FINISHED => StepStatus::Finished,
            other => return Err(error_of(other)),
        };
        self.state =
            MotionState { position: out.position, velocity: out.velocity, acceleration: out.acceleration };
        Ok(StepReport { status, duration_s: out.duration, state: self.state })
    }
}

impl Drop for JerkLimiter {
    fn drop(&mut self) {
        // SAFETY: the handle came from `strokerd_ruckig_create` and is destroyed exactly once, here.
        unsafe { ffi::strokerd_ruckig_destroy(self.handle.as_ptr()) }
    }
}

/// Maps a non-success shim/ruckig code to its error.
pub(super) fn error_of(code: i32) -> MotionError {
    match code {
        ffi::ERROR_INVALID_INPUT => MotionError::RejectedInput { result: code },
        ffi::ERR_NULL | ffi::ERR_EXCEPTION | ffi::ERR_ARGUMENT => MotionError::Shim { code },
        other => MotionError::Calculation { result: other },
    }
}

fn check(code: i32) -> Result<(), MotionError> {
    if code == ffi::OK { Ok(()) } else { Err(error_of(code)) }
}

fn validate_limits(limits: &JointLimits) -> Result<(), MotionError> {
    let groups =
        [("velocity", &limits.velocity), ("acceleration", &limits.acceleration), ("jerk", &limits.jerk)];
    for (quantity, values) in groups {
        for (&value, &joint) in values.iter().zip(&JOINT_NAMES) {
            if !(value.is_finite() && value > 0.0) {
                return Err(MotionError::InvalidLimit { joint, quantity, value });
            }
        }
    }
    Ok(())
}

fn finite(values: &[f64; DOFS], quantity: &'static str) -> Result<(), MotionError> {
    match values.iter().zip(&JOINT_NAMES).find(|(v, _)| !v.is_finite()) {
        Some((&value, &joint)) => Err(MotionError::InvalidInput { joint, quantity, value }),
        None => Ok(()),
    }
}

/// Finite and |value| <= limit per joint (ruckig cannot reach a target state beyond its limits).
fn within(values: &[f64; DOFS], limits: &[f64; DOFS], quantity: &'static str) -> Result<(), MotionError> {
    for ((&value, &limit), &joint) in values.iter().zip(limits).zip(&JOINT_NAMES) {
        if !(value.is_finite() && value.abs() <= limit) {
            return Err(MotionError::InvalidInput { joint, quantity, value });
        }
    }
    Ok(())
}
