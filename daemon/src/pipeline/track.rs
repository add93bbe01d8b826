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
use rt_core::depth_loss::no_depth_share;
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
            front_share: rep.coverage.front_share(),
            no_depth_share: rep.extract.map_or(0.0, |e| no_depth_share(&e)),
            local: rep.segmented.map(|(pose, _)| pose),
            covariance: icp.covariance,
            pivot: icp.pivot,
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
/// Both poses are looked up in `poses` now: after a gap longer than the history (0.64 s) the
/// motion before its oldest pose is missed; [`anchored_warm_start`] does not miss it.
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

/// A tracked frame's capture time with world ← camera then, looked up when it was tracked.
pub type FrameCamera = (u64, Isometry3<Real>);

/// As [`warm_start_for`], with the camera pose of the previous frame (`prev`) and of the last
/// trusted one ([`Recovery::last_good_camera`]) remembered from when they were tracked, used
/// once `poses` no longer spans that frame: only the current frame's pose must be there, so a gap of any length
/// — an outage of the camera or of the segmenter during which the robot moved and braked —
/// is bridged by the camera's whole motion over it (T = cam_now⁻¹ · cam_then · T_then; the
/// back is taken to have stayed where it was in the world). Without a remembered pose, as
/// [`warm_start_for`]. O(history) per frame, no allocation.
pub fn anchored_warm_start(
    recovery: &mut Recovery,
    poses: &PoseHistory,
    prev: Option<FrameCamera>,
    t_ns: u64,
    t_prev: &Isometry3<Real>,
) -> Isometry3<Real> {
    let now = poses.at(t_ns).map(|p| p.world_from_cam);
    // While the history still spans the earlier frame, its pose is looked up now (a pose
    // nearer to that capture time may have come since); beyond it, the remembered one.
    let moved = |then: Option<Isometry3<Real>>, t_then_ns: Option<u64>, t: &Isometry3<Real>| match (then, now)
    {
        (Some(c), Some(n)) if !t_then_ns.is_some_and(|t| poses.covers(t)) => n.inverse() * c * t,
        _ => predicted_warm_start(poses, t_then_ns, t_ns, t),
    };
    match recovery.warm_start() {
        WarmStart::Previous => moved(prev.map(|p| p.1), prev.map(|p| p.0), t_prev),
        WarmStart::LastGood(t_good_ns, t_good) => {
            moved(recovery.last_good_camera(), Some(t_good_ns), &t_good)
        }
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
    let mut prev: Option<FrameCamera> = None;
    let mut last_capture_ns: Option<u64> = None;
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
        let cam = poses.at(info.t_capture_ns).map(|p| p.world_from_cam);
        tracker.reset(anchored_warm_start(recovery, &poses, prev, info.t_capture_ns, &tracker.warm_start()));
        prev = cam.map(|c| (info.t_capture_ns, c));
        if let Some(t) = last_capture_ns.replace(info.t_capture_ns) {
            tracker.set_frame_interval(info.t_capture_ns.saturating_sub(t) as f64 * 1e-9);
        }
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
                recovery.observe_with_camera(&tracked.sample, cam.as_ref());
                let _ = out.force_push(tracked);
            }
            Err(_) => {
                counters.errors.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rt_core::interlock::FitnessGate;

    fn pose(t_ns: u64, x: Real) -> CameraPose {
        CameraPose { t_ns, world_from_cam: Isometry3::translation(x, 0.0, 0.0), joints: HsrJoints::default() }
    }

    #[test]
    fn a_gap_longer_than_the_pose_history_is_bridged_by_the_remembered_camera_pose() {
        // The camera at x = 0 when the previous frame was tracked (t = 1 ms), then it moved
        // on to x = 0.3 m over a gap of 2 s: the history keeps only its last 64 poses (all
        // near x = 0.3), not the pose at the previous frame.
        let mut poses = PoseHistory::new(pose(0, 0.0));
        poses.push(1_000_000, pose(1_000_000, 0.0));
        for k in 0..200u64 {
            let t = 1_000_000_000 + k * 10_000_000;
            poses.push(t, pose(t, 0.3 * (k as Real / 199.0).min(1.0)));
        }
        let t_now = 1_000_000_000 + 199 * 10_000_000;
        let t_prev = Isometry3::translation(0.0, 0.0, 1.0);
        let mut r = Recovery::new(0.4, FitnessGate::Visible, true);
        let anchored =
            anchored_warm_start(&mut r, &poses, Some((1_000_000, Isometry3::identity())), t_now, &t_prev);
        // The back stayed put in the world: seen from 0.3 m further on, it is 0.3 m back.
        let want = Isometry3::translation(-0.3, 0.0, 1.0);
        assert!((anchored.translation.vector - want.translation.vector).norm() < 1e-9, "{anchored}");
        // Looking both poses up now misses most of that motion (the oldest pose held is near
        // the end of it).
        let looked_up = warm_start_for(&mut r, &poses, Some(1_000_000), t_now, &t_prev);
        assert!((looked_up.translation.vector - want.translation.vector).norm() > 0.1, "{looked_up}");
        // Without a remembered pose: as before.
        let fallback = anchored_warm_start(&mut r, &poses, None, t_now, &t_prev);
        assert_eq!(fallback, t_prev);
    }

    #[test]
    fn re_acquiring_starts_from_the_trusted_pose_moved_by_the_camera_since_it_was_seen() {
        let mut poses = PoseHistory::new(pose(0, 0.0));
        for k in 0..100u64 {
            poses.push(k * 10_000_000, pose(k * 10_000_000, 0.002 * k as Real));
        }
        let good = Isometry3::translation(0.0, 0.0, 1.0);
        let mut r = Recovery::new(0.4, FitnessGate::Visible, true);
        let s = |t_ns: u64, fitness_visible: Real, t: Isometry3<Real>| TrackSample {
            transform: t,
            fitness_visible,
            ..TrackSample::identity(t_ns, t_ns)
        };
        // Trusted at x = 0 (long out of the history by now), then lost.
        r.observe_with_camera(&s(1, 0.9, good), Some(&Isometry3::identity()));
        let lost = Isometry3::translation(0.5, 0.0, 1.0);
        for k in 0..crate::pipeline::recovery::RESET_AFTER_FRAMES {
            r.observe_with_camera(&s(2 + u64::from(k), 0.0, lost), None);
        }
        let t_now = 99 * 10_000_000;
        let w = anchored_warm_start(&mut r, &poses, Some((t_now - 1, Isometry3::identity())), t_now, &lost);
        let want = -0.002 * 99.0;
        assert!(
            (w.translation.vector.x - want).abs() < 1e-9 && (w.translation.vector.z - 1.0).abs() < 1e-9,
            "{w}"
        );
        assert_eq!(r.resets(), 1);
    }
}
