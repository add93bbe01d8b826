//! Reuse of start-up work across the evaluation's trials. Building the model and the tracker
//! (the ICP index over P above all) is about a second a trial, and the trials of one seed start
//! from the very same model frame whatever their pattern: the second trial clones what the
//! first built instead of building it again.
//!
//! Exact by construction: an entry is reused only when everything the build reads is equal —
//! the model, extraction and tracker configuration (compared through their `Debug` text, which
//! prints every field and every float to the bit), the intrinsics and depth scale, and the
//! self-filtered model frame itself (depth, labels, colour, capture info). The build is a
//! function of those alone, so a hit gives what a build would. Start-up only (it allocates and
//! locks); the daemon does not use it.

use super::model_init::InitialModel;
use crate::camera::{FrameInfo, FrameSlot};
use crate::config::Config;
use rt_core::camera::Intrinsics;
use rt_core::segmented::Axis;
use rt_core::tracker::Tracker;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// What start-up builds from a model frame.
pub type Built = (InitialModel, Tracker, Axis);

/// The configuration and frame a build read.
#[derive(Debug)]
struct Inputs {
    config: String,
    slot: FrameSlot,
    info: FrameInfo,
}

impl Inputs {
    /// The configuration part of the key: what `build_stack`'s start-up reads of `cfg`.
    fn config_text(cfg: &Config, intr: &Intrinsics, depth_scale: f32) -> String {
        format!("{:?}|{:?}|{:?}|{intr:?}|{}", cfg.model, cfg.extract, cfg.tracker, depth_scale.to_bits())
    }

    /// Whether these are the inputs `config`, `slot` and `info` (compared without copying the frame).
    fn matches(&self, config: &str, slot: &FrameSlot, info: &FrameInfo) -> bool {
        self.config == config && self.info == *info && self.slot == *slot
    }
}

/// Builds kept for reuse, shared by the evaluation's worker threads.
#[derive(Debug)]
pub struct StackCache {
    entries: Mutex<Vec<(Inputs, Built)>>,
    capacity: usize,
    hits: AtomicUsize,
    misses: AtomicUsize,
}

impl StackCache {
    /// Keeps at most `capacity` builds (the oldest goes first): an entry holds a frame and a
    /// tracker, tens of megabytes.
    pub fn new(capacity: usize) -> Self {
        Self {
            entries: Mutex::new(Vec::new()),
            capacity,
            hits: AtomicUsize::new(0),
            misses: AtomicUsize::new(0),
        }
    }

    /// A copy of the build from exactly these inputs, or `build()`'s result (kept when it
    /// succeeded).
    pub fn get_or_build<E>(
        &self,
        cfg: &Config,
        intr: &Intrinsics,
        depth_scale: f32,
        slot: &FrameSlot,
        info: &FrameInfo,
        build: impl FnOnce() -> Result<Built, E>,
    ) -> Result<Built, E> {
        let config = Inputs::config_text(cfg, intr, depth_scale);
        // A poisoned lock (a worker panicked while holding it) only loses the reuse.
        if let Ok(entries) = self.entries.lock()
            && let Some((_, built)) = entries.iter().find(|(k, _)| k.matches(&config, slot, info))
        {
            self.hits.fetch_add(1, Ordering::Relaxed);
            return Ok(built.clone());
        }
        self.misses.fetch_add(1, Ordering::Relaxed);
        // Built outside the lock: the other worker's trials go on meanwhile.
        let built = build()?;
        if let Ok(mut entries) = self.entries.lock()
            && self.capacity > 0
        {
            if entries.len() >= self.capacity {
                entries.remove(0);
            }
            // The frame is copied only here, for a build that is kept.
            entries.push((Inputs { config, slot: slot.clone(), info: *info }, built.clone()));
        }
        Ok(built)
    }

    /// (builds reused, builds made).
    pub fn counts(&self) -> (usize, usize) {
        (self.hits.load(Ordering::Relaxed), self.misses.load(Ordering::Relaxed))
    }
}
