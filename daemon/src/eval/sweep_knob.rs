//! The knobs of the robustness sweep: the `[sim]` settings a grid point may turn, their names
//! in the sweep file, units, and how a point's values go into a trial's config (the back's yaw
//! and roll into `body_pose`, whose angles name the camera's axes).

use crate::config::Config;

/// A `[sim]` setting the sweep turns. Each is applied on top of the trial's own config
/// ([`super::scenario::trial_config`]), so a knob the point does not set keeps what
/// `strokerd eval` gives it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Knob {
    /// `[sim] noise_factor`: factor on the D435's depth RMS.
    NoiseFactor,
    /// `[sim] dropout`: share of valid pixels with no depth.
    Dropout,
    /// `[sim] label_grow_px`: the segmenter's torso boundary grown (< 0: eroded), px.
    LabelGrowPx,
    /// `[sim] label_blobs`: stray blobs the segmenter labels as the back, per frame.
    LabelBlobs,
    /// `[sim] distance_m` (or `body_pose`'s z): camera to the back's centre, m.
    DistanceM,
    /// The person turned about the spine (vertical body axis), deg: `body_pose`'s rotation
    /// about the camera's y axis (the sim's `pitch_deg` slot, since it names camera axes).
    BodyYawDeg,
    /// The back leant sideways in view, deg: `body_pose`'s rotation about the camera's
    /// optical (z) axis (the sim's `yaw_deg` slot).
    BodyRollDeg,
    /// `[sim] twist_gain`: share of the waist's yaw the shoulders turn by beyond the hips.
    TwistGain,
    /// `[sim] breathing_m`: breathing amplitude, m.
    BreathingM,
    /// `[sim] breathing_hz`: breathing rate, Hz.
    BreathingHz,
    /// The seed of the point's run 0 (body shape, sensor and segmenter noise).
    Seed,
    /// `[sim] fps`: the D435's frame rate (30, 60 or 90).
    Fps,
}

impl Knob {
    /// Every knob, in the order the file documents them.
    pub const ALL: [Knob; 12] = [
        Knob::NoiseFactor,
        Knob::Dropout,
        Knob::LabelGrowPx,
        Knob::LabelBlobs,
        Knob::DistanceM,
        Knob::BodyYawDeg,
        Knob::BodyRollDeg,
        Knob::TwistGain,
        Knob::BreathingM,
        Knob::BreathingHz,
        Knob::Seed,
        Knob::Fps,
    ];

    /// The key as the sweep file spells it.
    pub fn name(self) -> &'static str {
        match self {
            Knob::NoiseFactor => "noise_factor",
            Knob::Dropout => "dropout",
            Knob::LabelGrowPx => "label_grow_px",
            Knob::LabelBlobs => "label_blobs",
            Knob::DistanceM => "distance_m",
            Knob::BodyYawDeg => "body_yaw_deg",
            Knob::BodyRollDeg => "body_roll_deg",
            Knob::TwistGain => "twist_gain",
            Knob::BreathingM => "breathing_m",
            Knob::BreathingHz => "breathing_hz",
            Knob::Seed => "seed",
            Knob::Fps => "fps",
        }
    }

    /// The knob a sweep key names.
    pub fn from_name(name: &str) -> Option<Knob> {
        Knob::ALL.into_iter().find(|k| k.name() == name)
    }

    /// The `[sim]` keys whose range errors are this knob's (to name the sweep's key).
    pub fn sim_keys(self) -> &'static [&'static str] {
        match self {
            Knob::NoiseFactor => &["sim.noise_factor"],
            Knob::Dropout => &["sim.dropout"],
            Knob::LabelGrowPx => &["sim.label_grow_px"],
            Knob::LabelBlobs => &["sim.label_blobs"],
            Knob::DistanceM => &["sim.distance_m", "sim.body_pose.z", "sim.wall_m"],
            Knob::BodyYawDeg => &["sim.body_pose.pitch_deg"],
            Knob::BodyRollDeg => &["sim.body_pose.yaw_deg"],
            Knob::TwistGain => &["sim.twist_gain"],
            Knob::BreathingM => &["sim.breathing_m"],
            Knob::BreathingHz => &["sim.breathing_hz"],
            Knob::Seed => &["sim.seed"],
            Knob::Fps => &["sim.fps"],
        }
    }

    /// Takes whole numbers only.
    pub fn whole(self) -> bool {
        matches!(self, Knob::LabelGrowPx | Knob::LabelBlobs | Knob::Seed)
    }

    /// The unit shown after a value ("" for none).
    pub fn unit(self) -> &'static str {
        match self {
            Knob::NoiseFactor => "×",
            Knob::Dropout | Knob::TwistGain | Knob::Seed => "",
            Knob::LabelGrowPx => " px",
            Knob::LabelBlobs => " blobs",
            Knob::DistanceM | Knob::BreathingM => " m",
            Knob::BodyYawDeg | Knob::BodyRollDeg => "°",
            Knob::BreathingHz => " Hz",
            Knob::Fps => " fps",
        }
    }
}

/// One knob set to one value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setting {
    /// The knob.
    pub knob: Knob,
    /// Its value (whole knobs hold an integer; a seed is kept exact in `seed`).
    pub value: f64,
    /// The seed, for [`Knob::Seed`] (0 otherwise).
    pub seed: u64,
}

impl Setting {
    /// "noise_factor = 2×", as the table shows it.
    pub fn describe(&self) -> String {
        format!("{} = {}", self.knob.name(), self.value_text())
    }

    /// The value with its unit, e.g. "0.7 m".
    pub fn value_text(&self) -> String {
        match self.knob {
            Knob::Seed => self.seed.to_string(),
            k => format!("{}{}", self.value, k.unit()),
        }
    }
}

/// Sets the knobs in `cfg.sim` (the seed knob acts through the specs' seeds instead).
pub fn apply_settings(settings: &[Setting], cfg: &mut Config) {
    let s = &mut cfg.sim;
    let (mut yaw, mut roll) = (None, None);
    for set in settings {
        let v = set.value;
        match set.knob {
            Knob::NoiseFactor => s.noise_factor = v as f32,
            Knob::Dropout => s.dropout = v as f32,
            Knob::LabelGrowPx => s.label_grow_px = v as i32,
            Knob::LabelBlobs => s.label_blobs = v as u32,
            Knob::DistanceM => match s.body_pose.as_mut() {
                Some(p) => p[2] = v,
                None => s.distance_m = v,
            },
            Knob::BodyYawDeg => yaw = Some(v),
            Knob::BodyRollDeg => roll = Some(v),
            Knob::TwistGain => s.twist_gain = v,
            Knob::BreathingM => s.breathing_m = v,
            Knob::BreathingHz => s.breathing_hz = v,
            Knob::Seed => {}
            Knob::Fps => s.fps = v,
        }
    }
    if yaw.is_some() || roll.is_some() {
        // Offsets on the config's own pose of the back, or on the default straight one.
        let mut p = s.body_pose.unwrap_or([0.0, 0.0, s.distance_m, 0.0, 0.0, 0.0]);
        p[4] += yaw.unwrap_or(0.0);
        p[5] += roll.unwrap_or(0.0);
        s.body_pose = Some(p);
    }
}
