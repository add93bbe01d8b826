//! The moving, deforming back: the shape of [`super::body`] bent at the waist, twisted, breathing,
//! and placed in front of the camera.
//!
//! For a surface point S (rest shape pushed along its normal by the breathing offset), in the body
//! frame: first the twist, a rotation about the body's vertical axis (the line x = 0,
//! z = `axis_depth_m`) by ψ(v) = yaw · ((1 − twist_gain) + twist_gain · g(h)), h = (v_j − v)/v_j
//! the height above the waist joint normalised to the joint-to-top length (0 at the joint, 1 at
//! the top of the back); then the bow, a rigid rotation about the body's x axis through the joint
//! (0, v_j − height/2, axis_depth_m); then `body_to_camera`. Twisting therefore shears the back:
//! the shoulders turn by the full yaw while the waist line stays, as a real spine does.

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use rt_core::{Point, Vector};

use super::body::{BackShape, ColumnTerms};
use super::motion::{Breathing, SuddenMove, WaistMotion};

/// How the twist grows from the waist (h = 0) to the top of the back (h = 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TwistProfile {
    /// g(h) = h: every vertebra adds the same rotation (the default; the thoracic and lumbar
    /// spine share axial rotation roughly evenly per unit length).
    Linear,
    /// g(h) = h^p: p > 1 concentrates the twist near the shoulders.
    Power(f64),
}

impl TwistProfile {
    /// g(h) and g'(h) for h in [0, 1].
    pub fn eval(&self, h: f64) -> (f64, f64) {
        match *self {
            TwistProfile::Linear => (h, 1.0),
            TwistProfile::Power(p) => (h.powf(p), if h > 0.0 { p * h.powf(p - 1.0) } else { 0.0 }),
        }
    }
}

/// Geometry of the waist joint and how the twist spreads over the back.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WaistJoint {
    /// Joint below the waist line (m, ≥ 0); default 0: the joint is at the waist line.
    pub below_waist_m: f64,
    /// Depth of the rotation axes behind the back's surface (m); default 0.10, half an adult
    /// torso's depth, so the body turns about its own centre, not about its skin.
    pub axis_depth_m: f64,
    /// 1 = the shoulders turn by the full commanded yaw while the waist stays (default);
    /// 0 = the back turns rigidly; in between, a rigid part plus a twisting part.
    pub twist_gain: f64,
    /// g(h).
    pub twist_profile: TwistProfile,
}

impl Default for WaistJoint {
    fn default() -> Self {
        Self { below_waist_m: 0.0, axis_depth_m: 0.10, twist_gain: 1.0, twist_profile: TwistProfile::Linear }
    }
}

/// Everything that defines a simulated body; same config → bit-identical surfaces.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyConfig {
    /// Seeds the back's shape.
    pub seed: u64,
    /// Total gown-fold amplitude (m); default 0.001.
    pub wrinkle_m: f64,
    /// Waist joint geometry.
    pub joint: WaistJoint,
    /// Scripted waist angles.
    pub motion: WaistMotion,
    /// Breathing.
    pub breathing: Breathing,
    /// Sudden moves, added to the scripted angles.
    pub sudden: Vec<SuddenMove>,
    /// Marker centre (u, v); None = on the spine between the shoulder blades.
    pub marker_uv: Option<[f64; 2]>,
    /// Body frame → camera frame; default: back centre 1.0 m straight ahead, facing the camera
    /// (the paper's ~1 m), body axes parallel to the camera's.
    pub body_to_camera: Isometry3<f64>,
}

impl Default for BodyConfig {
    fn default() -> Self {
        Self {
            seed: 1,
            wrinkle_m: 0.001,
            joint: WaistJoint::default(),
            motion: WaistMotion::still(),
            breathing: Breathing::default(),
            sudden: Vec::new(),
            marker_uv: None,
            body_to_camera: Isometry3::translation(0.0, 0.0, 1.0),
        }
    }
}

/// A simulated back; [`Body::surface_at`] gives its surface at any time.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// The rest shape.
    pub shape: BackShape,
    /// Waist joint.
    pub joint: WaistJoint,
    /// Scripted waist angles.
    pub motion: WaistMotion,
    /// Breathing.
    pub breathing: Breathing,
    /// Sudden moves.
    pub sudden: Vec<SuddenMove>,
    /// Marker centre (u, v).
    pub marker_uv: [f64; 2],
    /// Body frame → camera frame.
    pub body_to_camera: Isometry3<f64>,
}

impl Body {
    /// Draws the shape from the seed and fixes the marker.
    pub fn new(cfg: &BodyConfig) -> Self {
        Self::with_shape(BackShape::random(cfg.seed, cfg.wrinkle_m), cfg)
    }

    /// A body with a given shape (e.g. [`BackShape::flat`] for analytic tests); `cfg.seed` is unused.
    pub fn with_shape(shape: BackShape, cfg: &BodyConfig) -> Self {
        let marker_uv = cfg.marker_uv.unwrap_or([0.0, shape.blade_v]);
        Self {
            shape,
            joint: cfg.joint,
            motion: cfg.motion,
            breathing: cfg.breathing,
            sudden: cfg.sudden.clone(),
            marker_uv,
            body_to_camera: cfg.body_to_camera,
        }
    }

    /// v of the waist joint.
    pub fn joint_v(&self) -> f64 {
        self.shape.height + self.joint.below_waist_m.max(0.0)
    }

    /// (pitch, waist yaw) in rad at time t, scripted motion plus sudden moves.
    pub fn waist_angles(&self, t: f64) -> (f64, f64) {
        let (mut p, mut y) = (self.motion.pitch.angle_rad(t), self.motion.yaw.angle_rad(t));
        for m in &self.sudden {
            let (dp, dy) = m.offset_rad(t);
            p += dp;
            y += dy;
        }
        (p, y)
    }

    /// The surface at time t; cheap (a few trig calls), then O(1) per point.
    pub fn surface_at(&self, t: f64) -> BodyPose<'_> {
        let (pitch, yaw) = self.waist_angles(t);
        self.surface_with(pitch, yaw, self.breathing.offset_m(t))
    }

    /// The surface for given waist angles (rad) and breathing offset (m), for tests and scripts.
    pub fn surface_with(&self, pitch: f64, yaw: f64, breath_m: f64) -> BodyPose<'_> {
        let joint = Vector::new(0.0, self.joint_v() - 0.5 * self.shape.height, self.joint.axis_depth_m);
        // Bow forward = shoulders (−y) move to +z = rotation by −pitch about +x.
        let bow = UnitQuaternion::from_axis_angle(&Vector::x_axis(), -pitch);
        let about_joint = Translation3::from(joint) * bow * Translation3::from(-joint);
        BodyPose {
            shape: &self.shape,
            joint: self.joint,
            joint_v: self.joint_v(),
            yaw,
            breath_m,
            pitch,
            to_camera: self.body_to_camera * about_joint,
        }
    }
}

/// A surface point with its tangents, camera frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfacePoint {
    /// The point.
    pub p: Point,
    /// ∂p/∂u.
    pub du: Vector,
    /// ∂p/∂v.
    pub dv: Vector,
}

impl SurfacePoint {
    /// Outward unit normal (toward the camera when the back faces it).
    pub fn normal(&self) -> Vector {
        self.dv.cross(&self.du).normalize()
    }
}

/// The back's surface at one instant; borrow of the body, no allocation.
#[derive(Debug, Clone, Copy)]
pub struct BodyPose<'a> {
    /// The rest shape (for `contains`, bounds, labels).
    pub shape: &'a BackShape,
    joint: WaistJoint,
    joint_v: f64,
    yaw: f64,
    breath_m: f64,
    pitch: f64,
    to_camera: Isometry3<f64>,
}

impl BodyPose<'_> {
    /// The same surface seen from a camera that has moved: `cam_from_cam0` maps the frame the
    /// body was placed in (the camera where the robot started) into the current camera frame.
    pub fn viewed_from(mut self, cam_from_cam0: &Isometry3<f64>) -> Self {
        self.to_camera = cam_from_cam0 * self.to_camera;
        self
    }

    /// Bow (rad) of this instant.
    pub fn pitch(&self) -> f64 {
        self.pitch
    }

    /// Waist yaw (rad) of this instant, before it is spread by the twist profile.
    pub fn yaw(&self) -> f64 {
        self.yaw
    }

    /// Twist ψ(v) and dψ/dv applied at height v.
    pub fn twist(&self, v: f64) -> (f64, f64) {
        let j = &self.joint;
        let h = (self.joint_v - v) / self.joint_v;
        let (g, dg) = j.twist_profile.eval(h.clamp(0.0, 1.0));
        let dg = if (0.0..=1.0).contains(&h) { dg } else { 0.0 };
        let psi = self.yaw * ((1.0 - j.twist_gain) + j.twist_gain * g);
        (psi, -self.yaw * j.twist_gain * dg / self.joint_v)
    }

    /// Point and tangents at (u, v), camera frame. The tangents omit the breathing offset's own
    /// derivative (a parallel surface keeps its normals; the error is below 1e-3 rad).
    pub fn eval(&self, u: f64, v: f64) -> SurfacePoint {
        let (w, wu, wv) = self.shape.depth(u, v);
        let (psi, dpsi) = self.twist(v);
        let (sn, cs) = psi.sin_cos();
        let (r, t) = self.twisted(u, v, w, wu, wv, sn, cs);
        let rot_y = |x: Vector| Vector::new(cs * x.x + sn * x.z, x.y, cs * x.z - sn * x.x);
        let tu = rot_y(Vector::new(1.0, 0.0, wu));
        // d/dv of R(ψ(v))·r = R·(∂r/∂v + ψ'·(e_y × r)).
        let tv = rot_y(Vector::new(0.0, 1.0, wv) + dpsi * Vector::new(r.z, 0.0, -r.x));
        SurfacePoint {
            p: self.to_camera * Point::from(t),
            du: self.to_camera.rotation * tu,
            dv: self.to_camera.rotation * tv,
        }
    }

    /// The breathing offset and the twist applied to the rest point with depth `w` (gradient
    /// `wu`, `wv`): (r = offset point relative to the twist axis, t = twisted point), body frame.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn twisted(&self, u: f64, v: f64, w: f64, wu: f64, wv: f64, sn: f64, cs: f64) -> (Vector, Vector) {
        let n = Vector::new(wu, wv, -1.0).normalize();
        let axis = Vector::new(0.0, 0.0, self.joint.axis_depth_m);
        let r = Vector::new(u, v - 0.5 * self.shape.height, w) + self.breath_m * n - axis;
        let t = Vector::new(cs * r.x + sn * r.z, r.y, cs * r.z - sn * r.x) + axis;
        (r, t)
    }

    /// One grid row of surface points, `out[i] = point(us[i], v)` to the last bit: the
    /// u-only factors are computed into `cols` on the frame's first row and reused after, the
    /// v-only ones once per row (the renderer's tessellation path).
    pub fn point_row(&self, us: &[f64], v: f64, first: bool, cols: &mut [ColumnTerms], out: &mut [Point]) {
        if first {
            for (c, &u) in cols.iter_mut().zip(us) {
                *c = self.shape.column_terms(u);
            }
        }
        let row = self.shape.row_terms(v);
        let (sn, cs) = self.twist(v).0.sin_cos();
        for ((o, &u), c) in out.iter_mut().zip(us).zip(cols.iter()) {
            let (w, wu, wv) = self.shape.combine(c, &row);
            *o = self.to_camera * Point::from(self.twisted(u, v, w, wu, wv, sn, cs).1);
        }
    }

    /// Surface point at (u, v), camera frame.
    pub fn point(&self, u: f64, v: f64) -> Point {
        self.eval(u, v).p
    }

    /// Outward unit normal at (u, v), camera frame.
    pub fn normal(&self, u: f64, v: f64) -> Vector {
        self.eval(u, v).normal()
    }

    /// Twisted body frame → camera frame (the bow, then `body_to_camera`), e.g. to seed a search
    /// for the nearest (u, v).
    pub fn to_camera(&self) -> &Isometry3<f64> {
        &self.to_camera
    }
}
