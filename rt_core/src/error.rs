//! Errors of every rt_core stage, as one enum with stable numeric codes.
//!
//! Codes are part of the interface (telemetry and logs carry them): never renumber, only append.

use thiserror::Error;

/// What went wrong in an rt_core stage. Every variant names the offending quantity.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum Error {
    /// A configuration value is outside its allowed range.
    #[error("invalid config value {key} = {value}: {allowed}")]
    InvalidConfig {
        /// The key, by rt_core's name for it (`icp.max_correspondence_m`); a loader whose file
        /// spells it otherwise translates it before showing it (the daemon's `config_keys`).
        key: &'static str,
        /// The rejected value.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// An input buffer does not have the size the stage was configured for.
    #[error("input {what} has {got} elements, expected {expected}")]
    InputSize {
        /// Which input.
        what: &'static str,
        /// The size received.
        got: usize,
        /// The size required.
        expected: usize,
    },
    /// An input is larger than the capacity fixed at construction.
    #[error("input {what} has {got} elements, capacity is {capacity}")]
    Capacity {
        /// Which buffer.
        what: &'static str,
        /// The size that was asked for.
        got: usize,
        /// The capacity fixed at construction.
        capacity: usize,
    },
    /// A stage received no usable input (e.g. no valid depth pixel inside the mask).
    #[error("{what} is empty")]
    Empty {
        /// Which input or intermediate result.
        what: &'static str,
    },
    /// A value that must be finite is NaN or infinite.
    #[error("{what} is not finite")]
    NonFinite {
        /// Which value.
        what: &'static str,
    },
    /// The stroke start and goal lie in different connected components of the mesh.
    #[error("stroke start vertex {start} and goal vertex {goal} are not connected on the mesh")]
    Disconnected {
        /// Start vertex index.
        start: u32,
        /// Goal vertex index.
        goal: u32,
    },
    /// The voxel grid would need more cells per axis than its integer keys can hold.
    #[error("voxel grid extent {extent_m} m is too large for voxel size {voxel_m} m")]
    VoxelExtent {
        /// Largest extent of the cloud's bounding box.
        extent_m: f64,
        /// The voxel edge length.
        voxel_m: f64,
    },
    /// A computed transform is not a proper rigid motion (non-orthonormal or reflected).
    #[error("{what} is not a rigid transform (|RtR - I| = {deviation:e})")]
    NotRigid {
        /// Which transform.
        what: &'static str,
        /// Largest deviation of RᵀR from the identity.
        deviation: f64,
    },
    /// The whole-body IK could not reach the target within tolerance (never clamped silently).
    #[error("IK target not reachable: {position_error_m} m and {axis_error_rad} rad from it")]
    IkInfeasible {
        /// Remaining position error (m).
        position_error_m: f64,
        /// Remaining approach-axis error (rad).
        axis_error_rad: f64,
    },
    /// A run-time input (not a config key) is outside the range the stage accepts.
    #[error("input {what} = {value}: {allowed}")]
    OutOfRange {
        /// Which input.
        what: &'static str,
        /// The rejected value.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
}

impl Error {
    /// Stable numeric code, for telemetry and exit statuses.
    pub fn code(&self) -> u16 {
        match self {
            Error::InvalidConfig { .. } => 100,
            Error::InputSize { .. } => 101,
            Error::Capacity { .. } => 102,
            Error::Empty { .. } => 103,
            Error::NonFinite { .. } => 104,
            Error::Disconnected { .. } => 200,
            Error::VoxelExtent { .. } => 201,
            Error::NotRigid { .. } => 202,
            Error::IkInfeasible { .. } => 203,
            Error::OutOfRange { .. } => 105,
        }
    }
}

/// Checks `lo <= value <= hi` (and finiteness) for a config key.
pub fn check_range(
    key: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
    allowed: &'static str,
) -> Result<(), Error> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(Error::InvalidConfig { key, value, allowed })
    }
}
