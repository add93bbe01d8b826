//! Operating-system real-time plumbing: memory locking, scheduling, the absolute-time periodic
//! timer, signals and the systemd notification protocol.
