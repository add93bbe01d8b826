//! A ROS 1 client written here: the master and slave XML-RPC APIs, TCPROS, and the four
//! message types the HSR backend needs.
//!
//! Written by hand because no maintained crate binds only to the configured address: rosrust
//! 0.9 binds its servers to 0.0.0.0 unless the host name is loopback, and roslibrust 0.26
//! always binds 0.0.0.0 — on the robot's shared network either would expose the node on every
//! interface. Here both servers bind to `[ros1] bind_ip` and nothing else.

pub mod http;
pub mod msgs;
pub mod node;
pub mod tcpros;
pub mod xmlrpc;

pub use node::Node;
