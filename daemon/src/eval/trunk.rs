//! One clean stroke of the fault campaign (the trunk) and the injections forked off it. The
//! trunk is a whole stroke on its seed with no fault: the simulated operator arms and starts
//! it, it runs through the retreat to Done, and any trip in it is a clean-stroke trip. Before
//! it starts, [`draw_points`] draws its injection points from the seeded [`Rng`]: for each
//! class a few (class, magnitude, stroke phase, a moment drawn uniformly over that phase).
//! Every armed cycle of a phase is checkpointed; once the phase ends and its length is known,
//! each point of it forks ([`super::fork`]) from the checkpoint of its moment, runs the
//! injection in the branch ([`super::branch`]), and the trunk goes on from where it is as if
//! the branch had never run.

use super::branch::{BranchHooks, max_cycles};
use super::faults::{FaultClass, Injection, Params, Rng, draw};
use super::fork::{BranchRun, Checkpoint, ForkCost};
use super::lockstep::{Flow, TrialHooks, TrialOptions};
use super::scenario::TrialSpec;
use super::stepper::Lockstep;
use crate::config::Config;
use crate::control::{ControlInputs, ControlOutput, Controller};
use crate::run::RunError;
use crate::telemetry::record::{CommandRequest, CycleRecord, OperatorCommand, Phase};
use rt_core::Real;
use rt_core::interlock::InterlockState;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::Instant;

/// Where and what one injection will be.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InjectionPoint {
    /// The class.
    pub class: FaultClass,
    /// Its drawn magnitude.
    pub params: Params,
    /// The stroke phase it goes into.
    pub phase: Phase,
    /// When in that phase, as a share of its armed cycles in [0, 1): the phase's length is
    /// known only once it has ended, so the point forks from that moment's checkpoint then.
    pub at: Real,
}

impl InjectionPoint {
    /// The armed cycle into its phase it forks at, in a phase of `len` armed cycles.
    pub fn delay(&self, len: usize) -> usize {
        ((self.at * len as Real) as usize).min(len.saturating_sub(1))
    }
}

/// The moving phases an injection goes into.
const PHASES: [Phase; 5] = [Phase::Approach, Phase::Descend, Phase::Follow, Phase::LiftOff, Phase::Retreat];

/// The trunk on `seed`'s injection points: `per_class` of every class (table order), each with
/// its magnitude, a stroke phase drawn uniformly (ik_unreachable: not the retreat) and a moment
/// drawn uniformly over that phase.
pub fn draw_points(seed: u64, per_class: u32) -> Vec<InjectionPoint> {
    let mut rng = Rng::new(seed.wrapping_mul(0x2545_f491_4f6c_dd1d) ^ 0xfa17);
    let mut v = Vec::with_capacity(FaultClass::ALL.len() * per_class as usize);
    for class in FaultClass::ALL {
        for _ in 0..per_class {
            let params = draw(class, &mut rng);
            // The retreat goes home and follows no tracked target: a drift of the tracked back
            // cannot make anything unreachable there, so the IK class is drawn in the others.
            let last = if class == FaultClass::IkUnreachable { 3 } else { 4 };
            let phase = PHASES[rng.int(0, last) as usize];
            v.push(InjectionPoint { class, params, phase, at: rng.uniform(0.0, 1.0) });
        }
    }
    v
}

/// Cycles at 100 Hz a trunk may spend not moving before it gives up (30 s).
const STUCK_CYCLES: u64 = 3000;

/// The trunk's operator and observer: arms and starts the stroke (every 0.5 s while the robot
/// is idle, as the campaign's operator always did: a trip is re-armed the same way), counts
/// trips and completed strokes, ends at Done.
#[derive(Debug, Default)]
pub struct TrunkHooks {
    /// Trips (reason codes): every one is a clean-stroke trip.
    pub trips: Vec<u16>,
    /// Strokes completed (Done reached).
    pub strokes_done: u32,
    /// It gave up, not moving for [`STUCK_CYCLES`].
    pub stuck: bool,
    last_phase: Phase,
    last_moving: u64,
}

impl TrialHooks for TrunkHooks {
    fn inputs(&mut self, cycle: u64, inp: &mut ControlInputs, c: &Controller) {
        let phase = c.phase();
        if matches!(phase, Phase::Hold | Phase::Idle) && cycle.is_multiple_of(50) {
            let armed = c.interlock().state() == InterlockState::Armed;
            let command = if armed { OperatorCommand::Start } else { OperatorCommand::Arm };
            inp.command = Some(CommandRequest { id: cycle, command });
        }
        if moving(phase) {
            self.last_moving = cycle;
        }
    }

    fn after(&mut self, cycle: u64, _inp: &ControlInputs, out: &ControlOutput, rec: &CycleRecord) -> Flow {
        if rec.tripped_now {
            self.trips.push(rec.trip.reason_code);
        }
        if rec.phase == Phase::Done && self.last_phase != Phase::Done {
            self.strokes_done += 1;
        }
        self.last_phase = rec.phase;
        if out.shutdown_complete || rec.phase == Phase::Done {
            return Flow::End;
        }
        if cycle > self.last_moving + STUCK_CYCLES {
            self.stuck = true;
            return Flow::End;
        }
        Flow::Continue
    }
}

fn moving(p: Phase) -> bool {
    matches!(p, Phase::Approach | Phase::Descend | Phase::Follow | Phase::LiftOff | Phase::Retreat)
}

/// What one trunk and its branches found.
#[derive(Debug, Clone, Default)]
pub struct TrunkResult {
    /// The trunk's seed.
    pub seed: u64,
    /// The injections, in the order they were forked.
    pub injections: Vec<Injection>,
    /// Points never reached (the trunk ended before).
    pub not_run: Vec<FaultClass>,
    /// The trunk's trips (clean-stroke trips).
    pub trips: Vec<u16>,
    /// The trunk reached Done.
    pub completed: bool,
    /// The trunk gave up (not moving for 30 s).
    pub stuck: bool,
    /// The trunk panicked (its branches' panics are counted apart).
    pub panicked: bool,
    /// Branches that panicked.
    pub branch_panics: u32,
    /// Simulated seconds: the trunk's, all branches'.
    pub trunk_sim_s: Real,
    /// See `trunk_sim_s`.
    pub branch_sim_s: Real,
    /// Each fork's cost and wall seconds (machine-dependent: reported beside the table).
    pub forks: Vec<(ForkCost, Real)>,
    /// Largest input log kept (bytes).
    pub log_bytes: usize,
    /// Wall seconds of the whole trunk, branches included.
    pub wall_s: Real,
}

/// Forks every point of `phase` still in `left` from its moment among `cps`, the phase's
/// armed cycles (none: the trunk never spent an armed cycle there, the points stay unrun).
fn fork_phase(
    trial: &mut Lockstep,
    cfg: &Config,
    seed: u64,
    phase: Phase,
    cps: &[Checkpoint],
    left: &mut Vec<InjectionPoint>,
    out: &mut TrunkResult,
) -> Result<(), RunError> {
    if cps.is_empty() {
        return Ok(());
    }
    let mut i = 0;
    while i < left.len() {
        let p = left[i];
        if p.phase != phase {
            i += 1;
            continue;
        }
        left.remove(i);
        let mut b = BranchHooks::new(cfg, seed, p.class, p.params, phase);
        let r: BranchRun = trial.branch_from(&cps[p.delay(cps.len())], &mut b, max_cycles(&p.params))?;
        out.branch_panics += u32::from(r.panicked);
        out.branch_sim_s += r.sim_s;
        out.forks.push((r.cost, r.wall_s));
        out.injections.push(b.injection);
    }
    Ok(())
}

/// Runs the trunk `spec` of `cfg` (already specialised) with `points` forked off it.
pub fn run_trunk(
    cfg: &Config,
    spec: &TrialSpec,
    opts: &TrialOptions,
    points: Vec<InjectionPoint>,
) -> Result<TrunkResult, RunError> {
    let wall = Instant::now();
    let mut out = TrunkResult { seed: spec.seed, ..TrunkResult::default() };
    let mut hooks = TrunkHooks::default();
    let mut trial = Lockstep::new(cfg, spec, opts, None)?.without_metrics().forkable();
    let mut left = points;
    // The armed cycles of the phase the trunk is in, checkpointed (~25 KB each, a phase is at
    // most a few thousand cycles): its points fork from them once it ends.
    let mut visit: Option<(Phase, Vec<Checkpoint>)> = None;
    let run = catch_unwind(AssertUnwindSafe(|| -> Result<(), RunError> {
        loop {
            let c = trial.controller();
            let (phase, armed) = (c.phase(), c.interlock().state() == InterlockState::Armed);
            let here = (moving(phase) && armed).then_some(phase);
            if visit.as_ref().map(|v| v.0) != here {
                if let Some((ended, cps)) = visit.take() {
                    fork_phase(&mut trial, cfg, spec.seed, ended, &cps, &mut left, &mut out)?;
                }
                visit = here.map(|p| (p, Vec::new()));
            }
            if let Some((p, cps)) = visit.as_mut()
                && left.iter().any(|q| q.phase == *p)
            {
                cps.push(trial.checkpoint());
            }
            if trial.step(&mut hooks)? {
                break;
            }
        }
        // The trunk ended in a phase (it gave up, or the trial's time ran out): its points
        // fork over the cycles it had.
        if let Some((ended, cps)) = visit.take() {
            fork_phase(&mut trial, cfg, spec.seed, ended, &cps, &mut left, &mut out)?;
        }
        Ok(())
    }));
    match run {
        Err(_) => out.panicked = true,
        Ok(r) => r?,
    }
    out.not_run = left.iter().map(|p| p.class).collect();
    out.trips = hooks.trips;
    out.completed = hooks.strokes_done > 0;
    out.stuck = hooks.stuck;
    out.trunk_sim_s = trial.sim_s();
    out.log_bytes = trial.log_bytes();
    out.wall_s = wall.elapsed().as_secs_f64();
    Ok(out)
}
