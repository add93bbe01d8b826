//! An input that aborts the process (not catchable in-process) is kept on disk by the child's
//! SIGABRT handler and counted by the supervisor, which restarts the target and finishes.

use std::process::Command;

#[test]
fn an_aborting_input_is_saved_and_the_run_goes_on() {
    let dir = std::env::temp_dir().join(format!("strokerd-fuzz-abort-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(env!("CARGO_BIN_EXE_strokerd-fuzz"))
        .args(["--target", "selftest_abort", "--inputs", "3", "--crashes"])
        .arg(&dir)
        .output()
        .expect("runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "exit 1 on a crash:\n{stdout}");
    let row = stdout.lines().find(|l| l.starts_with("| selftest_abort |")).expect("a row for the target");
    let cells: Vec<&str> = row.split('|').map(str::trim).collect();
    // | name | inputs | outcomes | crashing | distinct panics | aborts | ...: children 1 and 2
    // run "fine", then abort on the second seed (counted as 1 input: no progress line came);
    // child 3, with 1 input left, runs "fine" and finishes with its one outcome.
    assert_eq!(&cells[2..7], ["3", "1", "2", "0", "2"], "{row}");
    let saved: Vec<_> = std::fs::read_dir(dir.join("selftest_abort")).expect("crash dir").flatten().collect();
    assert_eq!(saved.len(), 1, "one distinct aborting input");
    assert_eq!(std::fs::read(saved[0].path()).unwrap(), b"abort: the second seed");
    let _ = std::fs::remove_dir_all(&dir);
}
