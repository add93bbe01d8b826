//! The fault campaign's smoke test and its fork's exactness.
//!
//! The smoke test runs one clean stroke on seed 1 with one injection of every fault class
//! forked off it, and asserts the campaign's targets on what it ran: every injection detected
//! with a right code within its latency, no limit share above 1 after a trip, the stop latched
//! at rest, no panic, no trip in the clean stroke. The classes with an open gap
//! (docs/fault_campaign.md, "Open gaps") are listed in `OPEN_GAPS` and only reported; so are
//! classes whose point the stroke never reached, and the unreachable target when it never left
//! the reach (the only class whose fault may never become observable).
//!
//! The fork test checks what the campaign's numbers rest on: a branch forked off a stroke with
//! nothing injected commands exactly what the stroke itself commands over the same cycles (from
//! now, and from a checkpoint taken 3 s earlier), and the stroke goes on after the branches
//! exactly as a stroke that was never forked.
//!
//! On the same forked stroke it checks that a branch which stops rendering and tracking once
//! its trip has latched (what the campaign runs) reports the very injection, and cycle for
//! cycle the very command stream, of one that renders and tracks every frame to its end.

use std::path::PathBuf;
use strokerd::camera::FrameSlot;
use strokerd::config::Config;
use strokerd::control::{ControlInputs, ControlOutput, Controller};
use strokerd::eval::branch::{BranchHooks, max_cycles};
use strokerd::eval::campaign::{CampaignOptions, run_campaign};
use strokerd::eval::faults::{FaultClass, Rng, draw};
use strokerd::eval::lockstep::{Flow, TrialHooks, TrialOptions};
use strokerd::eval::scenario::{Mode, Pattern, TrialKind, TrialSpec, trial_config};
use strokerd::eval::stepper::Lockstep;
use strokerd::pipeline::TrackedFrame;
use strokerd::telemetry::record::{CommandRequest, CycleRecord, OperatorCommand, Phase};

fn repo_file(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..").join(rel)
}

/// Classes whose target the gates do not meet yet on every seed (docs/fault_campaign.md,
/// "Open gaps"), reported and not judged. None: arm_across left it when the frame's own
/// occlusion edges judged the band where the model frame saw no back (`rt_core::occluder`).
const OPEN_GAPS: &[FaultClass] = &[];

#[test]
fn one_injection_of_every_class_meets_the_targets_and_the_clean_stroke_never_trips() {
    let cfg = Config::load(&repo_file("config/sim.toml")).expect("config/sim.toml");
    let out = std::env::temp_dir().join(format!("strokerd-campaign-{}", std::process::id()));
    let opts = CampaignOptions {
        injections: 1,
        per_stroke: 1,
        seed: 1,
        jobs: 2,
        out: out.clone(),
        classes: Vec::new(),
    };
    let r = run_campaign(&cfg, &opts).expect("campaign runs");
    println!("{}\n{}", r.table, r.cost);
    assert_eq!(r.trunks.len(), 1, "one clean stroke");
    let t = &r.trunks[0];
    if !t.not_run.is_empty() {
        println!("not run (the stroke ended before their point): {:?}", t.not_run);
    }
    assert_eq!(t.injections.len() + t.not_run.len(), FaultClass::ALL.len(), "one point per class");
    assert!(!t.injections.is_empty(), "no injection ran");
    // Only the drift can end with its fault never observable (its target stayed in reach until
    // the stroke's retreat or another gate's stop), or a fault injected in the retreat that
    // shows only once the robot rests at home; they are then reported, not judged.
    let unobservable: Vec<FaultClass> =
        t.injections.iter().filter(|i| i.observable_cycle.is_none()).map(|i| i.class).collect();
    println!("never observable: {unobservable:?}");
    let may_be = |i: &&strokerd::eval::faults::Injection| {
        i.class == FaultClass::IkUnreachable || i.phase == Phase::Retreat
    };
    let wrong: Vec<_> = t.injections.iter().filter(|i| i.observable_cycle.is_none() && !may_be(i)).collect();
    assert!(wrong.is_empty(), "never observable: {:?}", wrong.iter().map(|i| i.class).collect::<Vec<_>>());
    let skipped = |f: &String| {
        OPEN_GAPS
            .iter()
            .chain(&t.not_run)
            .chain(&unobservable)
            .any(|c| f.starts_with(&format!("{}:", c.name())))
    };
    let unexpected: Vec<&String> = r.failures.iter().filter(|f| !skipped(f)).collect();
    assert!(unexpected.is_empty(), "targets missed: {unexpected:?}");
    for f in &r.files {
        assert!(f.exists(), "{}", f.display());
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// Every cycle's command, phase, trip and delivered sample, printed to the bit; plays the
/// operator as the campaign's clean strokes do (arm, then start, every 0.5 s while idle).
#[derive(Default)]
struct Recorder {
    rows: Vec<String>,
}

impl TrialHooks for Recorder {
    fn inputs(&mut self, cycle: u64, inp: &mut ControlInputs, c: &Controller) {
        if matches!(c.phase(), Phase::Hold | Phase::Idle) && cycle.is_multiple_of(50) {
            let armed = c.interlock().state() == rt_core::interlock::InterlockState::Armed;
            let command = if armed { OperatorCommand::Start } else { OperatorCommand::Arm };
            inp.command = Some(CommandRequest { id: cycle, command });
        }
    }

    fn after(&mut self, cycle: u64, inp: &ControlInputs, out: &ControlOutput, rec: &CycleRecord) -> Flow {
        let c = &out.command;
        let sample =
            inp.sample.map(|s| (s.seq, s.transform, s.fitness, s.fitness_visible, s.rmse_m, s.local));
        self.rows.push(format!(
            "{cycle} {:?} {:?} {:?} {:?} {} {:?} {sample:?}",
            c.position, c.velocity, c.acceleration, rec.phase, rec.trip.reason_code, rec.contact_force_n
        ));
        Flow::Continue
    }
}

#[test]
fn a_branch_is_the_stroke_itself_its_post_trip_skip_changes_nothing_and_the_stroke_goes_on() {
    let base = Config::load(&repo_file("config/sim.toml")).expect("config/sim.toml");
    let spec =
        TrialSpec { kind: TrialKind::Success(Pattern::all()[0]), mode: Mode::Strokerd, run: 0, seed: 1 };
    let cfg = trial_config(&base, &spec);
    let opts = TrialOptions { max_s: 60.0, through_retreat: true, ..TrialOptions::default() };
    // Forked in the follow phase (it starts near 11 s), where the tracked path and the bands
    // carry the most state; the branch and the stroke after it run 1.5 s each.
    let (fork, branch, after) = (1200usize, 150usize, 150usize);
    let mut plain = Lockstep::new(&cfg, &spec, &opts, None).expect("builds");
    let mut want = Recorder::default();
    for _ in 0..fork + after {
        assert!(!plain.step(&mut want).expect("steps"), "the stroke ended early");
    }
    let mut forked = Lockstep::new(&cfg, &spec, &opts, None).expect("builds").without_metrics().forkable();
    let mut trunk = Recorder::default();
    // A checkpoint taken earlier in the follow phase: the campaign forks from such a one once
    // the phase has ended (trunk.rs), long after the trunk moved on.
    let early = fork - 300;
    for _ in 0..early {
        forked.step(&mut trunk).expect("steps");
    }
    let then = forked.checkpoint();
    for _ in early..fork {
        forked.step(&mut trunk).expect("steps");
    }
    assert_eq!(forked.controller().phase(), Phase::Follow, "forked while following");
    let mut seen = Recorder::default();
    let run = forked.branch(&mut seen, branch as u64).expect("branch runs");
    assert!(!run.panicked && run.cycles == branch as u64, "{run:?}");
    let mut seen_then = Recorder::default();
    let run = forked.branch_from(&then, &mut seen_then, branch as u64).expect("branch runs");
    assert!(!run.panicked && run.cycles == branch as u64, "{run:?}");
    // Sharing the forked stroke (its 12 s cost the most): its rows below then also show that
    // branches which skipped frames leave it as it was.
    let skipped = post_trip_pairs(&mut forked, &cfg, spec.seed);
    println!("{skipped} frames not rendered after the trips");
    for _ in 0..after {
        forked.step(&mut trunk).expect("steps");
    }
    assert_eq!(seen.rows, want.rows[fork..fork + branch], "the branch saw what the stroke saw");
    assert_eq!(
        seen_then.rows,
        want.rows[early..early + branch],
        "the branch from the earlier checkpoint saw what the stroke saw then"
    );
    assert_eq!(trunk.rows, want.rows, "the stroke went on as if never forked");
}

/// A branch's hooks, watched: every cycle's command, phase, trip and contact force printed to
/// the bit, and the frames rendered (each one passes `frame`).
struct Watched {
    inner: BranchHooks,
    rows: Vec<String>,
    frames: u32,
}

impl TrialHooks for Watched {
    fn delivers(&mut self, now_ns: u64, t_capture_ns: u64) -> bool {
        self.inner.delivers(now_ns, t_capture_ns)
    }

    fn needs_frames_when_latched(&mut self) -> bool {
        self.inner.needs_frames_when_latched()
    }

    fn frame(&mut self, now_ns: u64, t_capture_ns: u64, slot: &mut FrameSlot) -> bool {
        self.frames += 1;
        self.inner.frame(now_ns, t_capture_ns, slot)
    }

    fn sample(&mut self, now_ns: u64, f: &mut TrackedFrame) {
        self.inner.sample(now_ns, f);
    }

    fn inputs(&mut self, cycle: u64, inp: &mut ControlInputs, c: &Controller) {
        self.inner.inputs(cycle, inp, c);
    }

    fn after(&mut self, cycle: u64, inp: &ControlInputs, out: &ControlOutput, rec: &CycleRecord) -> Flow {
        let c = &out.command;
        self.rows.push(format!(
            "{cycle} {:?} {:?} {:?} {:?} {} {:?} {}",
            c.position,
            c.velocity,
            c.acceleration,
            rec.phase,
            rec.trip.reason_code,
            rec.contact_force_n,
            out.shutdown_complete
        ));
        self.inner.after(cycle, inp, out, rec)
    }
}

/// Forks a pair of branches off `trial`'s current cycle (following, the ball on the back) for a
/// few classes: one that stops rendering and tracking once its trip has latched (what the
/// campaign runs) and one that renders and tracks every frame to its end. Both must report the
/// same injection and command, cycle for cycle, the same stream; returns the frames the first
/// kind did not render.
fn post_trip_pairs(trial: &mut Lockstep, cfg: &Config, seed: u64) -> u32 {
    // Every way a frame reaches a branch's record: a control-side stop (the force, the
    // shutdown), a tracker-side one (the jumped back), withheld frames, the held frame of the
    // freeze (observed in `frame`) and the drift, judged by the oracle in the cycle after.
    let classes = [
        FaultClass::ForceSpike,
        FaultClass::SuddenMove,
        FaultClass::DropBurst,
        FaultClass::CameraFreeze,
        FaultClass::IkUnreachable,
        FaultClass::Sigterm,
    ];
    let mut rng = Rng::new(7);
    let mut skipped = 0;
    for class in classes {
        let params = draw(class, &mut rng);
        let mut branch = |all_frames: bool| {
            let hooks = BranchHooks::new(cfg, seed, class, params, Phase::Follow);
            let inner = if all_frames { hooks.with_frames_after_trip() } else { hooks };
            let mut w = Watched { inner, rows: Vec::new(), frames: 0 };
            let run = trial.branch(&mut w, max_cycles(&params)).expect("branch runs");
            assert!(!run.panicked, "{}: panicked", class.name());
            w
        };
        let (all, cut) = (branch(true), branch(false));
        let i = cut.inner.injection;
        assert!(i.trip_cycle.is_some(), "{}: no trip", class.name());
        assert_eq!(format!("{:?}", all.inner.injection), format!("{i:?}"), "{}: the injection", class.name());
        assert_eq!(all.rows, cut.rows, "{}: the command stream", class.name());
        assert!(cut.frames <= all.frames, "{}: more frames rendered", class.name());
        skipped += all.frames - cut.frames;
        println!("{}: {} of {} frames rendered, {i:?}", class.name(), cut.frames, all.frames);
    }
    assert!(skipped > 0, "no frame was skipped: the equality above proves nothing");
    skipped
}
