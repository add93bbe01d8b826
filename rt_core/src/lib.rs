//! Bounded-time algorithms of `strokerd`.
//!
//! Everything here is pure computation: no I/O, no threads, no clock reads. Each stage follows the
//! two-phase shape: `new(&Config)` sizes every buffer once, `step(&mut self, input, &mut out)`
//! never allocates and returns a report of its health next to its result.
//!
//! The one-time model pipeline (paper Section II-B/C) is:
//! depth frame → [`extract`] (deproject + mask) → [`voxel`] → P → [`normals`] →
//! [`bpa`] (Ball-Pivoting mesh) → [`graph`] + [`dijkstra`] → [`path`] → [`hand_pose`].

pub mod boundary;
pub mod bpa;
pub mod camera;
pub mod cell_reach;
pub mod chord_resample;
pub mod clock;
pub mod cloud;
pub mod degraded;
pub mod depth_loss;
pub mod dijkstra;
pub mod eigen3;
pub mod error;
pub mod extract;
pub mod front_noise;
pub mod graph;
pub mod grid_index;
pub mod hand_pose;
pub mod hsr_kinematics;
pub mod icp;
pub mod interlock;
pub mod kdtree;
pub mod mesh;
pub mod model;
pub mod nn_index;
pub mod normals;
pub mod occluder;
pub mod path;
pub mod progress;
pub mod resolved_rate;
pub mod segmented;
pub mod stroke_ends;
pub mod support;
#[doc(hidden)]
pub mod synthetic_depth;
pub mod thinning;
pub mod track_sample;
pub mod tracker;
pub mod trajectory;
pub mod visibility;
pub mod voxel;
pub mod whole_body_ik;

pub use error::Error;

/// Scalar type of every geometric quantity: f64, as Open3D and KISS-ICP use, so that sums of
/// tens of thousands of points keep sub-micrometre precision.
pub type Real = f64;
/// A point in the camera frame (metres; x right, y down, z forward).
pub type Point = nalgebra::Point3<Real>;
/// A direction or displacement in the camera frame.
pub type Vector = nalgebra::Vector3<Real>;
