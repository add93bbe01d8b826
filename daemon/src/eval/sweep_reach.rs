//! Grid points where the camera cannot see the back at all: the sweep marks them "out of reach"
//! and runs nothing there, since a stroke that cannot start is no finding about the tracker or
//! the gates. Seen means that the back's centre (where the stroke runs) returns depth the
//! tracker keeps: within the D435's measurable depths at the simulated resolution (Min-Z
//! f·B/126, the simulator's own model of it, and its maximum range) and within the `[mask]`
//! depth range the daemon extracts.

use crate::camera::sim::scene::SimConfig;
use crate::config::Config;

/// Why a D435 at the configured resolution cannot see the back of `cfg` (its `[sim]`,
/// validated into `sim`), or None when it can.
pub fn out_of_reach(cfg: &Config, sim: &SimConfig) -> Option<String> {
    let z = cfg.sim.body_pose.map_or(cfg.sim.distance_m, |p| p[2]);
    let fx = sim.render.intrinsics.fx;
    let min_z = f64::from(sim.render.noise.min_z(fx));
    let max_z = f64::from(sim.render.noise.max_z_m);
    let (keep_min, keep_max) = (f64::from(cfg.extract.min_depth_m), f64::from(cfg.extract.max_depth_m));
    let res = &cfg.sim.resolution;
    if z < min_z {
        return Some(format!(
            "back at {z} m, nearer than the D435's Min-Z {min_z:.3} m at {res} (f·B/126): no depth"
        ));
    }
    if z < keep_min {
        return Some(format!("back at {z} m, nearer than the depth kept ([mask] min_depth_m {keep_min} m)"));
    }
    if z > max_z {
        return Some(format!("back at {z} m, beyond the D435's {max_z} m range"));
    }
    if z > keep_max {
        return Some(format!(
            "back at {z} m, beyond the depth kept ([mask] max_depth_m {keep_max} m): the tracker gets no point of it"
        ));
    }
    None
}
