//! Every input the fuzzer found to crash a parser, committed under tests/fuzz/crashes/<target>/,
//! runs again here and must not panic (an abort ends this test binary, which fails it too).

use std::path::Path;
use strokerd_fuzz::engine::run_one;
use strokerd_fuzz::targets;

#[test]
fn committed_crash_inputs_no_longer_crash() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("crashes");
    let mut ran = 0;
    let mut failed = Vec::new();
    for dir in std::fs::read_dir(&root).expect("tests/fuzz/crashes exists").flatten() {
        let name = dir.file_name().to_string_lossy().into_owned();
        let Some(t) = targets::by_name(&name) else {
            if dir.path().is_dir() {
                panic!("crashes/{name}: no such target");
            }
            continue;
        };
        for f in std::fs::read_dir(dir.path()).expect("readable").flatten() {
            let input = std::fs::read(f.path()).expect("readable");
            ran += 1;
            if let Err(e) = run_one(&t, &input) {
                failed.push(format!("{}: {e}", f.path().display()));
            }
        }
    }
    assert!(
        failed.is_empty(),
        "{} of {ran} committed crash inputs still crash:\n{}",
        failed.len(),
        failed.join("\n")
    );
    eprintln!("{ran} committed crash inputs ran without a panic");
}
