//! Start-up: the one-time model built from the camera's first frame (the daemon's warm-up; it
//! allocates, the loops after it do not).

use crate::camera::{CameraBackend, FrameInfo, FrameSlot};
use crate::config::Config;
use crate::pipeline::self_filter::{SelfFilterConfig, clear_robot_marked};
use nalgebra::Isometry3;
use rt_core::camera::Intrinsics;
use rt_core::cloud::PointCloud;
use rt_core::extract::{DepthFrame, ExtractConfig, Extractor};
use rt_core::hsr_kinematics::HsrJoints;
use rt_core::model::{Model, ModelBuilder};
use rt_core::{Point, Real};

/// The model and the frame it was built from.
#[derive(Debug, Clone)]
pub struct InitialModel {
    /// P, normals, mesh, stroke path and contact poses (camera frame of that frame).
    pub model: Model,
    /// Its frame's sequence number and capture time (ns).
    pub seq: u64,
    /// See `seq`.
    pub t_capture_ns: u64,
    /// Centroid of P (camera frame).
    pub centroid: Point,
    /// Whether the model frame came with part labels (a recording has none: the mask is then the
    /// depth range and ROI alone).
    pub has_labels: bool,
    /// Whether it came with a colour image aligned to depth (for the bands' photometric term).
    pub has_colour: bool,
}

/// Why the model could not be built.
#[derive(Debug, thiserror::Error)]
pub enum ModelInitError {
    /// The camera gave no first frame.
    #[error("model: no first frame from the camera: {0}")]
    Camera(#[from] crate::camera::CameraError),
    /// The camera's own segmenter found nothing that looks like a back in the model frame.
    #[error("model: {0}")]
    NoBack(crate::camera::back_select::NoBack),
    /// A model stage failed (which one is named).
    #[error("model: {stage}: {source}")]
    Stage {
        /// The stage.
        stage: &'static str,
        /// Why.
        source: rt_core::Error,
    },
}

/// The robot self-filter to apply to the model frame, with the joints and camera pose then.
pub type ModelFrameFilter = (SelfFilterConfig, HsrJoints, Isometry3<Real>);

/// Captures one frame from `cam` into `slot` and builds the model from it; with `filter`, the
/// robot's own silhouette is removed from the frame first (so P holds no arm), and `slot` keeps
/// the filtered frame (the tracker's warm-up and model support use it).
pub fn build_initial_model(
    cfg: &Config,
    cam: &mut dyn CameraBackend,
    slot: &mut FrameSlot,
    filter: Option<&ModelFrameFilter>,
) -> Result<InitialModel, ModelInitError> {
    let info = capture_model_frame(cam, slot, filter)?;
    model_from_frame(cfg, &cam.intrinsics(), cam.depth_scale(), slot, &info)
}

/// The first half of [`build_initial_model`]: the model frame, captured into `slot` and
/// self-filtered; refused, with the segmenter's reason, when its labels hold no back.
pub fn capture_model_frame(
    cam: &mut dyn CameraBackend,
    slot: &mut FrameSlot,
    filter: Option<&ModelFrameFilter>,
) -> Result<FrameInfo, ModelInitError> {
    let info = cam.next_frame(slot)?;
    if let Some(why) = cam.no_back() {
        return Err(ModelInitError::NoBack(why));
    }
    if let Some((f, joints, world_from_cam)) = filter {
        clear_robot_marked(
            &mut slot.depth,
            Some(&mut slot.labels),
            &cam.intrinsics(),
            joints,
            world_from_cam,
            f,
        );
    }
    Ok(info)
}

/// The second half of [`build_initial_model`]: the model from the frame in `slot`, a function
/// of its arguments alone.
pub fn model_from_frame(
    cfg: &Config,
    intr: &Intrinsics,
    depth_scale: f32,
    slot: &FrameSlot,
    info: &FrameInfo,
) -> Result<InitialModel, ModelInitError> {
    let stage = |stage| move |source| ModelInitError::Stage { stage, source };
    let ecfg = ExtractConfig { depth_scale, ..cfg.extract };
    let mut ex = Extractor::new(intr, &ecfg).map_err(stage("extract"))?;
    let mut raw = PointCloud::with_capacity(cfg.model.max_input_points.max(slot.len()));
    let labels = if info.has_labels { Some(slot.labels.as_slice()) } else { None };
    ex.step(&DepthFrame { depth: &slot.depth, labels }, &mut raw).map_err(stage("extract"))?;
    if raw.is_empty() {
        return Err(stage("extract")(rt_core::Error::Empty {
            what: "masked cloud (no pixel passed the mask)",
        }));
    }
    let (mut builder, mut model) = ModelBuilder::new(&cfg.model).map_err(stage("config"))?;
    builder.voxelize(raw.points(), &mut model).map_err(stage("voxel"))?;
    builder.estimate_normals(&mut model).map_err(stage("normals"))?;
    builder.mesh(&mut model).map_err(stage("mesh"))?;
    builder.stroke(&mut model).map_err(stage("stroke"))?;
    let pts = model.points.points();
    let sum = pts.iter().fold(nalgebra::Vector3::zeros(), |a, p| a + p.coords);
    let centroid = Point::from(sum / pts.len().max(1) as Real);
    Ok(InitialModel {
        model,
        seq: info.seq,
        t_capture_ns: info.t_capture_ns,
        centroid,
        has_labels: info.has_labels,
        has_colour: info.has_colour,
    })
}
