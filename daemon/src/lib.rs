//! `strokerd`: the service around rt_core — configuration, I/O backends, the command line.

pub mod backend_config;
pub mod bind_ip;
pub mod camera;
pub mod capacity_hints;
pub mod config;
pub mod config_keys;
pub mod control;
pub mod eval;
#[doc(hidden)]
pub mod fuzz_entry;
pub mod input;
pub mod interlock_ceilings;
pub mod model_job;
pub mod motion;
pub mod pipeline;
pub mod plot;
pub mod recording;
pub mod replay_job;
pub mod robot;
#[cfg(feature = "ros1")]
pub mod ros1;
pub mod rt;
pub mod run;
pub mod sim_config;
pub mod sim_job;
pub mod sim_world;
pub mod synth;
pub mod telemetry;
