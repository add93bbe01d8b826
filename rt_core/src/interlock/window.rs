//! The deadline-miss window: the last N cycles' miss flags as a fixed bit ring, counted in O(1).

use super::config::MAX_DEADLINE_WINDOW;

const WORDS: usize = MAX_DEADLINE_WINDOW as usize / 64;

/// Misses among the last `len` cycles; cycles before the first push count as hits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MissWindow {
    bits: [u64; WORDS],
    len: usize,
    pos: usize,
    misses: u32,
}

impl MissWindow {
    /// A window of `len` cycles (clamped to 1..=1024; the config validates it).
    pub fn new(len: u32) -> Self {
        Self { bits: [0; WORDS], len: len.clamp(1, MAX_DEADLINE_WINDOW) as usize, pos: 0, misses: 0 }
    }

    /// Records one cycle, dropping the oldest; returns the misses now in the window.
    pub fn push(&mut self, missed: bool) -> u32 {
        let (word, bit) = (self.pos / 64, 1u64 << (self.pos % 64));
        let old = self.bits[word] & bit != 0;
        if missed {
            self.bits[word] |= bit;
        } else {
            self.bits[word] &= !bit;
        }
        self.misses = self.misses + u32::from(missed) - u32::from(old);
        self.pos = (self.pos + 1) % self.len;
        self.misses
    }

    /// Records one cycle that was preceded by `missed` missed deadlines (an overrun of the
    /// previous cycle, or grid points skipped by a stall): each is one slot of the window, so a
    /// stall of k periods counts k misses (at most the window's length: the window is then full).
    pub fn push_misses(&mut self, missed: u32) -> u32 {
        if missed == 0 {
            return self.push(false);
        }
        for _ in 0..(missed as usize).min(self.len) {
            self.push(true);
        }
        self.misses
    }

    /// Misses in the window.
    pub fn misses(&self) -> u32 {
        self.misses
    }
}
