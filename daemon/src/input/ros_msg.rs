//! ROS 1 message deserialization for the few types a RealSense bag needs.
//!
//! ROS 1 serializes little-endian, fixed arrays inline, and strings and variable arrays behind a
//! u32 length. Every read is bounds-checked against the message bytes, and a length prefix is
//! checked against the bytes left before anything is allocated, so a hostile prefix is an error,
//! never a huge allocation.

/// Bytes librealsense's ROS 1 writer (2.57, the last to write .bag) puts after a
/// sensor_msgs/Image's data; older recordings (the D435 test file) have none.
const LIBREALSENSE_IMAGE_TRAILER: usize = 4;

/// A bounds-checked reader over one serialized message.
pub(crate) struct MsgReader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

/// Why a message did not decode, in words (the caller adds the path and topic).
pub(crate) type MsgResult<T> = Result<T, String>;

impl<'a> MsgReader<'a> {
    pub(crate) fn new(bytes: &'a [u8]) -> Self {
        Self { bytes, pos: 0 }
    }

    fn take(&mut self, n: usize, what: &str) -> MsgResult<&'a [u8]> {
        let left = self.bytes.len() - self.pos;
        if n > left {
            return Err(format!(
                "{what} needs {n} bytes at message offset {} but only {left} remain (message is {} bytes)",
                self.pos,
                self.bytes.len()
            ));
        }
        let s = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn array<const N: usize>(&mut self, what: &str) -> MsgResult<[u8; N]> {
        let mut a = [0u8; N];
        a.copy_from_slice(self.take(N, what)?);
        Ok(a)
    }

    pub(crate) fn u8(&mut self, what: &str) -> MsgResult<u8> {
        Ok(self.array::<1>(what)?[0])
    }

    pub(crate) fn u32(&mut self, what: &str) -> MsgResult<u32> {
        Ok(u32::from_le_bytes(self.array(what)?))
    }

    pub(crate) fn f32(&mut self, what: &str) -> MsgResult<f32> {
        Ok(f32::from_le_bytes(self.array(what)?))
    }

    pub(crate) fn f64(&mut self, what: &str) -> MsgResult<f64> {
        Ok(f64::from_le_bytes(self.array(what)?))
    }

    /// A `uint8[]`: u32 length, then the bytes (borrowed, no copy).
    pub(crate) fn byte_array(&mut self, what: &str) -> MsgResult<&'a [u8]> {
        let n = self.u32(what)? as usize;
        self.take(n, what)
    }

    pub(crate) fn string(&mut self, what: &str) -> MsgResult<String> {
        let b = self.byte_array(what)?;
        String::from_utf8(b.to_vec()).map_err(|_| format!("{what} is not UTF-8"))
    }

    /// A `float64[]`; the length is checked against the bytes left before allocating.
    pub(crate) fn f64_array(&mut self, what: &str) -> MsgResult<Vec<f64>> {
        let n = self.u32(what)? as usize;
        let raw = self.take(n.saturating_mul(8), what)?;
        Ok(raw.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8]))).collect())
    }

    pub(crate) fn f64_fixed<const N: usize>(&mut self, what: &str) -> MsgResult<[f64; N]> {
        let mut a = [0.0; N];
        for v in &mut a {
            *v = self.f64(what)?;
        }
        Ok(a)
    }

    /// Bytes not read yet.
    pub(crate) fn left(&self) -> usize {
        self.bytes.len() - self.pos
    }

    /// Fails when bytes are left over: a message longer than its type means a wrong type.
    pub(crate) fn finish(&self, what: &str) -> MsgResult<()> {
        let left = self.bytes.len() - self.pos;
        if left == 0 { Ok(()) } else { Err(format!("{left} unexpected bytes after the {what}")) }
    }
}

/// std_msgs/Header.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Header {
    pub seq: u32,
    pub stamp_sec: u32,
    pub stamp_nsec: u32,
    #[allow(dead_code)]
    pub frame_id: String,
}

impl Header {
    fn read(r: &mut MsgReader<'_>) -> MsgResult<Self> {
        Ok(Self {
            seq: r.u32("header.seq")?,
            stamp_sec: r.u32("header.stamp.sec")?,
            stamp_nsec: r.u32("header.stamp.nsec")?,
            frame_id: r.string("header.frame_id")?,
        })
    }

    /// The stamp in seconds.
    pub(crate) fn stamp_s(&self) -> f64 {
        self.stamp_sec as f64 + self.stamp_nsec as f64 * 1e-9
    }
}

/// sensor_msgs/Image, with the pixel bytes borrowed from the message.
#[derive(Debug, Clone)]
pub(crate) struct Image<'a> {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    pub encoding: String,
    pub is_bigendian: u8,
    pub step: u32,
    pub data: &'a [u8],
}

impl<'a> Image<'a> {
    pub(crate) fn decode(bytes: &'a [u8]) -> MsgResult<Self> {
        let mut r = MsgReader::new(bytes);
        let img = Self {
            header: Header::read(&mut r)?,
            height: r.u32("height")?,
            width: r.u32("width")?,
            encoding: r.string("encoding")?,
            is_bigendian: r.u8("is_bigendian")?,
            step: r.u32("step")?,
            data: r.byte_array("data")?,
        };
        // librealsense 2.57's recorder appends 4 bytes after every image's data (on depth frames
        // the depth unit as f32; the file's option is what counts): skipped.
        if r.left() == LIBREALSENSE_IMAGE_TRAILER {
            r.array::<LIBREALSENSE_IMAGE_TRAILER>("librealsense image trailer")?;
        }
        r.finish("sensor_msgs/Image")?;
        Ok(img)
    }
}

/// The sensor_msgs/CameraInfo fields the intrinsics come from (R, P, binning and ROI are
/// decoded to check the message length, then dropped).
#[derive(Debug, Clone)]
pub(crate) struct CameraInfo {
    pub height: u32,
    pub width: u32,
    pub distortion_model: String,
    pub d: Vec<f64>,
    pub k: [f64; 9],
}

impl CameraInfo {
    pub(crate) fn decode(bytes: &[u8]) -> MsgResult<Self> {
        let mut r = MsgReader::new(bytes);
        let _header = Header::read(&mut r)?;
        let info = Self {
            height: r.u32("height")?,
            width: r.u32("width")?,
            distortion_model: r.string("distortion_model")?,
            d: r.f64_array("D")?,
            k: r.f64_fixed("K")?,
        };
        let _r: [f64; 9] = r.f64_fixed("R")?;
        let _p: [f64; 12] = r.f64_fixed("P")?;
        for what in ["binning_x", "binning_y", "roi.x_offset", "roi.y_offset", "roi.height", "roi.width"] {
            r.u32(what)?;
        }
        r.u8("roi.do_rectify")?;
        r.finish("sensor_msgs/CameraInfo")?;
        Ok(info)
    }
}

/// diagnostic_msgs/KeyValue.
pub(crate) fn decode_key_value(bytes: &[u8]) -> MsgResult<(String, String)> {
    let mut r = MsgReader::new(bytes);
    let kv = (r.string("key")?, r.string("value")?);
    r.finish("diagnostic_msgs/KeyValue")?;
    Ok(kv)
}

/// std_msgs/Float32.
pub(crate) fn decode_f32(bytes: &[u8]) -> MsgResult<f32> {
    let mut r = MsgReader::new(bytes);
    let v = r.f32("data")?;
    r.finish("std_msgs/Float32")?;
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn string(out: &mut Vec<u8>, s: &str) {
        out.extend((s.len() as u32).to_le_bytes());
        out.extend(s.as_bytes());
    }

    #[test]
    fn image_round_trip_and_hostile_lengths() {
        let mut m = Vec::new();
        m.extend(7u32.to_le_bytes());
        m.extend(1u32.to_le_bytes());
        m.extend(500_000_000u32.to_le_bytes());
        string(&mut m, "0");
        m.extend(1u32.to_le_bytes());
        m.extend(2u32.to_le_bytes());
        string(&mut m, "mono16");
        m.push(0);
        m.extend(4u32.to_le_bytes());
        m.extend(4u32.to_le_bytes());
        m.extend([1, 0, 2, 0]);
        let img = Image::decode(&m).unwrap();
        assert_eq!((img.header.seq, img.width, img.height, img.step), (7, 2, 1, 4));
        assert_eq!(img.header.stamp_s(), 1.5);
        assert_eq!(img.data, &[1, 0, 2, 0]);
        // A data length far past the end, and every truncation of the message.
        let mut hostile = m.clone();
        let at = hostile.len() - 8;
        hostile[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(Image::decode(&hostile).unwrap_err().contains("only 4 remain"));
        for cut in 0..m.len() {
            assert!(Image::decode(&m[..cut]).is_err());
        }
        let mut d = Vec::new();
        d.extend(u32::MAX.to_le_bytes());
        assert!(MsgReader::new(&d).f64_array("D").is_err());
    }
}
