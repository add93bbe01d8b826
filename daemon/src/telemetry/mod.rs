//! Telemetry: fixed-size records from the control thread, histograms, and the Unix socket that
//! serves them (newline-delimited JSON) to strokectl and other clients.

pub mod client;
pub mod config;
pub mod error;
pub mod histogram;
pub mod peercred;
pub mod protocol;
pub mod record;
pub mod render;
pub mod rt_status;
pub mod server;
pub mod stats;

pub use config::{TelemetryConfig, TelemetrySection};
pub use error::TelemetryError;
pub use server::TelemetryServer;
