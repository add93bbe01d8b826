//! `strokerd sim`: render a short scene of the simulated world and write it out — a recording
//! (`frames.bin`), per-frame ground truth (`ground_truth.json`) and PNG previews of depth and
//! labels, so a person can look at what the tracker will see.

use crate::camera::sim::scene::{SimCamera, SimConfig};
use crate::camera::sim::{Axes, SpeedLevel, WaistMotion};
use crate::camera::{CameraBackend, FrameSlot};
use crate::recording::{
    FrameFileWriter, RecordingError, depth_preview_rgb, label_preview_rgb, write_png_rgb,
};
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// A motion preset chosen on the command line (overrides `[sim]`'s speeds).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SimMotion {
    /// Standing still (breathing only).
    Still,
    /// The paper's Table I motion on the given axes and speed.
    Table1(Axes, SpeedLevel),
    /// The quantitative evaluation's speeds (pitch 0.45, yaw 0.50 deg/s).
    Evaluation(Axes),
}

impl SimMotion {
    /// The waist motion of the preset.
    pub fn waist(&self) -> WaistMotion {
        match *self {
            SimMotion::Still => WaistMotion::still(),
            SimMotion::Table1(axes, level) => WaistMotion::table1(axes, level),
            SimMotion::Evaluation(axes) => WaistMotion::evaluation(axes),
        }
    }
}

/// What the run produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimSummary {
    /// Frames rendered.
    pub frames: u64,
    /// Wall time spent rendering (s).
    pub render_s: f64,
}

/// Renders `seconds` of the scene `cfg` into `out_dir`.
pub fn run_sim(cfg: &SimConfig, seconds: f64, out_dir: &Path) -> Result<SimSummary, RecordingError> {
    let io = |source| RecordingError::Io { path: out_dir.to_path_buf(), source };
    std::fs::create_dir_all(out_dir).map_err(io)?;
    let mut cam = SimCamera::new(cfg);
    let intr = cam.intrinsics();
    let mut slot = FrameSlot::new(intr.width, intr.height);
    let mut rec =
        FrameFileWriter::create(&out_dir.join("frames.bin"), intr.width, intr.height, cam.depth_scale())?;
    let n = (seconds * cfg.fps).round().max(1.0) as u64;
    let mut gt = String::from("{\n \"generator\": \"strokerd sim\",\n");
    let _ = writeln!(
        gt,
        " \"camera\": {{\"width\": {}, \"height\": {}, \"fx\": {}, \"fy\": {}, \"ppx\": {}, \"ppy\": {}, \"depth_scale\": {}}},",
        intr.width,
        intr.height,
        intr.fx,
        intr.fy,
        intr.ppx,
        intr.ppy,
        cam.depth_scale()
    );
    let _ = writeln!(
        gt,
        " \"seed\": {}, \"fps\": {}, \"motion\": \"{:?}\",\n \"frames\": [",
        cfg.body.seed, cfg.fps, cfg.body.motion
    );
    let previews = [0, n / 2, n - 1];
    let mut render_s = 0.0;
    for k in 0..n {
        let t0 = Instant::now();
        let info = cam
            .next_frame(&mut slot)
            .map_err(|e| RecordingError::Format { path: out_dir.to_path_buf(), what: e.to_string() })?;
        render_s += t0.elapsed().as_secs_f64();
        rec.push(info.seq, info.t_capture_ns, &slot.depth, &slot.labels)?;
        let g = cam.ground_truth(info.seq);
        let m = g.marker.to_homogeneous();
        let rows: Vec<String> =
            (0..4).map(|r| format!("[{}, {}, {}, {}]", m[(r, 0)], m[(r, 1)], m[(r, 2)], m[(r, 3)])).collect();
        let _ = writeln!(
            gt,
            "  {{\"seq\": {}, \"t_s\": {:.6}, \"pitch_deg\": {:.6}, \"yaw_deg\": {:.6}, \"marker_T\": [{}]}}{}",
            g.seq,
            g.t_s,
            g.pitch_rad.to_degrees(),
            g.yaw_rad.to_degrees(),
            rows.join(", "),
            if k + 1 < n { "," } else { "" }
        );
        if previews.contains(&k) {
            let tag = if k == 0 {
                "first"
            } else if k == n - 1 {
                "last"
            } else {
                "middle"
            };
            write_png_rgb(
                &out_dir.join(format!("depth_{tag}.png")),
                intr.width,
                intr.height,
                &depth_preview_rgb(&slot.depth, 850, 1300),
            )?;
            write_png_rgb(
                &out_dir.join(format!("labels_{tag}.png")),
                intr.width,
                intr.height,
                &label_preview_rgb(&slot.labels),
            )?;
            write_png_rgb(&out_dir.join(format!("colour_{tag}.png")), intr.width, intr.height, &slot.colour)?;
        }
    }
    gt.push_str(" ]\n}\n");
    let frames = rec.finish()?;
    std::fs::write(out_dir.join("ground_truth.json"), gt).map_err(io)?;
    Ok(SimSummary { frames, render_s })
}
