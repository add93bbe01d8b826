//! Structural check of a ROS 1 bag v2.0 before the `rosbag` crate maps it.
//!
//! `rosbag` 0.6.3 bounds-checks records inside the chunk section, but `RosBag::chunk_records`
//! slices the mapped file at the header's `index_pos` without checking it, so a truncated or
//! unindexed bag panics there; and it reserves a chunk's declared uncompressed `size` before
//! decompressing, so a hostile size reserves up to 4 GiB. This walk reads only record headers
//! (with seeks, never the chunk payloads) and rejects both cases, naming the record that breaks.
//! It runs on the reader's sealed copy (`bag_snapshot`), the same bytes that are then mapped,
//! so nothing can change between the check and the mapping.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

use super::error::InputError;

const MAGIC: &[u8] = b"#ROSBAG V2.0\n";
/// Record headers are a few fields; anything larger is not a bag.
const MAX_RECORD_HEADER: u32 = 1 << 20;
/// Largest uncompressed chunk accepted (recorders write a few MiB).
const MAX_CHUNK_SIZE: u64 = 1 << 30;
/// LZ4 cannot expand more than ~255×; a larger claimed ratio is a corrupt size field.
const MAX_LZ4_RATIO: u64 = 256;

/// What the walk learnt: where the chunk section is and how many chunks it holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct BagLayout {
    pub file_len: u64,
    pub index_pos: u64,
    pub chunks: usize,
}

/// Walks the bag header and every record of the chunk section of `file` with bounds checks;
/// errors name `path` (the user's file, of which `file` is the sealed copy).
pub(crate) fn check_bag(file: &mut File, path: &Path) -> Result<BagLayout, InputError> {
    let io = |op, source| InputError::Io { path: path.into(), op, source };
    let file_len = file.metadata().map_err(|e| io("stat", e))?.len();
    let format = |what: String| InputError::BagFormat { path: path.into(), what };
    if file_len == 0 {
        return Err(InputError::Empty { path: path.into() });
    }
    let mut magic = [0u8; MAGIC.len()];
    if file_len < MAGIC.len() as u64 || {
        file.seek(SeekFrom::Start(0)).map_err(|e| io("seek", e))?;
        file.read_exact(&mut magic).map_err(|e| io("read", e))?;
        magic != MAGIC
    } {
        return Err(format("the file does not start with \"#ROSBAG V2.0\"".into()));
    }
    let mut walker = Walker { file, path, file_len };
    let head = walker.record(MAGIC.len() as u64, "bag header", u64::MAX)?;
    if head.op != Some(0x03) {
        return Err(format(format!("the first record has op {:?}, not the bag header (3)", head.op)));
    }
    let index_pos = head.index_pos.ok_or_else(|| format("the bag header has no index_pos field".into()))?;
    let start = head.end;
    if index_pos == 0 {
        return Err(format(
            "the bag is not indexed (index_pos = 0): the recorder was not closed cleanly; \
             `rosbag reindex` can repair it"
                .into(),
        ));
    }
    if index_pos < start {
        return Err(format(format!(
            "index_pos {index_pos} points into the bag header (ends at byte {start})"
        )));
    }
    let mut pos = start;
    let mut chunks = 0usize;
    while pos < index_pos.min(file_len) {
        let r = walker.record(pos, "record", index_pos)?;
        if r.op == Some(0x05) {
            chunks += 1;
            let size =
                r.chunk_size.ok_or_else(|| format(format!("chunk at byte {pos} has no size field")))?;
            let limit = match r.compression.as_deref() {
                Some(b"none") => r.data_len,
                Some(b"lz4") => r.data_len.saturating_mul(MAX_LZ4_RATIO).saturating_add(1 << 16),
                _ => MAX_CHUNK_SIZE,
            };
            if size > limit.min(MAX_CHUNK_SIZE) {
                return Err(format(format!(
                    "chunk at byte {pos} claims {size} uncompressed bytes from {} stored bytes",
                    r.data_len
                )));
            }
        }
        pos = r.end;
    }
    if index_pos > file_len {
        return Err(InputError::BagTruncated {
            path: path.into(),
            record: "index section",
            offset: index_pos,
            needed: index_pos,
            file_len,
        });
    }
    // The index section: every connection and chunk-info record must be whole, and there must
    // be as many as the bag header declares (a copy cut inside the index still has every chunk,
    // but it is not the file that was recorded).
    let (mut conns, mut infos) = (0u64, 0u64);
    let mut pos = index_pos;
    while pos < file_len {
        let r = walker.record(pos, "index section record", file_len)?;
        match r.op {
            Some(0x07) => conns += 1,
            Some(0x06) => infos += 1,
            _ => {}
        }
        pos = r.end;
    }
    for (what, declared, found) in
        [("connection", head.conn_count, conns), ("chunk info", head.chunk_count, infos)]
    {
        if let Some(declared) = declared
            && found < declared as u64
        {
            return Err(InputError::BagIndexIncomplete { path: path.into(), what, declared, found });
        }
    }
    Ok(BagLayout { file_len, index_pos, chunks })
}

/// The header fields of one record that the check needs.
struct RecordInfo {
    op: Option<u8>,
    index_pos: Option<u64>,
    conn_count: Option<u32>,
    chunk_count: Option<u32>,
    chunk_size: Option<u64>,
    compression: Option<Vec<u8>>,
    data_len: u64,
    end: u64,
}

struct Walker<'a> {
    file: &'a mut File,
    path: &'a Path,
    file_len: u64,
}

impl Walker<'_> {
    fn read_at(&mut self, pos: u64, buf: &mut [u8]) -> Result<(), InputError> {
        let io = |source| InputError::Io { path: self.path.into(), op: "read", source };
        self.file.seek(SeekFrom::Start(pos)).map_err(io)?;
        self.file.read_exact(buf).map_err(io)
    }

    fn u32_at(&mut self, pos: u64) -> Result<u32, InputError> {
        let mut b = [0u8; 4];
        self.read_at(pos, &mut b)?;
        Ok(u32::from_le_bytes(b))
    }

    /// Reads the record at `pos`: header length, header, data length; the data must end inside
    /// the file and not past `limit` (the start of the index section).
    fn record(&mut self, pos: u64, kind: &'static str, limit: u64) -> Result<RecordInfo, InputError> {
        let (path, file_len) = (self.path, self.file_len);
        let truncated = |record, needed| InputError::BagTruncated {
            path: path.into(),
            record,
            offset: pos,
            needed,
            file_len,
        };
        if pos + 4 > self.file_len {
            return Err(truncated(kind, pos + 4));
        }
        let header_len = self.u32_at(pos)?;
        if header_len > MAX_RECORD_HEADER {
            return Err(InputError::BagFormat {
                path: self.path.into(),
                what: format!("{kind} at byte {pos} has a {header_len}-byte header"),
            });
        }
        let header_end = pos + 4 + header_len as u64;
        if header_end + 4 > self.file_len {
            return Err(truncated(kind, header_end + 4));
        }
        let mut header = vec![0u8; header_len as usize];
        self.read_at(pos + 4, &mut header)?;
        let mut info = parse_fields(&header).map_err(|what| InputError::BagFormat {
            path: self.path.into(),
            what: format!("{kind} at byte {pos}: {what}"),
        })?;
        let kind = match info.op {
            Some(0x03) => "bag header",
            Some(0x05) => "chunk",
            Some(0x04) => "index data",
            _ => kind,
        };
        info.data_len = self.u32_at(header_end)? as u64;
        info.end = header_end + 4 + info.data_len;
        if info.end > self.file_len {
            return Err(truncated(kind, info.end));
        }
        if info.end > limit {
            return Err(InputError::BagFormat {
                path: self.path.into(),
                what: format!("{kind} at byte {pos} runs past the index section start {limit}"),
            });
        }
        Ok(info)
    }
}

/// Splits a record header into `len name=value` fields and keeps the ones the check uses.
fn parse_fields(mut h: &[u8]) -> Result<RecordInfo, String> {
    let mut info = RecordInfo {
        op: None,
        index_pos: None,
        conn_count: None,
        chunk_count: None,
        chunk_size: None,
        compression: None,
        data_len: 0,
        end: 0,
    };
    while !h.is_empty() {
        let Some((len, rest)) = h.split_first_chunk::<4>() else {
            return Err("a header field length is cut off".into());
        };
        let len = u32::from_le_bytes(*len) as usize;
        if len > rest.len() {
            return Err(format!("a header field claims {len} bytes, {} remain", rest.len()));
        }
        let (field, rest) = rest.split_at(len);
        h = rest;
        let eq = field.iter().position(|&b| b == b'=').ok_or("a header field has no '='")?;
        let (name, value) = (&field[..eq], &field[eq + 1..]);
        match (name, value.len()) {
            (b"op", 1) => info.op = Some(value[0]),
            (b"index_pos", 8) => {
                info.index_pos = Some(u64::from_le_bytes(value.try_into().unwrap_or([0; 8])))
            }
            (b"size", 4) => {
                info.chunk_size = Some(u32::from_le_bytes(value.try_into().unwrap_or([0; 4])) as u64)
            }
            (b"conn_count", 4) => {
                info.conn_count = Some(u32::from_le_bytes(value.try_into().unwrap_or([0; 4])))
            }
            (b"chunk_count", 4) => {
                info.chunk_count = Some(u32::from_le_bytes(value.try_into().unwrap_or([0; 4])))
            }
            (b"compression", _) => info.compression = Some(value.to_vec()),
            (b"op" | b"index_pos" | b"size", n) => {
                return Err(format!("field {} has {n} bytes", String::from_utf8_lossy(name)));
            }
            _ => {}
        }
    }
    Ok(info)
}
