//! Errors of file input and output, as one enum with stable numeric codes.
//!
//! Every message starts with the file's path and says what is wrong with that file, so a log line
//! alone tells the operator which file to look at. Codes are part of the interface (exit statuses,
//! telemetry): never renumber, only append.

use std::path::PathBuf;

use thiserror::Error;

/// What went wrong reading or writing a PLY or .bag file.
#[derive(Debug, Error)]
pub enum InputError {
    /// The operating system refused an open, read, write or rename.
    #[error("{}: cannot {op}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What was being done ("open", "read", "write", "rename to the final name", …).
        op: &'static str,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file has no bytes at all.
    #[error("{}: the file is empty", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// The PLY header is malformed or uses something this reader does not support.
    #[error("{}: PLY header line {line}: {what}", path.display())]
    PlyHeader {
        /// The file.
        path: PathBuf,
        /// 1-based header line number (0 when the header has no end).
        line: usize,
        /// What is wrong, in words.
        what: String,
    },
    /// The PLY body ends before the elements its header declares.
    #[error(
        "{}: header declares {declared} {element} elements but the file ends after {complete}",
        path.display()
    )]
    PlyTruncated {
        /// The file.
        path: PathBuf,
        /// Element name ("vertex", "face", …).
        element: String,
        /// Count declared in the header.
        declared: u64,
        /// Complete elements present in the file.
        complete: u64,
    },
    /// The PLY file lacks the vertex element or one of its x, y, z properties.
    #[error("{}: {what}", path.display())]
    PlyMissing {
        /// The file.
        path: PathBuf,
        /// What is missing.
        what: String,
    },
    /// An ASCII PLY value does not parse as the type its property declares.
    #[error("{}: {element} {index}: {what}", path.display())]
    PlyValue {
        /// The file.
        path: PathBuf,
        /// Element name.
        element: String,
        /// 0-based element index.
        index: u64,
        /// What is wrong.
        what: String,
    },
    /// A vertex coordinate or normal is NaN or infinite: P must be clean, so the file is rejected.
    #[error("{}: vertex {index} has a non-finite {what}", path.display())]
    NonFinite {
        /// The file.
        path: PathBuf,
        /// 0-based vertex index.
        index: u64,
        /// "coordinate" or "normal".
        what: &'static str,
    },
    /// The file is not a ROS 1 bag v2.0 or its top-level structure is broken.
    #[error("{}: not a readable ROS bag v2.0: {what}", path.display())]
    BagFormat {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// A bag record reaches past the end of the file (the recording was cut short).
    #[error(
        "{}: truncated bag: {record} at byte {offset} extends past the end of the file \
         (needs {needed} bytes, file has {file_len})",
        path.display()
    )]
    BagTruncated {
        /// The file.
        path: PathBuf,
        /// Record kind ("chunk", "index data", "bag header", "index section", …).
        record: &'static str,
        /// Byte offset of the record in the file.
        offset: u64,
        /// File length the record needs.
        needed: u64,
        /// Actual file length.
        file_len: u64,
    },
    /// The `rosbag` crate rejected a record (bad header field, LZ4 error, size mismatch).
    #[error("{}: bad bag record in the chunk section: {source}", path.display())]
    BagRecord {
        /// The file.
        path: PathBuf,
        /// The crate's error.
        source: rosbag::Error,
    },
    /// The bag has no depth image topic.
    #[error("{}: no depth stream (/device_0/sensor_*/Depth_*/image/data) in the file", path.display())]
    BagNoDepth {
        /// The file.
        path: PathBuf,
    },
    /// The bag has depth images but not the camera_info with the intrinsics.
    #[error("{}: no camera_info message on {topic}", path.display())]
    BagNoCameraInfo {
        /// The file.
        path: PathBuf,
        /// The topic that was looked for.
        topic: String,
    },
    /// The requested depth frame does not exist.
    #[error("{}: depth frame {requested} requested but the file has {frames} depth frames", path.display())]
    BagFrameIndex {
        /// The file.
        path: PathBuf,
        /// The requested 0-based index.
        requested: usize,
        /// Depth frames in the file.
        frames: usize,
    },
    /// A message's serialized bytes do not decode as its ROS type, or decode to unusable values.
    #[error("{}: message on {topic}: {what}", path.display())]
    BagMessage {
        /// The file.
        path: PathBuf,
        /// The message's topic.
        topic: String,
        /// What is wrong.
        what: String,
    },
    /// The index section at the end of the bag holds fewer records than its header declares: the
    /// file was cut inside the index (every chunk may still be there).
    #[error("{}: truncated bag: the bag header declares {declared} {what} records in the index, the file has {found}", path.display())]
    BagIndexIncomplete {
        /// The file.
        path: PathBuf,
        /// "connection" or "chunk info".
        what: &'static str,
        /// Records the bag header declares.
        declared: u32,
        /// Whole records in the file.
        found: u64,
    },
    /// The bag's depth stream has no image message at all.
    #[error("{}: the depth stream {topic} has no frames", path.display())]
    BagNoFrames {
        /// The file.
        path: PathBuf,
        /// The depth image topic.
        topic: String,
    },
    /// The recording's replay thread could not be started or stopped working.
    #[error("{}: replay: {what}", path.display())]
    BagReplay {
        /// The file.
        path: PathBuf,
        /// What happened.
        what: String,
    },
    /// The data handed to a writer is inconsistent (mismatched lengths, bad index, non-finite value).
    #[error("{}: refusing to write: {what}", path.display())]
    BadWriteData {
        /// The file that would have been written.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
}

impl InputError {
    /// Stable numeric code, for telemetry and exit statuses (rt_core uses 100..=299).
    pub fn code(&self) -> u16 {
        match self {
            InputError::Io { .. } => 300,
            InputError::Empty { .. } => 301,
            InputError::PlyHeader { .. } => 310,
            InputError::PlyTruncated { .. } => 311,
            InputError::PlyMissing { .. } => 312,
            InputError::PlyValue { .. } => 313,
            InputError::NonFinite { .. } => 314,
            InputError::BagFormat { .. } => 320,
            InputError::BagTruncated { .. } => 321,
            InputError::BagRecord { .. } => 322,
            InputError::BagNoDepth { .. } => 323,
            InputError::BagNoCameraInfo { .. } => 324,
            InputError::BagFrameIndex { .. } => 325,
            InputError::BagMessage { .. } => 326,
            InputError::BadWriteData { .. } => 330,
            InputError::BagNoFrames { .. } => 327,
            InputError::BagReplay { .. } => 328,
            InputError::BagIndexIncomplete { .. } => 329,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_the_file_and_codes_are_distinct() {
        let p = PathBuf::from("/tmp/x.ply");
        let e = InputError::PlyTruncated {
            path: p.clone(),
            element: "vertex".into(),
            declared: 1000,
            complete: 412,
        };
        assert_eq!(
            e.to_string(),
            "/tmp/x.ply: header declares 1000 vertex elements but the file ends after 412"
        );
        let t = InputError::BagTruncated {
            path: p.clone(),
            record: "chunk",
            offset: 123456,
            needed: 2,
            file_len: 1,
        };
        assert!(t.to_string().starts_with("/tmp/x.ply: truncated bag: chunk at byte 123456 extends past"));
        let codes = [
            e.code(),
            t.code(),
            InputError::Empty { path: p.clone() }.code(),
            InputError::BagNoDepth { path: p }.code(),
        ];
        let mut sorted = codes.to_vec();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), codes.len());
    }
}
