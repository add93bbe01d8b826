//! Lints `systemd/strokerd.service` with systemd's own tools: `systemd-analyze verify` on a copy
//! whose ExecStart points at the binary just built must exit 0 with an empty stderr (unknown keys
//! and bad values are only warnings there), and `systemd-analyze security --offline=true` prints
//! the unit's exposure score. systemd-analyze is a test prerequisite (scripts/test-setup.sh installs
//! Debian's `systemd`): where it is missing the tests fail, they do not skip.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const UNIT: &str = include_str!("../../systemd/strokerd.service");
const INSTALLED_EXEC: &str = "ExecStart=/usr/local/bin/strokerd ";

fn analyze(args: &[&str]) -> Output {
    match Command::new("systemd-analyze").args(args).output() {
        Ok(out) => out,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            panic!("systemd-analyze is not installed ({e}): run scripts/test-setup.sh (installs systemd)")
        }
        Err(e) => panic!("cannot run systemd-analyze: {e}"),
    }
}

/// Writes `text` as `strokerd.service` in a directory of its own (the file name is the unit name).
fn write_unit(tag: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("strokerd-unit-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("strokerd.service");
    std::fs::write(&path, text).unwrap();
    path
}

/// The unit with ExecStart rewritten to the built binary (quoted, `%` escaped as a specifier).
fn unit_for_built_binary() -> String {
    let bin = env!("CARGO_BIN_EXE_strokerd").replace('%', "%%");
    assert!(Path::new(env!("CARGO_BIN_EXE_strokerd")).is_absolute());
    let n = UNIT.lines().filter(|l| l.starts_with(INSTALLED_EXEC)).count();
    assert_eq!(n, 1, "the unit must have exactly one `{INSTALLED_EXEC}…` line");
    UNIT.lines()
        .map(|l| match l.strip_prefix(INSTALLED_EXEC) {
            Some(args) => format!("ExecStart=\"{bin}\" {args}\n"),
            None => format!("{l}\n"),
        })
        .collect()
}

fn verify(path: &Path) -> Output {
    analyze(&["verify", "--man=no", path.to_str().unwrap()])
}

#[test]
fn verify_is_clean() {
    let path = write_unit("verify", &unit_for_built_binary());
    let out = verify(&path);
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!("verify stdout: {}", String::from_utf8_lossy(&out.stdout));
    assert!(out.status.success(), "systemd-analyze verify failed ({}):\n{stderr}", out.status);
    assert!(stderr.trim().is_empty(), "systemd-analyze verify warned:\n{stderr}");
    std::fs::remove_dir_all(path.parent().unwrap()).unwrap();
}

#[test]
fn verify_catches_a_misspelt_key() {
    // Proves the empty-stderr check bites: the same unit with one unknown key is not clean.
    let text = unit_for_built_binary().replace("WatchdogSec=", "WatchdogSecs=");
    let path = write_unit("typo", &text);
    let out = verify(&path);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("WatchdogSecs"), "expected a warning, got:\n{stderr}");
    std::fs::remove_dir_all(path.parent().unwrap()).unwrap();
}

#[test]
fn security_exposure_is_at_most_readme_s_2_0() {
    let path = write_unit("security", &unit_for_built_binary());
    let out = analyze(&["security", "--offline=true", "--no-pager", path.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let score = stdout.lines().find(|l| l.contains("Overall exposure level"));
    println!("{}", score.unwrap_or("(no score line)"));
    println!("systemd-analyze security exit status: {}", out.status);
    let score = score.unwrap_or_else(|| panic!("no exposure score in:\n{stdout}"));
    // "→ Overall exposure level for strokerd.service: 2.0 OK": a number in 0..=10.
    let value: f64 = score
        .split(':')
        .nth(1)
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("unparsable score line: {score}"));
    // README: "exposure 2.0 \"OK\" by systemd-analyze security": no worse than that.
    assert!((0.0..=2.0).contains(&value) && score.contains("OK"), "{score}");
    std::fs::remove_dir_all(path.parent().unwrap()).unwrap();
}

#[test]
fn the_unit_keeps_its_essential_settings() {
    let has = |line: &str| UNIT.lines().any(|l| l.trim() == line);
    for line in [
        "Type=notify",
        "NotifyAccess=main",
        "WatchdogSec=2s",
        "Restart=on-failure",
        "KillSignal=SIGTERM",
        "LimitRTPRIO=95",
        "LimitMEMLOCK=infinity",
        "RestrictRealtime=no",
        "NoNewPrivileges=yes",
        "ProtectSystem=strict",
        "RuntimeDirectory=strokerd",
        "User=strokerd",
    ] {
        assert!(has(line), "systemd/strokerd.service lost `{line}`");
    }
}
