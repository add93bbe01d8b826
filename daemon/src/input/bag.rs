//! Depth frames from librealsense `.bag` recordings (ROS 1 bag v2.0, LZ4 or bz2 chunks).
//!
//! [`super::bag_check`] first walks the file's record headers so that the `rosbag` crate is only
//! handed structurally sound files (it panics on a truncated one); then one pass over the chunks
//! picks the first `/device_0/sensor_<i>/Depth_<j>/image/data` stream, its camera_info, the
//! sensor's depth-unit option (`Depth Units` in older recordings, `Depth_Units` from
//! librealsense 2.5x) and the device name, and the first colour stream, decoding each ROS message
//! from its bytes with bounds checks ([`super::ros_msg`]).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use rosbag::{ChunkRecord, MessageRecord, RosBag};
use rt_core::camera::{Distortion, Intrinsics};
use rt_core::extract::DepthFrame;

use super::bag_check::check_bag;
use super::bag_image::{check_layout, depth_into, is_colour_encoding};
use super::bag_snapshot::BagSnapshot;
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

/// What a recording holds: its depth stream (and colour stream, when there is one) with
/// everything needed to decode and deproject their frames.
#[derive(Debug, Clone, PartialEq)]
pub struct BagStreams {
    /// The depth image topic.
    pub depth_topic: String,
    /// Depth stream intrinsics from its camera_info.
    pub intrinsics: Intrinsics,
    /// Metres per depth unit.
    pub depth_scale: f32,
    /// False when the bag had no depth-unit option and [`DEFAULT_DEPTH_SCALE`] was assumed.
    pub depth_scale_from_file: bool,
    /// Depth frames in the stream.
    pub frame_count: usize,
    /// The device's "Name" from `/device_0/info`, when recorded.
    pub device_name: Option<String>,
    /// The first colour stream, when the file has one with a camera_info.
    pub colour: Option<ColourStream>,
}

/// A recording's colour stream.
#[derive(Debug, Clone, PartialEq)]
pub struct ColourStream {
    /// Its image topic.
    pub topic: String,
    /// Its intrinsics (equal to the depth's when the recording was aligned to depth).
    pub intrinsics: Intrinsics,
    /// Frames in the stream.
    pub frame_count: usize,
}

/// Reads the streams of a bag (one pass over the file, no frame kept).
pub fn probe_bag(path: impl AsRef<Path>) -> Result<BagStreams, InputError> {
    let path = path.as_ref();
    let scan = scan_bag(path, usize::MAX)?;
    scan.streams()
}

/// Reads depth frame `frame_index` (0-based, file order) of the first depth stream in a bag.
pub fn read_bag_depth(path: impl AsRef<Path>, frame_index: usize) -> Result<BagDepthFrame, InputError> {
    let path = path.as_ref();
    let mut scan = scan_bag(path, frame_index)?;
    let streams = scan.streams()?;
    let Some((depth, timestamp_s, frame_number)) = scan.frame.take() else {
        return Err(InputError::BagFrameIndex {
            path: path.into(),
            requested: frame_index,
            frames: scan.frames,
        });
    };
    Ok(BagDepthFrame {
        intrinsics: streams.intrinsics,
        depth_scale: streams.depth_scale,
        depth_scale_from_file: streams.depth_scale_from_file,
        depth,
        timestamp_s,
        frame_number,
        device_name: streams.device_name,
        topic: streams.depth_topic,
        frame_count: streams.frame_count,
    })
}

/// One pass over the bag's messages, keeping depth frame `want` (if it exists).
fn scan_bag(path: &Path, want: usize) -> Result<Scan<'_>, InputError> {
    let mut snap = BagSnapshot::take(path)?;
    check_bag(snap.file(), path)?;
    let bag = RosBag::new(snap.proc_path())
        .map_err(|e| InputError::BagFormat { path: path.into(), what: e.to_string() })?;
    let mut scan = Scan::new(path, want);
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
    Ok(scan)
}

/// State of the single pass over the messages.
struct Scan<'p> {
    path: &'p Path,
    want: usize,
    topics: HashMap<u32, String>,
    depth_topic: Option<String>,
    depth_conns: Vec<u32>,
    frames: usize,
    /// Depth, its stamp (s) and frame number.
    frame: Option<(Vec<u16>, f64, u64)>,
    /// Size of the first depth image.
    depth_size: Option<(u32, u32)>,
    colour_topic: Option<String>,
    colour_conns: Vec<u32>,
    colour_frames: usize,
    colour_size: Option<(u32, u32)>,
    /// First camera_info / depth-unit message per topic (the stream is not known yet when they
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
            depth_size: None,
            colour_topic: None,
            colour_conns: Vec::new(),
            colour_frames: 0,
            colour_size: None,
            stream_info: HashMap::new(),
            device_name: None,
        }
    }

    fn bad(&self, topic: &str, what: String) -> InputError {
        InputError::BagMessage { path: self.path.into(), topic: topic.into(), what }
    }

    fn connection(&mut self, id: u32, topic: &str, tp: &str) -> Result<(), InputError> {
        for (is_stream, chosen, conns) in [
            (is_depth_image_topic(topic), &mut self.depth_topic, &mut self.depth_conns),
            (is_colour_image_topic(topic), &mut self.colour_topic, &mut self.colour_conns),
        ] {
            if is_stream && chosen.get_or_insert_with(|| topic.to_string()) == topic {
                if tp != "sensor_msgs/Image" {
                    let what = format!("has type {tp}, expected sensor_msgs/Image");
                    return Err(InputError::BagMessage { path: self.path.into(), topic: topic.into(), what });
                }
                conns.push(id);
            }
        }
        self.topics.insert(id, topic.to_string());
        Ok(())
    }

    fn message(&mut self, conn: u32, data: &[u8]) -> Result<(), InputError> {
        if self.depth_conns.contains(&conn) {
            let bad = |s: &Self, what| s.bad(s.depth_topic.as_deref().unwrap_or(""), what);
            let img = Image::decode(data).map_err(|w| bad(self, w))?;
            let (w, h) = *self.depth_size.get_or_insert((img.width, img.height));
            // Every size is checked against the data present and the camera_info before a
            // buffer is sized from the header (a width of 0xFFFFFFFF must not allocate).
            check_layout(&img, w, h, 2).map_err(|what| bad(self, what))?;
            self.check_against_info(self.depth_topic.as_deref().unwrap_or(""), w, h)?;
            if self.frames == self.want {
                let mut depth = vec![0u16; w as usize * h as usize];
                depth_into(&img, w, h, &mut depth).map_err(|what| bad(self, what))?;
                self.frame = Some((depth, img.header.stamp_s(), img.header.seq as u64));
            }
            self.frames += 1;
            return Ok(());
        }
        if self.colour_conns.contains(&conn) {
            let bad = |s: &Self, what| s.bad(s.colour_topic.as_deref().unwrap_or(""), what);
            let img = Image::decode(data).map_err(|w| bad(self, w))?;
            if !is_colour_encoding(&img.encoding) {
                return Err(bad(self, format!("colour encoding {:?} is not supported", img.encoding)));
            }
            self.colour_size.get_or_insert((img.width, img.height));
            self.colour_frames += 1;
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
        } else if (topic.ends_with("/info/camera_info") || is_depth_units_topic(topic))
            && !self.stream_info.contains_key(topic)
        {
            self.stream_info.insert(topic.clone(), data.to_vec());
        }
        Ok(())
    }

    /// Refuses an image of `image_topic` whose size differs from its stream's camera_info, when
    /// that has been read already (librealsense writes it before the first frame).
    fn check_against_info(&self, image_topic: &str, w: u32, h: u32) -> Result<(), InputError> {
        let stream = image_topic.strip_suffix("/image/data").unwrap_or(image_topic);
        let info_topic = format!("{stream}/info/camera_info");
        let Some(bytes) = self.stream_info.get(&info_topic) else { return Ok(()) };
        let info = CameraInfo::decode(bytes).map_err(|w| self.bad(&info_topic, w))?;
        if (info.width, info.height) != (w, h) {
            let what = format!("image is {w}x{h} but its camera_info says {}x{}", info.width, info.height);
            return Err(self.bad(image_topic, what));
        }
        Ok(())
    }

    /// The streams found, with the depth stream's camera_info and depth unit decoded.
    fn streams(&self) -> Result<BagStreams, InputError> {
        let path: PathBuf = self.path.into();
        let Some(topic) = self.depth_topic.clone() else { return Err(InputError::BagNoDepth { path }) };
        let Some((width, height)) = self.depth_size else {
            return Err(InputError::BagNoFrames { path, topic });
        };
        let intrinsics = self.stream_intrinsics(&topic, width, height)?;
        let stream = topic.strip_suffix("/image/data").unwrap_or(&topic);
        let sensor = stream.rsplit_once('/').map_or(stream, |(s, _)| s);
        let units = ["Depth_Units", "Depth Units"]
            .iter()
            .map(|name| format!("{sensor}/option/{name}/value"))
            .find_map(|t| self.stream_info.get(&t).map(|b| (t, b)));
        let (depth_scale, depth_scale_from_file) = match units {
            None => (DEFAULT_DEPTH_SCALE, false),
            Some((t, b)) => {
                let v = decode_f32(b).map_err(|w| self.bad(&t, w))?;
                if !(v.is_finite() && (1e-6..=0.1).contains(&v)) {
                    return Err(self.bad(&t, format!("depth unit {v} m is outside 1e-6..=0.1")));
                }
                (v, true)
            }
        };
        let colour = match (&self.colour_topic, self.colour_size) {
            (Some(t), Some((w, h))) => Some(ColourStream {
                topic: t.clone(),
                intrinsics: self.stream_intrinsics(t, w, h)?,
                frame_count: self.colour_frames,
            }),
            _ => None,
        };
        Ok(BagStreams {
            depth_topic: topic,
            intrinsics,
            depth_scale,
            depth_scale_from_file,
            frame_count: self.frames,
            device_name: self.device_name.clone(),
            colour,
        })
    }

    /// The intrinsics of the stream whose image topic is `image_topic`.
    fn stream_intrinsics(&self, image_topic: &str, w: u32, h: u32) -> Result<Intrinsics, InputError> {
        let stream = image_topic.strip_suffix("/image/data").unwrap_or(image_topic);
        let info_topic = format!("{stream}/info/camera_info");
        let info_bytes = self.stream_info.get(&info_topic).ok_or_else(|| InputError::BagNoCameraInfo {
            path: self.path.into(),
            topic: info_topic.clone(),
        })?;
        let info = CameraInfo::decode(info_bytes).map_err(|w| self.bad(&info_topic, w))?;
        self.intrinsics(&info_topic, &info, w, h)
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
pub(crate) fn is_depth_image_topic(topic: &str) -> bool {
    is_image_topic(topic, "Depth_")
}

/// `/device_0/sensor_<i>/Color_<j>/image/data`.
pub(crate) fn is_colour_image_topic(topic: &str) -> bool {
    is_image_topic(topic, "Color_")
}

/// `/device_0/sensor_<i>/<kind><j>/image/data`.
fn is_image_topic(topic: &str, kind: &str) -> bool {
    let Some(rest) = topic.strip_prefix("/device_0/sensor_") else { return false };
    let Some((sensor, rest)) = rest.split_once('/') else { return false };
    let Some(stream) = rest.strip_suffix("/image/data") else { return false };
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    digits(sensor) && stream.strip_prefix(kind).is_some_and(digits)
}

/// A sensor's depth-unit option value, as librealsense names it (with a space before 2.5x).
fn is_depth_units_topic(topic: &str) -> bool {
    topic.ends_with("/option/Depth Units/value") || topic.ends_with("/option/Depth_Units/value")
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
        assert!(is_colour_image_topic("/device_0/sensor_1/Color_0/image/data"));
        assert!(!is_colour_image_topic("/device_0/sensor_0/Depth_0/image/data"));
        assert!(is_depth_units_topic("/device_0/sensor_0/option/Depth_Units/value"));
        assert!(is_depth_units_topic("/device_0/sensor_0/option/Depth Units/value"));
    }
}
