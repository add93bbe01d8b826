//! Entry points for the fuzzing harness (`tests/fuzz`) into the crate-private ROS message
//! decoders of the .bag reader. Hidden from the docs and not an API: each function runs exactly
//! what the reader runs on one message's bytes and reports only whether it decoded.

use crate::input::bag_image::{depth_into, is_colour_encoding, rgb_into};
use crate::input::ros_msg::{CameraInfo, Image, decode_f32, decode_key_value};

/// Largest image the harness copies out (pixels): the reader's buffers come from the stream's
/// validated intrinsics, the harness's from the fuzzed header, so it bounds them itself.
const MAX_HARNESS_PIXELS: u64 = 1 << 22;

/// A sensor_msgs/Image decoded, then copied as the reader does (depth or colour by encoding)
/// into a buffer sized from the image's own header; `Ok(false)` when it was too large to copy.
pub fn image(bytes: &[u8]) -> Result<bool, String> {
    let img = Image::decode(bytes)?;
    let (w, h) = (img.width, img.height);
    let n = w as u64 * h as u64;
    if n > MAX_HARNESS_PIXELS {
        return Ok(false);
    }
    if is_colour_encoding(&img.encoding) {
        rgb_into(&img, w, h, &mut vec![0; 3 * n as usize])?;
    } else {
        depth_into(&img, w, h, &mut vec![0; n as usize])?;
    }
    Ok(true)
}

/// A sensor_msgs/CameraInfo decoded (the intrinsics' source).
pub fn camera_info(bytes: &[u8]) -> Result<(), String> {
    CameraInfo::decode(bytes).map(|_| ())
}

/// A diagnostic_msgs/KeyValue decoded (`/device_0/info`).
pub fn key_value(bytes: &[u8]) -> Result<(), String> {
    decode_key_value(bytes).map(|_| ())
}

/// A std_msgs/Float32 decoded (the depth-unit option).
pub fn float32(bytes: &[u8]) -> Result<(), String> {
    decode_f32(bytes).map(|_| ())
}
