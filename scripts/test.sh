#!/usr/bin/env bash
# The project's test command (README, .ci/run): test setup, formatting, lints, every test.
#
# On a fresh Debian 12 machine this installs what the tests need by itself: scripts/test-setup.sh
# creates the Python venv (numpy, pyrealsense2 — librealsense's own SDK, for the deprojection
# fixture), installs libusb if missing, regenerates the bench data from ../shared and writes the
# librealsense fixture, the bag-writing venv (pyrealsense2 2.57), Debian's ROS 1 and Node.js. Then:
# cargo fmt --check, clippy -D warnings, cargo test (all crates), the segmenter's node tests.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

echo "== test setup"
scripts/test-setup.sh
echo "== cargo fmt --check"
cargo fmt --all -- --check
echo "== cargo clippy --all-targets -- -D warnings"
cargo clippy --workspace --all-targets -- -D warnings
echo "== cargo test"
cargo test --workspace
echo "== segmenter (node --test)"
(cd segmenter && node --check bodypix.js && node --test)
echo "== realsense feature (librealsense from the pyrealsense2 wheel, scripts/realsense-wheel.sh)"
(
    eval "$(scripts/realsense-wheel.sh)"
    cargo clippy -p strokerd --all-targets --features realsense -- -D warnings
    cargo test -p strokerd --features realsense --test realsense_playback
)
echo "== ruckig C++ allocations (valgrind)"
scripts/ruckig_alloc_check.sh
