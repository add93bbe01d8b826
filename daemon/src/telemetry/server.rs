//! The telemetry thread: a nonblocking Unix stream socket served with `poll`.
//!
//! Each iteration: poll the listener and the clients (short timeout), drain the records queue
//! into [`Stats`] (bounded per iteration), accept, read and answer requests, route the control
//! thread's command replies, time out unanswered commands, feed subscribers, and write what
//! each socket takes. A client is never waited for: one that does not read is dropped once its
//! unsent output exceeds `telemetry.max_pending_output_bytes`.
//!
//! Bounds against hostile or stuck clients (issue 24): each client's memory is fixed at accept
//! (its line buffer and its output bound, see [`Client`]); a client that completes no request
//! line for `telemetry.idle_timeout_s` is closed unless it is subscribed or awaits a command's
//! answer; and when `max_clients` are connected, up to [`STOP_SLOTS`] more connections are
//! accepted into reserved slots that serve one `stop` (anything else is refused as too many
//! clients) and are closed after [`STOP_SLOT_LINE`] without a line, so that `stop` always gets
//! through, whoever holds the table.
//!
//! Writes to a peer that has gone away fail with EPIPE rather than killing the process: Rust's
//! runtime sets SIGPIPE to ignored before `main`.

use super::client::{Client, Gone, LineStatus, Subscription};
use super::config::TelemetryConfig;
use super::error::TelemetryError;
use super::peercred::{CommandPolicy, own_euid, peer_cred};
use super::protocol::{Request, RequestError, RequestKind, error_reply, ok_reply, parse_request};
use super::record::{CommandReply, CommandRequest, CycleRecord, OperatorCommand};
use super::render::{ServerCounters, render_summary, sample_json, stats_json, status_json};
use super::rt_status::LiveRtStatus;
use super::stats::{RECENT, Stats};
use crossbeam::queue::ArrayQueue;
use rt_core::degraded::DegradedTerm;
use serde_json::{Value, json};
use std::io::ErrorKind;
use std::os::fd::AsRawFd;
use std::os::unix::fs::{FileTypeExt, MetadataExt, PermissionsExt};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Poll timeout of [`TelemetryServer::run`] (ms): how late a record or the stop flag is noticed.
pub const POLL_MS: i32 = 10;

/// Commands awaiting the control thread's answer, at most.
const MAX_PENDING: usize = 64;

/// How long a client whose reading ended may take to read its last replies before it is dropped.
const LINGER: Duration = Duration::from_secs(2);

/// Connections accepted beyond `max_clients`, each to serve a single `stop`.
pub const STOP_SLOTS: usize = 4;

/// How long a reserved stop slot waits for its request line (strokectl sends it at once).
pub const STOP_SLOT_LINE: Duration = Duration::from_secs(1);

/// A command forwarded to the control thread, waiting for its reply.
#[derive(Debug)]
struct Pending {
    id: u64,
    client: u64,
    req_id: Value,
    command: OperatorCommand,
    deadline: Instant,
}

/// The telemetry socket server. Construct on any thread, move into the telemetry thread, `run`.
pub struct TelemetryServer {
    cfg: TelemetryConfig,
    policy: CommandPolicy,
    rt: Arc<LiveRtStatus>,
    listener: UnixListener,
    path: PathBuf,
    inode: (u64, u64),
    records: Arc<ArrayQueue<CycleRecord>>,
    commands: Arc<ArrayQueue<CommandRequest>>,
    replies: Arc<ArrayQueue<CommandReply>>,
    stats: Stats,
    counters: ServerCounters,
    clients: Vec<Client>,
    pending: Vec<Pending>,
    next_command: u64,
    next_token: u64,
    started: Instant,
    pollfds: Vec<libc::pollfd>,
    tap: Option<Arc<ArrayQueue<CycleRecord>>>,
    /// The request line being handled (capacity `max_request_bytes`, reused for every line).
    line: Vec<u8>,
    /// The tracker terms switched off at start-up, for `status`.
    disabled_terms: Vec<DegradedTerm>,
}

impl TelemetryServer {
    /// Binds the socket (nonblocking). A stale socket file at the path is removed first; any
    /// other file is left alone and reported, as are a missing directory and a live server.
    /// `rt` is read at each `status`: the threads publish their scheduling into it once set.
    pub fn new(
        cfg: &TelemetryConfig,
        rt: Arc<LiveRtStatus>,
        records: Arc<ArrayQueue<CycleRecord>>,
        commands: Arc<ArrayQueue<CommandRequest>>,
        replies: Arc<ArrayQueue<CommandReply>>,
    ) -> Result<Self, TelemetryError> {
        let path = cfg.socket_path.clone();
        let listener = bind(&path)?;
        let bind_err = |source| TelemetryError::Bind { path: path.clone(), source };
        listener.set_nonblocking(true).map_err(bind_err)?;
        let mode = std::fs::Permissions::from_mode(cfg.socket_mode);
        std::fs::set_permissions(&path, mode).map_err(bind_err)?;
        let meta = std::fs::symlink_metadata(&path).map_err(bind_err)?;
        let policy = CommandPolicy {
            uids: cfg.command_uids.clone(),
            gids: cfg.command_gids.clone(),
            daemon_uid: cfg.allow_daemon_uid.then(own_euid),
        };
        Ok(Self {
            cfg: cfg.clone(),
            policy,
            rt,
            listener,
            inode: (meta.dev(), meta.ino()),
            path,
            records,
            commands,
            replies,
            stats: Stats::new(),
            counters: ServerCounters::default(),
            clients: Vec::with_capacity(cfg.max_clients + STOP_SLOTS),
            pending: Vec::with_capacity(MAX_PENDING),
            next_command: 1,
            next_token: 1,
            started: Instant::now(),
            pollfds: Vec::with_capacity(cfg.max_clients + STOP_SLOTS + 1),
            tap: None,
            line: Vec::with_capacity(cfg.max_request_bytes),
            disabled_terms: Vec::new(),
        })
    }

    /// Also hands every record it drains to `tap` (a full tap drops its oldest): the daemon's
    /// main thread keeps its run summary and record file from it.
    pub fn set_tap(&mut self, tap: Arc<ArrayQueue<CycleRecord>>) {
        self.tap = Some(tap);
    }

    /// The tracker terms switched off at start-up ([`rt_core::tracker::Tracker::disabled_terms`]):
    /// `status` lists them, so an operator sees that the tracking runs degraded.
    pub fn set_disabled_terms(&mut self, terms: &[DegradedTerm]) {
        self.disabled_terms = terms.to_vec();
    }

    /// Serves until `stop` is set, then drains the records queue one last time.
    pub fn run(&mut self, stop: &AtomicBool) -> Result<(), TelemetryError> {
        while !stop.load(Ordering::Acquire) {
            self.run_once(POLL_MS)?;
        }
        while self.drain_records() > 0 {}
        for c in &mut self.clients {
            c.flush();
        }
        Ok(())
    }

    /// One iteration: poll (at most `timeout_ms`), then do all the work that is ready.
    pub fn run_once(&mut self, timeout_ms: i32) -> Result<(), TelemetryError> {
        self.poll(timeout_ms)?;
        self.drain_records();
        self.accept();
        let now = Instant::now();
        for i in 0..self.clients.len() {
            self.serve_input(i, now);
        }
        self.route_replies();
        self.expire_commands(now);
        self.close_idle(now);
        self.feed_subscribers();
        self.flush_and_reap(now);
        Ok(())
    }

    /// Everything aggregated so far.
    pub fn stats(&self) -> &Stats {
        &self.stats
    }

    /// The server's own counters.
    pub fn counters(&self) -> &ServerCounters {
        &self.counters
    }

    /// The `stats` reply body, e.g. for the daemon's log.
    pub fn stats_snapshot_json(&self) -> Value {
        stats_json(&self.stats, &self.counters)
    }

    /// The text summary to print at exit (wake latency median/p99/p99.9/max, …).
    pub fn summary(&self) -> String {
        render_summary(&self.stats)
    }

    /// The bound socket path.
    pub fn socket_path(&self) -> &Path {
        &self.path
    }

    fn poll(&mut self, timeout_ms: i32) -> Result<(), TelemetryError> {
        self.pollfds.clear();
        self.pollfds.push(libc::pollfd { fd: self.listener.as_raw_fd(), events: libc::POLLIN, revents: 0 });
        for c in &self.clients {
            let mut events = 0;
            if !c.read_done {
                events |= libc::POLLIN;
            }
            if c.pending_out() > 0 {
                events |= libc::POLLOUT;
            }
            self.pollfds.push(libc::pollfd { fd: c.stream.as_raw_fd(), events, revents: 0 });
        }
        // A command awaiting its reply (which arrives on a queue, not a fd) is checked every ms.
        let timeout = if self.pending.is_empty() { timeout_ms } else { timeout_ms.min(1) };
        // SAFETY: `pollfds` is a live, initialised buffer of `pollfd` whose exact length is
        // passed; every fd in it is owned by the listener or a client and stays open during the
        // call. poll only writes the `revents` fields.
        let rc =
            unsafe { libc::poll(self.pollfds.as_mut_ptr(), self.pollfds.len() as libc::nfds_t, timeout) };
        if rc < 0 {
            let e = std::io::Error::last_os_error();
            if e.kind() != ErrorKind::Interrupted {
                return Err(TelemetryError::Poll { source: e });
            }
        }
        Ok(())
    }

    /// Moves up to [`RECENT`] records from the queue into the stats; returns how many.
    fn drain_records(&mut self) -> usize {
        let mut n = 0;
        while n < RECENT {
            let Some(r) = self.records.pop() else { break };
            self.stats.ingest(&r);
            if let Some(t) = &self.tap {
                let _ = t.force_push(r);
            }
            n += 1;
        }
        n
    }

    fn accept(&mut self) {
        let now = Instant::now();
        // Bounded per iteration so that a connect storm cannot starve the connected clients.
        for _ in 0..16 {
            let stream = match self.listener.accept() {
                Ok((s, _)) => s,
                Err(e) if e.kind() == ErrorKind::Interrupted => continue,
                Err(_) => return, // WouldBlock, or transient (EMFILE, ECONNABORTED): next time
            };
            if stream.set_nonblocking(true).is_err() {
                continue;
            }
            let regular = self.clients.iter().filter(|c| !c.stop_only).count();
            let stop_only = regular >= self.cfg.max_clients;
            if stop_only && self.clients.len() - regular >= STOP_SLOTS {
                self.counters.rejected_too_many += 1;
                reject(stream, &RequestError::TooManyClients { max: self.cfg.max_clients });
                continue;
            }
            let peer = peer_cred(&stream).ok();
            let token = self.next_token;
            self.next_token += 1;
            self.counters.accepted += 1;
            let (line, out) = (self.cfg.max_request_bytes, self.cfg.max_pending_output_bytes);
            let mut client = Client::new(stream, token, peer, line, out, now);
            client.stop_only = stop_only;
            self.clients.push(client);
        }
    }

    /// Closes clients that completed no request within their bound: `idle_timeout_s` for a
    /// regular client that is not subscribed and awaits no answer, [`STOP_SLOT_LINE`] for a
    /// reserved stop slot. They are told why (best effort) before the socket closes.
    fn close_idle(&mut self, now: Instant) {
        let idle = Duration::from_secs_f64(self.cfg.idle_timeout_s);
        for c in &mut self.clients {
            if c.read_done || c.gone != Gone::No || c.sub.is_some() {
                continue;
            }
            if self.pending.iter().any(|p| p.client == c.token) {
                continue;
            }
            let bound = if c.stop_only { STOP_SLOT_LINE } else { idle };
            if now.duration_since(c.last_request) < bound {
                continue;
            }
            self.counters.dropped_idle += 1;
            let secs = bound.as_secs_f64();
            c.send(&error_reply(&Value::Null, &RequestError::IdleTimeout { secs }));
            c.read_done = true;
            c.close_by = Some(now);
        }
    }

    fn serve_input(&mut self, i: usize, now: Instant) {
        if self.clients[i].read_done || self.clients[i].gone != Gone::No {
            return;
        }
        self.clients[i].begin_iteration();
        loop {
            match self.clients[i].read_line_into(&mut self.line, now) {
                LineStatus::Pending => break,
                LineStatus::TooLong => {
                    self.clients[i].sub = None;
                    let e = RequestError::RequestTooLong { limit: self.cfg.max_request_bytes };
                    self.fail(i, &Value::Null, &e);
                    break;
                }
                LineStatus::Line => {}
            }
            let trimmed = self.line.trim_ascii();
            if trimmed.is_empty() {
                continue;
            }
            let parsed = parse_request(trimmed);
            if self.clients[i].stop_only {
                // A reserved slot serves one request, and only a stop.
                self.clients[i].read_done = true;
                match parsed {
                    Ok(req) if req.kind == RequestKind::Command(OperatorCommand::Stop) => {
                        self.handle(i, req, now)
                    }
                    Ok(req) => {
                        self.fail(i, &req.id, &RequestError::TooManyClients { max: self.cfg.max_clients })
                    }
                    Err((id, _)) => {
                        self.fail(i, &id, &RequestError::TooManyClients { max: self.cfg.max_clients })
                    }
                }
                break;
            }
            match parsed {
                Ok(req) => self.handle(i, req, now),
                Err((id, e)) => self.fail(i, &id, &e),
            }
        }
        if self.clients[i].read_done && self.clients[i].close_by.is_none() {
            self.clients[i].close_by = Some(now + LINGER);
        }
    }

    fn fail(&mut self, i: usize, id: &Value, e: &RequestError) {
        self.counters.bad_requests += 1;
        self.clients[i].send(&error_reply(id, e));
    }

    fn handle(&mut self, i: usize, req: Request, now: Instant) {
        match req.kind {
            RequestKind::Status => {
                let rt = self.rt.snapshot();
                let up = self.started.elapsed().as_secs_f64();
                let body = status_json(&self.stats, &rt, up, &self.disabled_terms);
                self.clients[i].send(&ok_reply(&req.id, "status", body));
            }
            RequestKind::Stats => {
                let body = stats_json(&self.stats, &self.counters);
                self.clients[i].send(&ok_reply(&req.id, "stats", body));
            }
            RequestKind::Subscribe(hz) => {
                let max = self.cfg.subscribe_max_hz;
                if !(hz.is_finite() && hz > 0.0 && hz <= max) {
                    return self.fail(i, &req.id, &RequestError::HzOutOfRange { hz, max });
                }
                let period_ns = (1e9 / hz).round() as u64;
                // Start with the newest record already received.
                let next_record = self.stats.recent().pushed().saturating_sub(1);
                self.clients[i].sub = Some(Subscription { period_ns, next_due_ns: 0, next_record });
                self.clients[i].send(&ok_reply(&req.id, "subscribe", json!({ "hz": hz })));
            }
            RequestKind::Unsubscribe => {
                self.clients[i].sub = None;
                self.clients[i].send(&ok_reply(&req.id, "unsubscribe", json!({})));
            }
            RequestKind::Command(command) => self.forward(i, req.id, command, now),
        }
    }

    fn forward(&mut self, i: usize, req_id: Value, command: OperatorCommand, now: Instant) {
        let (peer, token) = (self.clients[i].peer, self.clients[i].token);
        if command != OperatorCommand::Stop && !self.policy.allows(peer) {
            self.counters.commands_unauthorised += 1;
            let uid = peer.map(|p| p.uid.to_string()).unwrap_or_else(|| "unknown".into());
            return self.fail(i, &req_id, &RequestError::NotAuthorised { cmd: command.name(), uid });
        }
        let id = self.next_command;
        if self.pending.len() >= MAX_PENDING || self.commands.push(CommandRequest { id, command }).is_err() {
            return self.fail(i, &req_id, &RequestError::CommandQueueFull { cmd: command.name() });
        }
        self.next_command += 1;
        self.counters.commands_forwarded += 1;
        let deadline = now + Duration::from_millis(self.cfg.command_timeout_ms);
        self.pending.push(Pending { id, client: token, req_id, command, deadline });
    }

    fn route_replies(&mut self) {
        // Bounded by the queue's capacity; replies for unknown (timed-out) ids are dropped.
        for _ in 0..self.replies.capacity() {
            let Some(r) = self.replies.pop() else { break };
            let Some(k) = self.pending.iter().position(|p| p.id == r.id) else { continue };
            let p = self.pending.swap_remove(k);
            let reply = if r.ok {
                ok_reply(&p.req_id, p.command.name(), json!({ "code": r.code, "message": r.message }))
            } else {
                self.counters.bad_requests += 1;
                let (cmd, control_code, message) = (p.command.name(), r.code, r.message);
                error_reply(&p.req_id, &RequestError::CommandRefused { cmd, control_code, message })
            };
            if let Some(c) = self.clients.iter_mut().find(|c| c.token == p.client) {
                c.send(&reply);
            }
        }
    }

    fn expire_commands(&mut self, now: Instant) {
        let mut k = 0;
        while k < self.pending.len() {
            if self.pending[k].deadline > now {
                k += 1;
                continue;
            }
            let p = self.pending.swap_remove(k);
            self.counters.commands_timed_out += 1;
            self.counters.bad_requests += 1;
            let e = RequestError::ControlTimeout { cmd: p.command.name(), ms: self.cfg.command_timeout_ms };
            if let Some(c) = self.clients.iter_mut().find(|c| c.token == p.client) {
                c.send(&error_reply(&p.req_id, &e));
            }
        }
    }

    fn feed_subscribers(&mut self) {
        let recent = self.stats.recent();
        let fitness = self.stats.last_fitness();
        for c in &mut self.clients {
            let Some(mut sub) = c.sub else { continue };
            if sub.next_record < recent.oldest() {
                self.counters.samples_skipped += recent.oldest() - sub.next_record;
            }
            for (n, r) in recent.iter_from(sub.next_record) {
                sub.next_record = n + 1;
                // Not due yet (unless the clock went back by more than a period: then restart).
                let went_back = r.scheduled_ns.saturating_add(sub.period_ns) < sub.next_due_ns;
                if r.scheduled_ns < sub.next_due_ns && !went_back {
                    continue;
                }
                sub.next_due_ns = r.scheduled_ns.saturating_add(sub.period_ns);
                c.send(&ok_reply(&Value::Null, "sample", sample_json(r, fitness)));
                if c.gone != Gone::No {
                    break;
                }
            }
            sub.next_record = sub.next_record.max(recent.pushed());
            c.sub = Some(sub);
        }
    }

    fn flush_and_reap(&mut self, now: Instant) {
        for c in &mut self.clients {
            c.flush();
        }
        let pending = &self.pending;
        let counters = &mut self.counters;
        self.clients.retain(|c| {
            match c.gone {
                Gone::Slow => {
                    counters.dropped_slow += 1;
                    return false;
                }
                Gone::Closed => return false,
                Gone::No => {}
            }
            // A half-closed subscriber keeps streaming (until a write fails or it is too slow);
            // anyone else whose reading ended stays only until flushed and answered, and never
            // beyond its deadline.
            match c.close_by {
                None => true,
                Some(_) if c.sub.is_some() => true,
                Some(t) if t <= now => false,
                Some(_) => c.pending_out() > 0 || pending.iter().any(|p| p.client == c.token),
            }
        });
    }
}

impl Drop for TelemetryServer {
    /// Removes the socket file, if it is still the one this server bound.
    fn drop(&mut self) {
        if let Ok(m) = std::fs::symlink_metadata(&self.path)
            && (m.dev(), m.ino()) == self.inode
        {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// Tells an over-limit client why, best effort (never blocks), and closes it.
fn reject(mut stream: UnixStream, e: &RequestError) {
    use std::io::Write;
    let mut line = error_reply(&Value::Null, e).to_string();
    line.push('\n');
    let _ = stream.write(line.as_bytes());
}

/// Binds `path`, removing a stale socket (one no server answers on) first.
fn bind(path: &Path) -> Result<UnixListener, TelemetryError> {
    let bind_err = |source| TelemetryError::Bind { path: path.to_path_buf(), source };
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(TelemetryError::NoDirectory { path: path.to_path_buf() });
    }
    if let Ok(meta) = std::fs::symlink_metadata(path) {
        if !meta.file_type().is_socket() {
            return Err(TelemetryError::NotASocket { path: path.to_path_buf() });
        }
        if UnixStream::connect(path).is_ok() {
            return Err(bind_err(std::io::Error::new(ErrorKind::AddrInUse, "another server is listening")));
        }
        std::fs::remove_file(path).map_err(bind_err)?;
    }
    UnixListener::bind(path).map_err(bind_err)
}
