// The strokerd ruckig shim: ruckig::Ruckig<8> (compile-time DOF, so std::array everywhere) behind
// the C ABI of ruckig_shim.h. The handle is allocated once in create(); updates never allocate.
//
// Built WITHOUT WITH_CLOUD_CLIENT: with it, ruckig's Trajectory keeps its profiles in std::vector
// and would be a different type from the one compiled here (and would allocate).

#include "ruckig_shim.h"

#include <cmath>
#include <new>

#include <ruckig/ruckig.hpp>

namespace {

constexpr size_t kDofs = STROKERD_RUCKIG_DOFS;

using Otg = ruckig::Ruckig<kDofs>;
using Input = ruckig::InputParameter<kDofs>;
using Output = ruckig::OutputParameter<kDofs>;

static_assert(sizeof(StrokerdRuckigOutput) == (3 * kDofs + 1) * sizeof(double) + 2 * sizeof(int32_t),
              "StrokerdRuckigOutput must have no implicit padding (mirrored by a #[repr(C)] Rust struct)");

bool all_finite(const double* v) noexcept {
    for (size_t i = 0; i < kDofs; ++i) {
        if (!std::isfinite(v[i])) {
            return false;
        }
    }
    return true;
}

void copy_in(ruckig::StandardVector<double, kDofs>& dst, const double* src) noexcept {
    for (size_t i = 0; i < kDofs; ++i) {
        dst[i] = src[i];
    }
}

void copy_out(double* dst, const ruckig::StandardVector<double, kDofs>& src) noexcept {
    for (size_t i = 0; i < kDofs; ++i) {
        dst[i] = src[i];
    }
}

}  // namespace

struct StrokerdRuckig {
    // ruckig leaves the std::array members it has no default for uninitialised: zero them, so a
    // handle is never read with indeterminate values (a zero velocity limit is rejected by ruckig).
    explicit StrokerdRuckig(double delta_time) : otg(delta_time) {
        input.current_position.fill(0.0);
        input.target_position.fill(0.0);
        input.max_velocity.fill(0.0);
    }

    Otg otg;
    Input input;
    Output output;
    StrokerdRuckigOutput last{};
};

namespace {

// Runs one update on the prepared input and passes the new state back to the input (streaming).
int32_t run_update(StrokerdRuckig* h, StrokerdRuckigOutput* out) {
    const ruckig::Result result = h->otg.update(h->input, h->output);
    const int32_t code = static_cast<int32_t>(result);
    if (result == ruckig::Result::Working || result == ruckig::Result::Finished) {
        h->output.pass_to_input(h->input);
        copy_out(h->last.position, h->output.new_position);
        copy_out(h->last.velocity, h->output.new_velocity);
        copy_out(h->last.acceleration, h->output.new_acceleration);
        h->last.duration = h->output.trajectory.get_duration();
    }
    // On an error the input keeps the previous state, and so does `last` (except for the code).
    h->last.result = code;
    *out = h->last;
    return code;
}

int32_t fail(StrokerdRuckigOutput* out, int32_t code) noexcept {
    if (out != nullptr) {
        out->result = code;
    }
    return code;
}

}  // namespace

extern "C" {

StrokerdRuckig* strokerd_ruckig_create(double delta_time) noexcept {
    if (!std::isfinite(delta_time) || delta_time <= 0.0) {
        return nullptr;
    }
    try {
        return new (std::nothrow) StrokerdRuckig(delta_time);
    } catch (...) {
        return nullptr;
    }
}

void strokerd_ruckig_destroy(StrokerdRuckig* handle) noexcept {
    delete handle;
}

int32_t strokerd_ruckig_set_limits(StrokerdRuckig* handle, const double* max_velocity,
                                   const double* max_acceleration, const double* max_jerk,
                                   const double* min_position, const double* max_position) noexcept {
    if (handle == nullptr || max_velocity == nullptr || max_acceleration == nullptr || max_jerk == nullptr) {
        return STROKERD_RUCKIG_ERR_NULL;
    }
    try {
        for (size_t i = 0; i < kDofs; ++i) {
            const double v = max_velocity[i];
            const double a = max_acceleration[i];
            const double j = max_jerk[i];
            if (!std::isfinite(v) || !std::isfinite(a) || !std::isfinite(j) || v <= 0.0 || a <= 0.0 ||
                j <= 0.0) {
                return STROKERD_RUCKIG_ERR_ARGUMENT;
            }
            if (min_position != nullptr && std::isnan(min_position[i])) {
                return STROKERD_RUCKIG_ERR_ARGUMENT;
            }
            if (max_position != nullptr && std::isnan(max_position[i])) {
                return STROKERD_RUCKIG_ERR_ARGUMENT;
            }
        }
        Input& in = handle->input;
        copy_in(in.max_velocity, max_velocity);
        copy_in(in.max_acceleration, max_acceleration);
        copy_in(in.max_jerk, max_jerk);
        for (size_t i = 0; i < kDofs; ++i) {
            in.min_position[i] = min_position != nullptr ? min_position[i] : -HUGE_VAL;
            in.max_position[i] = max_position != nullptr ? max_position[i] : HUGE_VAL;
        }
        handle->otg.reset();
        return STROKERD_RUCKIG_OK;
    } catch (...) {
        return STROKERD_RUCKIG_ERR_EXCEPTION;
    }
}

int32_t strokerd_ruckig_reset_state(StrokerdRuckig* handle, const double* position, const double* velocity,
                                    const double* acceleration) noexcept {
    if (handle == nullptr || position == nullptr || velocity == nullptr || acceleration == nullptr) {
        return STROKERD_RUCKIG_ERR_NULL;
    }
    if (!all_finite(position) || !all_finite(velocity) || !all_finite(acceleration)) {
        return STROKERD_RUCKIG_ERR_ARGUMENT;
    }
    try {
        Input& in = handle->input;
        copy_in(in.current_position, position);
        copy_in(in.current_velocity, velocity);
        copy_in(in.current_acceleration, acceleration);
        // Hold still at the new state until the first update says otherwise.
        in.target_position = in.current_position;
        for (size_t i = 0; i < kDofs; ++i) {
            in.target_velocity[i] = 0.0;
            in.target_acceleration[i] = 0.0;
        }
        handle->otg.reset();
        for (size_t i = 0; i < kDofs; ++i) {
            handle->last.position[i] = position[i];
            handle->last.velocity[i] = velocity[i];
            handle->last.acceleration[i] = acceleration[i];
        }
        handle->last.duration = 0.0;
        handle->last.result = STROKERD_RUCKIG_OK;
        return STROKERD_RUCKIG_OK;
    } catch (...) {
        return STROKERD_RUCKIG_ERR_EXCEPTION;
    }
}

int32_t strokerd_ruckig_update_position(StrokerdRuckig* handle, const double* target_position,
                                        const double* target_velocity, const double* target_acceleration, int32_t synchronize,
                                        StrokerdRuckigOutput* out) noexcept {
    if (handle == nullptr || target_position == nullptr || target_velocity == nullptr ||
        target_acceleration == nullptr || out == nullptr) {
        return fail(out, STROKERD_RUCKIG_ERR_NULL);
    }
    if (!all_finite(target_position) || !all_finite(target_velocity) || !all_finite(target_acceleration)) {
        return fail(out, STROKERD_RUCKIG_ERR_ARGUMENT);
    }
    try {
        Input& in = handle->input;
        in.control_interface = ruckig::ControlInterface::Position;
        // Time synchronisation (all joints arrive together) suits one large move; a target that
        // moves every cycle is followed best with each joint on its own, or every joint would
        // wait for the slowest (the base).
        in.synchronization = synchronize != 0 ? ruckig::Synchronization::Time : ruckig::Synchronization::None;
        copy_in(in.target_position, target_position);
        copy_in(in.target_velocity, target_velocity);
        copy_in(in.target_acceleration, target_acceleration);
        return run_update(handle, out);
    } catch (...) {
        return fail(out, STROKERD_RUCKIG_ERR_EXCEPTION);
    }
}

int32_t strokerd_ruckig_update_velocity(StrokerdRuckig* handle, const double* target_velocity,
                                        const double* target_acceleration, StrokerdRuckigOutput* out) noexcept {
    if (handle == nullptr || target_velocity == nullptr || target_acceleration == nullptr || out == nullptr) {
        return fail(out, STROKERD_RUCKIG_ERR_NULL);
    }
    if (!all_finite(target_velocity) || !all_finite(target_acceleration)) {
        return fail(out, STROKERD_RUCKIG_ERR_ARGUMENT);
    }
    try {
        Input& in = handle->input;
        in.control_interface = ruckig::ControlInterface::Velocity;
        // Each joint brakes as fast as its own limits allow: synchronising a stop would stretch
        // the short joints' profiles (coasting instead of braking).
        in.synchronization = ruckig::Synchronization::None;
        copy_in(in.target_velocity, target_velocity);
        copy_in(in.target_acceleration, target_acceleration);
        return run_update(handle, out);
    } catch (...) {
        return fail(out, STROKERD_RUCKIG_ERR_EXCEPTION);
    }
}

}  // extern "C"
