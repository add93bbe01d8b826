//! Camera model and deprojection, bit-for-bit as librealsense's `rs2_deproject_pixel_to_point`.
//!
//! The arithmetic mirrors `include/librealsense2/rsutil.h`: single precision throughout, the same
//! operation order, the same 10 fixed-point iterations for the Brown-Conrady models and the same
//! Newton iterations for Kannala-Brandt, with the C library's double-precision `tan`/`atan` where
//! the C code calls them. Rust never fuses multiply-adds, so the results match the SDK compiled
//! without FMA (as its wheels are) to the last bit on the same inputs.

use crate::error::Error;

/// Lens distortion models, numbered as librealsense's `rs2_distortion` enum.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Distortion {
    /// Rectified image: no distortion.
    None = 0,
    /// Forward distortion (projection only); the SDK cannot deproject through it.
    ModifiedBrownConrady = 1,
    /// Brown-Conrady applied to undistort when deprojecting (the model pixel → point inverts).
    InverseBrownConrady = 2,
    /// F-theta fisheye (T265).
    Ftheta = 3,
    /// Brown-Conrady; deprojection inverts it iteratively. The D435 depth stream reports this,
    /// with all coefficients zero.
    BrownConrady = 4,
    /// Kannala-Brandt fisheye with 4 coefficients.
    KannalaBrandt4 = 5,
}

impl Distortion {
    /// Parses librealsense's names ("Brown Conrady", "Inverse Brown Conrady", …, as written in
    /// .bag camera_info and rs2_distortion_to_string) and snake-case config spellings.
    pub fn parse(name: &str) -> Option<Self> {
        let n: String = name.chars().filter(|c| c.is_ascii_alphanumeric()).collect::<String>().to_lowercase();
        Some(match n.as_str() {
            "none" | "" => Self::None,
            "modifiedbrownconrady" => Self::ModifiedBrownConrady,
            "inversebrownconrady" => Self::InverseBrownConrady,
            "ftheta" => Self::Ftheta,
            "brownconrady" => Self::BrownConrady,
            "kannalabrandt4" => Self::KannalaBrandt4,
            _ => return None,
        })
    }
}

/// Pinhole intrinsics with distortion, field for field librealsense's `rs2_intrinsics`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    /// Image width (pixels).
    pub width: u32,
    /// Image height (pixels).
    pub height: u32,
    /// Principal point, x (pixels from the left edge).
    pub ppx: f32,
    /// Principal point, y (pixels from the top edge).
    pub ppy: f32,
    /// Focal length in pixel widths.
    pub fx: f32,
    /// Focal length in pixel heights.
    pub fy: f32,
    /// Distortion model.
    pub model: Distortion,
    /// Distortion coefficients, in librealsense's order (k1, k2, p1, p2, k3 for Brown-Conrady).
    pub coeffs: [f32; 5],
}

impl Intrinsics {
    /// Rejects intrinsics that cannot deproject (zero size, non-positive focal length, a
    /// forward-only distortion model, non-finite values).
    pub fn validate(&self) -> Result<(), Error> {
        let bad = |key, value: f64, allowed| Err(Error::InvalidConfig { key, value, allowed });
        if self.width == 0 || self.width > 8192 {
            return bad("camera.width", self.width as f64, "1..=8192 pixels");
        }
        if self.height == 0 || self.height > 8192 {
            return bad("camera.height", self.height as f64, "1..=8192 pixels");
        }
        for (key, v) in [("camera.fx", self.fx), ("camera.fy", self.fy)] {
            if !(v.is_finite() && v > 0.0) {
                return bad(key, v as f64, "a finite focal length > 0 pixels");
            }
        }
        for (key, v) in [("camera.ppx", self.ppx), ("camera.ppy", self.ppy)] {
            if !v.is_finite() {
                return bad(key, v as f64, "a finite principal point");
            }
        }
        if let Some(c) = self.coeffs.iter().find(|c| !c.is_finite()) {
            return bad("camera.coeffs", *c as f64, "finite distortion coefficients");
        }
        if self.model == Distortion::ModifiedBrownConrady {
            return bad(
                "camera.model",
                self.model as u8 as f64,
                "a model that can deproject (not modified_brown_conrady, which is forward-only)",
            );
        }
        if self.model == Distortion::Ftheta && self.coeffs[0] == 0.0 {
            return bad("camera.coeffs", 0.0, "ftheta needs coeffs[0] != 0");
        }
        Ok(())
    }
}

/// The undistorted normalised ray (x/z, y/z) of a pixel: the depth-independent half of
/// `rs2_deproject_pixel_to_point`; the point is `depth * (x, y, 1)`.
pub fn pixel_to_ray(intr: &Intrinsics, pixel: [f32; 2]) -> [f32; 2] {
    let c = &intr.coeffs;
    let mut x = (pixel[0] - intr.ppx) / intr.fx;
    let mut y = (pixel[1] - intr.ppy) / intr.fy;
    match intr.model {
        Distortion::InverseBrownConrady => {
            let (x0, y0) = (x, y);
            // rsutil.h: fixed-point undistortion, "10 iterations determined empirically".
            for _ in 0..10 {
                let r2 = x * x + y * y;
                let icdist = 1.0f32 / (1.0 + ((c[4] * r2 + c[1]) * r2 + c[0]) * r2);
                let xq = x / icdist;
                let yq = y / icdist;
                let dx = 2.0 * c[2] * xq * yq + c[3] * (r2 + 2.0 * xq * xq);
                let dy = 2.0 * c[3] * xq * yq + c[2] * (r2 + 2.0 * yq * yq);
                x = (x0 - dx) * icdist;
                y = (y0 - dy) * icdist;
            }
        }
        Distortion::BrownConrady => {
            let (x0, y0) = (x, y);
            for _ in 0..10 {
                let r2 = x * x + y * y;
                let icdist = 1.0f32 / (1.0 + ((c[4] * r2 + c[1]) * r2 + c[0]) * r2);
                let dx = 2.0 * c[2] * x * y + c[3] * (r2 + 2.0 * x * x);
                let dy = 2.0 * c[3] * x * y + c[2] * (r2 + 2.0 * y * y);
                x = (x0 - dx) * icdist;
                y = (y0 - dy) * icdist;
            }
        }
        Distortion::KannalaBrandt4 => {
            let rd = (x * x + y * y).sqrt().max(f32::EPSILON);
            let mut theta = rd;
            let mut theta2 = rd * rd;
            // Newton on theta·(1 + k1θ² + k2θ⁴ + k3θ⁶ + k4θ⁸) = rd, at most 4 steps.
            for _ in 0..4 {
                let f =
                    theta * (1.0 + theta2 * (c[0] + theta2 * (c[1] + theta2 * (c[2] + theta2 * c[3])))) - rd;
                if (f as f64).abs() < f32::EPSILON as f64 {
                    break;
                }
                let df = 1.0
                    + theta2
                        * (3.0 * c[0] + theta2 * (5.0 * c[1] + theta2 * (7.0 * c[2] + 9.0 * theta2 * c[3])));
                theta -= f / df;
                theta2 = theta * theta;
            }
            // C's tan() takes and returns double.
            let r = (theta as f64).tan() as f32;
            x *= r / rd;
            y *= r / rd;
        }
        Distortion::Ftheta => {
            let rd = (x * x + y * y).sqrt().max(f32::EPSILON);
            let num = ((c[0] * rd) as f64).tan();
            let den = (2.0 * ((c[0] / 2.0f32) as f64).tan()).atan();
            let r = (num / den) as f32;
            x *= r / rd;
            y *= r / rd;
        }
        Distortion::None | Distortion::ModifiedBrownConrady => {}
    }
    [x, y]
}

/// The pixel (column, row) a normalised ray (x/z, y/z) lands on: the exact inverse of
/// [`pixel_to_ray`] for every model, so that a point deprojected from a pixel projects back onto
/// it. For the Brown-Conrady models that is the forward distortion whose fixed point
/// `pixel_to_ray` iterates to (librealsense's `rs2_project_point_to_pixel` for them); for the
/// fisheye models the closed-form inverse of `pixel_to_ray`'s radial map (librealsense's own
/// F-theta projection is not quite the inverse of its deprojection; this one is). Far outside the
/// field of view a distortion polynomial can fold back into the image: callers that care check
/// the pixel's own ray (see `visibility`).
#[inline(always)]
pub fn ray_to_pixel(intr: &Intrinsics, ray: [f32; 2]) -> [f32; 2] {
    let c = &intr.coeffs;
    let [mut x, mut y] = ray;
    match intr.model {
        Distortion::BrownConrady => {
            // pixel_to_ray's fixed point x = (x0 − d(x))·icdist(x) ⇔ x0 = x·f(r²) + d(x).
            let r2 = x * x + y * y;
            let f = 1.0 + ((c[4] * r2 + c[1]) * r2 + c[0]) * r2;
            let dx = 2.0 * c[2] * x * y + c[3] * (r2 + 2.0 * x * x);
            let dy = 2.0 * c[3] * x * y + c[2] * (r2 + 2.0 * y * y);
            x = x * f + dx;
            y = y * f + dy;
        }
        Distortion::InverseBrownConrady => {
            // Fixed point x = (x0 − d(xq))·icdist with xq = x·f(r²), r² of x ⇔ x0 = xq + d(xq).
            let r2 = x * x + y * y;
            let f = 1.0 + ((c[4] * r2 + c[1]) * r2 + c[0]) * r2;
            let (xq, yq) = (x * f, y * f);
            let dx = 2.0 * c[2] * xq * yq + c[3] * (r2 + 2.0 * xq * xq);
            let dy = 2.0 * c[3] * xq * yq + c[2] * (r2 + 2.0 * yq * yq);
            x = xq + dx;
            y = yq + dy;
        }
        Distortion::KannalaBrandt4 => {
            // pixel_to_ray: rd = θ·(1 + k1θ² + k2θ⁴ + k3θ⁶ + k4θ⁸), r = tan θ.
            let r = (x * x + y * y).sqrt().max(f32::EPSILON);
            let theta = (r as f64).atan() as f32;
            let t2 = theta * theta;
            let rd = theta * (1.0 + t2 * (c[0] + t2 * (c[1] + t2 * (c[2] + t2 * c[3]))));
            x *= rd / r;
            y *= rd / r;
        }
        Distortion::Ftheta => {
            // pixel_to_ray: r = tan(c0·rd) / atan(2·tan(c0/2)).
            let r = (x * x + y * y).sqrt().max(f32::EPSILON);
            let den = (2.0 * ((c[0] / 2.0f32) as f64).tan()).atan();
            let rd = ((r as f64 * den).atan() / c[0] as f64) as f32;
            x *= rd / r;
            y *= rd / r;
        }
        // pixel_to_ray applies no undistortion for these: none to undo.
        Distortion::None | Distortion::ModifiedBrownConrady => {}
    }
    [x * intr.fx + intr.ppx, y * intr.fy + intr.ppy]
}

/// `rs2_deproject_pixel_to_point`: the 3-D point (metres, camera frame) seen at `pixel`
/// (column, row; integer values are pixel centres as librealsense counts them) at `depth` metres.
#[inline]
pub fn deproject_pixel_to_point(intr: &Intrinsics, pixel: [f32; 2], depth: f32) -> [f32; 3] {
    let [x, y] = pixel_to_ray(intr, pixel);
    [depth * x, depth * y, depth]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn d435(model: Distortion, coeffs: [f32; 5]) -> Intrinsics {
        Intrinsics {
            width: 640,
            height: 480,
            ppx: 331.388,
            ppy: 242.187,
            fx: 390.431,
            fy: 390.431,
            model,
            coeffs,
        }
    }

    #[test]
    fn principal_point_maps_to_optical_axis() {
        for m in [Distortion::None, Distortion::BrownConrady, Distortion::InverseBrownConrady] {
            let p =
                deproject_pixel_to_point(&d435(m, [0.1, -0.2, 0.001, 0.002, 0.05]), [331.388, 242.187], 1.5);
            assert!(p[0].abs() < 1e-6 && p[1].abs() < 1e-6 && p[2] == 1.5, "{m:?}: {p:?}");
        }
    }

    #[test]
    fn zero_coefficients_equal_pinhole() {
        let pin = d435(Distortion::None, [0.0; 5]);
        let bc = d435(Distortion::BrownConrady, [0.0; 5]);
        for (u, v) in [(0.0, 0.0), (639.0, 479.0), (100.0, 400.0)] {
            assert_eq!(
                deproject_pixel_to_point(&pin, [u, v], 2.0),
                deproject_pixel_to_point(&bc, [u, v], 2.0)
            );
        }
    }

    #[test]
    fn brown_conrady_deprojection_inverts_its_projection() {
        // Forward Brown-Conrady as rs2_project_point_to_pixel applies it.
        let intr = d435(Distortion::BrownConrady, [0.08, -0.15, 0.001, -0.0012, 0.03]);
        let [x, y] = pixel_to_ray(&intr, [600.0, 60.0]);
        let c = intr.coeffs;
        let r2 = x * x + y * y;
        let f = 1.0 + c[0] * r2 + c[1] * r2 * r2 + c[4] * r2 * r2 * r2;
        let dx = x * f + 2.0 * c[2] * x * y + c[3] * (r2 + 2.0 * x * x);
        let dy = y * f + 2.0 * c[3] * x * y + c[2] * (r2 + 2.0 * y * y);
        assert!((dx * intr.fx + intr.ppx - 600.0).abs() < 0.05);
        assert!((dy * intr.fy + intr.ppy - 60.0).abs() < 0.05);
    }

    #[test]
    fn projection_inverts_deprojection_for_every_model() {
        let cases = [
            (Distortion::None, [0.0; 5]),
            (Distortion::BrownConrady, [0.0; 5]),
            (Distortion::BrownConrady, [0.08, -0.15, 0.001, -0.0012, 0.03]),
            (Distortion::InverseBrownConrady, [0.08, -0.15, 0.001, -0.0012, 0.03]),
            (Distortion::KannalaBrandt4, [-0.01, 0.04, -0.04, 0.007, 0.0]),
            (Distortion::Ftheta, [0.9, 0.0, 0.0, 0.0, 0.0]),
        ];
        for (m, c) in cases {
            let intr = d435(m, c);
            for px in [[331.388, 242.187], [0.0, 0.0], [639.0, 479.0], [100.0, 400.0], [600.0, 60.0]] {
                let back = ray_to_pixel(&intr, pixel_to_ray(&intr, px));
                let err = (back[0] - px[0]).abs().max((back[1] - px[1]).abs());
                assert!(err < 0.05, "{m:?} {c:?}: {px:?} -> {back:?}");
            }
        }
    }

    #[test]
    fn validation_names_the_key() {
        let mut i = d435(Distortion::None, [0.0; 5]);
        i.fx = 0.0;
        assert!(matches!(i.validate(), Err(Error::InvalidConfig { key: "camera.fx", .. })));
        let m = d435(Distortion::ModifiedBrownConrady, [0.0; 5]);
        assert!(matches!(m.validate(), Err(Error::InvalidConfig { key: "camera.model", .. })));
        let mut n = d435(Distortion::None, [0.0; 5]);
        n.coeffs[2] = f32::NAN;
        assert!(matches!(n.validate(), Err(Error::InvalidConfig { key: "camera.coeffs", .. })));
    }

    #[test]
    fn parses_librealsense_names() {
        assert_eq!(Distortion::parse("Brown Conrady"), Some(Distortion::BrownConrady));
        assert_eq!(Distortion::parse("inverse_brown_conrady"), Some(Distortion::InverseBrownConrady));
        assert_eq!(Distortion::parse("Kannala Brandt4"), Some(Distortion::KannalaBrandt4));
        assert_eq!(Distortion::parse("plumb_bob"), None);
    }
}
