//! The camera → tracker half of the data flow: a pool of frame slots allocated at start, handed
//! between the capture and tracker threads through lock-free queues, and the tracker's samples
//! handed on to the control thread the same way.

pub mod capture;
pub mod freeze;
pub mod pool;
pub mod recovery;
pub mod self_filter;
pub mod track;

pub use pool::{FramePool, SampleQueue, TrackedFrame};
