//! A recording rewritten with every LZ4 chunk stored uncompressed (`compression=none`): the same
//! bag, message for message, whose image and camera_info fields lie in the file as plain bytes.
//! librealsense writes LZ4 chunks, so a byte-level tool (the fuzzer's seeds, the hostile-header
//! tests) changing a file would otherwise break the compressed stream instead of reaching a
//! field. The reader takes the result as it takes the original (it walks chunks in file order;
//! the bag header's `index_pos` moves with them).

use std::io::Read;

const MAGIC: &[u8] = b"#ROSBAG V2.0\n";

/// The bag with its LZ4 chunks decompressed, or None when `bag` is not a well-formed, indexed
/// ROS 1 bag (this never panics on any input).
pub fn uncompressed_bag(bag: &[u8]) -> Option<Vec<u8>> {
    let rest = bag.strip_prefix(MAGIC)?;
    let head = record_at(rest, 0)?;
    let head_end = MAGIC.len() + head.end;
    let index_pos =
        usize::try_from(u64::from_le_bytes(field(head.header, b"index_pos")?.try_into().ok()?)).ok()?;
    if index_pos < head_end || index_pos > bag.len() {
        return None;
    }
    let mut body = Vec::with_capacity(bag.len());
    let mut at = head_end;
    while at < index_pos {
        let r = record_at(bag, at)?;
        if field(r.header, b"compression") == Some(b"lz4".as_slice()) {
            let mut plain = Vec::new();
            lz4::Decoder::new(r.data).ok()?.read_to_end(&mut plain).ok()?;
            write_record(&mut body, r.header, &plain)?;
        } else {
            body.extend_from_slice(bag.get(at..r.end)?);
        }
        at = r.end;
    }
    let mut out = bag.get(..head_end)?.to_vec();
    let new_index = (head_end + body.len()) as u64;
    let pos = out.windows(10).position(|w| w == b"index_pos=")? + 10;
    out.get_mut(pos..pos + 8)?.copy_from_slice(&new_index.to_le_bytes());
    out.extend(body);
    out.extend_from_slice(bag.get(index_pos..)?);
    Some(out)
}

/// One record: its header fields' bytes, its data, and where it ends (offset in the buffer).
struct Record<'a> {
    header: &'a [u8],
    data: &'a [u8],
    end: usize,
}

fn u32_at(b: &[u8], at: usize) -> Option<usize> {
    Some(u32::from_le_bytes(b.get(at..at.checked_add(4)?)?.try_into().ok()?) as usize)
}

/// The record at `at` (header length, header, data length, data).
fn record_at(b: &[u8], at: usize) -> Option<Record<'_>> {
    let hl = u32_at(b, at)?;
    let h_end = at.checked_add(4)?.checked_add(hl)?;
    let header = b.get(at + 4..h_end)?;
    let dl = u32_at(b, h_end)?;
    let end = h_end.checked_add(4)?.checked_add(dl)?;
    let data = b.get(h_end + 4..end)?;
    Some(Record { header, data, end })
}

/// The value of header field `name` (`len name=value` fields).
fn field<'a>(mut h: &'a [u8], name: &[u8]) -> Option<&'a [u8]> {
    while !h.is_empty() {
        let len = u32_at(h, 0)?;
        let f = h.get(4..4usize.checked_add(len)?)?;
        let eq = f.iter().position(|&c| c == b'=')?;
        if &f[..eq] == name {
            return Some(&f[eq + 1..]);
        }
        h = &h[4 + len..];
    }
    None
}

/// Appends a record with `header`'s fields, `compression` set to `none`, and `data`.
fn write_record(out: &mut Vec<u8>, mut header: &[u8], data: &[u8]) -> Option<()> {
    let mut h = Vec::with_capacity(header.len());
    while !header.is_empty() {
        let len = u32_at(header, 0)?;
        let f = header.get(4..4usize.checked_add(len)?)?;
        if f.starts_with(b"compression=") {
            let v = b"compression=none";
            h.extend_from_slice(&(v.len() as u32).to_le_bytes());
            h.extend_from_slice(v);
        } else {
            h.extend_from_slice(&header[..4 + len]);
        }
        header = &header[4 + len..];
    }
    out.extend_from_slice(&u32::try_from(h.len()).ok()?.to_le_bytes());
    out.extend_from_slice(&h);
    out.extend_from_slice(&u32::try_from(data.len()).ok()?.to_le_bytes());
    out.extend_from_slice(data);
    Some(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn anything_that_is_not_a_bag_is_none_never_a_panic() {
        assert!(uncompressed_bag(b"").is_none());
        assert!(uncompressed_bag(b"#ROSBAG V2.0\n").is_none());
        let mut b = MAGIC.to_vec();
        b.extend_from_slice(&u32::MAX.to_le_bytes());
        assert!(uncompressed_bag(&b).is_none());
        for n in 0..64 {
            let mut c = MAGIC.to_vec();
            c.extend((0..n).map(|k| (k * 37 % 256) as u8));
            assert!(uncompressed_bag(&c).is_none());
        }
    }
}
