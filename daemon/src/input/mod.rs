//! Input files: depth frames and clouds, and the PLY files the daemon writes for inspection.
//!
//! - [`read_bag_depth`]: one depth frame of a librealsense `.bag` recording, with its intrinsics,
//!   depth unit and device name; [`probe_bag`] and [`stream_bag_images`]: every depth and colour
//!   frame in file order, for the replay camera.
//! - [`uncompressed_bag`]: a recording with its LZ4 chunks stored plain, for byte-level tools.
//! - [`read_ply_cloud`] / [`read_ply_points`]: a point cloud (ASCII or binary PLY).
//! - [`write_ply_cloud`], [`write_ply_mesh`], [`write_ply_path`]: P, its mesh and a stroke path,
//!   written atomically.
//!
//! No input makes these panic: a corrupt, truncated, empty or hostile file is an [`InputError`]
//! that names the file and what is wrong with it.

mod bag;
mod bag_check;
pub(crate) mod bag_image;
mod bag_rewrite;
mod bag_snapshot;
mod bag_stream;
#[cfg(test)]
mod bag_tests;
mod error;
mod ply_header;
mod ply_read;
mod ply_write;
pub(crate) mod ros_msg;

pub use bag::{BagDepthFrame, BagStreams, ColourStream, DEFAULT_DEPTH_SCALE, probe_bag, read_bag_depth};
pub use bag_rewrite::uncompressed_bag;
pub use bag_stream::{BagImage, stream_bag_images};
pub use error::InputError;
pub use ply_read::{PlyCloud, parse_ply, read_ply_cloud, read_ply_points};
pub use ply_write::{write_ply_cloud, write_ply_mesh, write_ply_path};
