//! The hard ceilings on safety-relevant keys, and the `[ros1] bind_ip` check, through the loader
//! `strokerd check-config` uses (`Config::load` on a file), whatever backend the file chooses.
//!
//! Every ceiling is tested at the ceiling (accepted) and just beyond it (refused, naming the key
//! as the file spells it), with the dangerous values of issue 24 among the refused ones.

use std::path::PathBuf;
use std::process::Command;
use strokerd::config::{Config, ConfigError};
use strokerd::control::config::{RELEASE_MAX_CEILING_M, TIMEOUT_CEILING_S};
use strokerd::interlock_ceilings as ceil;
use strokerd::motion::limits::{ACCELERATION_CEILING, HARDWARE_VELOCITY, JERK_CEILING, JointLimits};

/// Writes `text` to a temp file and loads it as `check-config` does.
fn load(text: &str) -> Result<Config, ConfigError> {
    let dir = std::env::temp_dir().join(format!("strokerd-ceilings-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("c{}.toml", COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed)));
    std::fs::write(&path, text).unwrap();
    let r = Config::load(&path);
    let _ = std::fs::remove_file(&path);
    r
}

static COUNTER: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// `[section]\nkey = value` is refused and the message names `section.key` and shows `value`.
#[track_caller]
fn refused(section: &str, key: &str, value: &str) -> String {
    let text = format!("[{section}]\n{key} = {value}\n");
    match load(&text) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.contains(&format!("{section}.{key}")), "{text}: names the key: {msg}");
            assert!(msg.contains(value), "{text}: shows the value: {msg}");
            msg
        }
    }
}

#[track_caller]
fn accepted(section: &str, key: &str, value: &str) -> Config {
    let text = format!("[{section}]\n{key} = {value}\n");
    load(&text).unwrap_or_else(|e| panic!("{text}: {e}"))
}

/// A float a hair beyond `x` (relative 1e-9), written so that it parses back to itself.
fn beyond(x: f64, up: bool) -> String {
    let d = x.abs().max(1.0) * 1e-9;
    format!("{:?}", if up { x + d } else { x - d })
}

#[test]
fn the_shipped_configs_load_and_the_defaults_are_inside_the_ceilings() {
    for f in ["strokerd.toml", "sim.toml"] {
        let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config").join(f);
        Config::load(&p).unwrap_or_else(|e| panic!("{f}: {e}"));
    }
    let c = Config::defaults();
    let i = &c.interlock;
    assert!(i.fitness_min >= ceil::FITNESS_MIN_FLOOR);
    assert!(i.rmse_max_m <= ceil::RMSE_MAX_CEILING_M);
    assert!(i.stale_max_s <= ceil::STALE_MAX_CEILING_S);
    assert!(i.max_speed_m_s <= ceil::MAX_SPEED_CEILING_M_S);
    assert!(i.max_angular_speed_deg_s <= ceil::MAX_ANGULAR_SPEED_CEILING_DEG_S);
    assert!(i.contact_force_max_n <= ceil::CONTACT_FORCE_CEILING_N);
    assert!(i.front_share_max <= ceil::FRONT_SHARE_CEILING);
    assert!(c.control.control.camera_timeout_s <= TIMEOUT_CEILING_S);
    assert!(c.control.joint_state_timeout_s <= TIMEOUT_CEILING_S);
    let d = JointLimits::default();
    for k in 0..8 {
        assert!(d.velocity[k] <= HARDWARE_VELOCITY[k], "joint {k}");
        assert!(d.acceleration[k] <= ACCELERATION_CEILING[k], "joint {k}");
        assert!(d.jerk[k] <= JERK_CEILING[k] && d.jerk[k] >= d.acceleration[k], "joint {k}");
    }
    assert_eq!(c.telemetry.socket_mode & !0o666, 0);
}

#[test]
fn interlock_ceilings_refuse_the_dangerous_values_and_take_the_ceiling_itself() {
    // The values of issue 24, refused.
    refused("interlock", "fitness_min", "0");
    refused("interlock", "stale_max_s", "2");
    refused("interlock", "contact_force_max_n", "150");
    let msg = refused("interlock", "max_speed_m_s", "5");
    assert!(msg.contains("0.01..=1 m/s"), "says the range: {msg}");
    // Each ceiling: the limit itself accepted, a hair beyond refused.
    for (key, limit, up) in [
        ("fitness_min", ceil::FITNESS_MIN_FLOOR, false),
        ("rmse_max_m", ceil::RMSE_MAX_CEILING_M, true),
        ("stale_max_s", ceil::STALE_MAX_CEILING_S, true),
        ("max_speed_m_s", ceil::MAX_SPEED_CEILING_M_S, true),
        ("max_angular_speed_deg_s", ceil::MAX_ANGULAR_SPEED_CEILING_DEG_S, true),
        ("contact_force_max_n", ceil::CONTACT_FORCE_CEILING_N, true),
        ("unconverged_step_m", ceil::UNCONVERGED_STEP_CEILING_M, true),
        ("front_share_max", ceil::FRONT_SHARE_CEILING, true),
    ] {
        accepted("interlock", key, &format!("{limit:?}"));
        refused("interlock", key, &beyond(limit, up));
        refused("interlock", key, "nan");
    }
    accepted("interlock", "rearm_healthy_cycles", "10");
    refused("interlock", "rearm_healthy_cycles", "9");
    accepted("interlock", "max_unconverged_frames", "10");
    refused("interlock", "max_unconverged_frames", "11");
    let c = load("[interlock]\ndeadline_window = 100\ndeadline_overrun_budget = 10\n").unwrap();
    assert_eq!(c.interlock.deadline_overrun_budget, 10);
    let e = load("[interlock]\ndeadline_window = 100\ndeadline_overrun_budget = 11\n").unwrap_err();
    assert!(e.to_string().contains("interlock.deadline_overrun_budget = 11"), "{e}");
}

#[test]
fn timeouts_are_bounded_by_what_a_person_may_be_exposed_to() {
    refused("control", "camera_timeout_s", "5");
    refused("control", "camera_timeout_s", &beyond(TIMEOUT_CEILING_S, true));
    accepted("control", "camera_timeout_s", &format!("{TIMEOUT_CEILING_S:?}"));
    refused("robot", "joint_state_timeout_s", "2");
    refused("robot", "joint_state_timeout_s", &beyond(TIMEOUT_CEILING_S, true));
    accepted("robot", "joint_state_timeout_s", &format!("{TIMEOUT_CEILING_S:?}"));
}

#[test]
fn the_release_after_a_stop_stays_short_and_slow() {
    accepted("control", "release_max_m", &format!("{RELEASE_MAX_CEILING_M:?}"));
    refused("control", "release_max_m", &beyond(RELEASE_MAX_CEILING_M, true));
    refused("control", "release_max_m", "1.0");
    accepted("control", "release_max_m", "0.0");
    accepted("control", "release_speed_m_s", "0.1");
    refused("control", "release_speed_m_s", &beyond(0.1, true));
    refused("control", "release_speed_m_s", "nan");
    refused("control", "release_clearance_m", &beyond(0.05, true));
}

#[test]
fn motion_limits_stay_within_the_hsrs_own() {
    let names =
        ["odom_x", "odom_y", "odom_t", "arm_lift", "arm_flex", "arm_roll", "wrist_flex", "wrist_roll"];
    let d = JointLimits::default();
    let array =
        |v: &[f64; 8]| format!("[{}]", v.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(", "));
    let at = |base: [f64; 8], k: usize, x: f64| {
        let mut v = base;
        v[k] = x;
        v
    };
    for k in 0..8 {
        let joint = format!("[{k}] ({})", names[k]);
        // Velocity: the hardware limit itself, not beyond.
        let text = format!("[motion]\nvelocity = {}\n", array(&at(d.velocity, k, HARDWARE_VELOCITY[k])));
        load(&text).unwrap_or_else(|e| panic!("{text}: {e}"));
        let e = load(&format!(
            "[motion]\nvelocity = {}\n",
            array(&at(d.velocity, k, HARDWARE_VELOCITY[k] * 1.001))
        ))
        .unwrap_err();
        assert!(e.to_string().contains(&format!("motion.velocity{joint}")), "{e}");
        // Acceleration: 1000x the default refused, the ceiling accepted (with a jerk that fits).
        let e = load(&format!(
            "[motion]\nacceleration = {}\n",
            array(&at(d.acceleration, k, d.acceleration[k] * 1000.0))
        ))
        .unwrap_err();
        assert!(e.to_string().contains(&format!("motion.acceleration{joint}")), "{e}");
        let text = format!(
            "[motion]\nacceleration = {}\njerk = {}\n",
            array(&at(d.acceleration, k, ACCELERATION_CEILING[k])),
            array(&at(d.jerk, k, ACCELERATION_CEILING[k] * 4.0))
        );
        load(&text).unwrap_or_else(|e| panic!("{text}: {e}"));
        let e = load(&format!(
            "[motion]\nacceleration = {}\n",
            array(&at(d.acceleration, k, ACCELERATION_CEILING[k] * 1.001))
        ))
        .unwrap_err();
        assert!(e.to_string().contains(&format!("motion.acceleration{joint}")), "{e}");
        // Jerk: 1e-300 and 1e308 refused; below its acceleration per second refused; the ceiling taken.
        for bad in [1e-300, 1e308, d.acceleration[k] * 0.999, JERK_CEILING[k] * 1.001] {
            let e = load(&format!("[motion]\njerk = {}\n", array(&at(d.jerk, k, bad)))).unwrap_err();
            assert!(e.to_string().contains(&format!("motion.jerk{joint}")), "{bad}: {e}");
        }
        let text = format!("[motion]\njerk = {}\n", array(&at(d.jerk, k, JERK_CEILING[k])));
        load(&text).unwrap_or_else(|e| panic!("{text}: {e}"));
    }
}

#[test]
fn home_stays_inside_the_joint_limits_less_the_controllers_margin() {
    use rt_core::hsr_kinematics::WHOLE_BODY_LIMITS;
    use strokerd::control::controller::LIMIT_MARGIN;
    let home = [0.0, 0.0, 0.0, 0.25, -0.6, 0.0, -0.97, 0.0];
    let with = |k: usize, x: f64| {
        let mut h = home;
        h[k] = x;
        let toml = |v: f64| if v.is_nan() { "nan".to_string() } else { format!("{v:?}") };
        format!("[robot]\nhome = [{}]\n", h.map(toml).join(", "))
    };
    for (k, &(_, lo, hi, _)) in WHOLE_BODY_LIMITS.iter().enumerate().skip(3) {
        for (x, ok) in [
            (lo + LIMIT_MARGIN, true),
            (hi - LIMIT_MARGIN, true),
            (lo, false),
            (hi, false),
            (lo - 1.0, false),
            (hi + 1.0, false),
            (f64::NAN, false),
        ] {
            let text = with(k, x);
            match (load(&text), ok) {
                (Ok(_), true) => {}
                (Err(e), false) => assert!(e.to_string().contains(&format!("robot.home[{k}]")), "{e}"),
                (r, _) => panic!("{text}: {:?}", r.map(|_| ())),
            }
        }
    }
    for (k, bad) in [(0, 2.5), (1, -2.5), (2, 3.2), (0, 1e9)] {
        let e = load(&with(k, bad)).unwrap_err();
        assert!(e.to_string().contains(&format!("robot.home[{k}]")), "{e}");
    }
}

#[test]
fn the_workspace_is_above_the_floor_and_within_reach() {
    let ws = |min: [f64; 3], max: [f64; 3]| {
        let f = |v: [f64; 3]| v.map(|x| format!("{x:?}")).join(", ");
        load(&format!("[robot]\nworkspace_min = [{}]\nworkspace_max = [{}]\n", f(min), f(max)))
    };
    let e = ws([0.2, -0.6, -5.0], [1.5, 0.6, 1.5]).unwrap_err();
    assert!(e.to_string().contains("robot.workspace_min[2]") && e.to_string().contains("-5"), "{e}");
    let e = ws([0.2, -0.6, 0.3], [1.5, 0.6, 1.7]).unwrap_err();
    assert!(e.to_string().contains("robot.workspace_max[2]"), "{e}");
    let e = ws([-2.5, -0.6, 0.3], [1.5, 0.6, 1.5]).unwrap_err();
    assert!(e.to_string().contains("robot.workspace_min[0]"), "{e}");
    let e = ws([0.2, -0.6, 0.3], [1.5, 2.5, 1.5]).unwrap_err();
    assert!(e.to_string().contains("robot.workspace_max[1]"), "{e}");
    let e = ws([0.2, 0.6, 0.3], [1.5, 0.6, 1.5]).unwrap_err();
    assert!(e.to_string().contains("robot.workspace_max[1]"), "max not above min: {e}");
    ws([-2.0, -2.0, 0.0], [2.0, 2.0, 1.6]).expect("the widest box");
}

#[test]
fn the_telemetry_socket_mode_has_read_and_write_bits_only() {
    for bad in ["0o777", "0o1666", "0o4666", "0o2660", "0o667", "0o766"] {
        let e = load(&format!("[telemetry]\nsocket_mode = {bad}\n")).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains(&format!("telemetry.socket_mode = {bad}")) && msg.contains("0o666"), "{msg}");
    }
    for ok in ["0o666", "0o660", "0o600"] {
        accepted("telemetry", "socket_mode", ok);
    }
}

#[test]
fn ros1_is_checked_whatever_backend_is_chosen() {
    // The simulated robot (the default backend): [ros1] is still checked.
    let msg = refused("ros1", "connect_timeout_s", "nan");
    assert!(msg.contains("0.1..=60 s"), "{msg}");
    refused("ros1", "time_from_start_s", "5.0");
    let e = load("[ros1]\nmaster_uri = \"localhost\"\n").unwrap_err();
    assert!(e.to_string().contains("ros1.master_uri"), "{e}");
    let e = load("[camera]\nbackend = \"sim\"\nfps = 25\n").unwrap_err();
    assert!(e.to_string().contains("camera.fps = 25"), "the RealSense mode is checked too: {e}");
}

#[test]
fn bind_ip_refuses_every_spelling_of_all_interfaces_and_says_which() {
    let real = "[camera]\nbackend = \"bag\"\nbag = \"/tmp/x.bag\"\n[robot]\nbackend = \"ros1\"\n";
    for (ip, says) in [
        ("::ffff:0.0.0.0", "IPv4-mapped"),
        ("::ffff:0:0", "IPv4-mapped"),
        ("0.0.0.0", "0.0.0.0"),
        ("::", "::"),
        ("::0.0.0.0", "::0.0.0.0"),
        ("[::]", "[::]"),
        ("0", "shorthand"),
        ("000.000.000.000", "shorthand"),
        ("0.0.0.00", "shorthand"),
        ("224.0.0.1", "multicast"),
        ("255.255.255.255", "broadcast"),
    ] {
        for prefix in ["", real] {
            let e = load(&format!("{prefix}[ros1]\nbind_ip = \"{ip}\"\n")).unwrap_err();
            let msg = e.to_string();
            assert!(msg.contains("ros1.bind_ip") && msg.contains(&format!("\"{ip}\"")), "{ip}: {msg}");
            assert!(msg.contains(says), "{ip} says {says}: {msg}");
        }
    }
    let c = load(&format!("{real}[ros1]\nbind_ip = \"192.168.1.20\"\n")).unwrap();
    assert_eq!(
        c.backends.ros1.unwrap().bind_ip.to_string(),
        "192.168.1.20",
        "one interface's address is fine"
    );
}

#[test]
fn check_config_refuses_the_mapped_unspecified_address() {
    let dir = std::env::temp_dir().join(format!("strokerd-ceilings-bin-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("mapped.toml");
    std::fs::write(&f, "[ros1]\nbind_ip = \"::ffff:0.0.0.0\"\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_strokerd")).arg("check-config").arg(&f).output().unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("error 502") && stderr.contains("ros1.bind_ip = \"::ffff:0.0.0.0\""), "{stderr}");
    assert!(stderr.contains("IPv4-mapped"), "{stderr}");
}
