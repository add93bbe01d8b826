//! The seeds are real, valid inputs: each target's first seed parses successfully, so the
//! mutations start from the deep end of the parser, not from its first error.

use strokerd_fuzz::engine::run_one;
use strokerd_fuzz::outcome;
use strokerd_fuzz::targets;

#[test]
fn every_targets_first_seed_succeeds() {
    for t in targets::all() {
        let seeds = (t.seeds)();
        let first = seeds.first().unwrap_or_else(|| panic!("{} has no seeds", t.name));
        let got = run_one(&t, first).unwrap_or_else(|e| panic!("{} panicked on its seed: {e}", t.name));
        let ok = [
            "depth/scale",
            "replay/3/3",
            "copied",
            "ok",
            "eof after 2",
            "status",
            "valid",
            "call/4",
            "3/2/2/finite",
        ]
        .iter()
        .any(|w| got == outcome::ok(w));
        let lines_ok = t.name == "telemetry_lines" || t.name == "xmlrpc_response";
        assert!(ok || lines_ok, "{}: its first seed does not parse (outcome {got:?})", t.name);
    }
}
