//! A frozen camera: the same depth frame delivered again with a fresh timestamp (a stuck USB
//! transfer, a driver handing out its last buffer). Real D435 depth noise makes two consecutive
//! frames bit-identical practically impossible (hundreds of thousands of noisy pixels), so an
//! exact repeat is a camera fault, not a still scene; the capture side reports it as the camera
//! lost ([`rt_core::interlock::TripReason::CameraLost`]).
//!
//! One 64-bit FNV-1a hash over the frame's depth per frame: O(pixels), no allocation, no copy
//! of the previous frame (a hash collision between two different frames, 2^-64, would only
//! raise a false stop, never hide one).

/// Remembers the previous frame's depth hash.
#[derive(Debug, Clone, Copy, Default)]
pub struct FreezeDetector {
    previous: Option<u64>,
}

impl FreezeDetector {
    /// Takes the next frame's depth; true when it is bit-identical to the frame before.
    pub fn repeated(&mut self, depth: &[u16]) -> bool {
        let h = depth_hash(depth);
        let same = self.previous == Some(h);
        self.previous = Some(h);
        same
    }

    /// Forgets the previous frame (a restarted stream).
    pub fn reset(&mut self) {
        self.previous = None;
    }
}

/// FNV-1a over the depth values, two bytes each, folded four pixels at a time.
fn depth_hash(depth: &[u16]) -> u64 {
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    let mut h: u64 = 0xcbf2_9ce4_8422_2325 ^ depth.len() as u64;
    let mut chunks = depth.chunks_exact(4);
    for c in &mut chunks {
        let w = u64::from(c[0]) | u64::from(c[1]) << 16 | u64::from(c[2]) << 32 | u64::from(c[3]) << 48;
        h = (h ^ w).wrapping_mul(PRIME);
    }
    for &d in chunks.remainder() {
        h = (h ^ u64::from(d)).wrapping_mul(PRIME);
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_repeat_is_seen_and_one_changed_pixel_is_not_a_repeat() {
        let mut d = FreezeDetector::default();
        let mut a = vec![1000u16; 101];
        assert!(!d.repeated(&a), "the first frame has nothing to repeat");
        assert!(d.repeated(&a));
        a[100] = 1001;
        assert!(!d.repeated(&a));
        a[3] = 0;
        assert!(!d.repeated(&a));
        assert!(d.repeated(&a));
        d.reset();
        assert!(!d.repeated(&a));
    }
}
