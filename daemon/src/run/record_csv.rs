//! The command stream as CSV: one line per control cycle, written by the main thread from the
//! records the telemetry thread passes on (never by the control thread).

use crate::telemetry::record::CycleRecord;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

/// Column names, in order.
pub const HEADER: &str = "cycle,scheduled_ns,wake_latency_ns,compute_ns,deadline_missed,phase,arm,failing,\
trip_code,tripped_now,s_m,length_m,contact_force_n,tracking_error_m,frame_seq,fitness,\
q0,q1,q2,q3,q4,q5,q6,q7,v0,v1,v2,v3,v4,v5,v6,v7,a0,a1,a2,a3,a4,a5,a6,a7";

/// A buffered CSV writer.
pub struct RecordCsv {
    out: std::io::BufWriter<std::fs::File>,
    line: String,
}

impl RecordCsv {
    /// Creates the file and writes the header.
    pub fn create(path: &Path) -> std::io::Result<Self> {
        let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
        writeln!(out, "{HEADER}")?;
        Ok(Self { out, line: String::with_capacity(1024) })
    }

    /// Appends one record (errors surface at [`RecordCsv::flush`]).
    pub fn write(&mut self, r: &CycleRecord) {
        self.line.clear();
        let l = &mut self.line;
        let _ = write!(
            l,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.cycle,
            r.scheduled_ns,
            r.wake_latency_ns,
            r.compute_ns,
            u8::from(r.deadline_missed),
            r.phase.name(),
            r.arm.name(),
            r.failing,
            r.trip.reason_code,
            u8::from(r.tripped_now),
            r.s_m,
            r.length_m,
            r.contact_force_n,
            r.tracking_error_m,
            r.frame.map_or(-1, |f| f.seq as i64),
            r.frame.map_or(f64::NAN, |f| f.fitness),
        );
        for v in r.q_cmd.iter().chain(&r.v_cmd).chain(&r.a_cmd) {
            let _ = write!(l, ",{v}");
        }
        let _ = writeln!(self.out, "{l}");
    }

    /// Flushes to disk.
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}
