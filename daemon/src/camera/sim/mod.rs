//! The simulated world behind the camera: a moving, deforming human back (this module's body
//! part) and, in the renderer's files, the D435 that images it.

pub mod body;
pub mod contact;
pub mod marker;
pub mod motion;
pub mod pose;
// The D435 image renderer (depth + labels, sensor and segmenter models, occluders).
mod cast;
#[doc(hidden)]
pub mod curved_back;
pub mod gown;
pub mod label_colour;
pub mod labels;
pub mod noise;
pub mod occluder;
mod plane;
pub mod raster;
pub mod rays;
pub mod render;
pub mod scene;
mod sensor;
pub mod shading;

#[cfg(test)]
mod body_tests;

pub use body::BackShape;
pub use contact::{Contact, SpringModel, contact};
pub use labels::LabelNoiseConfig;
pub use marker::{MARKER_SIZE_M, plate_motion};
pub use motion::{Axes, Breathing, MotionProfile, SpeedLevel, SuddenMove, WaistMotion};
pub use noise::NoiseConfig;
pub use occluder::Primitive;
pub use pose::{Body, BodyConfig, BodyPose, SurfacePoint, TwistProfile, WaistJoint};
pub use render::{DepthRenderer, Patch, RenderConfig, RenderReport};
pub use scene::MAX_ROBOT_PRIMITIVES;
