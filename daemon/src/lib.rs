//! `strokerd`: the service around rt_core — configuration, I/O backends, the command line.

pub mod config;
pub mod input;
pub mod model_job;
pub mod recording;
pub mod synth;
