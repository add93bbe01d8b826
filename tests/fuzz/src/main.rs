//! `strokerd-fuzz`: runs the fuzz targets and prints, per target, inputs run, distinct
//! outcomes (the path proxy, see docs/fuzzing.md), crashes and time.
//!
//! Each target runs in a child process (this binary with `--child`) so that an abort (which
//! `catch_unwind` cannot stop) costs one input, not the run: the child's SIGABRT handler saves
//! the input, and the supervisor restarts the target with the next seed for what is left.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};
use strokerd_fuzz::engine::{self, RunConfig};
use strokerd_fuzz::{abort_guard, seeds, targets};

const USAGE: &str = "usage: strokerd-fuzz [--inputs N] [--seed S] [--target NAME]... [--crashes DIR] [--recording BAG] [--list]";

/// Restarts after aborts per target before giving up on it.
const MAX_RESTARTS: u32 = 20;

/// Inputs between two progress lines of a child (what an abort can leave uncounted).
const PROGRESS_EVERY: u64 = 10_000;

struct Args {
    inputs: u64,
    seed: u64,
    targets: Vec<String>,
    crashes: PathBuf,
    recording: Option<PathBuf>,
    list: bool,
    child: bool,
    abort_file: Option<PathBuf>,
}

fn parse_args() -> Result<Args, String> {
    let mut a = Args {
        inputs: 1_000_000,
        seed: 1,
        targets: Vec::new(),
        crashes: PathBuf::from("fuzz-crashes"),
        recording: None,
        list: false,
        child: false,
        abort_file: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(arg) = it.next() {
        let mut value = |name: &str| it.next().ok_or_else(|| format!("{name} needs a value\n{USAGE}"));
        match arg.as_str() {
            "--inputs" => {
                a.inputs = value("--inputs")?.parse().map_err(|_| "--inputs takes a count".to_string())?
            }
            "--seed" => {
                a.seed = value("--seed")?.parse().map_err(|_| "--seed takes an integer".to_string())?
            }
            "--target" => a.targets.push(value("--target")?),
            "--crashes" => a.crashes = value("--crashes")?.into(),
            "--recording" => a.recording = Some(value("--recording")?.into()),
            "--abort-file" => a.abort_file = Some(value("--abort-file")?.into()),
            "--list" => a.list = true,
            "--child" => a.child = true,
            "-h" | "--help" => return Err(USAGE.into()),
            other => return Err(format!("unknown argument {other:?}\n{USAGE}")),
        }
    }
    for t in &a.targets {
        if targets::by_name(t).is_none() {
            return Err(format!("no target {t:?} (--list shows them)"));
        }
    }
    Ok(a)
}

fn main() -> ExitCode {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    if args.list {
        for t in targets::all() {
            println!("{:<18} {}", t.name, t.about);
        }
        return ExitCode::SUCCESS;
    }
    if args.child { child(&args) } else { supervise(&args) }
}

/// Runs one target in this process, printing progress and a result line for the supervisor.
fn child(args: &Args) -> ExitCode {
    let Some(target) = args.targets.first().and_then(|t| targets::by_name(t)) else {
        eprintln!("--child needs one --target");
        return ExitCode::from(2);
    };
    if let Some(f) = &args.abort_file
        && let Err(e) = abort_guard::arm(f)
    {
        eprintln!("cannot arm the abort guard at {}: {e}", f.display());
        return ExitCode::from(2);
    }
    let mut corpus = (target.seeds)();
    if let Some(bag) = &args.recording {
        match seeds::from_recording(target.name, bag) {
            Ok(extra) => corpus.extend(extra),
            Err(e) => eprintln!("strokerd-fuzz: no seeds from {}: {e}", bag.display()),
        }
    }
    let cfg = RunConfig { inputs: args.inputs, seed: args.seed, crash_dir: Some(args.crashes.clone()) };
    let r = engine::run_with_progress(&target, &corpus, &cfg, PROGRESS_EVERY, |n| println!("progress {n}"));
    targets::bag::remove_scratch();
    for c in &r.crashes {
        let saved = c.saved.as_deref().map_or("-".to_string(), |p| p.display().to_string());
        println!("crash {saved} {}", c.message.replace('\n', " "));
    }
    println!(
        "result {} {} {} {} {} {}",
        r.inputs,
        r.outcomes,
        r.crashing_inputs,
        r.crashes.len(),
        r.corpus,
        r.elapsed.as_micros()
    );
    ExitCode::SUCCESS
}

#[derive(Default)]
struct Totals {
    inputs: u64,
    outcomes: usize,
    crashing: u64,
    unique: usize,
    aborts: u32,
    micros: u128,
    messages: Vec<String>,
}

fn supervise(args: &Args) -> ExitCode {
    let exe = match std::env::current_exe() {
        Ok(e) => e,
        Err(e) => {
            eprintln!("cannot find this executable: {e}");
            return ExitCode::from(2);
        }
    };
    let chosen: Vec<_> = if args.targets.is_empty() {
        targets::all()
    } else {
        args.targets.iter().filter_map(|t| targets::by_name(t)).collect()
    };
    println!(
        "| target | inputs | distinct outcomes | crashing inputs | distinct crashes | aborts | time (s) | inputs/s |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|");
    let mut any_crash = false;
    for t in chosen {
        let tot = run_target(&exe, args, t.name);
        let secs = tot.micros as f64 / 1e6;
        println!(
            "| {} | {} | {} | {} | {} | {} | {:.1} | {:.0} |",
            t.name,
            tot.inputs,
            tot.outcomes,
            tot.crashing,
            tot.unique,
            tot.aborts,
            secs,
            tot.inputs as f64 / secs.max(1e-6)
        );
        for m in &tot.messages {
            println!("    {} {m}", t.name);
        }
        any_crash |= tot.crashing > 0 || tot.aborts > 0;
    }
    if any_crash { ExitCode::from(1) } else { ExitCode::SUCCESS }
}

/// Runs a target to its input count, restarting its child after an abort.
fn run_target(exe: &Path, args: &Args, name: &str) -> Totals {
    let mut tot = Totals::default();
    let abort_file =
        std::env::temp_dir().join(format!("strokerd-fuzz-abort-{}-{name}.bin", std::process::id()));
    let mut restarts = 0;
    while tot.inputs < args.inputs {
        let mut cmd = Command::new(exe);
        cmd.args(["--child", "--target", name, "--inputs"])
            .arg((args.inputs - tot.inputs).to_string())
            .arg("--seed")
            .arg((args.seed + u64::from(restarts)).to_string())
            .arg("--crashes")
            .arg(&args.crashes)
            .arg("--abort-file")
            .arg(&abort_file);
        if let Some(r) = &args.recording {
            cmd.arg("--recording").arg(r);
        }
        let started = std::time::Instant::now();
        let mut child = match cmd.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn() {
            Ok(c) => c,
            Err(e) => {
                tot.messages.push(format!("cannot start the child: {e}"));
                return tot;
            }
        };
        let (mut progress, mut result) = (0u64, None);
        if let Some(out) = child.stdout.take() {
            for line in BufReader::new(out).lines().map_while(Result::ok) {
                if let Some(n) = line.strip_prefix("progress ") {
                    progress = n.parse().unwrap_or(progress);
                } else if let Some(c) = line.strip_prefix("crash ") {
                    tot.messages.push(format!("crash: {c}"));
                } else if let Some(r) = line.strip_prefix("result ") {
                    result = Some(r.split(' ').map(|x| x.parse::<u128>().unwrap_or(0)).collect::<Vec<_>>());
                }
            }
        }
        let stderr =
            child.stderr.take().map(|e| std::io::read_to_string(e).unwrap_or_default()).unwrap_or_default();
        let status = child.wait();
        match result {
            Some(r) if r.len() == 6 => {
                tot.inputs += r[0] as u64;
                tot.outcomes = tot.outcomes.max(r[1] as usize);
                tot.crashing += r[2] as u64;
                tot.unique += r[3] as usize;
                tot.micros += r[5];
            }
            _ => {
                // Died: count the inputs it reported (conservatively) and keep the input.
                tot.inputs += progress + 1;
                tot.crashing += 1;
                tot.aborts += 1;
                tot.micros += started.elapsed().as_micros();
                let input = std::fs::read(&abort_file).unwrap_or_default();
                let saved = engine::save(&args.crashes, name, "abort", &input)
                    .map_or("-".to_string(), |p| p.display().to_string());
                let why = stderr.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("").to_string();
                tot.messages.push(format!("abort ({status:?}): {saved} {why}"));
                restarts += 1;
                if restarts > MAX_RESTARTS {
                    tot.messages.push(format!("stopped after {MAX_RESTARTS} restarts"));
                    break;
                }
            }
        }
    }
    let _ = std::fs::remove_file(&abort_file);
    tot
}
