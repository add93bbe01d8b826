//! Synthetic depth frames for tests and benchmarks: a height-field surface z = f(x, y) ray-cast
//! through every pixel's own (undistorted) ray, so that a test frame agrees with the extractor's
//! back-projection to the last bit. Not for the real-time path (it is a test fixture).

use crate::Real;
use crate::camera::{Intrinsics, pixel_to_ray};

/// Writes depth (mm) and `label` at every pixel whose ray meets `surface` (solved by 40
/// fixed-point steps z ← f(z·rx, z·ry) from z = 1 m) at a point (x, y) that `inside` accepts;
/// every other pixel keeps what `depth` and `labels` held (the caller's background).
///
/// # Panics
/// If `depth` or `labels` is shorter than width × height.
pub fn raycast(
    intr: &Intrinsics,
    surface: impl Fn(Real, Real) -> Real,
    inside: impl Fn(Real, Real) -> bool,
    label: i8,
    depth: &mut [u16],
    labels: &mut [i8],
) {
    for v in 0..intr.height {
        for u in 0..intr.width {
            let [rx, ry] = pixel_to_ray(intr, [u as f32, v as f32]);
            let (rx, ry) = (rx as Real, ry as Real);
            let mut z = 1.0;
            for _ in 0..40 {
                z = surface(z * rx, z * ry);
            }
            if inside(z * rx, z * ry) {
                let k = (v * intr.width + u) as usize;
                depth[k] = (z * 1000.0).round() as u16;
                labels[k] = label;
            }
        }
    }
}
