//! Config errors in the file's own terms: the key as written in the TOML file, the value as
//! written there, and the allowed range.
//!
//! rt_core's stages name their keys by their own structure (`icp.max_correspondence_m`,
//! `segmented.segments`, `camera.depth_scale`), which is not how the file spells them
//! (`[tracker] max_correspondence_m`, `[tracker] segments`, `[mask] depth_scale`). rt_core keeps
//! its names (it has no file); the loader translates them here. The walking test
//! (daemon/tests/config_walk.rs) writes an out-of-range value into every numeric key of the
//! shipped configs and fails on any message that does not name the file's key, so a key added
//! to rt_core without a line here is caught the first time the file's key is walked.

use rt_core::Error;

/// rt_core's key → the file's key it is fed from (for keys whose names differ).
pub const FILE_KEYS: &[(&str, &str)] = &[
    ("camera.depth_scale", "mask.depth_scale"),
    ("icp.delta_rotation_rad", "tracker.delta_rotation_rad"),
    ("icp.delta_translation_m", "tracker.delta_translation_m"),
    ("icp.index_cell_m", "tracker.index_cell_m"),
    ("icp.index_max_candidates", "tracker.index_max_candidates"),
    ("icp.kernel_scale_m", "tracker.kernel_scale_m"),
    ("icp.max_correspondence_m", "tracker.max_correspondence_m"),
    ("icp.max_iterations", "tracker.max_iterations"),
    ("icp.max_points", "tracker.max_points"),
    ("icp.min_correspondences", "tracker.min_correspondences"),
    ("icp.motion_prior_m_s", "tracker.motion_prior_m_s"),
    ("icp.relative_fitness", "tracker.relative_fitness"),
    ("icp.relative_rmse", "tracker.relative_rmse"),
    ("ik.ball_in_hand", "robot.ball_in_hand"),
    ("ik.weights", "robot.ik_weights"),
    ("model.bpa.radii", "model.bpa.radii_voxels"),
    ("segmented.bend_smoothing", "tracker.segment_bend_smoothing"),
    ("segmented.iterations", "tracker.segment_iterations"),
    ("segmented.max_points", "tracker.max_points"),
    ("segmented.outline_weight", "tracker.segment_outline_weight"),
    ("segmented.photo_max_points", "tracker.segment_photo_max_points"),
    ("segmented.photo_min_gradient", "tracker.segment_photo_min_gradient"),
    ("segmented.photo_weight", "tracker.segment_photo_weight"),
    ("segmented.segments", "tracker.segments"),
    ("segmented.smoothness", "tracker.segment_smoothness"),
    ("segmented.spatial_smoothing", "tracker.segment_spatial_smoothing"),
    ("segmented.spine_depth_m", "tracker.segment_spine_depth_m"),
    ("segmented.spine_tie", "tracker.segment_spine_tie"),
    ("segmented.threshold_m", "tracker.max_correspondence_m"),
    ("tracker.visibility_threshold_m", "tracker.max_correspondence_m"),
];

/// The file's key for rt_core's `key` (the key itself when the names agree).
pub fn file_key(key: &'static str) -> &'static str {
    FILE_KEYS.iter().find(|(internal, _)| *internal == key).map_or(key, |(_, file)| file)
}

/// A file key (`tracker.index_cell_m`) as a person finds it in the file: `[tracker]
/// index_cell_m`, the section's header and the key under it.
pub fn as_written(file_key: &str) -> String {
    match file_key.rsplit_once('.') {
        Some((section, key)) => format!("[{section}] {key}"),
        None => file_key.to_string(),
    }
}

/// `e` with its key translated to the file's.
pub fn in_file_terms(e: Error) -> Error {
    match e {
        Error::InvalidConfig { key, value, allowed } => {
            Error::InvalidConfig { key: file_key(key), value, allowed }
        }
        other => other,
    }
}

/// The value of `key` (dotted, possibly with a `[i] (name)` suffix) as written in `file`, as
/// TOML text: a string quoted, an array element by its index when the key names one.
pub fn written_value(file: &toml::Table, key: &str) -> Option<String> {
    written_value_of(file, key, f64::NAN)
}

/// [`written_value`], pointing at the element of an array key that holds `value` (the one
/// rt_core refused, when its key names the array but not the element): `[1, -1] ([1] = -1)`.
pub fn written_value_of(file: &toml::Table, key: &str, value: f64) -> Option<String> {
    let (path, index) = match key.split_once('[') {
        Some((p, rest)) => (p, rest.split(']').next().and_then(|i| i.parse::<usize>().ok())),
        None => (key.split(' ').next().unwrap_or(key), None),
    };
    let mut parts = path.split('.');
    let mut v = file.get(parts.next()?)?;
    for p in parts {
        match v {
            // An array element named by its meaning (`sim.body_pose.z`): the array as written.
            toml::Value::Array(_) => break,
            _ => v = v.as_table()?.get(p)?,
        }
    }
    match (v, index) {
        (toml::Value::Array(a), Some(i)) => a.get(i).map(toml_text),
        (toml::Value::Array(a), None) if !value.is_nan() => {
            let num = |e: &toml::Value| e.as_float().or_else(|| e.as_integer().map(|i| i as f64));
            let hit = a.iter().position(|e| num(e) == Some(value));
            Some(match hit {
                Some(i) => format!("{} ([{i}] = {})", toml_text(v), toml_text(&a[i])),
                None => toml_text(v),
            })
        }
        (v, _) => Some(toml_text(v)),
    }
}

/// The text of a number or boolean `key` (dotted, without index) as it stands in `text`: its
/// spelling kept (`0o777`, `1e-300`), which the parsed value loses. None for anything else
/// (strings, arrays, inline tables), which [`written_value`] renders instead.
pub fn raw_scalar(text: &str, key: &str) -> Option<String> {
    let (section, name) = key.rsplit_once('.').unwrap_or(("", key));
    let mut current = String::new();
    for line in text.lines() {
        let l = line.trim();
        if l.starts_with('[') {
            current = l.trim_matches(|c| c == '[' || c == ']').trim().to_string();
            continue;
        }
        if current != section {
            continue;
        }
        let Some((k, rest)) = l.split_once('=') else { continue };
        if k.trim() != name {
            continue;
        }
        let v = rest.split('#').next().unwrap_or("").trim();
        let scalar = !v.is_empty() && !v.starts_with(['"', '\'', '[', '{']);
        return scalar.then(|| v.to_string());
    }
    None
}

/// A value the way a person writes it in TOML: floats in their shortest form (`1e300`, not its
/// 301 digits), `nan` and `inf` as TOML spells them.
fn toml_text(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(f) if f.is_nan() => "nan".into(),
        toml::Value::Float(f) if f.is_infinite() => if *f > 0.0 { "inf" } else { "-inf" }.into(),
        toml::Value::Float(f) => format!("{f:?}"),
        toml::Value::Array(a) => format!("[{}]", a.iter().map(toml_text).collect::<Vec<_>>().join(", ")),
        other => other.to_string(),
    }
}

/// Where a TOML parse error is, in the file's terms: `[section] key` of the line it points at
/// (the key of the entry it lies in, for a multi-line array), or None at the top level.
pub fn entry_at(text: &str, offset: usize) -> Option<String> {
    let before = text.get(..offset.min(text.len()))?;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let line_end = text[line_start..].find('\n').map_or(text.len(), |i| line_start + i);
    let lines = text[..line_end].lines().rev();
    let mut key = None;
    for line in lines {
        let l = line.trim();
        if l.starts_with('#') || l.is_empty() {
            continue;
        }
        if l.starts_with('[') {
            let section = l.trim_start_matches('[').split(']').next().unwrap_or("").trim();
            return Some(match key {
                Some(k) => format!("[{section}] {k}"),
                None => format!("[{section}]"),
            });
        }
        if key.is_none()
            && let Some((k, _)) = l.split_once('=')
        {
            key = Some(k.trim().to_string());
        }
    }
    key
}

/// The allowed range of a Rust integer type toml names in "expected u32", for a value that does
/// not fit it (negative, too large, or not an integer): the key's own range is checked once it
/// fits.
pub fn integer_range(message: &str) -> Option<&'static str> {
    let t = message.rsplit("expected ").next()?.trim();
    Some(match t.split_whitespace().next()? {
        "u8" => "a whole number 0..=255",
        "u16" => "a whole number 0..=65535",
        "u32" => "a whole number 0..=4294967295",
        "u64" | "usize" => "a whole number 0..=18446744073709551615",
        "i32" => "a whole number -2147483648..=2147483647",
        "i64" => "a whole number -9223372036854775808..=9223372036854775807",
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn internal_keys_become_the_files() {
        assert_eq!(file_key("camera.depth_scale"), "mask.depth_scale");
        assert_eq!(file_key("ik.weights"), "robot.ik_weights");
        assert_eq!(file_key("interlock.fitness_min"), "interlock.fitness_min");
        assert_eq!(as_written(file_key("icp.index_cell_m")), "[tracker] index_cell_m");
        assert_eq!(as_written("model.bpa.radii_voxels"), "[model.bpa] radii_voxels");
        for (internal, file) in FILE_KEYS {
            assert_ne!(internal, file, "only keys whose names differ are listed");
            assert!(!FILE_KEYS.iter().any(|(i, _)| i == file), "{file} would be translated again");
        }
    }

    #[test]
    fn values_are_found_as_written() {
        let t: toml::Table = toml::from_str("[a]\nx = 1e300\ns = \"::\"\n[a.b]\nv = [1, -2.5]\n").unwrap();
        assert_eq!(written_value(&t, "a.x").as_deref(), Some("1e300"));
        assert_eq!(written_value(&t, "a.s").as_deref(), Some("\"::\""));
        assert_eq!(written_value(&t, "a.b.v[1] (odom_y)").as_deref(), Some("-2.5"));
        assert_eq!(written_value(&t, "a.b.v").as_deref(), Some("[1, -2.5]"));
        assert_eq!(written_value(&t, "a.missing"), None);
        assert_eq!(written_value(&t, "a.b.v.y").as_deref(), Some("[1, -2.5]"));
        assert_eq!(written_value_of(&t, "a.b.v", -2.5).as_deref(), Some("[1, -2.5] ([1] = -2.5)"));
        let t: toml::Table = toml::from_str("x = nan\ny = -inf\nz = [0.5, nan]\n").unwrap();
        assert_eq!(written_value(&t, "x").as_deref(), Some("nan"));
        assert_eq!(written_value(&t, "y").as_deref(), Some("-inf"));
        assert_eq!(written_value(&t, "z").as_deref(), Some("[0.5, nan]"));
    }

    #[test]
    fn scalars_keep_their_spelling() {
        let text = "[telemetry]\nsocket_mode = 0o777 # x\n[motion]\njerk = [1e-300]\n[a.b]\nc = 1e300\n";
        assert_eq!(raw_scalar(text, "telemetry.socket_mode").as_deref(), Some("0o777"));
        assert_eq!(raw_scalar(text, "a.b.c").as_deref(), Some("1e300"));
        assert_eq!(raw_scalar(text, "motion.jerk"), None);
        assert_eq!(raw_scalar(text, "telemetry.max_clients"), None);
    }

    #[test]
    fn parse_errors_are_placed_in_their_section() {
        let text = "[model]\nvoxel_size_m = 0.005\n\n[model.normals]\n# c\nk = -1\n";
        let at = text.find("-1").unwrap();
        assert_eq!(entry_at(text, at).as_deref(), Some("[model.normals] k"));
        let text = "[motion]\njerk = [\n  1.0,\n  -1,\n]\n";
        assert_eq!(entry_at(text, text.find("-1").unwrap()).as_deref(), Some("[motion] jerk"));
        assert_eq!(
            integer_range("invalid value: integer `-1`, expected u32"),
            Some("a whole number 0..=4294967295")
        );
    }
}
