// C ABI of the strokerd ruckig shim: the official ruckig::Ruckig<8> behind fixed-size arrays.
//
// Every function is noexcept and reports failure through its return value, never by throwing,
// because an exception must not unwind into Rust. No function allocates after create().
// The Rust mirror of these declarations is daemon/src/motion/ffi.rs: change both together.
#pragma once

#include <stdint.h>

#ifdef __cplusplus
#define STROKERD_NOEXCEPT noexcept
extern "C" {
#else
#define STROKERD_NOEXCEPT
#endif

// Number of joints: the HSR's whole body (odom_x, odom_y, odom_t, arm_lift, arm_flex, arm_roll,
// wrist_flex, wrist_roll). Fixed at compile time so ruckig uses std::array, not std::vector.
#define STROKERD_RUCKIG_DOFS 8

// Return codes. Non-negative and the ruckig error codes (-1, -100 ... -111) are ruckig::Result
// values passed through unchanged; the shim's own codes start at -1000.
#define STROKERD_RUCKIG_OK 0
#define STROKERD_RUCKIG_ERR_NULL (-1000)
#define STROKERD_RUCKIG_ERR_EXCEPTION (-1001)
#define STROKERD_RUCKIG_ERR_ARGUMENT (-1002)

// Opaque handle: a ruckig::Ruckig<8> with its InputParameter<8> and OutputParameter<8>.
typedef struct StrokerdRuckig StrokerdRuckig;

// One update's result: the new state (already passed back to the input for the next cycle).
typedef struct StrokerdRuckigOutput {
    double position[STROKERD_RUCKIG_DOFS];
    double velocity[STROKERD_RUCKIG_DOFS];
    double acceleration[STROKERD_RUCKIG_DOFS];
    // Duration of the whole current trajectory (s), from its last (re)calculation.
    double duration;
    // ruckig::Result (0 working, 1 finished, negative error) or a STROKERD_RUCKIG_ERR_* code.
    int32_t result;
    // Always 0; keeps the layout free of implicit padding.
    int32_t reserved;
} StrokerdRuckigOutput;

// Creates a handle for a control cycle of delta_time seconds (finite, > 0); NULL on failure.
StrokerdRuckig* strokerd_ruckig_create(double delta_time) STROKERD_NOEXCEPT;

// Destroys a handle from strokerd_ruckig_create; NULL is ignored.
void strokerd_ruckig_destroy(StrokerdRuckig* handle) STROKERD_NOEXCEPT;

// Sets the kinematic limits per joint. min_position and max_position may each be NULL
// (no positional limit on that side).
int32_t strokerd_ruckig_set_limits(StrokerdRuckig* handle, const double* max_velocity,
                                   const double* max_acceleration, const double* max_jerk,
                                   const double* min_position, const double* max_position) STROKERD_NOEXCEPT;

// Sets the current state (position, velocity, acceleration) and forgets the current trajectory.
int32_t strokerd_ruckig_reset_state(StrokerdRuckig* handle, const double* position, const double* velocity,
                                    const double* acceleration) STROKERD_NOEXCEPT;

// One cycle in POSITION mode towards (position, velocity, acceleration). Writes out, returns out->result.
int32_t strokerd_ruckig_update_position(StrokerdRuckig* handle, const double* target_position,
                                        const double* target_velocity, const double* target_acceleration,
                                        int32_t synchronize, StrokerdRuckigOutput* out) STROKERD_NOEXCEPT;

// One cycle in VELOCITY mode towards (velocity, acceleration), every joint time-optimal on its own
// (no synchronisation): with both zero this is the jerk-limited stop. Returns out->result.
int32_t strokerd_ruckig_update_velocity(StrokerdRuckig* handle, const double* target_velocity,
                                        const double* target_acceleration, StrokerdRuckigOutput* out) STROKERD_NOEXCEPT;

#ifdef __cplusplus
}
#endif
