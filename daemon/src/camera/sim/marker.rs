//! Ground truth: the paper's AR marker on the back and the BodyPix label of the back.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion};
use rt_core::extract::TORSO_BACK;
use rt_core::icp::umeyama::{PairSums, rigid_from_sums};

use rt_core::{Point, Real};

use super::body::ColumnTerms;
use super::gown::PrintCoord;
use super::pose::{Body, BodyPose};
use super::render::Patch;

/// Side of the square marker patch (m), as in the paper.
pub const MARKER_SIZE_M: f64 = 0.07;
/// Samples per side of the grid over the marker's square that its rigid fit uses.
const PLATE_SAMPLES: usize = 5;
/// Points [`Body::marker_plate_points`] gives: the centre and the grid.
pub const PLATE_POINTS: usize = 1 + PLATE_SAMPLES * PLATE_SAMPLES;
/// BodyPix id outside the back (background).
pub const BACKGROUND: i8 = -1;

impl BodyPose<'_> {
    /// Pose of a frame glued to the deformed surface at (u, v), camera frame: origin on the
    /// surface, z = outward normal, x = the +u tangent made orthogonal to z, y = z × x.
    pub fn frame_at(&self, u: f64, v: f64) -> Isometry3<f64> {
        let s = self.eval(u, v);
        let z = s.normal();
        let x = (s.du - s.du.dot(&z) * z).normalize();
        let y = z.cross(&x);
        let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
        Isometry3::from_parts(Translation3::from(s.p.coords), UnitQuaternion::from_rotation_matrix(&r))
    }
}

/// The rigid motion that best carries `from[i]` to `to[i]` (Kabsch, equal weights, centred on
/// the first pair); None when the points do not determine it. 25 points spread over a curved
/// 7 cm square always do; the caller says what stands in should they ever not.
pub fn plate_motion(from: &[Point], to: &[Point]) -> Option<Isometry3<f64>> {
    let (p0, q0) = (from.first()?, to.first()?);
    let mut sums = PairSums::new(p0.coords, q0.coords);
    for (p, q) in from.iter().zip(to).skip(1) {
        sums.add(p, q, 1.0);
    }
    rigid_from_sums(&sums)
}

/// BodyPix part id of the back at (u, v): torso_back (13) on it, background outside.
fn back_label(shape: &super::body::BackShape, u: f64, v: f64) -> i8 {
    if shape.contains(u, v) { TORSO_BACK } else { BACKGROUND }
}

/// The renderer tessellates the back's (u, v) rectangle and culls what [`Patch::label`] marks −1.
impl Patch for BodyPose<'_> {
    fn domain(&self) -> [Real; 4] {
        let ([u0, u1], [v0, v1]) = self.shape.uv_bounds();
        [u0, u1, v0, v1]
    }
    fn point(&self, u: Real, v: Real) -> Point {
        BodyPose::point(self, u, v)
    }
    fn label(&self, u: Real, v: Real) -> i8 {
        back_label(self.shape, u, v)
    }
    fn albedo(&self, u: Real, v: Real) -> f32 {
        self.shape.print.albedo(u, v)
    }
    fn point_row(&self, us: &[Real], v: Real, first: bool, cols: &mut [ColumnTerms], out: &mut [Point]) {
        BodyPose::point_row(self, us, v, first, cols, out)
    }
    fn albedo_row(&self, us: &[Real], v: Real, first: bool, cols: &mut [PrintCoord], out: &mut [f32]) {
        let print = &self.shape.print;
        if first {
            for (c, &u) in cols.iter_mut().zip(us) {
                *c = print.column(u);
            }
        }
        print.albedo_row(cols, v, out);
    }
}

impl Body {
    /// True pose of the marker at time t (camera frame), to score orientation error per axis as
    /// the paper's Table IV does.
    pub fn marker_pose(&self, t: f64) -> Isometry3<f64> {
        self.marker_pose_on(&self.surface_at(t))
    }

    /// The marker's pose on an already computed surface (saves re-evaluating the motion).
    pub fn marker_pose_on(&self, pose: &BodyPose) -> Isometry3<f64> {
        pose.frame_at(self.marker_uv[0], self.marker_uv[1])
    }

    /// True pose of the AR marker as the rigid 7 cm plate it is (camera frame): the rigid motion
    /// that best carries the skin under it from the rest shape to time t (Kabsch over a 5×5
    /// grid of its square), applied to its frame on the rest shape. On a back that moves
    /// rigidly this is [`Body::marker_pose`]. On a twisting back the skin under the marker
    /// shears (the shoulders turn more than the waist), which a plate cannot do: it turns with
    /// the skin's mean rotation, the rotation part of the surface's deformation, and that is
    /// what an AR detector reports of it. The surface frame instead keeps x on the u tangent:
    /// at 10° of yaw the two differ by 0.96° about the normal (body_tests).
    pub fn marker_plate_pose(&self, t: f64) -> Isometry3<f64> {
        self.marker_plate_pose_on(&self.surface_at(t))
    }

    /// [`Body::marker_plate_pose`] on an already computed surface.
    pub fn marker_plate_pose_on(&self, pose: &BodyPose) -> Isometry3<f64> {
        let rest = self.surface_with(0.0, 0.0, 0.0);
        let [u0, v0] = self.marker_uv;
        let at_rest = rest.frame_at(u0, v0);
        let motion = plate_motion(&self.marker_plate_points(&rest), &self.marker_plate_points(pose))
            .unwrap_or_else(|| pose.frame_at(u0, v0) * at_rest.inverse());
        motion * at_rest
    }

    /// The skin under the marker on `pose`: the plate's centre, then a 5×5 grid over its square
    /// (camera frame). What the plate's rigid fit is taken over, for the truth here and for the
    /// tracker's estimate of the plate in the evaluation.
    pub fn marker_plate_points(&self, pose: &BodyPose) -> [Point; PLATE_POINTS] {
        let [u0, v0] = self.marker_uv;
        let step = MARKER_SIZE_M / (PLATE_SAMPLES - 1) as f64;
        std::array::from_fn(|k| {
            if k == 0 {
                return pose.point(u0, v0);
            }
            let (i, j) = ((k - 1) / PLATE_SAMPLES, (k - 1) % PLATE_SAMPLES);
            pose.point(u0 - 0.5 * MARKER_SIZE_M + step * i as f64, v0 - 0.5 * MARKER_SIZE_M + step * j as f64)
        })
    }

    /// BodyPix part id at surface parameter (u, v): torso_back (13) on the back, else background.
    pub fn part_label(&self, u: f64, v: f64) -> i8 {
        back_label(&self.shape, u, v)
    }
}
