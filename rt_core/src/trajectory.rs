//! The trajectory update (paper Section II-D, last step): the base stroke path and contact poses,
//! planned once on the model P, moved by the tracked pose change T into the current frame.
//!
//! T is rigid, so arc lengths do not change: positions and ball centres move by T, normals and
//! tool frames turn by T's rotation. Each update is O(samples), writes into buffers sized in
//! [`TrackedPath::new`], and validates everything before writing, so a rejected T leaves the
//! previous tracked path intact.

use crate::Real;
use crate::error::Error;
use crate::hand_pose::ContactPose;
use crate::path::PathSample;
use nalgebra::{Isometry3, Matrix3, Rotation3};

/// Largest tolerated ‖RᵀR − I‖ (max entry) and |det R − 1| of T.
pub const RIGID_TOL: Real = 1e-6;

/// The stroke path and contact poses in the current camera frame.
#[derive(Debug, Clone)]
pub struct TrackedPath {
    samples: Vec<PathSample>,
    poses: Vec<ContactPose>,
    step_m: Real,
    /// Each sample's transform and rotation of the update in progress: all are checked before
    /// the path is written, and each is computed once.
    moves: Vec<(Isometry3<Real>, Rotation3<Real>)>,
}

impl TrackedPath {
    /// Allocates room for `max_samples` samples and poses; starts empty.
    pub fn new(max_samples: usize) -> Self {
        Self {
            samples: Vec::with_capacity(max_samples),
            poses: Vec::with_capacity(max_samples),
            step_m: 0.0,
            moves: Vec::with_capacity(max_samples),
        }
    }

    /// Replaces the tracked path by `base_path` and `base_poses` moved by `t`. On error nothing
    /// is written: the previous path stays as it was.
    pub fn update(
        &mut self,
        base_path: &[PathSample],
        base_poses: &[ContactPose],
        t: &Isometry3<Real>,
    ) -> Result<(), Error> {
        self.update_local(base_path, base_poses, |_| *t)
    }

    /// As [`TrackedPath::update`], each sample i moved by its own transform `t_of(i)` (a back
    /// that bends: the local transform where the sample lies). On error nothing is written.
    pub fn update_local(
        &mut self,
        base_path: &[PathSample],
        base_poses: &[ContactPose],
        t_of: impl Fn(usize) -> Isometry3<Real>,
    ) -> Result<(), Error> {
        let capacity = self.capacity();
        if base_path.len() > capacity {
            return Err(Error::Capacity { what: "tracked path samples", got: base_path.len(), capacity });
        }
        if base_poses.len() != base_path.len() {
            return Err(Error::InputSize {
                what: "base contact poses",
                got: base_poses.len(),
                expected: base_path.len(),
            });
        }
        let step_m = uniform_step(base_path)?;
        if let Some(i) = (0..base_path.len()).find(|&i| base_poses[i].arc_length != base_path[i].arc_length) {
            return Err(Error::OutOfRange {
                what: "base contact pose arc length (differs from its path sample)",
                value: base_poses[i].arc_length,
                allowed: "equal to the path sample's arc length",
            });
        }
        // Every transform is checked before anything is written.
        self.moves.clear();
        for i in 0..base_path.len() {
            let t = t_of(i);
            self.moves.push((t, rigid_rotation(&t)?));
        }
        self.samples.clear();
        self.poses.clear();
        for ((s, p), (t, r)) in base_path.iter().zip(base_poses).zip(&self.moves) {
            self.samples.push(move_sample(s, t, r));
            self.poses.push(move_pose(p, t, r));
        }
        self.step_m = step_m;
        Ok(())
    }

    /// The moved path samples (empty before the first successful update).
    pub fn samples(&self) -> &[PathSample] {
        &self.samples
    }

    /// The moved contact poses, one per sample.
    pub fn poses(&self) -> &[ContactPose] {
        &self.poses
    }

    /// The fixed arc-length step of the path (m): what makes a lookup by arc length O(1).
    pub fn step_m(&self) -> Real {
        self.step_m
    }

    /// Stroke length L (m): the last sample's arc length (0 when empty).
    pub fn length_m(&self) -> Real {
        self.samples.last().map_or(0.0, |s| s.arc_length)
    }

    /// Samples held.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// No successful update yet.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// The most samples an update accepts.
    pub fn capacity(&self) -> usize {
        self.samples.capacity().min(self.poses.capacity()).min(self.moves.capacity())
    }
}

/// Rigidity test of T: every number finite, ‖RᵀR − I‖∞ < [`RIGID_TOL`] and |det R − 1| <
/// [`RIGID_TOL`] (a non-unit quaternion gives a scaled R; a mirror has det −1).
pub fn rigid_rotation(t: &Isometry3<Real>) -> Result<Rotation3<Real>, Error> {
    let q = t.rotation.quaternion().coords;
    if !(q.iter().all(|v| v.is_finite()) && t.translation.vector.iter().all(|v| v.is_finite())) {
        return Err(Error::NonFinite { what: "trajectory transform T" });
    }
    let r = t.rotation.to_rotation_matrix();
    let m = r.matrix();
    let orthogonality = (m.transpose() * m - Matrix3::identity()).abs().max();
    let deviation = orthogonality.max((m.determinant() - 1.0).abs());
    if deviation < RIGID_TOL {
        Ok(r)
    } else {
        Err(Error::NotRigid { what: "trajectory transform T", deviation })
    }
}

/// The path's fixed arc-length step, checked: samples `i < n − 1` lie within half a step of
/// `i·step` and every segment is positive, the last one at most 1.5 steps. This is what lets
/// [`crate::progress::sample_at`] find the segment of an arc length with one correction step.
pub fn uniform_step(path: &[PathSample]) -> Result<Real, Error> {
    let n = path.len();
    if n < 2 {
        return Err(Error::Empty { what: "base stroke path (fewer than 2 samples)" });
    }
    let arc = |i: usize| path[i].arc_length;
    // Mean of the full segments; with two samples the only segment is the step.
    let step = if n > 2 { (arc(n - 2) - arc(0)) / (n - 2) as Real } else { arc(1) - arc(0) };
    let spacing = |value: Real| Error::OutOfRange {
        what: "base stroke path arc lengths (not an evenly resampled path)",
        value,
        allowed: "within half a step of i·step, increasing, last segment ≤ 1.5 steps",
    };
    if !(step.is_finite() && step > 0.0) {
        return Err(spacing(step));
    }
    for i in 0..n {
        let off = (arc(i) - i as Real * step).abs();
        let seg = if i > 0 { arc(i) - arc(i - 1) } else { 1.0 };
        let ok = if i + 1 < n { off <= 0.5 * step } else { seg <= 1.5 * step };
        if !(ok && seg > 0.0) {
            return Err(spacing(arc(i)));
        }
    }
    Ok(step)
}

/// One path sample moved by T: position by T, normal by R; arc length unchanged.
#[inline]
pub fn move_sample(s: &PathSample, t: &Isometry3<Real>, r: &Rotation3<Real>) -> PathSample {
    PathSample { position: t * s.position, normal: r * s.normal, arc_length: s.arc_length }
}

/// One contact pose moved by T: centre and contact by T, tool frame turned by R.
#[inline]
pub fn move_pose(p: &ContactPose, t: &Isometry3<Real>, r: &Rotation3<Real>) -> ContactPose {
    ContactPose {
        centre: t * p.centre,
        rotation: r * p.rotation,
        contact: t * p.contact,
        arc_length: p.arc_length,
    }
}

#[cfg(test)]
pub(crate) mod tests;
