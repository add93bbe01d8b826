//! A live RealSense D435 through realsense-rust (cargo feature `realsense`): depth Z16 and
//! colour RGB8 at the configured mode, colour aligned to depth by librealsense's align block,
//! the intrinsics and depth unit read from the device, the camera chosen by serial number.
//!
//! A camera that stops delivering (unplugged, a USB reset) is let go after [`LOST_AFTER_MS`]
//! without a frame and re-opened every [`RETRY_MS`] until it is back, all inside `next_frame`,
//! which meanwhile reports timeouts: the control thread sees the frames age and trips camera
//! lost (the robot stops, latched), and tracking resumes by itself once frames come again,
//! without restarting the daemon; moving again needs an operator's re-arm. The same code plays
//! a librealsense recording (`RealSenseSource::File`), which is how it is tested here.

use super::{CameraBackend, CameraError, FrameInfo, FrameSlot};
use crate::rt::periodic::now_ns;
use realsense_rust::config::Config as RsConfig;
use realsense_rust::context::Context;
use realsense_rust::frame::{ColorFrame, DepthFrame, FrameEx};
use realsense_rust::kind::{Rs2CameraInfo, Rs2DistortionModel, Rs2Format, Rs2Option, Rs2StreamKind};
use realsense_rust::pipeline::ActivePipeline;
use realsense_rust::pipeline::InactivePipeline;
use realsense_rust::processing_blocks::align::Align;
use rt_core::camera::{Distortion, Intrinsics};
use std::ffi::CString;
use std::path::PathBuf;
use std::time::Duration;

/// No frame for this long: the camera is let go and re-opened (ms).
pub const LOST_AFTER_MS: u64 = 1000;
/// Re-open attempts while it is gone (ms apart).
pub const RETRY_MS: u64 = 500;
/// One wait for frames (ms): short, so the capture loop sees its stop flag.
const WAIT_MS: u64 = 100;

/// Where the frames come from.
#[derive(Debug, Clone, PartialEq)]
pub enum RealSenseSource {
    /// A connected camera ("" = the first one).
    Device {
        /// Its serial number.
        serial: String,
    },
    /// A librealsense recording, played by librealsense (tests; a recording elsewhere is
    /// better played by the pure-Rust [`super::bag_replay`]).
    File(PathBuf),
}

/// What to open.
#[derive(Debug, Clone, PartialEq)]
pub struct RealSenseSettings {
    /// The camera or file.
    pub source: RealSenseSource,
    /// Depth and colour stream size and rate.
    pub width: u32,
    /// See `width`.
    pub height: u32,
    /// See `width`.
    pub fps: u32,
}

/// librealsense's align block, owned and used by one thread at a time.
struct AlignBlock(Align);

// SAFETY: the block is a heap object of librealsense used through its C API by whichever single
// thread owns this backend (the capture thread after start-up); librealsense processing blocks
// have no thread affinity, and the wrapper is never shared (no Sync).
unsafe impl Send for AlignBlock {}

/// An open camera.
struct Open {
    pipeline: ActivePipeline,
    align: AlignBlock,
}

/// The backend.
pub struct RealSenseCamera {
    settings: RealSenseSettings,
    ctx: Context,
    open: Option<Open>,
    intrinsics: Intrinsics,
    depth_scale: f32,
    device_name: String,
    last_frame_ns: u64,
    next_retry_ns: u64,
    /// Times the camera was let go and opened again.
    pub reconnects: u64,
    /// Why it was last let go or could not be opened.
    pub last_error: Option<String>,
    /// The last delivered frame's own cost (ns): align to depth and the copies into the slot,
    /// from the frames' arrival to the slot filled (the wait for the frames excluded).
    pub last_process_ns: u64,
    /// Frames delivered without colour because librealsense paired them with a colour frame
    /// more than half a period away.
    pub colour_mismatched: u64,
}

fn device_err(what: impl std::fmt::Display) -> CameraError {
    CameraError::Device(what.to_string())
}

/// Opens the pipeline of `s`; returns it with the depth stream's intrinsics, depth unit, name.
fn start(ctx: &Context, s: &RealSenseSettings) -> Result<(Open, Intrinsics, f32, String), String> {
    let pipeline = InactivePipeline::try_from(ctx).map_err(|e| format!("pipeline: {e}"))?;
    let mut cfg = RsConfig::new();
    match &s.source {
        RealSenseSource::Device { serial } if !serial.is_empty() => {
            let c = CString::new(serial.as_str()).map_err(|_| "serial contains a NUL byte".to_string())?;
            cfg.enable_device_from_serial(&c).map_err(|e| format!("serial {serial}: {e}"))?;
        }
        RealSenseSource::Device { .. } => {}
        RealSenseSource::File(p) => {
            cfg.enable_device_from_file(p, false).map_err(|e| format!("{}: {e}", p.display()))?;
        }
    }
    let (w, h, fps) = (s.width as usize, s.height as usize, s.fps as usize);
    if matches!(s.source, RealSenseSource::Device { .. }) {
        cfg.enable_stream(Rs2StreamKind::Depth, None, w, h, Rs2Format::Z16, fps)
            .and_then(|c| c.enable_stream(Rs2StreamKind::Color, None, w, h, Rs2Format::Rgb8, fps))
            .map_err(|e| format!("streams {w}x{h}@{fps}: {e}"))?;
    }
    let pipeline = pipeline.start(Some(cfg)).map_err(|e| format!("start: {e}"))?;
    let profile = pipeline.profile();
    let depth = profile
        .streams()
        .iter()
        .find(|p| p.kind() == Rs2StreamKind::Depth)
        .ok_or("the started pipeline has no depth stream")?;
    let ri = depth.intrinsics().map_err(|e| format!("depth intrinsics: {e}"))?;
    let d = ri.distortion();
    let model = match d.model {
        Rs2DistortionModel::None => Distortion::None,
        Rs2DistortionModel::BrownConrady => Distortion::BrownConrady,
        Rs2DistortionModel::BrownConradyModified => Distortion::ModifiedBrownConrady,
        Rs2DistortionModel::BrownConradyInverse => Distortion::InverseBrownConrady,
        other => return Err(format!("depth distortion model {other:?} is not supported")),
    };
    let intr = Intrinsics {
        width: ri.width() as u32,
        height: ri.height() as u32,
        ppx: ri.ppx(),
        ppy: ri.ppy(),
        fx: ri.fx(),
        fy: ri.fy(),
        model,
        coeffs: d.coeffs,
    };
    intr.validate().map_err(|e| format!("device intrinsics: {e}"))?;
    let device = profile.device();
    let scale = device
        .sensors()
        .iter()
        .find_map(|s| s.get_option(Rs2Option::DepthUnits))
        .ok_or("no sensor reports its depth units")?;
    if !(scale.is_finite() && (1e-6..=0.1).contains(&scale)) {
        return Err(format!("depth unit {scale} m is outside 1e-6..=0.1"));
    }
    let name = device.info(Rs2CameraInfo::Name).map(|c| c.to_string_lossy().into_owned()).unwrap_or_default();
    let align = Align::new(Rs2StreamKind::Depth, 1).map_err(|e| format!("align block: {e}"))?;
    Ok((Open { pipeline, align: AlignBlock(align) }, intr, scale, name))
}

impl RealSenseCamera {
    /// Opens the camera (or file) now: a camera that is not there is an error at start-up.
    pub fn open(settings: &RealSenseSettings) -> Result<Self, CameraError> {
        let ctx = Context::new().map_err(|e| device_err(format!("librealsense context: {e}")))?;
        let (open, intrinsics, depth_scale, device_name) = start(&ctx, settings).map_err(device_err)?;
        Ok(Self {
            settings: settings.clone(),
            ctx,
            open: Some(open),
            intrinsics,
            depth_scale,
            device_name,
            last_frame_ns: now_ns(),
            next_retry_ns: 0,
            reconnects: 0,
            last_error: None,
            last_process_ns: 0,
            colour_mismatched: 0,
        })
    }

    /// The device's name as it reports it.
    pub fn device_name(&self) -> &str {
        &self.device_name
    }

    /// Lets the camera go (it stopped delivering) and schedules the first re-open.
    fn lose(&mut self, why: String) {
        self.open = None;
        self.last_error = Some(why);
        self.next_retry_ns = now_ns() + RETRY_MS * 1_000_000;
    }

    /// Tries to open it again; a camera that comes back in another mode is refused.
    fn reopen(&mut self) -> Result<(), CameraError> {
        match start(&self.ctx, &self.settings) {
            Ok((open, intr, scale, _)) if intr == self.intrinsics && scale == self.depth_scale => {
                self.open = Some(open);
                self.reconnects += 1;
                self.last_frame_ns = now_ns();
                Ok(())
            }
            Ok((_, intr, scale, _)) => Err(device_err(format!(
                "the camera came back with other intrinsics or depth unit ({intr:?}, {scale} m)"
            ))),
            Err(e) => {
                self.lose(e);
                Ok(())
            }
        }
    }
}

/// Copies an image frame's pixels row by row into `out` (`bpp` bytes a pixel).
fn copy_rows<K>(f: &realsense_rust::frame::ImageFrame<K>, bpp: usize, out: &mut [u8]) -> Result<(), String> {
    let (w, h, stride) = (f.width(), f.height(), f.stride());
    if stride < w * bpp || f.get_data_size() < stride * h || out.len() != w * h * bpp {
        return Err(format!("frame {w}x{h} stride {stride}, {} bytes, does not fit", f.get_data_size()));
    }
    // SAFETY: librealsense guarantees get_data() points to get_data_size() bytes that stay valid
    // while the frame is alive (it is, for this borrow); the size was checked above.
    let data =
        unsafe { std::slice::from_raw_parts(f.get_data() as *const _ as *const u8, f.get_data_size()) };
    for (row, dst) in data.chunks_exact(stride).zip(out.chunks_exact_mut(w * bpp)) {
        dst.copy_from_slice(&row[..w * bpp]);
    }
    Ok(())
}

/// Copies a Z16 frame (little-endian u16) into `out`.
fn copy_depth(f: &DepthFrame, out: &mut [u16]) -> Result<(), String> {
    let (w, h, stride) = (f.width(), f.height(), f.stride());
    if f.bits_per_pixel() != 16 || stride < 2 * w || f.get_data_size() < stride * h || out.len() != w * h {
        return Err(format!(
            "depth frame {w}x{h} at {} bits, stride {stride}: not Z16 of the stream's size",
            f.bits_per_pixel()
        ));
    }
    // SAFETY: as in `copy_rows`: get_data_size() valid bytes while the frame lives, checked.
    let data =
        unsafe { std::slice::from_raw_parts(f.get_data() as *const _ as *const u8, f.get_data_size()) };
    for (row, dst) in data.chunks_exact(stride).zip(out.chunks_exact_mut(w)) {
        for (px, d) in row[..2 * w].chunks_exact(2).zip(dst) {
            *d = u16::from_le_bytes([px[0], px[1]]);
        }
    }
    Ok(())
}

impl CameraBackend for RealSenseCamera {
    fn intrinsics(&self) -> Intrinsics {
        self.intrinsics
    }

    fn depth_scale(&self) -> f32 {
        self.depth_scale
    }

    fn next_frame(&mut self, slot: &mut FrameSlot) -> Result<FrameInfo, CameraError> {
        let i = self.intrinsics;
        slot.check_size(i.width, i.height)?;
        let Some(open) = self.open.as_mut() else {
            if now_ns() >= self.next_retry_ns {
                self.reopen()?;
            } else {
                std::thread::sleep(Duration::from_millis(WAIT_MS));
            }
            return Err(CameraError::Timeout {
                after_ms: now_ns().saturating_sub(self.last_frame_ns) / 1_000_000,
            });
        };
        let frames = match open.pipeline.wait(Some(Duration::from_millis(WAIT_MS))) {
            Ok(f) => f,
            Err(e) => {
                let silent_ms = now_ns().saturating_sub(self.last_frame_ns) / 1_000_000;
                if silent_ms >= LOST_AFTER_MS {
                    self.lose(format!("no frame for {silent_ms} ms: {e}"));
                }
                return Err(CameraError::Timeout { after_ms: silent_ms });
            }
        };
        let t_ns = now_ns();
        let aligned =
            open.align.0.queue(frames).and_then(|_| open.align.0.wait(Duration::from_millis(WAIT_MS)));
        let aligned = aligned.map_err(|e| device_err(format!("align: {e}")))?;
        let depth = aligned.frames_of_type::<DepthFrame>();
        let Some(d) = depth.first() else { return Err(CameraError::Timeout { after_ms: 0 }) };
        if (d.width() as u32, d.height() as u32) != (i.width, i.height) {
            return Err(CameraError::SlotMismatch {
                slot_width: i.width,
                slot_height: i.height,
                width: d.width() as u32,
                height: d.height() as u32,
            });
        }
        copy_depth(d, &mut slot.depth).map_err(device_err)?;
        let colour = aligned.frames_of_type::<ColorFrame>();
        // librealsense's syncer can pair a depth frame with a neighbouring colour frame when
        // frames are dropped (seen in playback at recorded speed: one frame of 23 with another
        // frame's colour): colour more than half a period from the depth is not this instant's,
        // and the frame goes on without it (`colour_mismatched` counts them).
        let half_period_ms = 500.0 / f64::from(self.settings.fps.max(1));
        let in_step = |c: &ColorFrame| (c.timestamp() - d.timestamp()).abs() <= half_period_ms;
        let has_colour = match colour.first() {
            Some(c) if !in_step(c) => {
                self.colour_mismatched += 1;
                false
            }
            Some(c) if (c.width() as u32, c.height() as u32) == (i.width, i.height) => {
                copy_rows(c, 3, &mut slot.colour).map_err(device_err)?;
                true
            }
            _ => false,
        };
        self.last_frame_ns = t_ns;
        self.last_process_ns = now_ns().saturating_sub(t_ns);
        Ok(FrameInfo { seq: d.frame_number(), t_capture_ns: t_ns, has_labels: false, has_colour })
    }
}
