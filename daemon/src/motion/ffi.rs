//! Raw declarations of the C ABI in `daemon/cpp/ruckig_shim.h` (the ruckig C++ shim).
//!
//! Declarations only: the safe wrapper is `jerk_limiter`. Keep in step with the header.

use std::marker::{PhantomData, PhantomPinned};

/// Joints in one state vector; `STROKERD_RUCKIG_DOFS` in the header.
pub const DOFS: usize = 8;

/// The shim's "no error"; equal to ruckig's `Working`.
pub const OK: i32 = 0;
/// ruckig's `Result::Working`: the trajectory is being followed.
pub const WORKING: i32 = 0;
/// ruckig's `Result::Finished`: the target state has been reached.
pub const FINISHED: i32 = 1;
/// ruckig's `Result::ErrorInvalidInput`: ruckig refused the input (limits or target state).
pub const ERROR_INVALID_INPUT: i32 = -100;
/// The shim was handed a null pointer.
pub const ERR_NULL: i32 = -1000;
/// The shim caught a C++ exception (it never lets one unwind into Rust).
pub const ERR_EXCEPTION: i32 = -1001;
/// The shim rejected a non-finite or non-positive argument before calling ruckig.
pub const ERR_ARGUMENT: i32 = -1002;

/// The opaque C++ handle (`StrokerdRuckig`): only ever used behind a pointer.
#[repr(C)]
pub struct RuckigHandle {
    _data: [u8; 0],
    _marker: PhantomData<(*mut u8, PhantomPinned)>,
}

/// `StrokerdRuckigOutput`: one update's new state, trajectory duration and result code.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct RuckigOutput {
    /// New position per joint.
    pub position: [f64; DOFS],
    /// New velocity per joint.
    pub velocity: [f64; DOFS],
    /// New acceleration per joint.
    pub acceleration: [f64; DOFS],
    /// Duration of the current trajectory (s).
    pub duration: f64,
    /// ruckig result (0 working, 1 finished, negative error) or a shim error code.
    pub result: i32,
    /// Always 0; keeps the layout free of implicit padding.
    pub reserved: i32,
}

const _: () = assert!(std::mem::size_of::<RuckigOutput>() == (3 * DOFS + 1) * 8 + 8);

// SAFETY (for the block as a whole): these signatures mirror `ruckig_shim.h` exactly; every
// function there is `noexcept`, so none can unwind into Rust.
unsafe extern "C" {
    /// Creates a handle for a cycle of `delta_time` s; null on failure.
    pub fn strokerd_ruckig_create(delta_time: f64) -> *mut RuckigHandle;
    /// Destroys a handle; null is ignored.
    pub fn strokerd_ruckig_destroy(handle: *mut RuckigHandle);
    /// Sets per-joint limits; `min_position`/`max_position` may be null.
    pub fn strokerd_ruckig_set_limits(
        handle: *mut RuckigHandle,
        max_velocity: *const f64,
        max_acceleration: *const f64,
        max_jerk: *const f64,
        min_position: *const f64,
        max_position: *const f64,
    ) -> i32;
    /// Sets the current state and forgets the current trajectory.
    pub fn strokerd_ruckig_reset_state(
        handle: *mut RuckigHandle,
        position: *const f64,
        velocity: *const f64,
        acceleration: *const f64,
    ) -> i32;
    /// One position-mode cycle; fills `out` and returns its result code.
    pub fn strokerd_ruckig_update_position(
        handle: *mut RuckigHandle,
        target_position: *const f64,
        target_velocity: *const f64,
        target_acceleration: *const f64,
        synchronize: i32,
        out: *mut RuckigOutput,
    ) -> i32;
    /// One velocity-mode cycle (joints unsynchronised); fills `out` and returns its result code.
    pub fn strokerd_ruckig_update_velocity(
        handle: *mut RuckigHandle,
        target_velocity: *const f64,
        target_acceleration: *const f64,
        out: *mut RuckigOutput,
    ) -> i32;
}
