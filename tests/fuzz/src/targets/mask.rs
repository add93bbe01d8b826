//! The segmenter's mask protocol (camera/mask_protocol.rs) as camera/external_masks.rs reads
//! it: a stream of 40-byte headers, each checked against the camera's size, and its payload's
//! part ids. The first two input bytes choose the camera size (1..=16 x 1..=16), the rest is
//! the stream. A header that decodes must encode back to the same 36 bytes (a round-trip check).

use crate::engine::Target;
use crate::outcome::{self, Outcome};
use strokerd::camera::mask_protocol::{
    FORMAT_PART_IDS, FORMAT_RGB8, FRAME_MAGIC, HEADER_LEN, Header, MASK_MAGIC, NO_PART, check_ids,
    decode_mask_header, encode,
};

/// The mask stream target.
pub const TARGETS: &[Target] = &[Target {
    name: "mask_stream",
    about: "mask headers and payloads as the segmenter reader takes them",
    run,
    max_len: 4096,
    seeds,
    structured: None,
}];

fn run(input: &[u8]) -> Outcome {
    let [a, b, rest @ ..] = input else { return outcome::ok("no camera size") };
    let (w, h) = (1 + u32::from(a % 16), 1 + u32::from(b % 16));
    let mut s = rest;
    let mut masks = 0;
    loop {
        let Some((head, tail)) = s.split_first_chunk::<HEADER_LEN>() else {
            return outcome::ok(&format!("eof after {}", masks.min(3)));
        };
        let hd = match decode_mask_header(head, w, h) {
            Ok(hd) => hd,
            Err(e) => return outcome::err(e.code().into(), &e.to_string()),
        };
        assert_eq!(encode(&hd)[..36], head[..36], "a decoded mask header encodes back to its bytes");
        let n = (w * h) as usize;
        if tail.len() < n {
            return outcome::ok(&format!("payload cut after {}", masks.min(3)));
        }
        if let Err(e) = check_ids(&tail[..n], w) {
            return outcome::err(e.code().into(), &e.to_string());
        }
        masks += 1;
        s = &tail[n..];
    }
}

fn message(magic: [u8; 4], format: u16, w: u32, h: u32, ids: &[u8]) -> Vec<u8> {
    let hd = Header {
        magic,
        format,
        seq: 42,
        t_capture_ns: 1_000_000_007,
        width: w,
        height: h,
        payload_len: ids.len() as u32,
    };
    let mut m = encode(&hd).to_vec();
    m.extend_from_slice(ids);
    m
}

/// Streams from the protocol's own encoder: valid masks, a bad id, a frame sent as a mask.
fn seeds() -> Vec<Vec<u8>> {
    let ids: Vec<u8> = (0..12u8).map(|i| if i % 5 == 0 { NO_PART } else { i * 2 % 24 }).collect();
    let mut two = vec![3, 2]; // a 4x3 camera
    two.extend(message(MASK_MAGIC, FORMAT_PART_IDS, 4, 3, &ids));
    two.extend(message(MASK_MAGIC, FORMAT_PART_IDS, 4, 3, &[NO_PART; 12]));
    let mut bad_id = vec![3, 2];
    bad_id.extend(message(MASK_MAGIC, FORMAT_PART_IDS, 4, 3, &[0, 1, 2, 99, 4, 5, 6, 7, 8, 9, 10, 11]));
    let mut frame = vec![3, 2];
    frame.extend(message(FRAME_MAGIC, FORMAT_RGB8, 4, 3, &[7; 36]));
    let mut one_px = vec![0, 0];
    one_px.extend(message(MASK_MAGIC, FORMAT_PART_IDS, 1, 1, &[23]));
    vec![two, bad_id, frame, one_px]
}
