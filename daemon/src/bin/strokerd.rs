//! `strokerd`: the stroking daemon. In this version: `model` (build the one-time model and write
//! it out) and `check-config`.

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;
use strokerd::config::Config;
use strokerd::model_job::{ModelInput, run_model};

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
