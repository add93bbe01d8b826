//! Depth frames from librealsense `.bag` recordings (ROS 1 bag v2.0, LZ4 or bz2 chunks).
//!
//! [`super::bag_check`] first walks the file's record headers so that the `rosbag` crate is only
//! handed structurally sound files (it panics on a truncated one); then one pass over the chunks
//! picks the first `/device_0/sensor_<i>/Depth_<j>/image/data` stream, its camera_info, the
//! sensor's `Depth Units` option and the device name, decoding each ROS message from its bytes
//! with bounds checks ([`super::ros_msg`]).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use rosbag::{ChunkRecord, MessageRecord, RosBag};
use rt_core::camera::{Distortion, Intrinsics};
use rt_core::extract::DepthFrame;

use super::bag_check::check_bag;
use super::error::InputError;
use super::ros_msg::{CameraInfo, Image, decode_f32, decode_key_value};

/// librealsense's default depth unit, used when the bag has no `Depth Units` option.
pub const DEFAULT_DEPTH_SCALE: f32 = 0.001;

/// One depth frame of a recording with everything needed to deproject it.
#[derive(Debug, Clone, PartialEq)]
pub struct BagDepthFrame {
    /// Depth stream intrinsics from its camera_info.
    pub intrinsics: Intrinsics,
    /// Metres per depth unit.
    pub depth_scale: f32,
    /// False when the bag had no `Depth Units` option and [`DEFAULT_DEPTH_SCALE`] was assumed.
    pub depth_scale_from_file: bool,
    /// Raw depth units, row-major, width × height; 0 = no depth.
    pub depth: Vec<u16>,
    /// Device frame timestamp (header.stamp, seconds in the camera's clock domain).
    pub timestamp_s: f64,
    /// Device frame number (header.seq).
    pub frame_number: u64,
    /// The device's "Name" from `/device_0/info`, when recorded.
    pub device_name: Option<String>,
    /// The image topic the frame came from.
    pub topic: String,
    /// Depth frames in the stream, so a caller can iterate without a second lookup.
    pub frame_count: usize,
}

impl BagDepthFrame {
    /// The frame as rt_core's extractor takes it (no part labels in a recording).
    pub fn depth_frame(&self) -> DepthFrame<'_> {
        DepthFrame { depth: &self.depth, labels: None }
    }
}

/// Reads depth frame `frame_index` (0-based, file order) of the first depth stream in a bag.
pub fn read_bag_depth(path: impl AsRef<Path>, frame_index: usize) -> Result<BagDepthFrame, InputError> {
    let path = path.as_ref();
    check_bag(path)?;
    let bag =
        RosBag::new(path).map_err(|e| InputError::BagFormat { path: path.into(), what: e.to_string() })?;
    let mut scan = Scan::new(path, frame_index);
    for record in bag.chunk_records() {
        let record = record.map_err(|source| InputError::BagRecord { path: path.into(), source })?;
        let ChunkRecord::Chunk(chunk) = record else { continue };
        for msg in chunk.messages() {
            match msg.map_err(|source| InputError::BagRecord { path: path.into(), source })? {
                MessageRecord::Connection(c) => scan.connection(c.id, c.topic, c.tp)?,
                MessageRecord::MessageData(m) => scan.message(m.conn_id, m.data)?,
            }
        }
    }
    scan.finish()
}

/// State of the single pass over the messages.
struct Scan<'p> {
    path: &'p Path,
    want: usize,
    topics: HashMap<u32, String>,
    depth_topic: Option<String>,
    depth_conns: Vec<u32>,
    frames: usize,
    frame: Option<(Vec<u16>, u32, u32, f64, u64)>,
    /// First camera_info / Depth Units message per topic (the stream is not known yet when they
    /// arrive, as librealsense writes them before the first frame).
    stream_info: HashMap<String, Vec<u8>>,
    device_name: Option<String>,
}

impl<'p> Scan<'p> {
    fn new(path: &'p Path, want: usize) -> Self {
        Self {
            path,
            want,
            topics: HashMap::new(),
            depth_topic: None,
            depth_conns: Vec::new(),
            frames: 0,
            frame: None,
            stream_info: HashMap::new(),
            device_name: None,
        }
    }

    fn bad(&self, topic: &str, what: String) -> InputError {
        InputError::BagMessage { path: self.path.into(), topic: topic.into(), what }
    }

    fn connection(&mut self, id: u32, topic: &str, tp: &str) -> Result<(), InputError> {
        if is_depth_image_topic(topic) {
            let chosen = self.depth_topic.get_or_insert_with(|| topic.to_string());
            if chosen == topic {
                if tp != "sensor_msgs/Image" {
                    return Err(self.bad(topic, format!("has type {tp}, expected sensor_msgs/Image")));
                }
                self.depth_conns.push(id);
            }
        }
        self.topics.insert(id, topic.to_string());
        Ok(())
    }

    fn message(&mut self, conn: u32, data: &[u8]) -> Result<(), InputError> {
        if self.depth_conns.contains(&conn) {
            if self.frames == self.want {
                self.frame = Some(self.decode_depth(data)?);
            }
            self.frames += 1;
            return Ok(());
        }
        let Some(topic) = self.topics.get(&conn) else { return Ok(()) };
        if topic == "/device_0/info" {
            if self.device_name.is_none() {
                let (k, v) = decode_key_value(data).map_err(|w| self.bad("/device_0/info", w))?;
                if k == "Name" {
                    self.device_name = Some(v);
                }
            }
        } else if (topic.ends_with("/info/camera_info") || topic.ends_with("/option/Depth Units/value"))
            && !self.stream_info.contains_key(topic)
        {
            self.stream_info.insert(topic.clone(), data.to_vec());
        }
        Ok(())
    }

    fn decode_depth(&self, data: &[u8]) -> Result<(Vec<u16>, u32, u32, f64, u64), InputError> {
        let topic = self.depth_topic.as_deref().unwrap_or("");
        let img = Image::decode(data).map_err(|w| self.bad(topic, w))?;
        if img.encoding != "mono16" && img.encoding != "16UC1" {
            return Err(self.bad(topic, format!("encoding {:?}, expected mono16 or 16UC1", img.encoding)));
        }
        let (w, h) = (img.width as u64, img.height as u64);
        let need = (img.step as u64) * h;
        if (img.step as u64) < 2 * w || (data.len() as u64) < need || (img.data.len() as u64) < need {
            return Err(self.bad(
                topic,
                format!(
                    "{}x{} image with step {} needs {need} data bytes, has {} (step must be >= 2 x width)",
                    img.width,
                    img.height,
                    img.step,
                    img.data.len()
                ),
            ));
        }
        let mut depth = Vec::with_capacity((w * h) as usize);
        for row in img.data.chunks_exact(img.step as usize).take(h as usize) {
            for px in row[..2 * w as usize].chunks_exact(2) {
                let b = [px[0], px[1]];
                depth.push(if img.is_bigendian != 0 { u16::from_be_bytes(b) } else { u16::from_le_bytes(b) });
            }
        }
        Ok((depth, img.width, img.height, img.header.stamp_s(), img.header.seq as u64))
    }

    fn finish(mut self) -> Result<BagDepthFrame, InputError> {
        let path: PathBuf = self.path.into();
        let Some(topic) = self.depth_topic.take() else { return Err(InputError::BagNoDepth { path }) };
        let Some((depth, width, height, timestamp_s, frame_number)) = self.frame.take() else {
            return Err(InputError::BagFrameIndex { path, requested: self.want, frames: self.frames });
        };
        let stream = topic.strip_suffix("/image/data").unwrap_or(&topic);
        let info_topic = format!("{stream}/info/camera_info");
        let info_bytes = self
            .stream_info
            .get(&info_topic)
            .ok_or_else(|| InputError::BagNoCameraInfo { path: path.clone(), topic: info_topic.clone() })?;
        let info = CameraInfo::decode(info_bytes).map_err(|w| self.bad(&info_topic, w))?;
        let intrinsics = self.intrinsics(&info_topic, &info, width, height)?;
        let sensor = stream.rsplit_once('/').map_or(stream, |(s, _)| s);
        let units_topic = format!("{sensor}/option/Depth Units/value");
        let (depth_scale, depth_scale_from_file) = match self.stream_info.get(&units_topic) {
            None => (DEFAULT_DEPTH_SCALE, false),
            Some(b) => {
                let v = decode_f32(b).map_err(|w| self.bad(&units_topic, w))?;
                if !(v.is_finite() && (1e-6..=0.1).contains(&v)) {
                    return Err(self.bad(&units_topic, format!("depth unit {v} m is outside 1e-6..=0.1")));
                }
                (v, true)
            }
        };
        Ok(BagDepthFrame {
            intrinsics,
            depth_scale,
            depth_scale_from_file,
            depth,
            timestamp_s,
            frame_number,
            device_name: self.device_name.take(),
            topic,
            frame_count: self.frames,
        })
    }

    fn intrinsics(&self, topic: &str, info: &CameraInfo, w: u32, h: u32) -> Result<Intrinsics, InputError> {
        if (info.width, info.height) != (w, h) {
            return Err(self.bad(
                topic,
                format!("camera_info is {}x{} but the images are {w}x{h}", info.width, info.height),
            ));
        }
        let model = Distortion::parse(&info.distortion_model).ok_or_else(|| {
            self.bad(topic, format!("unknown distortion model {:?}", info.distortion_model))
        })?;
        if info.d.len() > 5 {
            return Err(
                self.bad(topic, format!("{} distortion coefficients, at most 5 supported", info.d.len()))
            );
        }
        let mut coeffs = [0.0f32; 5];
        for (c, d) in coeffs.iter_mut().zip(&info.d) {
            *c = *d as f32;
        }
        let k = info.k;
        let intr = Intrinsics {
            width: w,
            height: h,
            ppx: k[2] as f32,
            ppy: k[5] as f32,
            fx: k[0] as f32,
            fy: k[4] as f32,
            model,
            coeffs,
        };
        intr.validate()
            .map_err(|e| self.bad(topic, format!("camera_info gives unusable intrinsics: {e}")))?;
        Ok(intr)
    }
}

/// `/device_0/sensor_<i>/Depth_<j>/image/data`.
fn is_depth_image_topic(topic: &str) -> bool {
    let Some(rest) = topic.strip_prefix("/device_0/sensor_") else { return false };
    let Some((sensor, rest)) = rest.split_once('/') else { return false };
    let Some(stream) = rest.strip_suffix("/image/data") else { return false };
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    digits(sensor) && stream.strip_prefix("Depth_").is_some_and(digits)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_topic_pattern() {
        assert!(is_depth_image_topic("/device_0/sensor_0/Depth_0/image/data"));
        assert!(is_depth_image_topic("/device_0/sensor_12/Depth_3/image/data"));
        assert!(!is_depth_image_topic("/device_0/sensor_1/Color_0/image/data"));
        assert!(!is_depth_image_topic("/device_0/sensor_0/Depth_0/image/metadata"));
        assert!(!is_depth_image_topic("/device_0/sensor_/Depth_0/image/data"));
    }
}
