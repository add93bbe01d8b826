//! `strokerd`: the service around rt_core — configuration, I/O backends, the command line.

pub mod camera;
pub mod config;
pub mod input;
pub mod model_job;
pub mod motion;
pub mod recording;
pub mod rt;
pub mod sim_config;
pub mod sim_job;
pub mod synth;
pub mod telemetry;
