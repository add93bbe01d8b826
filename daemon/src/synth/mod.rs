//! Built-in synthetic "back seen by a D435" depth frame, so the main job runs without any files.
//!
//! The scene is ray-cast per pixel with a pinhole D435 depth camera (x right, y down, z forward):
//! a parametric adult back (about 0.40 m × 0.50 m, shape drawn by the seed) centred `distance_m`
//! ahead, an upper/lower arm beside each side at a similar depth, a head above, and a wall behind,
//! so that neither depth range nor ROI alone isolates the back and the part-label mask matters.
//! Depth noise follows the stereo model RMS = noise_1m·z², values are quantised to 1 mm, and
//! pixels drop out i.i.d. and increasingly at grazing incidence. A later issue replaces this with
//! the full simulator; this one only has to be small, deterministic and plausible.

mod rng;
mod shape;

pub use rng::SplitMix64;

use rt_core::Error;
use rt_core::camera::{Distortion, Intrinsics};
use rt_core::error::check_range;
use rt_core::extract::{DepthFrame, TORSO_BACK};

use shape::{BackShape, HALF_HEIGHT, HIPS, Hit, hit_back, hit_cylinder, hit_ellipsoid};

/// BodyPix part ids used by the scene besides [`TORSO_BACK`].
pub mod labels {
    /// No body part (the wall).
    pub const BACKGROUND: i8 = -1;
    /// Back of the head, person's left half (BodyPix only has face labels for the head).
    pub const LEFT_FACE: i8 = 0;
    /// Back of the head, person's right half.
    pub const RIGHT_FACE: i8 = 1;
    /// Left upper arm, back side.
    pub const LEFT_UPPER_ARM_BACK: i8 = 3;
    /// Right upper arm, back side.
    pub const RIGHT_UPPER_ARM_BACK: i8 = 5;
    /// Left lower arm, back side.
    pub const LEFT_LOWER_ARM_BACK: i8 = 7;
    /// Right lower arm, back side.
    pub const RIGHT_LOWER_ARM_BACK: i8 = 9;
}

/// Metres per depth unit of the rendered frames (the D435 default).
pub const SYNTH_DEPTH_SCALE: f32 = 0.001;

/// Camera, placement and sensor-imperfection settings of the synthetic frame.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthConfig {
    /// Seeds both the back's shape and the per-pixel noise and dropouts.
    pub seed: u64,
    /// Image width (pixels).
    pub width: u32,
    /// Image height (pixels).
    pub height: u32,
    /// Focal length in pixel widths.
    pub fx: f32,
    /// Focal length in pixel heights.
    pub fy: f32,
    /// Principal point x (pixels).
    pub ppx: f32,
    /// Principal point y (pixels).
    pub ppy: f32,
    /// Distance from the camera to the back's centre line (m).
    pub distance_m: f64,
    /// Depth noise RMS at 1 m (m); it grows with z².
    pub noise_1m: f64,
    /// Probability that any pixel has no depth.
    pub dropout: f64,
    /// |cos| of the incidence angle below which a pixel always drops out; dropout ramps up from
    /// twice this value.
    pub grazing_cos: f64,
    /// Distance of the background wall (m).
    pub wall_m: f64,
    /// Amplitude of the clothes-wrinkle ripple on the back (m).
    pub ripple_m: f64,
}

impl Default for SynthConfig {
    fn default() -> Self {
        Self {
            seed: 0,
            width: 848,
            height: 480,
            fx: 425.0,
            fy: 425.0,
            ppx: 423.5,
            ppy: 239.5,
            distance_m: 1.0,
            noise_1m: 0.0015,
            dropout: 0.02,
            grazing_cos: 0.2,
            wall_m: 2.5,
            ripple_m: 0.001,
        }
    }
}

impl SynthConfig {
    /// The camera of the frames (Brown-Conrady with zero coefficients, as a D435 reports).
    pub fn intrinsics(&self) -> Intrinsics {
        Intrinsics {
            width: self.width,
            height: self.height,
            ppx: self.ppx,
            ppy: self.ppy,
            fx: self.fx,
            fy: self.fy,
            model: Distortion::BrownConrady,
            coeffs: [0.0; 5],
        }
    }

    /// Checks every value against its allowed range, naming the key.
    pub fn validate(&self) -> Result<(), Error> {
        self.intrinsics().validate()?;
        check_range("synth.distance_m", self.distance_m, 0.3, 3.0, "0.3..=3 m")?;
        check_range("synth.noise_1m", self.noise_1m, 0.0, 0.05, "0..=0.05 m")?;
        check_range("synth.dropout", self.dropout, 0.0, 1.0, "a probability 0..=1")?;
        check_range("synth.grazing_cos", self.grazing_cos, 0.0, 0.5, "0..=0.5")?;
        check_range("synth.ripple_m", self.ripple_m, 0.0, 0.01, "0..=0.01 m")?;
        let wall_lo = self.distance_m + 0.5;
        check_range("synth.wall_m", self.wall_m, wall_lo, 20.0, "at least distance_m + 0.5 m, <= 20 m")
    }
}

/// One rendered frame: depth and its aligned part labels.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthFrame {
    /// The camera the frame was rendered with (Brown-Conrady with zero coefficients, as a D435).
    pub intrinsics: Intrinsics,
    /// Metres per depth unit ([`SYNTH_DEPTH_SCALE`]).
    pub depth_scale: f32,
    /// Depth units, row-major; 0 = dropout.
    pub depth: Vec<u16>,
    /// BodyPix part id per pixel; −1 = background.
    pub labels: Vec<i8>,
}

impl SynthFrame {
    /// The frame as rt_core's extractor takes it, labels included.
    pub fn depth_frame(&self) -> DepthFrame<'_> {
        DepthFrame { depth: &self.depth, labels: Some(&self.labels) }
    }
}

/// A synthetic scene fixed by its config; rendering it is a pure function of the config.
#[derive(Debug, Clone)]
pub struct SynthBack {
    config: SynthConfig,
    intrinsics: Intrinsics,
    back: BackShape,
    arm_radius: f64,
    arm_x: f64,
    arm_z: f64,
}

impl SynthBack {
    /// Validates the config (naming the offending key), then builds the scene as [`Self::new`].
    pub fn try_new(config: &SynthConfig) -> Result<Self, Error> {
        config.validate()?;
        Ok(Self::new(config))
    }

    /// Draws the back's shape from the seed, for configs made in code (such as the defaults);
    /// it never fails or panics, and an out-of-range value only gives a meaningless frame, which
    /// the extractor's own intrinsics check then rejects. Use [`Self::try_new`] for user input.
    pub fn new(config: &SynthConfig) -> Self {
        let c = config;
        let mut rng = SplitMix64::new(c.seed ^ 0x5EED_0FBA_C4C4);
        let back = BackShape::random(&mut rng, c.ripple_m);
        let arm_radius = rng.range(0.042, 0.05);
        let arm_x = back.half_width + arm_radius + rng.range(0.005, 0.02);
        let arm_z = c.distance_m + 0.6 * back.side_depth;
        Self { config: c.clone(), intrinsics: c.intrinsics(), back, arm_radius, arm_x, arm_z }
    }

    /// The camera of the rendered frames.
    pub fn intrinsics(&self) -> &Intrinsics {
        &self.intrinsics
    }

    /// Renders the frame: same config, same bytes.
    pub fn render(&self) -> SynthFrame {
        let c = &self.config;
        let (w, h) = (c.width as usize, c.height as usize);
        let mut depth = vec![0u16; w * h];
        let mut labels = vec![labels::BACKGROUND; w * h];
        let mut rng = SplitMix64::new(c.seed ^ 0xD1CE_0F5E_ED00);
        for row in 0..h {
            let dy = (row as f64 - c.ppy as f64) / c.fy as f64;
            for col in 0..w {
                let dx = (col as f64 - c.ppx as f64) / c.fx as f64;
                let (hit, label) = self.cast(dx, dy);
                // Draw both values for every pixel so the streams stay aligned across configs.
                let (u, n) = (rng.uniform(), rng.normal());
                let i = row * w + col;
                labels[i] = label;
                let g = c.grazing_cos;
                let p_drop = if hit.cos < 2.0 * g {
                    c.dropout.max((2.0 - hit.cos / g.max(1e-9)).min(1.0))
                } else {
                    c.dropout
                };
                if u < p_drop {
                    continue;
                }
                let z = hit.z + n * c.noise_1m * hit.z * hit.z;
                depth[i] = (z / SYNTH_DEPTH_SCALE as f64).round().clamp(1.0, 65535.0) as u16;
            }
        }
        SynthFrame { intrinsics: self.intrinsics, depth_scale: SYNTH_DEPTH_SCALE, depth, labels }
    }

    /// The nearest surface along the pixel ray (dx, dy, 1) and its part label.
    fn cast(&self, dx: f64, dy: f64) -> (Hit, i8) {
        let c = &self.config;
        let side = |left: i8, right: i8| if dx < 0.0 { left } else { right };
        let mut best = (Hit { z: c.wall_m, cos: 1.0 / (dx * dx + dy * dy + 1.0).sqrt() }, labels::BACKGROUND);
        let mut consider = |hit: Option<Hit>, label: i8| {
            if let Some(hit) = hit
                && hit.z < best.0.z
            {
                best = (hit, label);
            }
        };
        let near = c.distance_m - 0.05;
        if (dx * near).abs() < self.back.half_width && (dy * near).abs() < HIPS + 0.01 {
            consider(hit_back(&self.back, [0.0, 0.0, c.distance_m], dx, dy), TORSO_BACK);
        }
        let (r, ax, az) = (self.arm_radius, self.arm_x, self.arm_z);
        let arm_x = if dx < 0.0 { -ax } else { ax };
        let upper = side(labels::LEFT_UPPER_ARM_BACK, labels::RIGHT_UPPER_ARM_BACK);
        consider(hit_cylinder(arm_x, az, r, -HALF_HEIGHT + 0.02, 0.07, dx, dy), upper);
        let lower = side(labels::LEFT_LOWER_ARM_BACK, labels::RIGHT_LOWER_ARM_BACK);
        consider(hit_cylinder(arm_x, az - 0.01, 0.85 * r, 0.07, 0.34, dx, dy), lower);
        let head_c = [0.0, -HALF_HEIGHT - 0.18, c.distance_m + 0.05];
        consider(
            hit_ellipsoid(head_c, [0.075, 0.11, 0.095], dx, dy),
            side(labels::LEFT_FACE, labels::RIGHT_FACE),
        );
        best
    }
}

#[cfg(test)]
mod tests;
