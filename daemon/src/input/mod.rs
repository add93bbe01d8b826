//! Input files: depth frames and clouds.
