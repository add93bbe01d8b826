//! Contact poses of the ball along the stroke path: what later stages move the hand through.
//!
//! At each path sample the ball's centre sits on the outward normal at
//! `ball_radius − press_depth` from the surface point, so the ball presses `press_depth` into
//! the back; the tool frame's z axis (approach) is −normal, its x axis the stroke direction
//! projected onto the tangent plane, y = z × x (right-handed).

use crate::error::{Error, check_range};
use crate::path::PathSample;
use crate::{Point, Real, Vector};
use nalgebra::{Matrix3, Rotation3};

/// Ball geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactConfig {
    /// Radius of the soft ball held in the hand (m).
    pub ball_radius_m: Real,
    /// How far the ball is pressed into the back (m); must be less than the radius.
    pub press_depth_m: Real,
}

impl Default for ContactConfig {
    fn default() -> Self {
        Self { ball_radius_m: 0.05, press_depth_m: 0.01 }
    }
}

impl ContactConfig {
    /// Checks the radius and that the press depth is smaller than it.
    pub fn validate(&self) -> Result<(), Error> {
        check_range("model.contact.ball_radius_m", self.ball_radius_m, 0.005, 0.2, "0.005..=0.2 m")?;
        check_range("model.contact.press_depth_m", self.press_depth_m, 0.0, 0.05, "0..=0.05 m")?;
        if self.press_depth_m >= self.ball_radius_m {
            return Err(Error::InvalidConfig {
                key: "model.contact.press_depth_m",
                value: self.press_depth_m,
                allowed: "less than model.contact.ball_radius_m",
            });
        }
        Ok(())
    }
}

/// The ball's pose at one path sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactPose {
    /// Ball centre (m).
    pub centre: Point,
    /// Columns: stroke direction, lateral, approach (= −surface normal).
    pub rotation: Rotation3<Real>,
    /// The surface point touched.
    pub contact: Point,
    /// Arc length from S (m).
    pub arc_length: Real,
}

/// Ball centre for a surface point and its outward normal.
#[inline]
pub fn ball_centre(p: &Point, n: &Vector, cfg: &ContactConfig) -> Point {
    p + n * (cfg.ball_radius_m - cfg.press_depth_m)
}

/// Tool frame from the approach axis and a stroke direction (Gram-Schmidt).
pub fn tool_frame(approach: &Vector, direction: &Vector) -> Option<Rotation3<Real>> {
    let x = direction - approach * direction.dot(approach);
    let len = x.norm();
    if len < 1e-9 {
        return None;
    }
    let x = x / len;
    let y = approach.cross(&x);
    Some(Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, *approach])))
}

/// Computes one contact pose per path sample into `out` (cleared; must have room).
pub fn contact_poses(
    path: &[PathSample],
    cfg: &ContactConfig,
    out: &mut Vec<ContactPose>,
) -> Result<(), Error> {
    cfg.validate()?;
    if path.len() < 2 {
        return Err(Error::Empty { what: "stroke path (fewer than 2 samples)" });
    }
    if out.capacity() < path.len() {
        return Err(Error::Capacity { what: "contact poses", got: path.len(), capacity: out.capacity() });
    }
    out.clear();
    let mut last_dir = path[1].position - path[0].position;
    for (i, s) in path.iter().enumerate() {
        let (a, b) = (i.saturating_sub(1), (i + 1).min(path.len() - 1));
        let dir = path[b].position - path[a].position;
        let approach = -s.normal;
        let rotation = tool_frame(&approach, &dir)
            .or_else(|| tool_frame(&approach, &last_dir))
            .ok_or(Error::NonFinite { what: "stroke direction (parallel to the normal)" })?;
        last_dir = rotation.matrix().column(0).into_owned();
        out.push(ContactPose {
            centre: ball_centre(&s.position, &s.normal, cfg),
            rotation,
            contact: s.position,
            arc_length: s.arc_length,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn poses_press_the_ball_into_the_surface_along_the_stroke() {
        let path: Vec<PathSample> = (0..5)
            .map(|i| PathSample {
                position: Point::new(0.0, 0.01 * i as Real, 1.0),
                normal: Vector::new(0.0, 0.0, -1.0),
                arc_length: 0.01 * i as Real,
            })
            .collect();
        let cfg = ContactConfig::default();
        let mut out = Vec::with_capacity(5);
        contact_poses(&path, &cfg, &mut out).unwrap();
        for (p, s) in out.iter().zip(&path) {
            assert!((p.centre - s.position - Vector::new(0.0, 0.0, -0.04)).norm() < 1e-12);
            let m = p.rotation.matrix();
            assert!((m.column(2) - Vector::new(0.0, 0.0, 1.0)).norm() < 1e-12, "approach = −normal");
            assert!((m.column(0) - Vector::new(0.0, 1.0, 0.0)).norm() < 1e-12, "x along the stroke");
            assert!((m.determinant() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn press_deeper_than_the_ball_is_rejected() {
        let cfg = ContactConfig { ball_radius_m: 0.03, press_depth_m: 0.03 };
        assert!(matches!(
            cfg.validate(),
            Err(Error::InvalidConfig { key: "model.contact.press_depth_m", .. })
        ));
    }
}
