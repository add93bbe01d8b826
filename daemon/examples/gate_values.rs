//! The interlock's gated values on healthy tracking, frame by frame: runs Table I strokes in
//! the simulator (lockstep, deterministic) and prints, per trial and over all of them, the
//! distribution of every tracker-side gated value (fitness, RMSE, the back's speed and angular
//! speed between consecutive samples, the front and no-depth shares), and for the angular
//! speed the axis it turns about (in `odom`: x forward, y left, z up). The values are the
//! interlock's own: its newest sample, in the world frame (the head's motion is not the
//! back's). This is the measurement a gate is designed from: what the value does when nothing
//! is wrong.
//!
//!     cargo run --release -p strokerd --example gate_values -- config/sim.toml \
//!         noise_factor=2.5 seeds=3,4 patterns=0,4,8
//!
//! Keys after the config: any of `noise_factor`, `dropout`, `distance_m`, `twist_gain`,
//! `breathing_m`, `label_grow_px`, `label_blobs`, `fps` (the `[sim]` keys), `seeds` and
//! `patterns` (indices into Table I's nine, pitch/yaw/both × lower/middle/higher).

use std::path::PathBuf;
use strokerd::config::Config;
use strokerd::control::{ControlInputs, Controller};
use strokerd::eval::lockstep::{TrialHooks, TrialOptions, run_trial_hooked};
use strokerd::eval::scenario::{Mode, Pattern, TrialKind, TrialSpec, trial_config};

/// One delivered sample's gated values.
#[derive(Clone, Copy)]
struct Row {
    t_s: f64,
    fitness_visible: f64,
    rmse_mm: f64,
    speed_m_s: f64,
    ang_deg_s: f64,
    /// The estimates' noise: σ of the turn (deg) and of the reference point's move (mm).
    turn_sigma_deg: f64,
    move_sigma_mm: f64,
    /// Speed over the gate's limit (the angular one with its noise term at `pose_noise_sigmas`,
    /// the translation's alone): trips above 1.
    ang_ratio: f64,
    speed_ratio: f64,
    axis: [f64; 3],
    front: f64,
    no_depth: f64,
    phase: &'static str,
    q_points: u32,
    fitness_raw: f64,
}

#[derive(Default)]
struct Probe {
    rows: Vec<Row>,
    prev: Option<rt_core::track_sample::TrackSample>,
    reference: Option<rt_core::Point>,
    trip: Option<rt_core::interlock::Trip>,
    trip_t_s: f64,
    /// The config's `[interlock] pose_noise_sigmas`.
    sigmas: f64,
}

impl Probe {
    /// The pose-jump gate's limit (as `checks::pose_jump`): `limit` plus `k` σ over dt, at
    /// most doubled.
    fn limit(&self, limit: f64, sigma: f64, dt_s: f64) -> f64 {
        let noise = self.sigmas * sigma / dt_s;
        limit + if noise > 0.0 { noise.min(limit) } else { 0.0 }
    }
}

impl TrialHooks for Probe {
    fn inputs(&mut self, _cycle: u64, inp: &mut ControlInputs, c: &Controller) {
        self.reference = Some(c.interlock().reference_point());
        if let (None, rt_core::interlock::InterlockState::Tripped(t)) = (self.trip, c.interlock().state()) {
            self.trip = Some(t);
            self.trip_t_s = self.prev.map_or(0.0, |p| p.t_capture_ns as f64 * 1e-9);
        }
        // The sample as the interlock judged it (in the world frame: the head's own motion is
        // not the back's), one cycle after it arrived.
        let Some(s) = c.interlock().newest_sample().copied() else { return };
        if self.prev.is_some_and(|p| p.seq == s.seq) {
            return;
        }
        let reference = self.reference.unwrap_or_default();
        if let Some(p) = self.prev {
            let m = rt_core::interlock::motion(&p, &s, &reference);
            let d = s.transform.rotation * p.transform.rotation.inverse();
            // The turn's axis in the frame of the model time's world pose: R_a⁻¹ of the axis.
            let axis = d.axis().map_or([0.0; 3], |a| {
                let v = p.transform.rotation.inverse() * a.into_inner();
                [v.x, v.y, v.z]
            });
            self.rows.push(Row {
                t_s: s.t_capture_ns as f64 * 1e-9,
                fitness_visible: s.fitness_visible,
                rmse_mm: s.rmse_m * 1e3,
                speed_m_s: m.speed_m_s,
                ang_deg_s: m.angular_speed_deg_s,
                turn_sigma_deg: m.turned_sigma_deg,
                move_sigma_mm: m.moved_sigma_m * 1e3,
                ang_ratio: m.angular_speed_deg_s / self.limit(90.0, m.turned_sigma_deg, m.dt_s),
                speed_ratio: m.speed_m_s / 0.5,
                axis,
                front: s.front_share,
                no_depth: s.no_depth_share,
                phase: c.phase().name(),
                q_points: inp.frame.map_or(0, |f| f.points),
                fitness_raw: s.fitness,
            });
        }
        self.prev = Some(s);
    }
}

fn pct(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn summary(label: &str, rows: &[Row]) {
    let col = |f: fn(&Row) -> f64| rows.iter().map(f).collect::<Vec<f64>>();
    println!("{label}: {} samples", rows.len());
    for (name, mut v) in [
        ("fitness_visible", col(|r| r.fitness_visible)),
        ("rmse_mm", col(|r| r.rmse_mm)),
        ("speed_m_s", col(|r| r.speed_m_s)),
        ("ang_deg_s", col(|r| r.ang_deg_s)),
        ("turn_sigma_deg", col(|r| r.turn_sigma_deg)),
        ("move_sigma_mm", col(|r| r.move_sigma_mm)),
        ("ang_ratio", col(|r| r.ang_ratio)),
        ("speed_ratio", col(|r| r.speed_ratio)),
        ("front_share", col(|r| r.front)),
        ("no_depth_share", col(|r| r.no_depth)),
    ] {
        println!(
            "  {name:16} min {:9.4} p1 {:9.4} p50 {:9.4} p99 {:9.4} p99.9 {:9.4} max {:9.4}",
            pct(&mut v, 0.0),
            pct(&mut v, 0.01),
            pct(&mut v, 0.5),
            pct(&mut v, 0.99),
            pct(&mut v, 0.999),
            pct(&mut v, 1.0)
        );
    }
    // The turn's axis, weighted by the angle: which direction the estimate jitters about.
    let mut w = [0.0f64; 3];
    for r in rows {
        for (wk, a) in w.iter_mut().zip(r.axis) {
            *wk += (a * r.ang_deg_s).abs();
        }
    }
    let n = w.iter().sum::<f64>().max(1e-12);
    println!("  turn axis share (odom x, y, z): {:.2} {:.2} {:.2}", w[0] / n, w[1] / n, w[2] / n);
    if std::env::var_os("GATE_VALUES_ALL").is_some() {
        for r in rows {
            println!(
                "  t {:6.2} {:9} {:6.1} deg/s ({:5.2},{:5.2},{:5.2}) {:.3} m/s fit {:.3} raw {:.3} rmse {:.2} q {} front {:.4}",
                r.t_s,
                r.phase,
                r.ang_deg_s,
                r.axis[0],
                r.axis[1],
                r.axis[2],
                r.speed_m_s,
                r.fitness_visible,
                r.fitness_raw,
                r.rmse_mm,
                r.q_points,
                r.front
            );
        }
    }
}

fn main() {
    let mut args = std::env::args().skip(1);
    let path = PathBuf::from(args.next().expect("usage: gate_values CONFIG [key=value …]"));
    let mut cfg = Config::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let (mut seeds, mut patterns) = (vec![3u64, 4], vec![0usize, 4, 8]);
    for a in args {
        let (k, v) = a.split_once('=').unwrap_or_else(|| panic!("{a}: expected key=value"));
        let f = || v.parse::<f64>().unwrap_or_else(|_| panic!("{a}: not a number"));
        match k {
            "noise_factor" => cfg.sim.noise_factor = f() as f32,
            "dropout" => cfg.sim.dropout = f() as f32,
            "distance_m" => cfg.sim.distance_m = f(),
            "twist_gain" => cfg.sim.twist_gain = f(),
            "breathing_m" => cfg.sim.breathing_m = f(),
            "label_grow_px" => cfg.sim.label_grow_px = f() as i32,
            "label_blobs" => cfg.sim.label_blobs = f() as u32,
            "fps" => cfg.sim.fps = f(),
            "front_m" => cfg.tracker.support.front_margin_m = f(),
            "pose_noise_sigmas" => cfg.interlock.pose_noise_sigmas = f(),
            "seeds" => seeds = v.split(',').map(|s| s.parse().expect("seed")).collect(),
            "patterns" => patterns = v.split(',').map(|s| s.parse().expect("pattern")).collect(),
            _ => panic!("{k}: unknown key"),
        }
    }
    let opts = TrialOptions::default();
    let mut all = Vec::new();
    for &seed in &seeds {
        for &p in &patterns {
            let spec =
                TrialSpec { kind: TrialKind::Success(Pattern::all()[p]), mode: Mode::Strokerd, run: 0, seed };
            let c = trial_config(&cfg, &spec);
            let mut probe = Probe { sigmas: c.interlock.pose_noise_sigmas, ..Probe::default() };
            let r = run_trial_hooked(&c, &spec, &opts, None, &mut probe).expect("trial runs");
            let label = format!(
                "seed {seed} {}: completed {} trip {} at {:.2} s, path max {:.1} mm",
                spec.kind.name(),
                r.completed,
                r.trip_code,
                r.trip_t_s,
                r.path_max_m * 1e3
            );
            // Healthy tracking only: up to the trip (after it the robot stands where it stopped).
            let end = if probe.trip.is_some() { probe.trip_t_s } else { f64::INFINITY };
            if let Some(t) = probe.trip {
                println!(
                    "trip {:?} value {:.3} limit {:.3} on the sample captured at {:.2} s",
                    t.reason, t.value, t.limit, probe.trip_t_s
                );
            }
            let rows: Vec<Row> = probe.rows.into_iter().filter(|x| x.t_s <= end).collect();
            summary(&label, &rows);
            all.extend(rows);
        }
    }
    summary("all", &all);
}
