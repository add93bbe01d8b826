//! The in-process fuzzing loop: seeds first, then seeded mutations of the corpus, every input
//! under `catch_unwind`; an input with a new [`Outcome`] joins the corpus (outcome-guided, the
//! cheap stand-in for coverage feedback), a panicking one is a crash, saved to disk.

use crate::abort_guard;
use crate::mutate::mutate;
use crate::outcome::{Outcome, normalise};
use std::cell::{Cell, RefCell};
use std::collections::hash_map::Entry;
use std::collections::{HashMap, HashSet};
use std::hash::{DefaultHasher, Hash, Hasher};
use std::panic::{self, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::Once;
use std::time::{Duration, Instant};

/// One fuzz target: a real parser behind `fn(&[u8])`.
#[derive(Clone, Copy)]
pub struct Target {
    /// Short name (the crash directory's and the command line's).
    pub name: &'static str,
    /// What it runs, in a line (printed by `--list`).
    pub about: &'static str,
    /// Runs the parser on one input; a panic is a crash.
    pub run: fn(&[u8]) -> Outcome,
    /// Longest input the engine makes.
    pub max_len: usize,
    /// The built-in seeds (real inputs: shipped files, our encoders' output, librealsense bags).
    pub seeds: fn() -> Vec<Vec<u8>>,
    /// A structure-aware mutation tried on half the inputs (false: nothing to mutate there,
    /// the byte mutation runs instead), for formats where a blind byte rarely lands on a field.
    pub structured: Option<fn(&mut fastrand::Rng, &mut [u8]) -> bool>,
}

/// How long and from where a run goes.
#[derive(Debug, Clone)]
pub struct RunConfig {
    /// Inputs to run, seeds included.
    pub inputs: u64,
    /// PRNG seed: the same seed and corpus give the same inputs.
    pub seed: u64,
    /// Where crashing inputs go (`DIR/<target>/crash-<signature>.bin`); none: kept in memory.
    pub crash_dir: Option<PathBuf>,
}

/// One distinct crash: its panic message (with location) and the first input that caused it.
#[derive(Debug, Clone)]
pub struct Crash {
    /// `file:line:col: message`.
    pub message: String,
    /// The input.
    pub input: Vec<u8>,
    /// Where it was saved, if it was.
    pub saved: Option<PathBuf>,
}

/// What a run did.
#[derive(Debug, Clone)]
pub struct Report {
    /// Inputs run.
    pub inputs: u64,
    /// Distinct outcomes seen (the path proxy).
    pub outcomes: usize,
    /// Inputs that panicked.
    pub crashing_inputs: u64,
    /// Distinct crashes (by panic location and message shape).
    pub crashes: Vec<Crash>,
    /// Corpus size at the end (seeds plus inputs kept for a new outcome).
    pub corpus: usize,
    /// Wall time of the loop.
    pub elapsed: Duration,
}

/// Corpus entries kept at most (older entries are still mutated; new ones stop being added).
const MAX_CORPUS: usize = 8192;

thread_local! {
    static CAPTURING: Cell<bool> = const { Cell::new(false) };
    static LAST_PANIC: RefCell<Option<String>> = const { RefCell::new(None) };
}

/// Installs (once) a panic hook that records a fuzzed input's panic instead of printing it;
/// panics outside the loop (a failing test's assertion) still go to the previous hook.
fn install_panic_hook() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let previous = panic::take_hook();
        panic::set_hook(Box::new(move |info| {
            if CAPTURING.with(Cell::get) {
                let at = info
                    .location()
                    .map_or(String::from("?"), |l| format!("{}:{}:{}", l.file(), l.line(), l.column()));
                let msg = info
                    .payload()
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| info.payload().downcast_ref::<String>().cloned())
                    .unwrap_or_default();
                LAST_PANIC.with(|p| *p.borrow_mut() = Some(format!("{at}: {msg}")));
            } else {
                previous(info);
            }
        }));
    });
}

/// Runs `target` on one input; `Err` carries the panic message.
pub fn run_one(target: &Target, input: &[u8]) -> Result<Outcome, String> {
    install_panic_hook();
    abort_guard::set_current(input);
    CAPTURING.with(|c| c.set(true));
    let r = panic::catch_unwind(AssertUnwindSafe(|| (target.run)(input)));
    CAPTURING.with(|c| c.set(false));
    abort_guard::clear_current();
    r.map_err(|_| LAST_PANIC.with(|p| p.borrow_mut().take()).unwrap_or_else(|| "panic".into()))
}

/// The fuzzing loop.
pub fn run(target: &Target, seeds: &[Vec<u8>], cfg: &RunConfig) -> Report {
    run_with_progress(target, seeds, cfg, u64::MAX, |_| {})
}

/// The fuzzing loop, calling `progress` with the inputs run every `every` inputs.
pub fn run_with_progress(
    target: &Target,
    seeds: &[Vec<u8>],
    cfg: &RunConfig,
    every: u64,
    mut progress: impl FnMut(u64),
) -> Report {
    let start = Instant::now();
    let mut rng = fastrand::Rng::with_seed(cfg.seed);
    let mut corpus: Vec<Vec<u8>> = seeds.iter().map(|s| s[..s.len().min(target.max_len)].to_vec()).collect();
    if corpus.is_empty() {
        corpus.push(Vec::new());
    }
    let mut seen: HashSet<Outcome> = HashSet::new();
    let mut crashes: HashMap<String, Crash> = HashMap::new();
    let mut crash_order = Vec::new();
    let mut crashing_inputs = 0;
    let mut inputs = 0;
    let mut buf = Vec::with_capacity(target.max_len);
    let n_seeds = corpus.len();
    while inputs < cfg.inputs {
        let i = inputs as usize;
        buf.clear();
        if i < n_seeds {
            buf.extend_from_slice(&corpus[i]);
        } else {
            // Newer corpus entries (new outcomes) are picked as often as all the seeds together.
            let pick = if corpus.len() > n_seeds && rng.bool() {
                rng.usize(n_seeds..corpus.len())
            } else {
                rng.usize(..corpus.len())
            };
            buf.extend_from_slice(&corpus[pick]);
            let other = rng.usize(..corpus.len());
            let structured = target.structured.filter(|_| rng.bool()).is_some_and(|f| f(&mut rng, &mut buf));
            if !structured {
                mutate(&mut rng, &mut buf, &corpus[other], target.max_len);
            }
        }
        inputs += 1;
        if inputs % every == 0 {
            progress(inputs);
        }
        match run_one(target, &buf) {
            Ok(o) => {
                if seen.insert(o) && i >= n_seeds && corpus.len() < MAX_CORPUS {
                    corpus.push(buf.clone());
                }
            }
            Err(message) => {
                crashing_inputs += 1;
                let sig = signature(&message);
                if let Entry::Vacant(e) = crashes.entry(sig) {
                    let saved = cfg.crash_dir.as_deref().and_then(|d| save(d, target.name, "crash", &buf));
                    crash_order.push(e.key().clone());
                    e.insert(Crash { message, input: buf.clone(), saved });
                }
            }
        }
    }
    Report {
        inputs,
        outcomes: seen.len(),
        crashing_inputs,
        crashes: crash_order.iter().filter_map(|s| crashes.remove(s)).collect(),
        corpus: corpus.len(),
        elapsed: start.elapsed(),
    }
}

/// A crash's identity: where it panicked and the message's shape.
fn signature(message: &str) -> String {
    normalise(message)
}

/// A stable short name for an input (its content hash).
pub fn input_hash(input: &[u8]) -> String {
    let mut h = DefaultHasher::new();
    input.hash(&mut h);
    format!("{:016x}", h.finish())
}

/// Saves `input` as `dir/<target>/<kind>-<hash>.bin`; None (with a message) when it cannot.
pub fn save(dir: &Path, target: &str, kind: &str, input: &[u8]) -> Option<PathBuf> {
    let d = dir.join(target);
    let p = d.join(format!("{kind}-{}.bin", input_hash(input)));
    match std::fs::create_dir_all(&d).and_then(|_| std::fs::write(&p, input)) {
        Ok(()) => Some(p),
        Err(e) => {
            eprintln!("strokerd-fuzz: cannot save a crashing input to {}: {e}", p.display());
            None
        }
    }
}
