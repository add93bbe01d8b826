//! The fault campaign's smoke test: one session (one injection of every fault class, SIGTERM
//! last) and one clean stroke on seed 1, with the campaign's targets asserted on what it ran:
//! every injection detected with the right code within its latency, no limit share above 1 after
//! a trip, the stop latched at rest, no panic, no trip in the clean stroke. The classes with an
//! open detection gap (docs/fault_campaign.md) are listed here, so that the test fails when one
//! is closed (and the list must shrink) as well as when any other class regresses.

use std::path::PathBuf;
use strokerd::config::Config;
use strokerd::eval::campaign::{CampaignOptions, run_campaign};
use strokerd::eval::faults::FaultClass;

fn repo_file(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..").join(rel)
}

/// Classes whose target the gates do not meet yet (docs/fault_campaign.md, "Open gaps").
const OPEN_GAPS: &[FaultClass] = &[FaultClass::ZeroDepthPatch, FaultClass::Towel, FaultClass::ArmAcross];

#[test]
fn one_injection_of_every_class_meets_the_targets_and_a_clean_stroke_never_trips() {
    let cfg = Config::load(&repo_file("config/sim.toml")).expect("config/sim.toml");
    let out = std::env::temp_dir().join(format!("strokerd-campaign-{}", std::process::id()));
    let opts = CampaignOptions { injections: 1, seed: 1, jobs: 2, out: out.clone() };
    let r = run_campaign(&cfg, &opts).expect("campaign runs");
    println!("{}", r.table);
    let s = &r.sessions[0];
    assert!(s.not_run.is_empty(), "not run: {:?}", s.not_run);
    for class in FaultClass::ALL {
        assert_eq!(s.injections.iter().filter(|i| i.class == class).count(), 1, "{}", class.name());
    }
    let gap = |f: &String| OPEN_GAPS.iter().any(|c| f.starts_with(&format!("{}:", c.name())));
    let unexpected: Vec<&String> = r.failures.iter().filter(|f| !gap(f)).collect();
    assert!(unexpected.is_empty(), "targets missed: {unexpected:?}");
    for c in OPEN_GAPS {
        assert!(
            r.failures.iter().any(|f| f.starts_with(&format!("{}:", c.name()))),
            "{} meets its targets now: take it off OPEN_GAPS",
            c.name()
        );
    }
    for f in &r.files {
        assert!(f.exists(), "{}", f.display());
    }
    let _ = std::fs::remove_dir_all(&out);
}
