//! The tracker thread: newest frame → extraction + ICP → a fixed-size sample for the control
//! thread. Allocation-free after the tracker's construction.

use super::recovery::{Recovery, WarmStart};
use super::self_filter::{SelfFilterConfig, clear_robot_marked};
use super::{FramePool, SampleQueue, TrackedFrame};
use crate::control::history::TimedRing;
use crate::rt::periodic::{now_ns, thread_cpu_ns};
use crate::telemetry::record::FrameRecord;
use crossbeam::queue::ArrayQueue;
use nalgebra::Isometry3;
use rt_core::Real;
use rt_core::clock::Clock;
use rt_core::extract::DepthFrame;
use rt_core::hsr_kinematics::HsrJoints;
use rt_core::track_sample::TrackSample;
use rt_core::tracker::{TrackReport, Tracker};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// Frames after which the tracker thread counts as warmed up.
pub const WARM_UP_FRAMES: u64 = 30;

/// The monotonic clock the whole daemon uses, for the tracker's stage timings.
pub struct MonotonicClock;

impl Clock for MonotonicClock {
    fn now_ns(&self) -> u64 {
        now_ns()
    }
}

/// Counters of the tracker thread.
#[derive(Debug, Default)]
pub struct TrackerCounters {
    /// Frames tracked.
    pub tracked: AtomicU64,
    /// Frames the tracker rejected with an error (counted; no sample published).
    pub errors: AtomicU64,
    /// Pixels the self-filter removed.
    pub self_filtered: AtomicU64,
    /// Allocations on the tracker thread after [`WARM_UP_FRAMES`] (with an allocation probe).
    pub allocations_after_warm_up: AtomicU64,
}

/// The sample of one tracked frame. `fitness_visible` is the tracker's visibility-aware score;
/// when the tracker computed none (visibility off, or a cloud given without a frame) it is the
/// raw Eq. (2) fitness, so the interlock's `fitness_gate = "visible"` then gates on Eq. (2).
pub fn sample_of(seq: u64, t_capture_ns: u64, rep: &TrackReport, done_ns: u64) -> TrackedFrame {
    let icp = &rep.icp;
    let t = &icp.transform;
    let finite = icp.non_finite == 0
        && t.translation.vector.iter().chain(t.rotation.coords.iter()).all(|v| v.is_finite())
        && icp.fitness.is_finite()
        && icp.inlier_rmse.is_finite();
    TrackedFrame {
        sample: TrackSample {
            seq,
            t_capture_ns,
            transform: *t,
            fitness: icp.fitness,
            fitness_visible: rep.visibility.map_or(icp.fitness, |v| v.fitness),
            rmse_m: icp.inlier_rmse,
            converged: icp.converged,
            last_step_m: icp.last_step_m,
            finite,
            local: rep.segmented.map(|(pose, _)| pose),
        },
        record: FrameRecord {
            seq,
            latency_ns: done_ns.saturating_sub(t_capture_ns),
            extract_ns: rep.time_extract_ns,
            voxel_ns: rep.time_voxel_ns,
            icp_ns: rep.time_icp_ns,
            track_ns: rep.time_extract_ns
                + rep.time_voxel_ns
                + rep.time_icp_ns
                + rep.time_segmented_ns
                + rep.time_visibility_ns,
            track_cpu_ns: 0,
            fitness: icp.fitness,
            rmse_m: icp.inlier_rmse,
            iterations: icp.iterations as u32,
            points: icp.q_points as u32,
        },
    }
}

/// The robot at an instant, as the tracker needs it: the camera's pose in the world and the
/// joints (for the self-filter), published by the control thread every cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraPose {
    /// When (CLOCK_MONOTONIC ns).
    pub t_ns: u64,
    /// world ← camera.
    pub world_from_cam: Isometry3<Real>,
    /// The measured joints then.
    pub joints: HsrJoints,
}

/// Control → tracker: camera poses (a full queue drops the oldest).
pub type CameraPoseQueue = ArrayQueue<CameraPose>;

/// Camera poses the tracker has seen: 64 cycles = 0.64 s, several frames.
pub type PoseHistory = TimedRing<CameraPose, 64>;

/// The warm start for a frame captured at `t_ns` after one at `t_prev_ns`: the previous T with
/// the camera's own motion in between taken out (T_pred = cam_now⁻¹ · cam_prev · T_prev). The
/// torso lifting moves the head camera along the back, the direction point-to-point ICP slides
/// along slowest; predicting it keeps ICP within its iteration cap. Without both poses, T_prev.
pub fn predicted_warm_start(
    poses: &PoseHistory,
    t_prev_ns: Option<u64>,
    t_ns: u64,
    t_prev: &Isometry3<Real>,
) -> Isometry3<Real> {
    match (t_prev_ns.and_then(|t| poses.at(t)), poses.at(t_ns)) {
        (Some(prev), Some(now)) => now.world_from_cam.inverse() * prev.world_from_cam * t_prev,
        _ => *t_prev,
    }
}

/// The warm start of the frame captured at `t_ns`: the previous T, or while re-acquiring the
/// last trusted one, either moved by the camera's own motion since ([`predicted_warm_start`]).
pub fn warm_start_for(
    recovery: &mut Recovery,
    poses: &PoseHistory,
    t_prev_ns: Option<u64>,
    t_ns: u64,
    t_prev: &Isometry3<Real>,
) -> Isometry3<Real> {
    match recovery.warm_start() {
        WarmStart::Previous => predicted_warm_start(poses, t_prev_ns, t_ns, t_prev),
        WarmStart::LastGood(t_good_ns, t_good) => predicted_warm_start(poses, Some(t_good_ns), t_ns, &t_good),
    }
}

/// What the tracker thread shares with the others.
#[derive(Clone, Copy)]
pub struct TrackerLinks<'a> {
    /// Frames in.
    pub pool: &'a FramePool,
    /// Samples out.
    pub out: &'a SampleQueue,
    /// Robot poses in (from the control thread).
    pub camera_poses: &'a CameraPoseQueue,
    /// Set to end the loop.
    pub stop: &'a AtomicBool,
    /// Counters for the summary.
    pub counters: &'a TrackerCounters,
}

/// Tracks frames until `stop`. Frames without labels use the mask's range/ROI only.
pub fn run_tracker(
    tracker: &mut Tracker,
    links: &TrackerLinks<'_>,
    self_filter: Option<&SelfFilterConfig>,
    recovery: &mut Recovery,
    alloc_probe: Option<fn() -> usize>,
) {
    let TrackerLinks { pool, out, camera_poses, stop, counters } = *links;
    let clock = MonotonicClock;
    let mut warm_allocs = None;
    let intr = tracker.intrinsics();
    let blank = CameraPose { t_ns: 0, world_from_cam: Isometry3::identity(), joints: HsrJoints::default() };
    let mut poses = PoseHistory::new(blank);
    let mut t_prev_ns = None;
    while !stop.load(Ordering::Acquire) {
        let Some((mut slot, info)) = pool.take_newest() else {
            // Idle until the next frame: 1 ms is a thirtieth of a frame period.
            std::thread::sleep(std::time::Duration::from_millis(1));
            continue;
        };
        while let Some(p) = camera_poses.pop() {
            poses.push(p.t_ns, p);
        }
        if let (Some(f), Some(i), Some(p)) = (self_filter, intr.as_ref(), poses.at(info.t_capture_ns)) {
            let labels = if info.has_labels { Some(slot.labels.as_mut_slice()) } else { None };
            let cleared = clear_robot_marked(&mut slot.depth, labels, i, &p.joints, &p.world_from_cam, f);
            counters.self_filtered.fetch_add(cleared as u64, Ordering::Relaxed);
        }
        tracker.reset(warm_start_for(recovery, &poses, t_prev_ns, info.t_capture_ns, &tracker.warm_start()));
        t_prev_ns = Some(info.t_capture_ns);
        let frame = DepthFrame {
            depth: &slot.depth,
            labels: if info.has_labels { Some(&slot.labels) } else { None },
        };
        let cpu0 = thread_cpu_ns();
        let colour = info.has_colour.then_some(slot.colour.as_slice());
        let result = tracker.step_coloured(&frame, colour, &clock);
        let cpu_ns = thread_cpu_ns().saturating_sub(cpu0);
        pool.give_back(slot);
        match result {
            Ok(rep) => {
                let n = counters.tracked.fetch_add(1, Ordering::Relaxed) + 1;
                if let Some(p) = alloc_probe {
                    // Frames after the 30th: the allocations since then are published each frame.
                    match warm_allocs {
                        None if n >= WARM_UP_FRAMES => warm_allocs = Some(p()),
                        Some(a) => {
                            counters.allocations_after_warm_up.store((p() - a) as u64, Ordering::Relaxed)
                        }
                        None => {}
                    }
                }
                let mut tracked = sample_of(info.seq, info.t_capture_ns, &rep, now_ns());
                tracked.record.track_cpu_ns = cpu_ns;
                recovery.observe(&tracked.sample);
                let _ = out.force_push(tracked);
            }
            Err(_) => {
                counters.errors.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
}
