//! The segmenter interface's wire format (README, "BodyPix masks"): on one local
//! Unix stream socket the daemon sends colour frames and the segmenter (BodyPix, or the test's
//! stand-in) answers with part-label masks. Every message is a 40-byte little-endian header and
//! a payload:
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 4 | magic: `SKFR` (frame, daemon → segmenter) or `SKMK` (mask, segmenter → daemon) |
//! | 4 | 2 | version, 1 |
//! | 6 | 2 | pixel format: 1 = RGB8 (frames), 2 = part id u8 (masks; 0..=23, 255 = no body part) |
//! | 8 | 8 | the frame's sequence number (a mask echoes its frame's) |
//! | 16 | 8 | the frame's capture time, CLOCK_MONOTONIC ns (a mask echoes it; matching uses it) |
//! | 24 | 4 | width |
//! | 28 | 4 | height |
//! | 32 | 4 | payload bytes: width × height × (3 for RGB8, 1 for part ids) |
//! | 36 | 4 | reserved, 0 |
//!
//! Timing: one segmenter is served at a time. A mask message must arrive whole within
//! `[mask] external_message_s` (default 0.5 s) of its first byte, and a segmenter that answers
//! none of the frames sent to it for `[mask] external_stall_s` (default 5 s) is dropped (the
//! connection is closed; errors 1706 and 1707). A segmenter connecting meanwhile waits, and is
//! served when the slot frees; a newer one waiting replaces an older one waiting.

/// Header size (bytes).
pub const HEADER_LEN: usize = 40;
/// Frame magic.
pub const FRAME_MAGIC: [u8; 4] = *b"SKFR";
/// Mask magic.
pub const MASK_MAGIC: [u8; 4] = *b"SKMK";
/// Protocol version.
pub const VERSION: u16 = 1;
/// RGB8 pixels.
pub const FORMAT_RGB8: u16 = 1;
/// One part id per pixel.
pub const FORMAT_PART_IDS: u16 = 2;
/// The "no body part" id in a mask.
pub const NO_PART: u8 = 255;

/// One message header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Header {
    /// [`FRAME_MAGIC`] or [`MASK_MAGIC`].
    pub magic: [u8; 4],
    /// [`FORMAT_RGB8`] or [`FORMAT_PART_IDS`].
    pub format: u16,
    /// The frame's sequence number.
    pub seq: u64,
    /// The frame's capture time (ns).
    pub t_capture_ns: u64,
    /// Image size.
    pub width: u32,
    /// See `width`.
    pub height: u32,
    /// Bytes after the header.
    pub payload_len: u32,
}

/// Why a segmenter's message was refused. Codes in the 1700 block.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MaskError {
    /// The first four bytes are not `SKMK`.
    #[error("not a mask message (magic {0:?}, expected \"SKMK\")")]
    Magic([u8; 4]),
    /// Another protocol version.
    #[error("protocol version {0}, this daemon speaks 1")]
    Version(u16),
    /// A mask whose format is not part ids.
    #[error("pixel format {0}, a mask is 2 (part ids)")]
    Format(u16),
    /// The mask's size is not the camera's.
    #[error("mask is {width}x{height}, the camera {want_w}x{want_h}")]
    Size {
        /// The mask's width.
        width: u32,
        /// The mask's height.
        height: u32,
        /// The camera's width.
        want_w: u32,
        /// The camera's height.
        want_h: u32,
    },
    /// The payload length does not match width × height.
    #[error("payload of {0} bytes, width x height is {1}")]
    Payload(u32, u64),
    /// A pixel's id is neither a BodyPix part (0..=23) nor 255.
    #[error("part id {id} at pixel ({x}, {y}): expected 0..=23 or 255")]
    PartId {
        /// The id.
        id: u8,
        /// Column.
        x: u32,
        /// Row.
        y: u32,
    },
    /// A mask message began but did not arrive whole within `[mask] external_message_s`.
    #[error("a mask message took over {after_ms} ms from its first byte (bound: external_message_s)")]
    MessageTimeout {
        /// How long it had taken when given up.
        after_ms: u64,
    },
    /// The segmenter answered none of the frames sent to it for `[mask] external_stall_s`.
    #[error("no mask for the frames sent for {after_ms} ms (bound: external_stall_s); segmenter dropped")]
    Stalled {
        /// How long the oldest unanswered frame had waited.
        after_ms: u64,
    },
}

impl MaskError {
    /// Stable numeric code.
    pub fn code(&self) -> u16 {
        match self {
            MaskError::Magic(_) => 1700,
            MaskError::Version(_) => 1701,
            MaskError::Format(_) => 1702,
            MaskError::Size { .. } => 1703,
            MaskError::Payload(..) => 1704,
            MaskError::PartId { .. } => 1705,
            MaskError::MessageTimeout { .. } => 1706,
            MaskError::Stalled { .. } => 1707,
        }
    }
}

/// Serializes a header.
pub fn encode(h: &Header) -> [u8; HEADER_LEN] {
    let mut b = [0u8; HEADER_LEN];
    b[0..4].copy_from_slice(&h.magic);
    b[4..6].copy_from_slice(&VERSION.to_le_bytes());
    b[6..8].copy_from_slice(&h.format.to_le_bytes());
    b[8..16].copy_from_slice(&h.seq.to_le_bytes());
    b[16..24].copy_from_slice(&h.t_capture_ns.to_le_bytes());
    b[24..28].copy_from_slice(&h.width.to_le_bytes());
    b[28..32].copy_from_slice(&h.height.to_le_bytes());
    b[32..36].copy_from_slice(&h.payload_len.to_le_bytes());
    b
}

/// Parses and checks a mask header against the camera's size.
pub fn decode_mask_header(b: &[u8; HEADER_LEN], width: u32, height: u32) -> Result<Header, MaskError> {
    let u16_at = |o: usize| u16::from_le_bytes([b[o], b[o + 1]]);
    let u32_at = |o: usize| u32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]);
    let u64_at = |o: usize| u64::from_le_bytes(std::array::from_fn(|k| b[o + k]));
    let magic = [b[0], b[1], b[2], b[3]];
    if magic != MASK_MAGIC {
        return Err(MaskError::Magic(magic));
    }
    if u16_at(4) != VERSION {
        return Err(MaskError::Version(u16_at(4)));
    }
    let h = Header {
        magic,
        format: u16_at(6),
        seq: u64_at(8),
        t_capture_ns: u64_at(16),
        width: u32_at(24),
        height: u32_at(28),
        payload_len: u32_at(32),
    };
    if h.format != FORMAT_PART_IDS {
        return Err(MaskError::Format(h.format));
    }
    if (h.width, h.height) != (width, height) {
        return Err(MaskError::Size { width: h.width, height: h.height, want_w: width, want_h: height });
    }
    let n = width as u64 * height as u64;
    if h.payload_len as u64 != n {
        return Err(MaskError::Payload(h.payload_len, n));
    }
    Ok(h)
}

/// Checks every id of a mask payload (`width` pixels a row).
pub fn check_ids(ids: &[u8], width: u32) -> Result<(), MaskError> {
    match ids.iter().position(|&id| id > 23 && id != NO_PART) {
        None => Ok(()),
        Some(i) => {
            let w = width.max(1) as usize;
            Err(MaskError::PartId { id: ids[i], x: (i % w) as u32, y: (i / w) as u32 })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mask_header(w: u32, h: u32) -> Header {
        Header {
            magic: MASK_MAGIC,
            format: FORMAT_PART_IDS,
            seq: 7,
            t_capture_ns: 99,
            width: w,
            height: h,
            payload_len: w * h,
        }
    }

    #[test]
    fn headers_round_trip_and_bad_ones_name_the_problem() {
        let h = mask_header(4, 3);
        assert_eq!(decode_mask_header(&encode(&h), 4, 3), Ok(h));
        assert_eq!(decode_mask_header(&encode(&h), 5, 3).unwrap_err().code(), 1703);
        let mut b = encode(&h);
        b[0] = b'X';
        assert_eq!(decode_mask_header(&b, 4, 3).unwrap_err().code(), 1700);
        let mut b = encode(&h);
        b[4] = 2;
        assert_eq!(decode_mask_header(&b, 4, 3), Err(MaskError::Version(2)));
        let b = encode(&Header { format: FORMAT_RGB8, ..h });
        assert_eq!(decode_mask_header(&b, 4, 3), Err(MaskError::Format(1)));
        let b = encode(&Header { payload_len: 11, ..h });
        assert!(decode_mask_header(&b, 4, 3).unwrap_err().to_string().contains("11 bytes"));
        assert_eq!(check_ids(&[0, 13, 23, 255], 2), Ok(()));
        assert_eq!(check_ids(&[0, 13, 40, 255], 2), Err(MaskError::PartId { id: 40, x: 0, y: 1 }));
    }
}
