//! `strokectl`: the telemetry client of strokerd.
//!
//! Sends one newline-delimited JSON request to the daemon's Unix socket and prints the reply in
//! words (or, with `--json`, the raw reply lines). `watch` streams samples until interrupted.
//! Exit status: 0 success, 1 the daemon answered with an error, 2 usage, 3 the socket could not
//! be reached or the connection failed.

use clap::{Parser, Subcommand};
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::io::{BufRead, BufReader, Read, Write};
use std::os::unix::net::UnixStream;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

/// Longest reply line accepted (a `stats` reply is a few kB).
const MAX_LINE: u64 = 1 << 20;

/// How long to wait for a single reply before giving up (the daemon answers in milliseconds,
/// commands within its `command_timeout_ms`).
const REPLY_TIMEOUT: Duration = Duration::from_secs(15);

#[derive(Parser)]
#[command(name = "strokectl", version, about = "Query and command strokerd over its telemetry socket")]
struct Cli {
    /// The daemon's telemetry socket.
    #[arg(long, default_value = "/run/strokerd/telemetry.sock")]
    socket: PathBuf,
    /// Print the raw JSON reply lines.
    #[arg(long)]
    json: bool,
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Phase, interlock state, latched trip, RT permissions, uptime.
    Status,
    /// Latency histograms, deadline misses, frames, fitness.
    Stats,
    /// Stream samples until interrupted.
    Watch {
        /// Sample rate (Hz).
        #[arg(long, default_value_t = 10.0)]
        hz: f64,
    },
    /// Arm (or re-arm after a trip).
    Arm,
    /// Start a stroke.
    Start,
    /// Stop: jerk-limited stop, then hold.
    Stop,
}

/// Why strokectl failed, with its exit status.
enum Failure {
    /// The daemon answered with an error (already printed).
    Refused,
    /// Connecting, writing or reading failed.
    Io(String),
}

fn main() -> ExitCode {
    // First: on a CPU older than the build's target, say so instead of dying of SIGILL.
    if let Some(m) = strokerd::rt::cpu::unsupported() {
        eprintln!("strokectl: {m}");
        return ExitCode::from(2);
    }
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
    match run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Refused) => ExitCode::from(1),
        Err(Failure::Io(msg)) => {
            warn(&format!("{}: {msg}", cli.socket.display()));
            ExitCode::from(3)
        }
    }
}

fn run(cli: &Cli) -> Result<(), Failure> {
    let request = match &cli.cmd {
        Cmd::Status => json!({"cmd": "status"}),
        Cmd::Stats => json!({"cmd": "stats"}),
        Cmd::Watch { hz } => json!({"cmd": "subscribe", "hz": hz}),
        Cmd::Arm => json!({"cmd": "arm"}),
        Cmd::Start => json!({"cmd": "start"}),
        Cmd::Stop => json!({"cmd": "stop"}),
    };
    let mut stream =
        UnixStream::connect(&cli.socket).map_err(|e| Failure::Io(format!("cannot connect: {e}")))?;
    let io = |e: std::io::Error| Failure::Io(e.to_string());
    stream.set_read_timeout(Some(REPLY_TIMEOUT)).map_err(io)?;
    let mut line = request.to_string();
    line.push('\n');
    stream.write_all(line.as_bytes()).map_err(io)?;
    let mut reader = BufReader::new(stream);
    let first = read_reply(&mut reader)?;
    show(cli, &first)?;
    if !matches!(cli.cmd, Cmd::Watch { .. }) {
        return Ok(());
    }
    // Samples arrive at the requested rate: no timeout while streaming.
    reader.get_ref().set_read_timeout(None).map_err(io)?;
    loop {
        let sample = read_reply(&mut reader)?;
        show(cli, &sample)?;
    }
}

/// Reads one reply line (bounded) and parses it.
fn read_reply(reader: &mut BufReader<UnixStream>) -> Result<(String, Value), Failure> {
    let mut raw = String::new();
    let n = reader
        .by_ref()
        .take(MAX_LINE)
        .read_line(&mut raw)
        .map_err(|e| Failure::Io(format!("reading the reply: {e}")))?;
    if n == 0 {
        return Err(Failure::Io("the daemon closed the connection".into()));
    }
    let v =
        serde_json::from_str(raw.trim_end()).map_err(|e| Failure::Io(format!("unreadable reply: {e}")))?;
    Ok((raw.trim_end().to_string(), v))
}

/// Prints a reply; an error reply is printed to stderr and becomes `Failure::Refused`.
fn show(cli: &Cli, (raw, v): &(String, Value)) -> Result<(), Failure> {
    let ok = v.get("ok").and_then(Value::as_bool).unwrap_or(false);
    let mut out = String::new();
    if cli.json {
        let _ = writeln!(out, "{raw}");
    } else if !ok {
        let e = &v["error"];
        warn(&format!("error {} ({}): {}", num(&e["code"]), text(&e["name"]), text(&e["message"])));
    } else {
        match v.get("type").and_then(Value::as_str).unwrap_or("") {
            "status" => print_status(&mut out, v),
            "stats" => print_stats(&mut out, v),
            "subscribe" => {
                let _ = writeln!(
                    out,
                    "{:>8} {:>10} {:<9} {:<9} {:>7} {:>13} {:>8} {:>9}",
                    "cycle", "t_s", "phase", "arm", "fitness", "s/L (m)", "force_n", "track_mm"
                );
            }
            "sample" => print_sample(&mut out, v),
            kind => {
                let _ = writeln!(out, "{kind}: accepted ({})", text(&v["message"]));
            }
        }
    }
    // Not println!: it panics when stdout is a closed pipe (`strokectl watch | head`).
    let mut stdout = std::io::stdout().lock();
    stdout
        .write_all(out.as_bytes())
        .and_then(|()| stdout.flush())
        .map_err(|e| Failure::Io(format!("stdout: {e}")))?;
    if ok { Ok(()) } else { Err(Failure::Refused) }
}

/// Prints to stderr; unlike eprintln!, never panics when stderr is closed.
fn warn(msg: &str) {
    let _ = writeln!(std::io::stderr(), "strokectl: {msg}");
}

fn text(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Null => "-".into(),
        other => other.to_string(),
    }
}

fn num(v: &Value) -> String {
    v.as_f64().map(|x| format!("{x}")).unwrap_or_else(|| "-".into())
}

fn fixed(v: &Value, digits: usize) -> String {
    v.as_f64().map(|x| format!("{x:.digits$}")).unwrap_or_else(|| "-".into())
}

fn yes(v: &Value) -> &'static str {
    if v.as_bool().unwrap_or(false) { "yes" } else { "no" }
}

fn print_status(out: &mut String, v: &Value) {
    let _ = writeln!(out, "strokerd {}, up {} s", text(&v["version"]), fixed(&v["uptime_s"], 1));
    let _ = writeln!(out, "phase:      {} (cycle {})", text(&v["phase"]), num(&v["cycle"]));
    let _ = writeln!(out, "interlock:  {}", text(&v["interlock"]));
    let failing: Vec<String> =
        v["failing"].as_array().map(|a| a.iter().map(text).collect()).unwrap_or_default();
    let _ =
        writeln!(out, "failing:    {}", if failing.is_empty() { "none".into() } else { failing.join(", ") });
    let t = &v["trip"];
    if t.is_null() {
        let _ = writeln!(out, "trip:       none latched");
    } else {
        let _ = writeln!(
            out,
            "trip:       {} (code {}): value {} limit {} at cycle {}, sample {}",
            text(&t["reason"]),
            num(&t["code"]),
            num(&t["value"]),
            num(&t["limit"]),
            num(&t["cycle"]),
            num(&t["seq"])
        );
    }
    let history = v["trip_history"].as_array().map(|a| a.len()).unwrap_or(0);
    let _ = writeln!(out, "history:    {history} trip(s)");
    let _ = writeln!(
        out,
        "fitness:    {}   deadline misses: {}",
        fixed(&v["fitness"], 3),
        num(&v["deadline_misses"])
    );
    // A daemon older than the list has none: print nothing rather than a wrong "none".
    if let Some(terms) = v["disabled_terms"].as_array() {
        let off: Vec<String> =
            terms.iter().map(|d| format!("{} ({})", text(&d["term"]), text(&d["reason"]))).collect();
        let _ = writeln!(out, "terms off:  {}", if off.is_empty() { "none".into() } else { off.join(", ") });
    }
    let rt = &v["rt"];
    let _ = writeln!(
        out,
        "rt:         memory locked {}, SCHED_FIFO control {} tracker {} capture {}, affinity {}",
        yes(&rt["memory_locked"]),
        yes(&rt["control_fifo"]),
        yes(&rt["tracker_fifo"]),
        yes(&rt["capture_fifo"]),
        yes(&rt["affinity_applied"])
    );
}

fn print_stats(out: &mut String, v: &Value) {
    let _ = writeln!(out, "{} cycles ({} lost by the queue)", num(&v["records"]), num(&v["records_missed"]));
    let _ = writeln!(
        out,
        "{:<14} {:>8} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}",
        "(µs)", "count", "min", "median", "p99", "p99.9", "max", "mean"
    );
    for name in ["wake_latency", "compute", "frame_latency", "extract", "voxel", "icp"] {
        let h = &v["histograms_us"][name];
        let _ = writeln!(
            out,
            "{:<14} {:>8} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}",
            name,
            num(&h["count"]),
            fixed(&h["min"], 1),
            fixed(&h["median"], 1),
            fixed(&h["p99"], 1),
            fixed(&h["p999"], 1),
            fixed(&h["max"], 1),
            fixed(&h["mean"], 1)
        );
    }
    let f = &v["frames"];
    let _ = writeln!(
        out,
        "deadline misses {}; frames captured {}, dropped {}, tracked {}",
        num(&v["deadline_misses"]),
        num(&f["captured"]),
        num(&f["dropped"]),
        num(&f["tracked"])
    );
    let fit = &v["fitness"];
    let _ = writeln!(
        out,
        "fitness min {} mean {} last {} ({} frames)",
        fixed(&fit["min"], 3),
        fixed(&fit["mean"], 3),
        fixed(&fit["last"], 3),
        num(&fit["count"])
    );
}

fn print_sample(out: &mut String, v: &Value) {
    let progress = format!("{}/{}", fixed(&v["s_m"], 3), fixed(&v["length_m"], 3));
    let track_mm = v["tracking_error_m"].as_f64().map(|m| format!("{:.1}", m * 1000.0));
    let _ = writeln!(
        out,
        "{:>8} {:>10} {:<9} {:<9} {:>7} {:>13} {:>8} {:>9}",
        num(&v["cycle"]),
        fixed(&v["t_s"], 3),
        text(&v["phase"]),
        text(&v["arm"]),
        fixed(&v["fitness"], 3),
        progress,
        fixed(&v["contact_force_n"], 2),
        track_mm.unwrap_or_else(|| "-".into())
    );
}
