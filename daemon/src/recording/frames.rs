//! `frames.bin`: a compact, seekable recording of depth + label frames.
//!
//! Layout (little-endian): magic `b"STRKREC1"`, width u32, height u32, depth_scale f32, frame
//! count u64 (patched when the writer finishes), then per frame: seq u64, t_capture_ns u64,
//! depth u16 × w·h, labels i8 × w·h. Every frame has the same size, so the reader checks the
//! file length against the header before reading anything and a truncated file is an error
//! naming how many whole frames it holds.

use std::fs::File;
use std::io::{BufWriter, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

const MAGIC: &[u8; 8] = b"STRKREC1";
const HEADER: u64 = 8 + 4 + 4 + 4 + 8;

/// Why a recording could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The OS refused.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is not a recording, is truncated, or a buffer has the wrong size.
    #[error("{}: {what}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
}

impl RecordingError {
    /// Stable numeric code.
    pub fn code(&self) -> u16 {
        match self {
            Self::Io { .. } => 600,
            Self::Format { .. } => 601,
        }
    }
}

fn frame_bytes(w: u32, h: u32) -> u64 {
    16 + 3 * w as u64 * h as u64
}

/// Appends frames; `finish` writes the frame count into the header.
pub struct FrameFileWriter {
    out: BufWriter<File>,
    path: PathBuf,
    width: u32,
    height: u32,
    frames: u64,
    scratch: Vec<u8>,
}

impl FrameFileWriter {
    /// Creates `path` and writes the header.
    pub fn create(path: &Path, width: u32, height: u32, depth_scale: f32) -> Result<Self, RecordingError> {
        let io = |source| RecordingError::Io { path: path.to_path_buf(), source };
        let mut out = BufWriter::new(File::create(path).map_err(io)?);
        out.write_all(MAGIC).map_err(io)?;
        out.write_all(&width.to_le_bytes()).map_err(io)?;
        out.write_all(&height.to_le_bytes()).map_err(io)?;
        out.write_all(&depth_scale.to_le_bytes()).map_err(io)?;
        out.write_all(&0u64.to_le_bytes()).map_err(io)?;
        let n = (width * height) as usize;
        Ok(Self {
            out,
            path: path.to_path_buf(),
            width,
            height,
            frames: 0,
            scratch: Vec::with_capacity(3 * n),
        })
    }

    /// Appends one frame.
    pub fn push(
        &mut self,
        seq: u64,
        t_capture_ns: u64,
        depth: &[u16],
        labels: &[i8],
    ) -> Result<(), RecordingError> {
        let n = (self.width * self.height) as usize;
        if depth.len() != n || labels.len() != n {
            return Err(RecordingError::Format {
                path: self.path.clone(),
                what: format!("frame of {} / {} pixels, expected {n}", depth.len(), labels.len()),
            });
        }
        self.scratch.clear();
        self.scratch.extend_from_slice(&seq.to_le_bytes());
        self.scratch.extend_from_slice(&t_capture_ns.to_le_bytes());
        self.scratch.extend(depth.iter().flat_map(|d| d.to_le_bytes()));
        self.scratch.extend(labels.iter().map(|&l| l as u8));
        self.out
            .write_all(&self.scratch)
            .map_err(|source| RecordingError::Io { path: self.path.clone(), source })?;
        self.frames += 1;
        Ok(())
    }

    /// Flushes and writes the frame count; returns it.
    pub fn finish(mut self) -> Result<u64, RecordingError> {
        let path = self.path.clone();
        let io = |source| RecordingError::Io { path: path.clone(), source };
        self.out.flush().map_err(io)?;
        let mut f = self.out.into_inner().map_err(|e| io(e.into_error()))?;
        f.seek(SeekFrom::Start(HEADER - 8)).map_err(io)?;
        f.write_all(&self.frames.to_le_bytes()).map_err(io)?;
        f.sync_all().map_err(io)?;
        Ok(self.frames)
    }
}

/// Reads frames back, by index.
pub struct FrameFileReader {
    file: File,
    path: PathBuf,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Metres per depth unit.
    pub depth_scale: f32,
    /// Whole frames in the file.
    pub frames: u64,
    buf: Vec<u8>,
}

impl FrameFileReader {
    /// Opens and validates the header against the file length.
    pub fn open(path: &Path) -> Result<Self, RecordingError> {
        let io = |source| RecordingError::Io { path: path.to_path_buf(), source };
        let bad = |what: String| RecordingError::Format { path: path.to_path_buf(), what };
        let mut file = File::open(path).map_err(io)?;
        let len = file.metadata().map_err(io)?.len();
        let mut h = [0u8; HEADER as usize];
        if len < HEADER {
            return Err(bad(format!("{len} bytes: shorter than the {HEADER}-byte header")));
        }
        file.read_exact(&mut h).map_err(io)?;
        if &h[..8] != MAGIC {
            return Err(bad("not a strokerd recording (bad magic)".into()));
        }
        let u32_at = |i: usize| u32::from_le_bytes(h[i..i + 4].try_into().unwrap_or([0; 4]));
        let (width, height) = (u32_at(8), u32_at(12));
        let depth_scale = f32::from_le_bytes(h[16..20].try_into().unwrap_or([0; 4]));
        let frames = u64::from_le_bytes(h[20..28].try_into().unwrap_or([0; 8]));
        if width == 0
            || height == 0
            || width > 8192
            || height > 8192
            || depth_scale.is_nan()
            || depth_scale <= 0.0
        {
            return Err(bad(format!("bad header: {width}x{height}, depth scale {depth_scale}")));
        }
        let fb = frame_bytes(width, height);
        let whole = (len - HEADER) / fb;
        if whole < frames {
            return Err(bad(format!(
                "truncated: header says {frames} frames, the file holds {whole} whole frames"
            )));
        }
        Ok(Self {
            file,
            path: path.to_path_buf(),
            width,
            height,
            depth_scale,
            frames,
            buf: vec![0; fb as usize],
        })
    }

    /// Reads frame `k` into the buffers; returns (seq, t_capture_ns).
    pub fn read(
        &mut self,
        k: u64,
        depth: &mut [u16],
        labels: &mut [i8],
    ) -> Result<(u64, u64), RecordingError> {
        let n = (self.width * self.height) as usize;
        if k >= self.frames || depth.len() != n || labels.len() != n {
            return Err(RecordingError::Format {
                path: self.path.clone(),
                what: format!("frame {k} of {} / buffer of {} pixels", self.frames, depth.len()),
            });
        }
        let io = |source| RecordingError::Io { path: self.path.clone(), source };
        self.file.seek(SeekFrom::Start(HEADER + k * self.buf.len() as u64)).map_err(io)?;
        self.file.read_exact(&mut self.buf).map_err(io)?;
        let seq = u64::from_le_bytes(self.buf[0..8].try_into().unwrap_or([0; 8]));
        let t = u64::from_le_bytes(self.buf[8..16].try_into().unwrap_or([0; 8]));
        for (i, d) in depth.iter_mut().enumerate() {
            *d = u16::from_le_bytes([self.buf[16 + 2 * i], self.buf[17 + 2 * i]]);
        }
        for (i, l) in labels.iter_mut().enumerate() {
            *l = self.buf[16 + 2 * n + i] as i8;
        }
        Ok((seq, t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_truncation() {
        let p = std::env::temp_dir().join(format!("strokerd-rec-{}.bin", std::process::id()));
        let mut w = FrameFileWriter::create(&p, 3, 2, 0.001).unwrap();
        for k in 0..4u16 {
            w.push(k as u64, 1000 * k as u64, &[k, 1, 2, 3, 4, 5], &[13, -1, 3, 13, 13, -1]).unwrap();
        }
        assert!(w.push(9, 9, &[1], &[1]).is_err());
        assert_eq!(w.finish().unwrap(), 4);
        let mut r = FrameFileReader::open(&p).unwrap();
        assert_eq!((r.width, r.height, r.frames), (3, 2, 4));
        let (mut d, mut l) = (vec![0u16; 6], vec![0i8; 6]);
        assert_eq!(r.read(2, &mut d, &mut l).unwrap(), (2, 2000));
        assert_eq!((d[0], l[1]), (2, -1));
        let bytes = std::fs::read(&p).unwrap();
        std::fs::write(&p, &bytes[..bytes.len() - 5]).unwrap();
        let e = FrameFileReader::open(&p).err().unwrap();
        assert!(e.to_string().contains("truncated") && e.to_string().contains("3 whole frames"), "{e}");
        std::fs::write(&p, b"nonsense").unwrap();
        assert!(FrameFileReader::open(&p).is_err());
        let _ = std::fs::remove_file(&p);
    }
}
