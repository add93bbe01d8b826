//! The config loader (config.rs): TOML text to a validated `Config`, as `Config::load` does
//! after reading the file (which refuses non-UTF-8, so such inputs are an outcome of their own).
//! Seeded with the shipped configs.

use crate::engine::Target;
use crate::outcome::{self, Outcome};
use strokerd::config::Config;

/// The config target.
pub const TARGETS: &[Target] = &[Target {
    name: "config",
    about: "Config::from_toml on the file's text",
    run,
    max_len: 64 * 1024,
    seeds,
    structured: None,
}];

fn run(input: &[u8]) -> Outcome {
    let Ok(text) = std::str::from_utf8(input) else { return outcome::err(500, "not UTF-8") };
    match Config::from_toml(text, "fuzz.toml") {
        Ok(_) => outcome::ok("valid"),
        Err(e) => {
            // toml's messages quote the input line between the position (first line) and the
            // problem (last line): the quote is left out.
            let msg = e.to_string();
            let mut lines = msg.lines().filter(|l| !l.trim().is_empty());
            let (first, last) = (lines.next().unwrap_or(""), lines.next_back().unwrap_or(""));
            outcome::err(e.code().into(), &format!("{first} {last}"))
        }
    }
}

fn seeds() -> Vec<Vec<u8>> {
    vec![
        include_bytes!("../../../../config/strokerd.toml").to_vec(),
        include_bytes!("../../../../config/sim.toml").to_vec(),
        Vec::new(),
        b"[tracker]\nmax_iterations = 0\n".to_vec(),
        b"[telemetry]\nsocket = \"/run/strokerd.sock\"\nmax_clients = 4\n".to_vec(),
    ]
}
