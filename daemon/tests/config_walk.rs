//! Every numeric key of the shipped configs, walked: an out-of-range value written into a copy
//! of the file is refused by the loader `strokerd check-config` uses (`Config::load`), and the
//! message names the key as the file spells it, shows the value and says the allowed range.
//!
//! Keys and values are enumerated from the files themselves (every table, every array element,
//! and the examples the files leave commented out), so a key added to config/strokerd.toml is
//! walked without touching this test; `every_key_of_the_code_is_in_the_shipped_file` makes sure
//! a key added to the code is added to the file.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use strokerd::config::{Config, ConfigError, FileConfig};

/// The shipped configs (the sweep's matrix, config/sweep.toml, is no daemon config: its own
/// loader and tests, daemon/tests/sweep.rs, check it).
fn shipped() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .filter(|p| !p.ends_with("sweep.toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 2, "config/*.toml: {files:?}");
    files
}

/// One injected value: how it was chosen, and the TOML value.
#[derive(Debug, Clone)]
struct Case {
    kind: &'static str,
    value: toml::Value,
}

/// Out-of-range candidates for a leaf written as `v`: negative, zero and huge for every number,
/// NaN where the type allows it (a float).
fn cases(v: &toml::Value) -> Vec<Case> {
    match v {
        toml::Value::Float(_) => vec![
            Case { kind: "negative", value: toml::Value::Float(-1.0) },
            Case { kind: "zero", value: toml::Value::Float(0.0) },
            Case { kind: "huge", value: toml::Value::Float(1e300) },
            Case { kind: "nan", value: toml::Value::Float(f64::NAN) },
        ],
        toml::Value::Integer(_) => vec![
            Case { kind: "negative", value: toml::Value::Integer(-1) },
            Case { kind: "zero", value: toml::Value::Integer(0) },
            Case { kind: "huge", value: toml::Value::Integer(i64::MAX) },
        ],
        _ => Vec::new(),
    }
}

/// A numeric leaf: the table path, the key, and the array indices inside its value.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
struct Leaf {
    section: Vec<String>,
    key: String,
    index: Vec<usize>,
}

impl Leaf {
    /// `section.key[i]`, the way the allow-list and the report name it.
    fn name(&self) -> String {
        let mut s = format!("{}.{}", self.section.join("."), self.key);
        for i in &self.index {
            s += &format!("[{i}]");
        }
        s
    }

    fn get_mut<'a>(&self, t: &'a mut toml::Table) -> &'a mut toml::Value {
        let mut table = t;
        for s in &self.section {
            table = table.get_mut(s).unwrap().as_table_mut().unwrap();
        }
        let mut v = table.get_mut(&self.key).unwrap();
        for &i in &self.index {
            v = &mut v.as_array_mut().unwrap()[i];
        }
        v
    }
}

fn leaves(t: &toml::Table, section: &[String], out: &mut Vec<(Leaf, toml::Value)>) {
    for (k, v) in t {
        match v {
            toml::Value::Table(sub) => {
                let mut s = section.to_vec();
                s.push(k.clone());
                leaves(sub, &s, out);
            }
            _ => values(v, &Leaf { section: section.to_vec(), key: k.clone(), index: vec![] }, out),
        }
    }
}

fn values(v: &toml::Value, at: &Leaf, out: &mut Vec<(Leaf, toml::Value)>) {
    match v {
        toml::Value::Array(a) => {
            for (i, e) in a.iter().enumerate() {
                let mut l = at.clone();
                l.index.push(i);
                values(e, &l, out);
            }
        }
        toml::Value::Integer(_) | toml::Value::Float(_) => out.push((at.clone(), v.clone())),
        _ => {}
    }
}

/// The file's table with the examples it leaves commented out (`# key = value` under a section,
/// for a key the section does not set) put in, as long as the file still loads with them.
fn with_examples(text: &str) -> (toml::Table, Vec<String>) {
    let mut table: toml::Table = toml::from_str(text).unwrap();
    let mut section: Vec<String> = Vec::new();
    let mut added = Vec::new();
    let mut candidates = Vec::new();
    for line in text.lines() {
        let l = line.trim();
        if l.starts_with('[') {
            section = l.trim_matches(|c| c == '[' || c == ']').split('.').map(str::to_string).collect();
        } else if let Some(body) = l.strip_prefix("# ")
            && let Ok(entry) = toml::from_str::<toml::Table>(body)
            && entry.len() == 1
            && !section.is_empty()
        {
            candidates.push((section.clone(), entry));
        }
    }
    // Together first (start and goal only go together), then one by one.
    for together in [true, false] {
        for (section, entry) in &candidates {
            let (k, v) = entry.iter().next().unwrap();
            let mut t = table.clone();
            let mut s = &mut t;
            for p in section {
                s = s
                    .entry(p.clone())
                    .or_insert(toml::Value::Table(Default::default()))
                    .as_table_mut()
                    .unwrap();
            }
            if s.contains_key(k) {
                continue;
            }
            s.insert(k.clone(), v.clone());
            if together || Config::from_toml(&toml::to_string(&t).unwrap(), "t").is_ok() {
                table = t;
                added.push(format!("{}.{k}", section.join(".")));
            }
        }
        if Config::from_toml(&toml::to_string(&table).unwrap(), "t").is_ok() {
            break;
        }
        table = toml::from_str(text).unwrap();
        added.clear();
    }
    (table, added)
}

/// Values that are inside their key's range (the walk writes them blind), with why: every other
/// case must be refused. A key without an index covers all its elements.
const IN_RANGE: &[(&str, &[&str], &str)] = &[
    ("mask.labels", &["zero"], "part id 0 (left_face) is a part id"),
    ("mask.roi[0]", &["zero"], "the ROI may start at column 0"),
    ("mask.roi[1]", &["zero"], "the ROI may start at row 0"),
    ("mask.min_depth_m", &["zero"], "0..max_depth_m: 0 keeps every depth the camera gives"),
    ("mask.external_tolerance_s", &["zero"], "0..=1 s: only a mask of the frame's own time"),
    ("mask.external_wait_s", &["zero"], "0..=2 s: a frame never waits (untracked, then stale)"),
    ("model.normals.max_flatness", &["zero"], "0..=1: 0 flags every point as not flat"),
    ("model.path.smoothing_half_window", &["zero"], "0 = no smoothing"),
    ("model.path.smoothing_iterations", &["zero"], "0 = no smoothing"),
    ("model.stroke.start_fraction", &["zero"], "0..=0.49: S at the top of the back"),
    ("model.stroke.goal_fraction", &["zero"], "0..=0.49: G at the bottom of the back"),
    ("model.stroke.start[0]", &["negative", "zero"], "camera-frame x, -2..=2 m"),
    ("model.stroke.start[1]", &["negative", "zero"], "camera-frame y, -2..=2 m"),
    ("model.stroke.goal[0]", &["negative", "zero"], "camera-frame x, -2..=2 m"),
    ("model.stroke.goal[1]", &["negative", "zero"], "camera-frame y, -2..=2 m"),
    ("model.contact.press_depth_m", &["zero"], "touching without pressing"),
    ("tracker.relative_fitness", &["zero"], "0 = run to the other criteria or the cap"),
    ("tracker.relative_rmse", &["zero"], "0 = run to the other criteria or the cap"),
    ("tracker.delta_rotation_rad", &["zero"], "0 = run to the other criteria or the cap"),
    ("tracker.delta_translation_m", &["zero"], "0 = run to the other criteria or the cap"),
    ("tracker.self_filter_margin_px", &["zero"], "0 = off (the paper's method)"),
    ("interlock.pose_noise_sigmas", &["zero"], "0 = the angular limit alone"),
    ("tracker.visibility_window_px", &["zero"], "0..=5: a 1x1 window"),
    ("tracker.visibility_min_share", &["zero"], "0..=1: no floor"),
    ("tracker.model_support_margin_px", &["zero"], "0..=30: the model frame's own mask"),
    ("tracker.segment_smoothness", &["zero"], "0 = bands untied (measured best)"),
    ("tracker.segment_outline_weight", &["zero"], "0 = off"),
    ("tracker.segment_spine_tie", &["zero"], "0 = off"),
    ("tracker.segment_spatial_smoothing", &["zero"], "0 = off"),
    ("tracker.segment_photo_weight", &["zero"], "0 = off"),
    ("tracker.segment_photo_min_gradient", &["zero"], "0..=1: every textured point"),
    ("control.release_max_m", &["zero"], "0 = hold, never release"),
    ("control.trip_exit_s", &["zero"], "0 = wait for the operator's re-arm"),
    ("tracker.motion_prior_deg_s", &["zero"], "0 = no motion prior"),
    ("tracker.motion_prior_m_s", &["zero"], "0 = no motion prior"),
    ("control.release_clearance_m", &["zero"], "0 = stop as soon as the force is at the limit"),
    ("interlock.deadline_overrun_budget", &["zero"], "no miss allowed: stricter"),
    ("interlock.unconverged_step_m", &["zero"], "every capped frame counts: stricter"),
    ("interlock.front_share_max", &["zero"], "any point in front of the back stops: stricter"),
    ("stroke.ramp_s", &["zero"], "0..=5: full speed from the first cycle"),
    ("sim.seed", &["zero", "huge"], "any u64 seeds the simulated body"),
    ("sim.pitch_deg_s", &["negative", "zero"], "a waist speed, either way or still"),
    ("sim.yaw_deg_s", &["negative", "zero"], "a waist speed, either way or still"),
    ("sim.twist_gain", &["zero"], "0 = the back turns rigidly"),
    ("sim.breathing_m", &["zero"], "0 = no breathing"),
    ("sim.breathing_hz", &["zero"], "0 = no breathing"),
    ("sim.subpixel", &["zero"], "0 = noiseless depth"),
    ("sim.noise_factor", &["zero"], "0 = noiseless depth"),
    ("sim.dropout", &["zero"], "0 = no dropouts"),
    ("sim.label_grow_px", &["negative", "zero"], "< 0 erodes the labels"),
    ("sim.label_blobs", &["zero"], "no stray blobs"),
    ("sim.body_pose[0]", &["negative", "zero"], "camera-frame x, -1..=1 m"),
    ("sim.body_pose[1]", &["negative", "zero"], "camera-frame y, -1..=1 m"),
    ("sim.body_pose[3]", &["negative", "zero"], "roll, -60..=60 deg"),
    ("sim.body_pose[4]", &["negative", "zero"], "pitch, -60..=60 deg"),
    ("sim.body_pose[5]", &["negative", "zero"], "yaw, -60..=60 deg"),
    ("sim.drop_object[0]", &["zero"], "dropped at the start"),
    ("sim.drop_object[1]", &["zero"], "for no time"),
    ("sim.drop_object[2]", &["negative", "zero"], "camera-frame x, -2..=2 m"),
    ("sim.drop_object[3]", &["negative", "zero"], "camera-frame y, -2..=2 m"),
    ("sim.drop_object[6]", &["negative", "zero"], "label -1 (not a person) or part 0"),
    ("sim.robot_link_lost_at_s", &["zero"], "the link fails from the start"),
    ("robot.home[0]", &["negative", "zero"], "odom_x, -2..=2 m"),
    ("robot.home[1]", &["negative", "zero"], "odom_y, -2..=2 m"),
    ("robot.home[2]", &["negative", "zero"], "odom_t, -pi..=pi"),
    ("robot.home[4]", &["negative"], "arm_flex, -2.615..=-0.005 rad"),
    ("robot.home[5]", &["negative", "zero"], "arm_roll, -2.085..=3.835 rad"),
    ("robot.home[6]", &["negative", "zero"], "wrist_flex, -1.915..=1.215 rad"),
    ("robot.home[7]", &["negative", "zero"], "wrist_roll, -1.915..=3.665 rad"),
    ("robot.head_pan_rad", &["negative", "zero"], "-3.84..=1.75 rad"),
    ("robot.head_tilt_rad", &["negative", "zero"], "-1.57..=0.52 rad"),
    ("robot.camera_mount_xyz", &["zero"], "-0.5..=0.5 m"),
    ("robot.camera_mount_rpy", &["negative", "zero"], "-7..=7 rad"),
    ("robot.ball_in_hand", &["zero"], "-0.5..=0.5 m"),
    ("robot.ik_posture_gain", &["zero"], "0 = free to drift"),
    ("robot.rate_error_gain", &["zero"], "0..=50"),
    ("robot.rate_posture_gain", &["zero"], "0..=50"),
    ("robot.rate_accel_horizon_s", &["zero"], "0 = off"),
    ("robot.workspace_min[0]", &["negative", "zero"], "-2..=2 m"),
    ("robot.workspace_min[1]", &["negative", "zero"], "-2..=2 m"),
    ("robot.workspace_min[2]", &["zero"], "the floor"),
    ("robot.workspace_max[1]", &["zero"], "above workspace_min[1] = -0.6"),
    ("rt.control_cpu", &["zero"], "CPU 0"),
    ("rt.tracker_cpu", &["zero"], "CPU 0"),
    ("rt.capture_cpu", &["zero"], "CPU 0"),
    ("telemetry.socket_mode", &["zero"], "within 0o666: fails closed (only root may connect)"),
];

/// Whether `leaf` = `kind` is listed in [`IN_RANGE`].
fn listed_in_range(leaf: &Leaf, kind: &str) -> bool {
    let name = leaf.name();
    let bare = format!("{}.{}", leaf.section.join("."), leaf.key);
    IN_RANGE.iter().any(|(k, kinds, _)| (*k == name || *k == bare) && kinds.contains(&kind))
}

#[test]
fn every_numeric_key_of_the_shipped_configs_refuses_out_of_range_values_in_the_files_terms() {
    let dir = std::env::temp_dir().join(format!("strokerd-config-walk-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let copy = dir.join("walk.toml");
    let (mut keys, mut checked, mut refused, mut in_range) = (BTreeSet::new(), 0, 0, Vec::new());
    let mut failures = Vec::new();
    for file in shipped() {
        let text = std::fs::read_to_string(&file).unwrap();
        let (base, examples) = with_examples(&text);
        println!("{}: commented examples walked too: {examples:?}", file.display());
        let mut found = Vec::new();
        leaves(&base, &[], &mut found);
        for (leaf, written) in found {
            keys.insert(format!("{}:{}", file.display(), leaf.name()));
            for case in cases(&written) {
                checked += 1;
                let mut t = base.clone();
                *leaf.get_mut(&mut t) = case.value.clone();
                std::fs::write(&copy, toml::to_string(&t).unwrap()).unwrap();
                let name = format!("{}:{}", leaf.name(), case.kind);
                match Config::load(&copy) {
                    Ok(_) => {
                        if listed_in_range(&leaf, case.kind) {
                            in_range.push(name);
                        } else {
                            failures.push(format!("{}: {name} = {} accepted", file.display(), case.value));
                        }
                    }
                    Err(e) => {
                        refused += 1;
                        if let Some(why) = badly_worded(&e, &leaf, &case) {
                            failures.push(format!("{}: {name}: {why}: {e}", file.display()));
                        }
                    }
                }
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    println!(
        "walked {} numeric keys (array elements counted one by one) of the shipped configs: {checked} \
         values checked, {refused} refused in the file's terms, {} in range: {in_range:?}",
        keys.len(),
        in_range.len()
    );
    assert!(failures.is_empty(), "{} of {checked} cases wrong:\n{}", failures.len(), failures.join("\n"));
    // Every in-range entry was met: the list holds no stale exemption that could hide a key.
    for (key, kinds, why) in IN_RANGE {
        for kind in *kinds {
            let met = in_range.iter().any(|n: &String| {
                let (name, k) = n.rsplit_once(':').unwrap();
                k == *kind && (name == *key || name.split('[').next() == Some(key))
            });
            assert!(met, "{key}:{kind} ({why}) listed in range but never walked");
        }
    }
    assert!(keys.len() > 150 && checked > 500, "the walk found the keys: {} / {checked}", keys.len());
}

/// Why `e` is not an acceptable refusal of `case` at `leaf`, if it is not.
fn badly_worded(e: &ConfigError, leaf: &Leaf, case: &Case) -> Option<String> {
    let msg = e.to_string();
    let dotted = format!("{}.{}", leaf.section.join("."), leaf.key);
    let bracketed = format!("[{}] {}", leaf.section.join("."), leaf.key);
    if !msg.contains(&dotted) && !msg.contains(&bracketed) {
        return Some(format!("does not name {dotted} or {bracketed}"));
    }
    let want = match case.value {
        toml::Value::Float(f) => f,
        toml::Value::Integer(i) => i as f64,
        _ => unreachable!(),
    };
    // The value as the message shows it: after "key = " of an out-of-range error, anywhere in a
    // TOML type error (which quotes the line).
    let value_text = match e {
        ConfigError::Invalid { source: rt_core::Error::InvalidConfig { key, .. }, .. } => {
            let after = msg.split_once(&format!("{key} = ")).map_or("", |(_, r)| r);
            after.split(": ").next().unwrap_or("").to_string()
        }
        _ => msg.clone(),
    };
    let shown = value_text
        .split(|c: char| !(c.is_ascii_alphanumeric() || c == '.' || c == '-' || c == '+'))
        .filter_map(|t| t.trim_end_matches('.').parse::<f64>().ok())
        .any(|v| {
            v == want || (v.is_nan() && want.is_nan()) || (want.abs() > 1e18 && (v / want - 1.0).abs() < 1e-9)
        });
    if !shown {
        return Some(format!("does not show the value {}", case.value));
    }
    let range_words =
        ["..=", "..", "at most", "at least", "> 0", "<=", " or ", "greater than", "above", "within"];
    if !range_words.iter().any(|w| msg.contains(w)) {
        return Some("does not say the allowed range".into());
    }
    if let ConfigError::Invalid { source: rt_core::Error::InvalidConfig { key, .. }, .. } = e {
        for (internal, _) in strokerd::config_keys::FILE_KEYS {
            if key == internal || msg.contains(&format!(" {internal} ")) {
                return Some(format!("names rt_core's internal key {internal}"));
            }
        }
    }
    None
}

/// Every key of the code's sections (their defaults, serialized) is set or shown commented in
/// config/strokerd.toml, so that the walk above reaches it.
#[test]
fn every_key_of_the_code_is_in_the_shipped_file() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/strokerd.toml");
    let text = std::fs::read_to_string(path).unwrap();
    let (shipped, _) = with_examples(&text);
    let defaults = toml::Table::try_from(FileConfig::default()).unwrap();
    let mut missing = Vec::new();
    fn keys(t: &toml::Table, prefix: &str, out: &mut BTreeSet<String>) {
        for (k, v) in t {
            let name = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
            match v {
                toml::Value::Table(sub) => keys(sub, &name, out),
                _ => {
                    out.insert(name);
                }
            }
        }
    }
    let (mut code, mut file) = (BTreeSet::new(), BTreeSet::new());
    keys(&defaults, "", &mut code);
    keys(&shipped, "", &mut file);
    for k in &code {
        if !file.contains(k) {
            missing.push(k.clone());
        }
    }
    println!("{} keys in the code, {} in config/strokerd.toml (with its examples)", code.len(), file.len());
    assert!(missing.is_empty(), "keys of the code not in config/strokerd.toml: {missing:?}");
    assert!(code.len() > 100, "{}", code.len());
}
