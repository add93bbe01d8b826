//! `strokerd`: the stroking daemon. In this version: `model` (build the one-time model and write
//! it out), `sim` (render a scene of the simulated world) and `check-config`.

use clap::{Parser, Subcommand};

/// `println!` that never panics: a closed stdout (`strokerd check-config FILE | head`) ends the
/// output, not the process with a panic.
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}

/// `eprintln!` that never panics when stderr is closed.
macro_rules! err {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($t)*);
    }};
}
use std::path::PathBuf;
use std::process::ExitCode;
use strokerd::camera::sim::{Axes, SpeedLevel};
use strokerd::config::Config;
use strokerd::model_job::{ModelInput, run_model};
use strokerd::run::{RunOptions, run};
use strokerd::sim_job::{SimMotion, run_sim};

#[derive(Parser)]
#[command(name = "strokerd", version, about = "Back-stroking daemon for the Toyota HSR")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Build the model (P, normals, mesh, stroke path, contact poses) and write it as PLY/CSV.
    Model {
        /// A RealSense .bag recording or a .ply cloud (camera frame, metres).
        #[arg(long, conflicts_with = "synthetic", required_unless_present = "synthetic")]
        input: Option<PathBuf>,
        /// Use the built-in synthetic back instead of a file.
        #[arg(long)]
        synthetic: bool,
        /// Seed of the synthetic back's shape and noise.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Depth frame of a .bag to use (0 = first).
        #[arg(long, default_value_t = 0)]
        frame: usize,
        /// Configuration file (TOML); built-in defaults when omitted.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
    },
    /// Render a scene of the simulated world (recording, ground truth, PNG previews).
    Sim {
        /// Configuration file (TOML); its [sim] section describes the scene, the flags override it.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// Scene length (s).
        #[arg(long, default_value_t = 5.0)]
        seconds: f64,
        /// Frames per second (30, 60 or 90 as the D435); overrides [sim] fps.
        #[arg(long)]
        fps: Option<f64>,
        /// Body shape seed; overrides [sim] seed.
        #[arg(long)]
        seed: Option<u64>,
        /// still | pitch | yaw | both: a Table I preset overriding [sim]'s speeds.
        #[arg(long)]
        motion: Option<String>,
        /// lower | middle | higher (Table I) or evaluation (0.45 / 0.50 deg/s).
        #[arg(long, default_value = "higher")]
        speed: String,
    },
    /// Run the daemon: build the model from the first frame, then track and stroke. With
    /// config/sim.toml it performs one stroke on the simulated back and exits.
    Run {
        /// Configuration file (TOML).
        #[arg(long)]
        config: PathBuf,
        /// Keep running after a stroke (as the service does) until SIGTERM/SIGINT.
        #[arg(long)]
        continuous: bool,
        /// Stop (through the jerk-limited stop) and exit after this many seconds.
        #[arg(long)]
        max_seconds: Option<f64>,
        /// Write every control cycle (the command stream) as CSV to this file.
        #[arg(long)]
        record: Option<PathBuf>,
    },
    /// Reproduce the paper's experiments in simulation (success rate over Table I's patterns,
    /// Tables III and IV over Table II's conditions) for the paper's method and ours, with the
    /// whole daemon stack in lockstep with the simulator; writes tables, CSV/JSON and PNG plots.
    Eval {
        /// Base configuration (TOML); each trial changes only the seed, the motion and the mode.
        #[arg(long)]
        config: PathBuf,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// Runs per Table I pattern and mode (the paper: 5) [default: 5]; with --sweep, runs
        /// per pattern and grid point [default: the sweep file's].
        #[arg(long)]
        runs: Option<u32>,
        /// Runs per Table II condition and mode.
        #[arg(long, default_value_t = 1)]
        condition_runs: u32,
        /// Seed of the first run [default: 1; with --sweep, the sweep file's].
        #[arg(long)]
        seed: Option<u64>,
        /// paper | strokerd | both [default: both; --sweep runs strokerd only].
        #[arg(long)]
        mode: Option<String>,
        /// Success tolerance: the ball's largest distance from the true path while following (m).
        #[arg(long, default_value_t = 0.03)]
        tolerance_m: f64,
        /// Length of the conditions without a stroke, C1-C3 (s).
        #[arg(long, default_value_t = 30.0)]
        track_only_s: f64,
        /// A stroke not done within this many simulated seconds fails [default: 60; with
        /// --sweep, the sweep file's].
        #[arg(long)]
        max_s: Option<f64>,
        /// Modelled capture-to-sample latency (s).
        #[arg(long, default_value_t = 0.04)]
        latency_s: f64,
        /// Worker threads.
        #[arg(long, default_value_t = 2)]
        jobs: usize,
        /// Run the success-rate strokes on through the retreat home instead of ending them when
        /// the lift-off at G completes (a trip in the retreat then fails the run).
        #[arg(long)]
        through_retreat: bool,
        /// Run only these patterns or conditions (repeatable): C1..C6, pitch/lower, yaw/higher, ...
        #[arg(long)]
        only: Vec<String>,
        /// Run the fault campaign instead (docs/fault_campaign.md): every fault class injected
        /// `--injections` times, forked off clean strokes on seeded runs.
        #[arg(long)]
        campaign: bool,
        /// Injections per fault class in the campaign.
        #[arg(long, default_value_t = 100)]
        injections: u32,
        /// Injections per fault class forked off one clean stroke in the campaign (fewer means
        /// more clean strokes and a longer run).
        #[arg(long, default_value_t = strokerd::eval::campaign::DEFAULT_PER_STROKE)]
        per_stroke: u32,
        /// Inject only this fault class in the campaign (repeatable; default all): camera_freeze,
        /// towel, arm_across, ... (docs/fault_campaign.md, "Classes").
        #[arg(long = "class")]
        class: Vec<String>,
        /// Run the robustness sweep in this file instead (config/sweep.toml,
        /// docs/robustness.md): strokes at grid points around the [sim] defaults, one knob at a
        /// time plus combined corners, in strokerd mode.
        #[arg(long, conflicts_with_all = ["campaign", "only", "condition_runs", "track_only_s", "injections", "per_stroke", "class"])]
        sweep: Option<PathBuf>,
    },
    /// Replay a RealSense .bag recording through the model and the tracker threads (no robot):
    /// the model from its first depth frame, then every later frame tracked; prints a summary
    /// and writes one CSV line per tracked frame. Needs no librealsense.
    Replay {
        /// The recording (ROS 1 bag v2, as librealsense writes them).
        bag: PathBuf,
        /// Configuration file (TOML); built-in defaults when omitted.
        #[arg(long)]
        config: Option<PathBuf>,
        /// recorded (frames at their recorded times) | fast (as fast as the tracker goes).
        #[arg(long, default_value = "recorded")]
        speed: String,
        /// Per-frame CSV (seq, time, fitness, RMSE, iterations, timing, translation).
        #[arg(long)]
        csv: Option<PathBuf>,
    },
    /// Validate a configuration file without running anything.
    CheckConfig {
        /// The TOML file.
        file: PathBuf,
    },
}

fn load(config: Option<&PathBuf>) -> Result<Config, ExitCode> {
    match config {
        None => Ok(Config::defaults()),
        Some(p) => Config::load(p).map_err(|e| {
            err!("strokerd: error {}: {e}", e.code());
            ExitCode::from(2)
        }),
    }
}

fn run_daemon(
    config: &PathBuf,
    continuous: bool,
    max_seconds: Option<f64>,
    record: Option<PathBuf>,
) -> ExitCode {
    let cfg = match load(Some(config)) {
        Ok(c) => c,
        Err(code) => return code,
    };
    if let Some(m) = max_seconds
        && !(m.is_finite() && m > 0.0)
    {
        err!("strokerd: error 502: --max-seconds {m}: expected a positive number of seconds");
        return ExitCode::from(2);
    }
    err!("strokerd: effective config from {}:\n{cfg:#?}", config.display());
    match run(&cfg, &RunOptions { continuous, max_seconds, record_csv: record, alloc_probe: None }) {
        Ok(s) => {
            out!("{}", s.json);
            if s.completed || s.signalled || continuous { ExitCode::SUCCESS } else { ExitCode::from(3) }
        }
        Err(e) => {
            err!("strokerd: error {}: {e}", e.code());
            ExitCode::from(1)
        }
    }
}

/// `strokerd eval --campaign`: prints the table; exit 0 when every target is met, 3 when not.
fn run_campaign(config: &PathBuf, opts: &strokerd::eval::campaign::CampaignOptions) -> ExitCode {
    let cfg = match load(Some(config)) {
        Ok(c) => c,
        Err(code) => return code,
    };
    match strokerd::eval::campaign::run_campaign(&cfg, opts) {
        Ok(r) => {
            out!("{}", r.table);
            out!("{}", r.cost);
            for f in &r.files {
                out!("  {}", f.display());
            }
            ExitCode::from(if r.failures.is_empty() { 0 } else { 3 })
        }
        Err(e) => {
            err!("strokerd: error {}: {e}", e.code());
            ExitCode::from(if matches!(e, strokerd::eval::EvalError::Option { .. }) { 2 } else { 1 })
        }
    }
}

/// What the command line changes of a sweep file's `[sweep]`.
struct SweepOverrides {
    runs: Option<u32>,
    seed: Option<u64>,
    max_s: Option<f64>,
}

/// `strokerd eval --sweep`: prints the table and, apart, what the run cost; exit 0 when every
/// stroke ran (whatever their outcome: the table is the finding), 2 for a bad sweep file.
fn run_sweep(
    config: &PathBuf,
    file: &std::path::Path,
    over: SweepOverrides,
    opts: &strokerd::eval::sweep::SweepOptions,
) -> ExitCode {
    let cfg = match load(Some(config)) {
        Ok(c) => c,
        Err(code) => return code,
    };
    let mut plan = match strokerd::eval::sweep_config::load_sweep(file, &cfg) {
        Ok(p) => p,
        Err(e) => {
            err!("strokerd: error {}: {e}", e.code());
            return ExitCode::from(2);
        }
    };
    plan.runs = over.runs.unwrap_or(plan.runs);
    plan.seed = over.seed.unwrap_or(plan.seed);
    plan.max_s = over.max_s.unwrap_or(plan.max_s);
    match strokerd::eval::sweep::run_sweep(&cfg, &plan, opts) {
        Ok(r) => {
            out!("{}", r.table);
            out!("{}", r.cost);
            out!("wrote:");
            for f in &r.files {
                out!("  {}", f.display());
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            err!("strokerd: error {}: {e}", e.code());
            ExitCode::from(if matches!(e, strokerd::eval::EvalError::Option { .. }) { 2 } else { 1 })
        }
    }
}

/// `strokerd eval`: prints the tables and how long it took; exit 0 when every trial ran.
fn eval(config: &PathBuf, opts: strokerd::eval::EvalOptions) -> ExitCode {
    let cfg = match load(Some(config)) {
        Ok(c) => c,
        Err(code) => return code,
    };
    match strokerd::eval::run_eval(&cfg, &opts) {
        Ok(r) => {
            out!("{}", r.tables);
            out!("eval: {} trials in {:.1} s wall time; wrote:", r.results.len(), r.wall_s);
            for f in &r.files {
                out!("  {}", f.display());
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            err!("strokerd: error {}: {e}", e.code());
            ExitCode::from(if matches!(e, strokerd::eval::EvalError::Option { .. }) { 2 } else { 1 })
        }
    }
}

/// `strokerd replay`: exit 0 when the whole recording was replayed.
fn replay(
    config: Option<&PathBuf>,
    bag: &std::path::Path,
    speed: &str,
    csv: Option<&std::path::Path>,
) -> ExitCode {
    use strokerd::camera::bag_replay::ReplaySpeed;
    let cfg = match load(config) {
        Ok(c) => c,
        Err(code) => return code,
    };
    let Some(speed) = ReplaySpeed::parse(speed) else {
        err!("strokerd: error 502: --speed {speed}: expected recorded or fast");
        return ExitCode::from(2);
    };
    match strokerd::replay_job::run_replay(&cfg, bag, speed, csv) {
        Ok(s) => {
            let (fit, vis) = s.fitness_min();
            let (med, max) = s.track_ms();
            out!(
                "replay {}: {} ({} depth frames, colour {}): model from frame 0, then {} delivered, {} tracked, \
                 {} dropped in {:.2} s; fitness min {fit:.3} (visible {vis:.3}); tracker median {med:.2} ms, \
                 worst {max:.2} ms; terms off: {}",
                bag.display(),
                s.device_name.as_deref().unwrap_or("unnamed device"),
                s.frames_in_file,
                if s.colour { "aligned" } else { "none or not aligned" },
                s.delivered,
                s.tracked,
                s.dropped,
                s.wall_s,
                s.disabled_text(),
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            err!("strokerd: error {}: {e}", e.code());
            ExitCode::from(1)
        }
    }
}

fn main() -> ExitCode {
    // First: on a CPU older than the build's target, say so instead of dying of SIGILL.
    if let Some(m) = strokerd::rt::cpu::unsupported() {
        err!("strokerd: {m}");
        return ExitCode::from(2);
    }
    let cli = Cli::parse();
    match cli.command {
        Command::Eval {
            config,
            out,
            runs,
            condition_runs,
            seed,
            mode,
            tolerance_m,
            track_only_s,
            max_s,
            latency_s,
            jobs,
            only,
            through_retreat,
            campaign,
            injections,
            per_stroke,
            class,
            sweep,
        } => {
            if let Some(file) = sweep {
                if let Some(m) = mode.as_deref()
                    && m != "strokerd"
                {
                    err!("strokerd: error 1400: --mode {m}: the sweep runs strokerd's tracker only");
                    return ExitCode::from(2);
                }
                let opts = strokerd::eval::sweep::SweepOptions {
                    tolerance_m,
                    latency_s,
                    through_retreat,
                    jobs,
                    out,
                };
                return run_sweep(&config, &file, SweepOverrides { runs, seed, max_s }, &opts);
            }
            let (runs, seed, max_s) = (runs.unwrap_or(5), seed.unwrap_or(1), max_s.unwrap_or(60.0));
            let mode = mode.unwrap_or_else(|| "both".into());
            if campaign {
                use strokerd::eval::faults::FaultClass;
                let mut classes = Vec::new();
                for name in &class {
                    let Some(c) = FaultClass::from_name(name) else {
                        let all: Vec<&str> = FaultClass::ALL.iter().map(|c| c.name()).collect();
                        err!("strokerd: error 1400: --class {name}: expected one of {}", all.join(", "));
                        return ExitCode::from(2);
                    };
                    classes.push(c);
                }
                let opts = strokerd::eval::campaign::CampaignOptions {
                    injections,
                    per_stroke,
                    seed,
                    jobs,
                    out,
                    classes,
                };
                return run_campaign(&config, &opts);
            }
            use strokerd::eval::scenario::Mode;
            let modes = match mode.as_str() {
                "paper" => vec![Mode::Paper],
                "strokerd" => vec![Mode::Strokerd],
                "both" => Mode::ALL.to_vec(),
                other => {
                    err!("strokerd: error 1400: --mode {other}: expected paper, strokerd or both");
                    return ExitCode::from(2);
                }
            };
            let trial = strokerd::eval::lockstep::TrialOptions {
                latency_s,
                track_only_s,
                max_s,
                operator_rearm: false,
                timing_reps: 0,
                through_retreat,
            };
            let opts = strokerd::eval::EvalOptions {
                runs,
                condition_runs,
                seed,
                modes,
                tolerance_m,
                trial,
                jobs,
                out,
                only,
            };
            eval(&config, opts)
        }
        Command::Run { config, continuous, max_seconds, record } => {
            run_daemon(&config, continuous, max_seconds, record)
        }
        Command::Sim { config, out, seconds, fps, seed, motion, speed } => {
            let cfg = match load(config.as_ref()) {
                Ok(c) => c,
                Err(code) => return code,
            };
            let mut sim = cfg.sim.clone();
            if let Some(f) = fps {
                sim.fps = f;
            }
            if let Some(s) = seed {
                sim.seed = s;
            }
            let mut scene = match sim.to_config() {
                Ok(s) => s,
                Err(e) => {
                    err!("strokerd: error {}: {e}", e.code());
                    return ExitCode::from(2);
                }
            };
            let axes = match motion.as_deref() {
                None => None,
                Some("still") => Some(None),
                Some("pitch") => Some(Some(Axes::Pitch)),
                Some("yaw") => Some(Some(Axes::Yaw)),
                Some("both") => Some(Some(Axes::Both)),
                Some(other) => {
                    err!("strokerd: error 502: --motion {other}: expected still, pitch, yaw or both");
                    return ExitCode::from(2);
                }
            };
            if let Some(axes) = axes {
                let preset = match (axes, speed.as_str()) {
                    (None, _) => SimMotion::Still,
                    (Some(a), "lower") => SimMotion::Table1(a, SpeedLevel::Lower),
                    (Some(a), "middle") => SimMotion::Table1(a, SpeedLevel::Middle),
                    (Some(a), "higher") => SimMotion::Table1(a, SpeedLevel::Higher),
                    (Some(a), "evaluation") => SimMotion::Evaluation(a),
                    (_, other) => {
                        err!(
                            "strokerd: error 502: --speed {other}: expected lower, middle, higher or evaluation"
                        );
                        return ExitCode::from(2);
                    }
                };
                scene.body.motion = preset.waist();
            }
            if !(seconds.is_finite() && seconds > 0.0 && seconds <= 3600.0) {
                err!("strokerd: error 502: --seconds {seconds}: expected (0, 3600]");
                return ExitCode::from(2);
            }
            let fps = scene.fps;
            match run_sim(&scene, seconds, &out) {
                Ok(s) => {
                    out!(
                        "sim: {} frames ({seconds} s at {fps} fps) rendered in {:.2} s = {:.1} fps ({:.1}x real time)",
                        s.frames,
                        s.render_s,
                        s.frames as f64 / s.render_s,
                        seconds / s.render_s
                    );
                    out!(
                        "wrote {}/{{frames.bin, ground_truth.json, depth_*.png, labels_*.png}}",
                        out.display()
                    );
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    err!("strokerd: error {}: {e}", e.code());
                    ExitCode::from(1)
                }
            }
        }
        Command::Replay { bag, config, speed, csv } => replay(config.as_ref(), &bag, &speed, csv.as_deref()),
        Command::CheckConfig { file } => match Config::load(&file) {
            Ok(c) => {
                out!("{}: ok", file.display());
                out!("{c:#?}");
                ExitCode::SUCCESS
            }
            Err(e) => {
                err!("strokerd: error {}: {e}", e.code());
                ExitCode::from(2)
            }
        },
        Command::Model { input, synthetic, seed, frame, config, out } => {
            let cfg = match load(config.as_ref()) {
                Ok(c) => c,
                Err(code) => return code,
            };
            let input = if synthetic {
                ModelInput::Synthetic { seed }
            } else {
                let path = input.expect("clap requires --input without --synthetic");
                match ModelInput::from_path(&path, frame) {
                    Ok(i) => i,
                    Err(e) => {
                        err!("strokerd: error {}: {e}", e.code());
                        return ExitCode::from(2);
                    }
                }
            };
            match run_model(&input, &cfg, &out) {
                Ok((summary, _)) => {
                    out!("{summary}");
                    out!("wrote {}/{{P.ply, mesh.ply, path.ply, contact_poses.csv}}", out.display());
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    err!("strokerd: error {}: {e}", e.code());
                    ExitCode::from(1)
                }
            }
        }
    }
}
