//! `strokerd`: the stroking daemon. In this version: `model` (build the one-time model and write
//! it out), `sim` (render a scene of the simulated world) and `check-config`.

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;
use strokerd::camera::sim::{Axes, SpeedLevel};
use strokerd::config::Config;
use strokerd::model_job::{ModelInput, run_model};
use strokerd::sim_job::{SimJob, SimMotion, run_sim};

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
        /// Configuration file (TOML), validated; the scene options are the flags below.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// Scene length (s).
        #[arg(long, default_value_t = 5.0)]
        seconds: f64,
        /// Frames per second (30, 60 or 90 as the D435).
        #[arg(long, default_value_t = 30.0)]
        fps: f64,
        /// Body shape seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// still | pitch | yaw | both (the paper's Table I axes).
        #[arg(long, default_value = "both")]
        motion: String,
        /// lower | middle | higher (Table I) or evaluation (0.45 / 0.50 deg/s).
        #[arg(long, default_value = "higher")]
        speed: String,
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
            eprintln!("strokerd: error {}: {e}", e.code());
            ExitCode::from(2)
        }),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Sim { config, out, seconds, fps, seed, motion, speed } => {
            if let Err(code) = load(config.as_ref()) {
                return code;
            }
            let axes = match motion.as_str() {
                "still" => None,
                "pitch" => Some(Axes::Pitch),
                "yaw" => Some(Axes::Yaw),
                "both" => Some(Axes::Both),
                other => {
                    eprintln!("strokerd: error 502: --motion {other}: expected still, pitch, yaw or both");
                    return ExitCode::from(2);
                }
            };
            let motion = match (axes, speed.as_str()) {
                (None, _) => SimMotion::Still,
                (Some(a), "lower") => SimMotion::Table1(a, SpeedLevel::Lower),
                (Some(a), "middle") => SimMotion::Table1(a, SpeedLevel::Middle),
                (Some(a), "higher") => SimMotion::Table1(a, SpeedLevel::Higher),
                (Some(a), "evaluation") => SimMotion::Evaluation(a),
                (_, other) => {
                    eprintln!(
                        "strokerd: error 502: --speed {other}: expected lower, middle, higher or evaluation"
                    );
                    return ExitCode::from(2);
                }
            };
            let valid = seconds.is_finite()
                && seconds > 0.0
                && seconds <= 3600.0
                && [30.0, 60.0, 90.0].contains(&fps);
            if !valid {
                eprintln!("strokerd: error 502: --seconds must be in (0, 3600] and --fps one of 30, 60, 90");
                return ExitCode::from(2);
            }
            match run_sim(&SimJob { seconds, fps, seed, motion }, &out) {
                Ok(s) => {
                    println!(
                        "sim: {} frames ({seconds} s at {fps} fps) rendered in {:.2} s = {:.1} fps ({:.1}x real time)",
                        s.frames,
                        s.render_s,
                        s.frames as f64 / s.render_s,
                        seconds / s.render_s
                    );
                    println!(
                        "wrote {}/{{frames.bin, ground_truth.json, depth_*.png, labels_*.png}}",
                        out.display()
                    );
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("strokerd: error {}: {e}", e.code());
                    ExitCode::from(1)
                }
            }
        }
        Command::CheckConfig { file } => match Config::load(&file) {
            Ok(c) => {
                println!("{}: ok", file.display());
                println!("{c:#?}");
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("strokerd: error {}: {e}", e.code());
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
                        eprintln!("strokerd: error {}: {e}", e.code());
                        return ExitCode::from(2);
                    }
                }
            };
            match run_model(&input, &cfg, &out) {
                Ok((summary, _)) => {
                    println!("{summary}");
                    println!("wrote {}/{{P.ply, mesh.ply, path.ply, contact_poses.csv}}", out.display());
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("strokerd: error {}: {e}", e.code());
                    ExitCode::from(1)
                }
            }
        }
    }
}
