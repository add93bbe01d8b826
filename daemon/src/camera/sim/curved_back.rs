//! A curved, yawing test back shared by the renderer's hash test and its benchmark: one
//! geometry, so the benchmark times what the test pins down.

use super::render::Patch;
use rt_core::extract::TORSO_BACK;
use rt_core::{Point, Real};

/// A cylinder-like back 0.40 × 0.55 m (radius 0.3 m across, a spine groove), 1 m ahead,
/// rotated by `yaw` about the vertical axis through its centre.
pub struct CurvedBack {
    /// Rotation about the vertical axis (rad).
    pub yaw: Real,
    /// Label of the strip u < −0.15 m (the rest is torso_back): a second part for label tests.
    pub side_label: i8,
}

impl Patch for CurvedBack {
    fn domain(&self) -> [Real; 4] {
        [-0.20, 0.20, -0.275, 0.275]
    }
    fn point(&self, u: Real, v: Real) -> Point {
        let bulge = 0.3 - (0.09 - u * u).max(0.0).sqrt() + 0.006 * (-(u / 0.02).powi(2)).exp();
        let (s, c) = self.yaw.sin_cos();
        Point::new(c * u + s * bulge, v, 1.0 - s * u + c * bulge)
    }
    fn label(&self, u: Real, _: Real) -> i8 {
        if u < -0.15 { self.side_label } else { TORSO_BACK }
    }
}
