//! Wake-up latency of the control loop's `PeriodicTimer`, measured the way cyclictest measures
//! its own: a loop on an absolute-time schedule, the lateness of each wake-up against the
//! deadline it slept to, with a small fixed amount of work per cycle. `scripts/bench_control.sh`
//! runs this and cyclictest back to back and compares them.
//!
//!   cargo bench -p strokerd --bench control_jitter -- [--seconds 30] [--period-us 10000]
//!       [--work-iters 20000] [--fifo PRIO] [--cpu N] [--dma-latency US] [--hist FILE]
//!
//! `--fifo`, `--cpu` and mlockall are tried and reported; a refusal is a warning, not an error.
//! `--dma-latency 0` holds `/dev/cpu_dma_latency` at 0 µs for the run (no deep C-states), as
//! cyclictest does by default, so that the two are compared under the same power management.
//! `--hist FILE` writes one `latency_us count` line per 1 µs bin (floor), the format the script
//! reads for every column.

use std::hint::black_box;
use std::io::Write;

use strokerd::rt::{PeriodicTimer, lock_memory, now_ns, set_affinity, set_fifo};

struct Args {
    seconds: f64,
    period_us: u64,
    work_iters: u64,
    fifo: Option<i32>,
    cpu: Option<usize>,
    dma_latency: Option<i32>,
    hist: Option<String>,
}

fn parse() -> Result<Args, String> {
    let mut a = Args {
        seconds: 30.0,
        period_us: 10_000,
        work_iters: 20_000,
        fifo: None,
        cpu: None,
        dma_latency: None,
        hist: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(k) = it.next() {
        let mut val = || it.next().ok_or(format!("{k} needs a value"));
        match k.as_str() {
            "--bench" => {}
            "--seconds" => a.seconds = val()?.parse().map_err(|e| format!("--seconds: {e}"))?,
            "--period-us" => a.period_us = val()?.parse().map_err(|e| format!("--period-us: {e}"))?,
            "--work-iters" => a.work_iters = val()?.parse().map_err(|e| format!("--work-iters: {e}"))?,
            "--fifo" => a.fifo = Some(val()?.parse().map_err(|e| format!("--fifo: {e}"))?),
            "--cpu" => a.cpu = Some(val()?.parse().map_err(|e| format!("--cpu: {e}"))?),
            "--dma-latency" => {
                a.dma_latency = Some(val()?.parse().map_err(|e| format!("--dma-latency: {e}"))?)
            }
            "--hist" => a.hist = Some(val()?),
            other => return Err(format!("unknown argument {other}")),
        }
    }
    if !(a.seconds.is_finite() && a.seconds > 0.0 && a.seconds <= 3600.0) {
        return Err("--seconds must be in (0, 3600]".into());
    }
    Ok(a)
}

/// The fixed work of one cycle: an integer hash chain the optimiser cannot remove.
fn work(iters: u64, seed: u64) -> u64 {
    let mut x = seed | 1;
    for _ in 0..iters {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
    }
    black_box(x)
}

/// Nearest-rank percentile of sorted values.
fn pct(sorted: &[u64], p: f64) -> u64 {
    if sorted.is_empty() {
        return 0;
    }
    let rank = ((p / 100.0) * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

fn main() {
    let a = match parse() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("control_jitter: {e}");
            std::process::exit(2);
        }
    };
    let report = |what: &str, r: Result<(), strokerd::rt::RtError>| match r {
        Ok(()) => println!("rt: {what}: granted"),
        Err(e) => println!("rt: {what}: WARNING {e}"),
    };
    report("mlockall", lock_memory());
    if let Some(p) = a.fifo {
        report(&format!("SCHED_FIFO {p}"), set_fifo(p));
    }
    if let Some(c) = a.cpu {
        report(&format!("affinity cpu {c}"), set_affinity(&[c]));
    }
    // The PM QoS request lasts as long as the file stays open.
    let _qos = a.dma_latency.and_then(|us| {
        let f = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/cpu_dma_latency")
            .and_then(|mut f| f.write_all(&us.to_ne_bytes()).map(|()| f));
        match &f {
            Ok(_) => println!("rt: /dev/cpu_dma_latency {us} us: held"),
            Err(e) => println!("rt: /dev/cpu_dma_latency {us} us: WARNING {e}"),
        }
        f.ok()
    });
    let period_ns = a.period_us.saturating_mul(1000);
    let cycles = ((a.seconds * 1e9) / period_ns.max(1) as f64).ceil().max(1.0) as usize;
    let mut timer = match PeriodicTimer::new(period_ns) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("control_jitter: {e}");
            std::process::exit(2);
        }
    };
    // Preallocated: the loop itself does not allocate.
    let mut lat = vec![0u64; cycles];
    let mut work_ns = vec![0u64; cycles];
    let (mut skipped, mut misses, mut acc) = (0u64, 0u64, 0u64);
    for (l, wn) in lat.iter_mut().zip(work_ns.iter_mut()) {
        // Lateness against the deadline slept to, as cyclictest measures it (an overrun that
        // skipped grid points counts in full, not modulo the period as `Wake::latency_ns` does).
        let deadline = timer.next_deadline_ns();
        let w = timer.wait();
        *l = w.woke_ns.saturating_sub(deadline);
        skipped += w.skipped;
        acc = acc.wrapping_add(work(a.work_iters, w.cycle));
        let done = now_ns();
        *wn = done.saturating_sub(w.woke_ns);
        misses += u64::from(timer.deadline_missed(done));
    }
    black_box(acc);
    let mut sorted = lat.clone();
    sorted.sort_unstable();
    work_ns.sort_unstable();
    let us = |ns: u64| ns as f64 / 1000.0;
    println!(
        "control_jitter: {cycles} cycles at {} us, work median {:.1} us max {:.1} us, {misses} deadline \
         misses, {skipped} skipped",
        a.period_us,
        us(pct(&work_ns, 50.0)),
        us(pct(&work_ns, 100.0)),
    );
    println!(
        "control_jitter latency us: min {:.1} median {:.1} p99 {:.1} p99.9 {:.1} max {:.1}",
        us(sorted[0]),
        us(pct(&sorted, 50.0)),
        us(pct(&sorted, 99.0)),
        us(pct(&sorted, 99.9)),
        us(pct(&sorted, 100.0)),
    );
    if let Some(path) = a.hist {
        let mut bins: Vec<(u64, u64)> = Vec::new();
        for &ns in &sorted {
            let b = ns / 1000;
            match bins.last_mut() {
                Some((v, n)) if *v == b => *n += 1,
                _ => bins.push((b, 1)),
            }
        }
        let text: String = bins.iter().map(|(v, n)| format!("{v} {n}\n")).collect();
        if let Err(e) = std::fs::File::create(&path).and_then(|mut f| f.write_all(text.as_bytes())) {
            eprintln!("control_jitter: cannot write {path}: {e}");
            std::process::exit(1);
        }
    }
}
