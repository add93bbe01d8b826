//! The simulated backends for `strokerd run`: the world, the live simulated camera and the
//! simulated HSR, placed so that the camera at the robot's home pose sees the back as `[sim]`
//! says (the scene is configured in the camera's frame at start).

use crate::camera::sim::raster::INHERIT_LABEL;
use crate::camera::sim::scene::SimCamera;
use crate::camera::sim_live::LiveSimCamera;
use crate::config::Config;
use crate::robot::sim::SimRobot;
use crate::rt::periodic::now_ns;
use crate::sim_world::SimWorld;
use crossbeam::queue::ArrayQueue;
use rt_core::hsr_kinematics::head_camera_pose;
use std::sync::Arc;

/// Both simulated backends and the world they share.
pub struct SimBackends {
    /// The camera, paced to real time.
    pub camera: LiveSimCamera,
    /// The robot.
    pub robot: SimRobot,
    /// The world (for ground truth).
    pub world: SimWorld,
}

/// Builds the simulated world from `[sim]`, `[robot]` and the ball's size in `[model.contact]`,
/// starting now and paced to the monotonic clock (the daemon).
pub fn build(cfg: &Config) -> Result<SimBackends, rt_core::Error> {
    build_at(cfg, now_ns(), true)
}

/// As [`build`], with simulated t = 0 at `t0_ns`; `paced` = false renders each frame as soon as
/// it is asked for (the lockstep evaluation, which keeps its own simulated clock).
pub fn build_at(cfg: &Config, t0_ns: u64, paced: bool) -> Result<SimBackends, rt_core::Error> {
    let sim = cfg.sim.to_config()?;
    let drop = cfg.sim.drop_object()?;
    let scene = SimCamera::new(&sim);
    let c = &cfg.control;
    let world = SimWorld {
        t0_ns,
        body: scene.body().clone(),
        world_from_cam0: head_camera_pose(&c.home, &c.mount),
        mount: c.mount,
        ball_in_hand: c.ik.ball_in_hand,
        ball_radius_m: cfg.model.contact.ball_radius_m,
        view: Arc::new(ArrayQueue::new(1)),
        robot_label: if cfg.sim.segmenter_labels_robot { INHERIT_LABEL } else { -1 },
    };
    let robot = SimRobot::new(world.clone(), c.home, cfg.sim.robot_link_lost_at_s);
    let camera =
        LiveSimCamera::new(scene, world.clone(), sim.fps, paced, drop).with_outage(cfg.sim.camera_outage()?);
    Ok(SimBackends { camera, robot, world })
}
