//! `[sim]`: the simulated world's settings in the TOML file, validated into a [`SimConfig`].
//!
//! Kept apart from `config.rs` because the robot never reads it: only `strokerd sim` (and later
//! the daemon's simulator backends and the evaluation) do.

use crate::camera::sim::scene::SimConfig;
use crate::camera::sim::{LabelNoiseConfig, MotionProfile, Primitive, RenderConfig, SuddenMove, WaistMotion};
use nalgebra::Isometry3;
use rt_core::error::check_range;
use serde::Deserialize;

/// `[sim]`.
#[derive(Debug, Clone, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SimSection {
    /// Body shape seed (the sensor noise derives its own).
    pub seed: u64,
    /// "848x480", "640x480" or "424x240".
    pub resolution: String,
    /// 30, 60 or 90.
    pub fps: f64,
    /// Distance from the camera to the back's centre (m).
    pub distance_m: f64,
    /// Distance of the wall behind (m); beyond the sensor's 10 m range it has no depth.
    pub wall_m: f64,
    /// Full pose of the back in the camera frame instead of `distance_m`:
    /// `[x, y, z, roll_deg, pitch_deg, yaw_deg]` (e.g. a head camera looking down at the back).
    pub body_pose: Option<[f64; 6]>,
    /// Occluders in the camera frame (the robot's arm links, the ball), label −1:
    /// capsules `[ax, ay, az, bx, by, bz, radius]` …
    pub capsules: Vec<[f64; 7]>,
    /// … and spheres `[x, y, z, radius]` (m).
    pub spheres: Vec<[f64; 4]>,
    /// Waist pitch speed (deg/s, constant; 0 = still).
    pub pitch_deg_s: f64,
    /// Waist yaw speed (deg/s, constant; 0 = still).
    pub yaw_deg_s: f64,
    /// Turn the waist back and forth within ±this (deg) at `pitch_deg_s` / `yaw_deg_s` instead
    /// of on and on: a session of many strokes (the fault campaign) would otherwise bow the
    /// back far beyond anything one stroke sees (0.5 deg/s for 140 s is 70°).
    pub sway_amplitude_deg: Option<f64>,
    /// Share of the waist yaw the shoulders turn by beyond the hips (1 = all of it).
    pub twist_gain: f64,
    /// Breathing amplitude (m) and rate (Hz).
    pub breathing_m: f64,
    /// See `breathing_m`.
    pub breathing_hz: f64,
    /// Sudden moves: `[[time_s, pitch_deg, yaw_deg], …]`, each a 0.5 s raised-cosine bump.
    pub sudden: Vec<[f64; 3]>,
    /// D435 subpixel accuracy (0.08 typical) and an extra factor on the resulting RMS.
    pub subpixel: f32,
    /// See `subpixel`.
    pub noise_factor: f32,
    /// i.i.d. dropout probability.
    pub dropout: f32,
    /// Segmenter noise: torso boundary growth in pixels (< 0 erodes) and stray blobs per frame.
    pub label_grow_px: i32,
    /// See `label_grow_px`.
    pub label_blobs: u32,
    /// An object dropped into view (fault injection, `strokerd run`):
    /// `[at_s, for_s, x, y, z, radius_m, label]`, centre in the camera frame at start; label is
    /// what the segmenter gives its pixels (13 = torso_back: taken for the back, −1 = not a
    /// person).
    pub drop_object: Option<[f64; 7]>,
    /// The camera delivers no frame for a while (fault injection, `strokerd run`):
    /// `[at_s, for_s]`, `at_s` counted from start-up (the model built).
    pub camera_outage: Option<[f64; 2]>,
    /// The simulated HSR's controller link fails from this simulated time on (s).
    pub robot_link_lost_at_s: Option<f64>,
    /// The segmenter labels the robot's arm and ball as the body part they cover (BodyPix has
    /// no robot class: an arm pressed against the back is taken for the back); false = it
    /// labels them background, a perfect segmenter.
    pub segmenter_labels_robot: bool,
}

impl Default for SimSection {
    fn default() -> Self {
        let n = RenderConfig::default().noise;
        Self {
            seed: 1,
            resolution: "848x480".into(),
            fps: 30.0,
            distance_m: 1.0,
            wall_m: 2.5,
            body_pose: None,
            capsules: Vec::new(),
            spheres: Vec::new(),
            pitch_deg_s: 0.0,
            yaw_deg_s: 0.0,
            sway_amplitude_deg: None,
            twist_gain: 1.0,
            breathing_m: 0.002,
            breathing_hz: 0.25,
            sudden: Vec::new(),
            subpixel: n.subpixel,
            noise_factor: n.extra_factor,
            dropout: n.dropout,
            label_grow_px: 0,
            label_blobs: 0,
            drop_object: None,
            camera_outage: None,
            robot_link_lost_at_s: None,
            segmenter_labels_robot: true,
        }
    }
}

impl SimSection {
    /// The dropped object, validated.
    pub fn drop_object(&self) -> Result<Option<crate::camera::sim_live::DropObject>, rt_core::Error> {
        let Some([at_s, for_s, x, y, z, radius_m, label]) = self.drop_object else { return Ok(None) };
        check_range("sim.drop_object.at_s", at_s, 0.0, 3600.0, "0..=3600 s")?;
        check_range("sim.drop_object.for_s", for_s, 0.0, 3600.0, "0..=3600 s")?;
        for (key, v) in [("sim.drop_object.x", x), ("sim.drop_object.y", y)] {
            check_range(key, v, -2.0, 2.0, "-2..=2 m")?;
        }
        check_range("sim.drop_object.z", z, 0.1, 5.0, "0.1..=5 m in front of the camera")?;
        check_range("sim.drop_object.radius_m", radius_m, 0.01, 0.5, "0.01..=0.5 m")?;
        check_range("sim.drop_object.label", label, -1.0, 23.0, "-1..=23 (BodyPix part id)")?;
        if label.fract() != 0.0 {
            return Err(rt_core::Error::InvalidConfig {
                key: "sim.drop_object.label",
                value: label,
                allowed: "an integer BodyPix part id",
            });
        }
        Ok(Some(crate::camera::sim_live::DropObject {
            at_s,
            for_s,
            centre: rt_core::Point::new(x, y, z),
            radius_m,
            label: label as i8,
        }))
    }

    /// The camera outage, validated.
    pub fn camera_outage(&self) -> Result<Option<crate::camera::sim_live::CameraOutage>, rt_core::Error> {
        let Some([at_s, for_s]) = self.camera_outage else { return Ok(None) };
        check_range("sim.camera_outage.at_s", at_s, 0.0, 3600.0, "0..=3600 s")?;
        check_range("sim.camera_outage.for_s", for_s, 0.0, 3600.0, "0..=3600 s")?;
        Ok(Some(crate::camera::sim_live::CameraOutage { at_s, for_s }))
    }

    /// Validates every value (naming the key) and builds the simulator's config.
    pub fn to_config(&self) -> Result<SimConfig, rt_core::Error> {
        let bad = |key, value: f64, allowed| rt_core::Error::InvalidConfig { key, value, allowed };
        let render = match self.resolution.as_str() {
            "848x480" => RenderConfig::d435_848x480(),
            "640x480" => RenderConfig::d435_640x480(),
            "424x240" => RenderConfig::d435_424x240(),
            _ => return Err(bad("sim.resolution", f64::NAN, "\"848x480\", \"640x480\" or \"424x240\"")),
        };
        if ![30.0, 60.0, 90.0].contains(&self.fps) {
            return Err(bad("sim.fps", self.fps, "30, 60 or 90 (D435 depth modes)"));
        }
        check_range("sim.distance_m", self.distance_m, 0.3, 3.0, "0.3..=3 m")?;
        // Beyond the simulated D435's 10 m range the wall has no depth: a room with nothing
        // behind the back (the outline term then has no edge to find).
        check_range(
            "sim.wall_m",
            self.wall_m,
            self.distance_m + 0.3,
            30.0,
            "0.3 m beyond the back ..= 30 m",
        )?;
        check_range("sim.pitch_deg_s", self.pitch_deg_s, -10.0, 10.0, "-10..=10 deg/s")?;
        check_range("sim.yaw_deg_s", self.yaw_deg_s, -10.0, 10.0, "-10..=10 deg/s")?;
        if let Some(a) = self.sway_amplitude_deg {
            check_range("sim.sway_amplitude_deg", a, 0.5, 45.0, "0.5..=45 deg")?;
        }
        check_range("sim.twist_gain", self.twist_gain, 0.0, 2.0, "0..=2")?;
        check_range("sim.breathing_m", self.breathing_m, 0.0, 0.02, "0..=0.02 m")?;
        check_range("sim.breathing_hz", self.breathing_hz, 0.0, 1.0, "0..=1 Hz")?;
        check_range("sim.subpixel", self.subpixel as f64, 0.0, 1.0, "0..=1")?;
        check_range("sim.noise_factor", self.noise_factor as f64, 0.0, 20.0, "0..=20")?;
        check_range("sim.dropout", self.dropout as f64, 0.0, 0.5, "0..=0.5")?;
        check_range("sim.label_grow_px", self.label_grow_px as f64, -20.0, 20.0, "-20..=20 px")?;
        check_range("sim.label_blobs", self.label_blobs as f64, 0.0, 100.0, "0..=100")?;
        self.drop_object()?;
        self.camera_outage()?;
        if let Some(t) = self.robot_link_lost_at_s {
            check_range("sim.robot_link_lost_at_s", t, 0.0, 3600.0, "0..=3600 s")?;
        }
        let mut cfg = SimConfig {
            render,
            fps: self.fps,
            noise_seed: self.seed ^ 0x5EED,
            wall_m: self.wall_m,
            ..SimConfig::default()
        };
        cfg.render.noise.subpixel = self.subpixel;
        cfg.render.noise.extra_factor = self.noise_factor;
        cfg.render.noise.dropout = self.dropout;
        cfg.render.labels = LabelNoiseConfig {
            torso_grow_px: self.label_grow_px,
            blobs: self.label_blobs,
            ..LabelNoiseConfig::typical()
        };
        let b = &mut cfg.body;
        b.seed = self.seed;
        b.body_to_camera = match self.body_pose {
            None => Isometry3::translation(0.0, 0.0, self.distance_m),
            Some([x, y, z, r, p, w]) => {
                check_range("sim.body_pose.z", z, 0.3, 3.0, "0.3..=3 m in front of the camera")?;
                for (key, v) in [("sim.body_pose.x", x), ("sim.body_pose.y", y)] {
                    check_range(key, v, -1.0, 1.0, "-1..=1 m")?;
                }
                for (key, a) in [
                    ("sim.body_pose.roll_deg", r),
                    ("sim.body_pose.pitch_deg", p),
                    ("sim.body_pose.yaw_deg", w),
                ] {
                    check_range(key, a, -60.0, 60.0, "-60..=60 deg")?;
                }
                Isometry3::from_parts(
                    nalgebra::Translation3::new(x, y, z),
                    nalgebra::UnitQuaternion::from_euler_angles(
                        r.to_radians(),
                        p.to_radians(),
                        w.to_radians(),
                    ),
                )
            }
        };
        b.joint.twist_gain = self.twist_gain;
        b.breathing.amplitude_m = self.breathing_m;
        b.breathing.rate_hz = self.breathing_hz;
        let profile = |s: f64| match (s, self.sway_amplitude_deg) {
            (0.0, _) => MotionProfile::Still,
            (s, Some(a)) => MotionProfile::Triangle { amplitude_deg: a, speed_deg_s: s },
            (s, None) => MotionProfile::Constant { speed_deg_s: s },
        };
        b.motion = WaistMotion { pitch: profile(self.pitch_deg_s), yaw: profile(self.yaw_deg_s) };
        for &[t, pitch, yaw] in &self.sudden {
            check_range("sim.sudden[].time_s", t, 0.0, 3600.0, "0..=3600 s")?;
            check_range("sim.sudden[].pitch_deg", pitch, -20.0, 20.0, "-20..=20 deg")?;
            check_range("sim.sudden[].yaw_deg", yaw, -20.0, 20.0, "-20..=20 deg")?;
            b.sudden.push(SuddenMove { start_s: t, duration_s: 0.5, pitch_deg: pitch, yaw_deg: yaw });
        }
        let occluders = self.capsules.len() + self.spheres.len();
        if occluders > 8 {
            return Err(bad("sim.capsules", occluders as f64, "at most 8 capsules and spheres together"));
        }
        for c in &self.capsules {
            check_range("sim.capsules[].radius", c[6], 0.005, 0.3, "0.005..=0.3 m")?;
            if !c.iter().all(|v| v.is_finite()) {
                return Err(bad("sim.capsules[]", f64::NAN, "finite coordinates"));
            }
            let (a, b) = (rt_core::Point::new(c[0], c[1], c[2]), rt_core::Point::new(c[3], c[4], c[5]));
            let _ = cfg.occluders.push(Primitive::Capsule { a, b, radius: c[6], label: -1 });
        }
        for s in &self.spheres {
            check_range("sim.spheres[].radius", s[3], 0.005, 0.3, "0.005..=0.3 m")?;
            if !s.iter().all(|v| v.is_finite()) {
                return Err(bad("sim.spheres[]", f64::NAN, "finite coordinates"));
            }
            let centre = rt_core::Point::new(s[0], s[1], s[2]);
            let _ = cfg.occluders.push(Primitive::Sphere { centre, radius: s[3], label: -1 });
        }
        Ok(cfg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_camera_outage_out_of_range_names_its_key() {
        let s = |o: [f64; 2]| SimSection { camera_outage: Some(o), ..SimSection::default() };
        assert_eq!(SimSection::default().camera_outage(), Ok(None));
        let o = s([5.0, 2.0]).camera_outage().unwrap().unwrap();
        assert_eq!((o.at_s, o.for_s), (5.0, 2.0));
        let e = s([-1.0, 2.0]).to_config().unwrap_err().to_string();
        assert!(e.contains("sim.camera_outage.at_s"), "{e}");
        let e = s([1.0, f64::NAN]).to_config().unwrap_err().to_string();
        assert!(e.contains("sim.camera_outage.for_s"), "{e}");
    }
}
