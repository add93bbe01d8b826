//! Every depth and colour frame of a recording, in file order, decoded into two reused buffers:
//! what the replay camera's decoder thread runs. The file is checked structurally first
//! ([`super::bag_check`]), so a truncated recording is an error before the first frame, and any
//! message that does not decode stops the stream with an error naming its topic.

use std::ops::ControlFlow;
use std::path::Path;

use rosbag::{ChunkRecord, MessageRecord, RosBag};

use super::bag::BagStreams;
use super::bag_check::check_bag;
use super::bag_image::{depth_into, rgb_into};
use super::bag_snapshot::BagSnapshot;
use super::error::InputError;
use super::ros_msg::Image;

/// One decoded frame, borrowed from the stream's buffers until the callback returns.
#[derive(Debug)]
pub enum BagImage<'a> {
    /// A depth frame: raw units, row-major, the depth stream's size.
    Depth {
        /// The pixels.
        depth: &'a [u16],
        /// header.stamp (s, the device's clock).
        stamp_s: f64,
        /// header.seq (the device's frame number).
        seq: u64,
    },
    /// A colour frame as RGB8, the colour stream's size.
    Colour {
        /// The pixels, 3 bytes each.
        rgb: &'a [u8],
        /// header.stamp (s).
        stamp_s: f64,
        /// header.seq.
        seq: u64,
    },
}

/// Decodes every frame of `streams` (as [`super::probe_bag`] found them) and hands each to `f`
/// until it returns `Break`. `depth` must hold the depth stream's pixels and `rgb`, when given,
/// 3 bytes per colour pixel (colour frames are skipped without it).
pub fn stream_bag_images(
    path: &Path,
    streams: &BagStreams,
    depth: &mut [u16],
    mut rgb: Option<&mut [u8]>,
    mut f: impl FnMut(BagImage<'_>) -> ControlFlow<()>,
) -> Result<(), InputError> {
    let mut snap = BagSnapshot::take(path)?;
    check_bag(snap.file(), path)?;
    let bag = RosBag::new(snap.proc_path())
        .map_err(|e| InputError::BagFormat { path: path.into(), what: e.to_string() })?;
    let bad =
        |topic: &str, what: String| InputError::BagMessage { path: path.into(), topic: topic.into(), what };
    let (dw, dh) = (streams.intrinsics.width, streams.intrinsics.height);
    let colour = streams.colour.as_ref();
    let mut depth_conns = Vec::new();
    let mut colour_conns = Vec::new();
    for record in bag.chunk_records() {
        let record = record.map_err(|source| InputError::BagRecord { path: path.into(), source })?;
        let ChunkRecord::Chunk(chunk) = record else { continue };
        for msg in chunk.messages() {
            match msg.map_err(|source| InputError::BagRecord { path: path.into(), source })? {
                MessageRecord::Connection(c) => {
                    if c.topic == streams.depth_topic {
                        depth_conns.push(c.id);
                    } else if colour.is_some_and(|s| s.topic == c.topic) {
                        colour_conns.push(c.id);
                    }
                }
                MessageRecord::MessageData(m) => {
                    let flow = if depth_conns.contains(&m.conn_id) {
                        let t = &streams.depth_topic;
                        let img = Image::decode(m.data).map_err(|w| bad(t, w))?;
                        depth_into(&img, dw, dh, depth).map_err(|w| bad(t, w))?;
                        let (stamp_s, seq) = (img.header.stamp_s(), img.header.seq as u64);
                        f(BagImage::Depth { depth, stamp_s, seq })
                    } else if let (Some(s), Some(out)) = (colour, rgb.as_deref_mut())
                        && colour_conns.contains(&m.conn_id)
                    {
                        let img = Image::decode(m.data).map_err(|w| bad(&s.topic, w))?;
                        let (w, h) = (s.intrinsics.width, s.intrinsics.height);
                        rgb_into(&img, w, h, out).map_err(|w| bad(&s.topic, w))?;
                        let (stamp_s, seq) = (img.header.stamp_s(), img.header.seq as u64);
                        f(BagImage::Colour { rgb: out, stamp_s, seq })
                    } else {
                        ControlFlow::Continue(())
                    };
                    if flow.is_break() {
                        return Ok(());
                    }
                }
            }
        }
    }
    Ok(())
}
