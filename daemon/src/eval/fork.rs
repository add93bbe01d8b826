//! Forking a lockstep trial: a branch runs from the trunk's state at one cycle with its own
//! hooks (a fault injected), then the trunk goes on exactly as if the branch had never run.
//! The fault campaign ([`super::trunk`]) runs many short branches off one clean stroke instead
//! of a whole stroke per injection.
//!
//! A fork does not copy the big things: the branch runs on the trunk's own simulator, tracker
//! and buffers (the model, the ICP indices, the renderer's ray tables are used, never copied),
//! and everything that carries over from one cycle to the next is saved before it
//! ([`Checkpoint`]: the loop's state, the camera's frame counter and view, the robot's joints,
//! the tracker's warm start and band deformations, the queued robot pose) and put back after.
//! The controller is the exception: it has no way to copy it (its jerk limiter is a C++ object
//! and the type is not ours to change), so the branch gets a second controller built as the
//! trunk's was and stepped through the trunk's logged inputs up to the fork. A pure function of
//! its inputs, it is then the same controller, bit for bit (`daemon/tests/fault_campaign.rs`
//! checks both halves: a branch with nothing injected commands what the trunk commands, and
//! the trunk goes on unchanged).

use super::lockstep::TrialHooks;
use super::stepper::{Lockstep, LoopState};
use crate::camera::sim_live::LiveSimState;
use crate::control::{ControlInputs, Controller};
use crate::robot::sim::SimRobotState;
use crate::run::RunError;
use crate::sim_world::RobotView;
use crate::telemetry::record::CycleRecord;
use rt_core::Real;
use rt_core::tracker::TrackerState;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::Instant;

/// Everything a branch may change and the trunk needs back; also where a branch may start
/// later ([`Lockstep::branch_from`]), once the trunk knows how long the phase it was in lasted.
#[derive(Debug, Clone)]
pub struct Checkpoint {
    /// Controller inputs logged when it was taken: the branch's controller replays that many.
    log_len: usize,
    st: LoopState,
    camera: LiveSimState,
    robot: SimRobotState,
    tracker: TrackerState,
    view: Option<RobotView>,
}

/// What one fork cost (wall clock: machine-dependent, reported beside the table, never in it).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ForkCost {
    /// Saving the checkpoint (ns).
    pub save_ns: u64,
    /// Building the branch's controller and replaying the trunk's inputs into it (ns).
    pub replay_ns: u64,
    /// Cycles replayed.
    pub replayed_cycles: u64,
    /// Putting the checkpoint back (ns).
    pub restore_ns: u64,
    /// Bytes the checkpoint holds (inline and on the heap).
    pub checkpoint_bytes: usize,
}

/// How a branch ran.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BranchRun {
    /// Its fork's cost.
    pub cost: ForkCost,
    /// Cycles it ran.
    pub cycles: u64,
    /// Simulated seconds it ran.
    pub sim_s: Real,
    /// Wall seconds it ran, fork included.
    pub wall_s: Real,
    /// It panicked (caught; the trunk went on from the checkpoint).
    pub panicked: bool,
}

impl Lockstep<'_> {
    /// Keeps every cycle's controller inputs from now on, so the trial can be forked (call
    /// before the first step).
    pub fn forkable(mut self) -> Self {
        // A stroke is ~30 s; a longer trial grows the log (start-up and forks allocate anyway).
        let cycles = (self.opts.max_s.min(60.0) * self.cfg.control.control.rate_hz) as usize;
        self.log = Some(Vec::with_capacity(cycles + 1));
        self
    }

    /// Bytes of the inputs logged so far.
    pub fn log_bytes(&self) -> usize {
        self.log.as_ref().map_or(0, |l| l.len() * size_of::<ControlInputs>())
    }

    /// The trial's state now, for a branch to start from later ([`Lockstep::branch_from`]).
    pub fn checkpoint(&self) -> Checkpoint {
        let view = self.world.view.pop();
        if let Some(v) = view {
            let _ = self.world.view.force_push(v);
        }
        Checkpoint {
            log_len: self.log.as_ref().map_or(0, Vec::len),
            st: self.st.clone(),
            camera: self.camera.state(),
            robot: self.robot.state(),
            tracker: self.tracker.state(),
            view,
        }
    }

    fn rewind(&mut self, cp: &Checkpoint) {
        self.st.clone_from(&cp.st);
        self.camera.restore(&cp.camera);
        self.robot.restore(&cp.robot);
        self.tracker.restore(&cp.tracker);
        while self.world.view.pop().is_some() {}
        if let Some(v) = cp.view {
            let _ = self.world.view.force_push(v);
        }
    }

    /// A controller in the trunk's state after its first `cycles` logged inputs: built as the
    /// trunk's was, stepped through them.
    fn replayed_controller(&self, cycles: usize) -> Result<Controller, RunError> {
        let (cfg, c) = (self.cfg, &self.cfg.control);
        let mut ctl =
            Controller::new(c, &cfg.interlock, &cfg.stroke, &cfg.motion, self.world_model.clone(), &c.home)?;
        let mut rec = CycleRecord::default();
        for inputs in self.log.iter().flatten().take(cycles) {
            let _ = ctl.step(inputs, &mut rec);
        }
        Ok(ctl)
    }

    /// Runs a branch from the current state with `hooks` until the trial or `hooks` ends it or
    /// `max_cycles` have run, then puts the trunk back where it was. Errors when the trial was
    /// not made [`Lockstep::forkable`], or when a step fails (the trunk is put back all the
    /// same).
    pub fn branch(&mut self, hooks: &mut dyn TrialHooks, max_cycles: u64) -> Result<BranchRun, RunError> {
        let t0 = Instant::now();
        let from = self.checkpoint();
        let save_ns = t0.elapsed().as_nanos() as u64;
        let mut run = self.branch_from(&from, hooks, max_cycles)?;
        run.cost.save_ns += save_ns;
        Ok(run)
    }

    /// Runs a branch from `from`, a checkpoint this trial took earlier (or now), as
    /// [`Lockstep::branch`] does, then puts the trunk back where it is now: a point drawn as a
    /// share of a phase is forked once the phase has ended and its length is known.
    pub fn branch_from(
        &mut self,
        from: &Checkpoint,
        hooks: &mut dyn TrialHooks,
        max_cycles: u64,
    ) -> Result<BranchRun, RunError> {
        let wall = Instant::now();
        if self.log.is_none() {
            return Err(RunError::Sim(rt_core::Error::Empty { what: "input log of a forked trial" }));
        }
        let t0 = Instant::now();
        let now = self.checkpoint();
        let save_ns = t0.elapsed().as_nanos() as u64;
        let t1 = Instant::now();
        let ctl = self.replayed_controller(from.log_len)?;
        let replay_ns = t1.elapsed().as_nanos() as u64;
        let replayed_cycles = from.log_len as u64;
        self.rewind(from);
        // The branch's inputs are not the trunk's: they stay out of its log.
        let log = self.log.take();
        self.branch_controller = Some(ctl);
        let (c0, s0) = (self.cycle(), self.sim_s());
        let run = catch_unwind(AssertUnwindSafe(|| -> Result<(), RunError> {
            for _ in 0..max_cycles {
                if self.step(hooks)? {
                    break;
                }
            }
            Ok(())
        }));
        let (cycles, sim_s) = (self.cycle() - c0, self.sim_s() - s0);
        self.branch_controller = None;
        self.log = log;
        let t2 = Instant::now();
        self.rewind(&now);
        let restore_ns = t2.elapsed().as_nanos() as u64;
        let checkpoint_bytes = from.bytes();
        let cost = ForkCost { save_ns, replay_ns, replayed_cycles, restore_ns, checkpoint_bytes };
        let panicked = match run {
            Err(_) => true,
            Ok(r) => {
                r?;
                false
            }
        };
        Ok(BranchRun { cost, cycles, sim_s, wall_s: wall.elapsed().as_secs_f64(), panicked })
    }
}

impl Checkpoint {
    /// Bytes it holds (inline and on the heap).
    pub fn bytes(&self) -> usize {
        size_of::<Checkpoint>() + self.st.res.frames.capacity() * size_of::<super::lockstep::FrameRow>()
    }
}
