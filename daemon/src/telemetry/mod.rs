//! Telemetry: fixed-size records from the control thread, histograms, and the Unix socket that
//! serves them (newline-delimited JSON) to strokectl and other clients.

pub mod record;
