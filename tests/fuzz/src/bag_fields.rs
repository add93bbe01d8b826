//! Structure-aware mutation of a .bag: find the size fields of every `sensor_msgs/Image` and
//! `sensor_msgs/CameraInfo` message in the file (height, width, step, the pixel data's length)
//! and write a hostile value into one or two of them, in place.
//!
//! The blind byte mutator rarely lands a chosen value on a 4-byte field in a megabyte of
//! pixels: at 10⁵ inputs it never rebuilt the width-0 or 0xFFFFFFFF image header that crashed
//! `strokerd model --input` (docs/fuzzing.md). Written in place, the change keeps every record
//! and chunk length valid, so the input reaches the message decoders and the sizing code rather
//! than the container checks. Only uncompressed chunks are walked (the seeds include each bag
//! rewritten so, `strokerd::input::uncompressed_bag`); LZ4 chunks are skipped.
//!
//! The walk follows the ROS bag 2.0 layout (records of `header_len, header, data_len, data`;
//! op 0x05 chunk, 0x07 connection, 0x02 message data) written here, not taken from the reader
//! under test, so a reader bug cannot hide the fields from the mutator.

use std::collections::HashMap;

/// What a field is, for the values worth trying in it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldKind {
    /// An image's or camera_info's height or width.
    Dimension,
    /// An Image's row stride in bytes.
    Step,
    /// The length prefix of an Image's pixel data.
    DataLength,
}

/// A u32 field at a byte offset of the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Field {
    /// Offset of its 4 little-endian bytes.
    pub at: usize,
    /// What it is.
    pub kind: FieldKind,
}

fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(b.get(at..at.checked_add(4)?)?.try_into().ok()?))
}

/// One record at `at`: (header range, data range, end).
fn record(b: &[u8], at: usize) -> Option<(std::ops::Range<usize>, std::ops::Range<usize>, usize)> {
    let hl = u32_at(b, at)? as usize;
    let h = at.checked_add(4)?..at.checked_add(4)?.checked_add(hl)?;
    let dl = u32_at(b, h.end)? as usize;
    let d = h.end.checked_add(4)?..h.end.checked_add(4)?.checked_add(dl)?;
    (d.end <= b.len()).then_some((h, d.clone(), d.end))
}

/// The value of header field `name` (`len, name=value` entries).
fn header_field<'a>(h: &'a [u8], name: &[u8]) -> Option<&'a [u8]> {
    let mut at = 0;
    while at < h.len() {
        let len = u32_at(h, at)? as usize;
        let f = h.get(at + 4..at.checked_add(4)?.checked_add(len)?)?;
        if let Some(v) = f.strip_prefix(name).and_then(|r| r.strip_prefix(b"=")) {
            return Some(v);
        }
        at += 4 + len;
    }
    None
}

/// The message type named in a connection record's data (`type=...`).
fn connection_type(data: &[u8]) -> Option<&[u8]> {
    header_field(data, b"type")
}

/// Every record in `b[range]`, in order, as (header, data) ranges of `b`.
fn records(b: &[u8], mut at: usize, end: usize) -> Vec<(std::ops::Range<usize>, std::ops::Range<usize>)> {
    let mut out = Vec::new();
    while at < end {
        let Some((h, d, next)) = record(b, at) else { break };
        if next > end {
            break;
        }
        out.push((h, d));
        at = next;
    }
    out
}

/// The size fields of every Image and CameraInfo message in uncompressed chunks of `bag`.
pub fn size_fields(bag: &[u8]) -> Vec<Field> {
    const MAGIC: &[u8] = b"#ROSBAG V2.0\n";
    if !bag.starts_with(MAGIC) {
        return Vec::new();
    }
    let top = records(bag, MAGIC.len(), bag.len());
    let mut inner = Vec::new();
    for (h, d) in &top {
        let header = &bag[h.clone()];
        match header_field(header, b"op") {
            Some([0x05]) if header_field(header, b"compression") == Some(b"none") => {
                inner.extend(records(bag, d.start, d.end));
            }
            _ => inner.push((h.clone(), d.clone())),
        }
    }
    let mut types: HashMap<u32, &[u8]> = HashMap::new();
    for (h, d) in &inner {
        let header = &bag[h.clone()];
        if header_field(header, b"op") == Some(&[0x07])
            && let (Some(c), Some(t)) = (header_field(header, b"conn"), connection_type(&bag[d.clone()]))
            && let Ok(c) = <[u8; 4]>::try_from(c)
        {
            types.insert(u32::from_le_bytes(c), t);
        }
    }
    let mut fields = Vec::new();
    for (h, d) in &inner {
        let header = &bag[h.clone()];
        let conn = header_field(header, b"conn").and_then(|c| <[u8; 4]>::try_from(c).ok());
        let (Some([0x02]), Some(conn)) = (header_field(header, b"op"), conn) else { continue };
        match types.get(&u32::from_le_bytes(conn)).copied() {
            Some(b"sensor_msgs/Image") => image_fields(bag, d.start, d.end, true, &mut fields),
            Some(b"sensor_msgs/CameraInfo") => image_fields(bag, d.start, d.end, false, &mut fields),
            _ => {}
        }
    }
    fields
}

/// The fields of one message at `at..end`: std_msgs/Header (seq, stamp, frame_id), then height
/// and width; for an Image also the encoding, is_bigendian, step and the data's length.
fn image_fields(b: &[u8], at: usize, end: usize, image: bool, out: &mut Vec<Field>) {
    let Some(frame_len) = u32_at(b, at + 12) else { return };
    let hw = at + 16 + frame_len as usize;
    if hw + 8 > end {
        return;
    }
    out.push(Field { at: hw, kind: FieldKind::Dimension });
    out.push(Field { at: hw + 4, kind: FieldKind::Dimension });
    if !image {
        return;
    }
    let Some(enc_len) = u32_at(b, hw + 8) else { return };
    let step = hw + 12 + enc_len as usize + 1;
    if step + 8 <= end {
        out.push(Field { at: step, kind: FieldKind::Step });
        out.push(Field { at: step + 4, kind: FieldKind::DataLength });
    }
}

/// A hostile value for a field holding `was`.
fn hostile(rng: &mut fastrand::Rng, kind: FieldKind, was: u32) -> u32 {
    let common = [0, 1, 2, u32::MAX, u32::MAX - 1, 0x7FFF_FFFF, 0x8000_0000, 0xFFFF, 0x1_0000];
    match rng.u8(..4) {
        0 => common[rng.usize(..common.len())],
        1 => was.wrapping_add(rng.u32(..3)).wrapping_sub(1),
        2 => match kind {
            // A size that multiplies out past memory, or a stride that is not a pixel's.
            FieldKind::Dimension => was.wrapping_mul(1 << rng.u32(1..16)),
            FieldKind::Step => was / 2 + rng.u32(..2),
            FieldKind::DataLength => was.wrapping_mul(2),
        },
        _ => rng.u32(..),
    }
}

/// Writes a hostile value into one size field of `buf` (sometimes two); false when `buf` has
/// none (the caller then mutates blindly).
pub fn mutate_fields(rng: &mut fastrand::Rng, buf: &mut [u8]) -> bool {
    let fields = size_fields(buf);
    if fields.is_empty() {
        return false;
    }
    for _ in 0..1 + usize::from(rng.u8(..4) == 0) {
        let f = fields[rng.usize(..fields.len())];
        let was = u32_at(buf, f.at).unwrap_or(0);
        let v = hostile(rng, f.kind, was);
        buf[f.at..f.at + 4].copy_from_slice(&v.to_le_bytes());
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_seed_bags_fields_are_found_where_the_reader_reads_them() {
        let plain: Vec<Vec<u8>> =
            crate::targets::bag::bag_seeds().into_iter().filter(|b| !size_fields(b).is_empty()).collect();
        assert!(!plain.is_empty(), "the uncompressed seeds have image fields");
        for bag in &plain {
            let f = size_fields(bag);
            // 8x6 images: every Dimension field holds 8 or 6, every Image's step a whole row.
            for x in &f {
                let v = u32_at(bag, x.at).unwrap();
                match x.kind {
                    FieldKind::Dimension => assert!(v == 8 || v == 6, "{x:?} = {v}"),
                    FieldKind::Step => assert!(v == 16 || v == 24, "{x:?} = {v} (mono16 / rgb8 rows)"),
                    FieldKind::DataLength => assert!(v == 96 || v == 144, "{x:?} = {v}"),
                }
            }
            assert!(f.iter().any(|x| x.kind == FieldKind::Step));
        }
        assert!(size_fields(b"#ROSBAG V2.0\n\xff\xff").is_empty() && size_fields(b"").is_empty());
    }
}
