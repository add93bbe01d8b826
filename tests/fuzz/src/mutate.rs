//! Byte-level mutations, AFL-style, written by hand: the crates that provide them (libFuzzer
//! via cargo-fuzz, LibAFL) need a nightly toolchain or a C++ fuzzing runtime, and this engine
//! only needs a dozen operators driven by a seeded PRNG.

/// Values that sit on parsers' edges: zero, one, sign and width limits.
const INTERESTING_32: [u32; 10] =
    [0, 1, 2, 0x7F, 0xFF, 0x7FFF, 0xFFFF, 0x7FFF_FFFF, 0x8000_0000, 0xFFFF_FFFF];

/// Bytes that matter to the text formats (JSON, TOML, XML, HTTP, key=value).
const TEXT_BYTES: &[u8] = b"\n\r\t \"'=:,.[]{}<>/&;#\\-+0123456789eE";

/// Applies 1 to 4 stacked random mutations to `buf`, with `other` (another corpus entry) for
/// splicing; the result is at most `max_len` bytes.
pub fn mutate(rng: &mut fastrand::Rng, buf: &mut Vec<u8>, other: &[u8], max_len: usize) {
    for _ in 0..rng.usize(1..=4) {
        one(rng, buf, other, max_len);
    }
    buf.truncate(max_len);
}

fn one(rng: &mut fastrand::Rng, buf: &mut Vec<u8>, other: &[u8], max_len: usize) {
    if buf.is_empty() {
        let n = rng.usize(1..=8);
        buf.extend((0..n).map(|_| rng.u8(..)));
        return;
    }
    let len = buf.len();
    match rng.u8(0..12) {
        // A bit flip.
        0 => {
            let i = rng.usize(..len);
            buf[i] ^= 1 << rng.u8(0..8);
        }
        // A random byte.
        1 => {
            let i = rng.usize(..len);
            buf[i] = rng.u8(..);
        }
        // An interesting 32-bit value, little-endian, at a 4-byte-aligned offset (ROS and the
        // mask header are little-endian u32 fields on 4-byte boundaries).
        2 | 3 => {
            if len >= 4 {
                let at = rng.usize(..=(len - 4) / 4) * 4;
                let v = INTERESTING_32[rng.usize(..INTERESTING_32.len())];
                buf[at..at + 4].copy_from_slice(&v.to_le_bytes());
            }
        }
        // Add or subtract a small amount from a u32 field.
        4 => {
            if len >= 4 {
                let at = rng.usize(..=(len - 4) / 4) * 4;
                let v = u32::from_le_bytes(buf[at..at + 4].try_into().unwrap_or([0; 4]));
                let d = rng.u32(1..=16);
                let v = if rng.bool() { v.wrapping_add(d) } else { v.wrapping_sub(d) };
                buf[at..at + 4].copy_from_slice(&v.to_le_bytes());
            }
        }
        // Truncation.
        5 => buf.truncate(rng.usize(..len)),
        // Remove a chunk.
        6 => {
            let (a, n) = span(rng, len);
            buf.drain(a..a + n);
        }
        // Duplicate a chunk in place.
        7 => {
            let (a, n) = span(rng, len);
            if len + n <= max_len {
                let chunk = buf[a..a + n].to_vec();
                buf.splice(a..a, chunk);
            }
        }
        // Copy a chunk over another place.
        8 => {
            let (a, n) = span(rng, len);
            let to = rng.usize(..=len - n);
            buf.copy_within(a..a + n, to);
        }
        // Splice: our head, the other input's tail.
        9 => {
            if !other.is_empty() {
                let cut = rng.usize(..=len);
                let from = rng.usize(..other.len());
                buf.truncate(cut);
                buf.extend_from_slice(&other[from..other.len().min(from + max_len.saturating_sub(cut))]);
            }
        }
        // A structural byte of the text formats inserted or overwritten.
        10 => {
            let c = TEXT_BYTES[rng.usize(..TEXT_BYTES.len())];
            let i = rng.usize(..=len);
            if rng.bool() && i < len {
                buf[i] = c;
            } else if len < max_len {
                buf.insert(i, c);
            }
        }
        // A run of one byte inserted (long tokens, deep nesting).
        _ => {
            let c =
                if rng.bool() { buf[rng.usize(..len)] } else { TEXT_BYTES[rng.usize(..TEXT_BYTES.len())] };
            let n = rng.usize(1..=64).min(max_len.saturating_sub(len));
            let i = rng.usize(..=len);
            buf.splice(i..i, std::iter::repeat_n(c, n));
        }
    }
}

/// A random non-empty span of a buffer of `len` (> 0) bytes, short spans more likely.
fn span(rng: &mut fastrand::Rng, len: usize) -> (usize, usize) {
    let max = if rng.bool() { len.min(16) } else { len };
    let n = rng.usize(1..=max);
    (rng.usize(..=len - n), n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mutations_are_seeded_bounded_and_change_inputs() {
        let run = |seed| {
            let mut rng = fastrand::Rng::with_seed(seed);
            let mut outs = Vec::new();
            for _ in 0..500 {
                let mut b = b"0123456789abcdef0123456789abcdef".to_vec();
                mutate(&mut rng, &mut b, b"OTHER", 40);
                assert!(b.len() <= 40);
                outs.push(b);
            }
            outs
        };
        assert_eq!(run(7), run(7), "same seed, same inputs");
        assert_ne!(run(7), run(8));
        let changed = run(7).iter().filter(|b| b.as_slice() != b"0123456789abcdef0123456789abcdef").count();
        assert!(changed > 400, "{changed} of 500 changed");
    }
}
