//! A ROS 1 node: registration with the master, the slave XML-RPC API, TCPROS publishers and
//! subscribers. Both servers listen on the configured address only.
//!
//! Threads: one serves the slave API, one accepts TCPROS subscribers, one per publisher this
//! node subscribes to reads its messages and calls the subscription's callback. Publishing
//! writes to every connected subscriber from the caller's thread (the backend's publisher
//! thread, never the control loop). The node's tables sit behind mutexes: only these I/O
//! threads take them, never a real-time thread.

use super::http;
use super::msgs::MsgType;
use super::tcpros::{self, field};
use super::xmlrpc::{Value, encode_call, encode_fault, encode_response, parse_call, parse_response};
use std::io::ErrorKind;
use std::net::{IpAddr, Shutdown, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;
use std::time::Duration;

/// Called with each message's bytes, on the subscription's reader thread.
pub type Callback = Arc<dyn Fn(&[u8]) + Send + Sync>;

struct Publication {
    topic: String,
    ty: MsgType,
    conns: Vec<TcpStream>,
    scratch: Vec<u8>,
}

struct Subscription {
    topic: String,
    ty: MsgType,
    callback: Callback,
    /// Publisher slave URIs already connected.
    connected: Vec<String>,
}

struct Inner {
    name: String,
    master_uri: String,
    bind_ip: IpAddr,
    api_uri: String,
    tcpros_port: u16,
    pubs: Mutex<Vec<Publication>>,
    subs: Mutex<Vec<Subscription>>,
    /// Clones of every open socket, shut down on drop so blocked readers return.
    sockets: Mutex<Vec<TcpStream>>,
    readers: Mutex<Vec<JoinHandle<()>>>,
    stop: AtomicBool,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// A running node; dropping it unregisters it and stops its threads.
pub struct Node {
    inner: Arc<Inner>,
    servers: Vec<JoinHandle<()>>,
}

/// A `[code, status, value]` reply of the ROS APIs: the value, or the status as the error.
fn ros_reply(v: Value, what: &str) -> Result<Value, String> {
    match v {
        Value::Array(mut a) if a.len() == 3 && a[0].as_int().is_some() => {
            let value = a.pop().unwrap_or(Value::Nil);
            let status = a.pop().and_then(|s| s.as_str().map(str::to_string)).unwrap_or_default();
            if a[0].as_int() == Some(1) { Ok(value) } else { Err(format!("{what}: {status}")) }
        }
        other => Err(format!("{what}: malformed reply {other:?}")),
    }
}

fn call(uri: &str, method: &str, params: &[Value]) -> Result<Value, String> {
    let body = http::post(uri, &encode_call(method, params))?;
    ros_reply(parse_response(&body)?, &format!("{method} at {uri}"))
}

impl Node {
    /// Starts a node named `name` (a leading '/' is added), its servers bound to `bind_ip`,
    /// and checks that the master at `master_uri` answers.
    pub fn start(master_uri: &str, bind_ip: IpAddr, name: &str) -> Result<Self, String> {
        let name = if name.starts_with('/') { name.to_string() } else { format!("/{name}") };
        let api = TcpListener::bind((bind_ip, 0))
            .map_err(|e| format!("binding the slave API to {bind_ip}: {e}"))?;
        let tcp = TcpListener::bind((bind_ip, 0)).map_err(|e| format!("binding TCPROS to {bind_ip}: {e}"))?;
        let api_port = api.local_addr().map_err(|e| e.to_string())?.port();
        let tcpros_port = tcp.local_addr().map_err(|e| e.to_string())?.port();
        let host = match bind_ip {
            IpAddr::V6(ip) => format!("[{ip}]"),
            IpAddr::V4(ip) => ip.to_string(),
        };
        let inner = Arc::new(Inner {
            name: name.clone(),
            master_uri: master_uri.to_string(),
            bind_ip,
            api_uri: format!("http://{host}:{api_port}/"),
            tcpros_port,
            pubs: Mutex::new(Vec::new()),
            subs: Mutex::new(Vec::new()),
            sockets: Mutex::new(Vec::new()),
            readers: Mutex::new(Vec::new()),
            stop: AtomicBool::new(false),
        });
        call(master_uri, "getUri", &[Value::Str(name)])
            .map_err(|e| format!("ROS master not reachable: {e}"))?;
        for l in [&api, &tcp] {
            l.set_nonblocking(true).map_err(|e| e.to_string())?;
        }
        let spawn = |n: &str, f: Box<dyn FnOnce() + Send>| {
            std::thread::Builder::new().name(n.into()).spawn(f).map_err(|e| format!("{n} thread: {e}"))
        };
        let (a, b) = (inner.clone(), inner.clone());
        let servers = vec![
            spawn("ros-api", Box::new(move || accept_loop(&a, api, serve_api)))?,
            spawn("ros-tcpros", Box::new(move || accept_loop(&b, tcp, accept_subscriber)))?,
        ];
        Ok(Self { inner, servers })
    }

    /// This node's slave API URI (what the master hands out).
    pub fn api_uri(&self) -> &str {
        &self.inner.api_uri
    }

    /// Advertises `topic`; returns the handle [`Node::publish`] takes.
    pub fn advertise(&self, topic: &str, ty: MsgType) -> Result<usize, String> {
        let id = {
            let mut pubs = lock(&self.inner.pubs);
            pubs.push(Publication { topic: topic.into(), ty, conns: Vec::new(), scratch: Vec::new() });
            pubs.len() - 1
        };
        let i = &self.inner;
        let params = [i.name.clone(), topic.into(), ty.name.into(), i.api_uri.clone()].map(Value::Str);
        call(&i.master_uri, "registerPublisher", &params)?;
        Ok(id)
    }

    /// Sends `msg` to every subscriber of publication `id`; returns how many got it (a
    /// subscriber whose socket fails is dropped).
    pub fn publish(&self, id: usize, msg: &[u8]) -> usize {
        let mut pubs = lock(&self.inner.pubs);
        let Some(p) = pubs.get_mut(id) else { return 0 };
        let Publication { conns, scratch, .. } = p;
        conns.retain_mut(|c| tcpros::write_frame(c, msg, scratch).is_ok());
        conns.len()
    }

    /// Subscribes to `topic`; `callback` gets every message's bytes on a reader thread.
    pub fn subscribe(&self, topic: &str, ty: MsgType, callback: Callback) -> Result<(), String> {
        lock(&self.inner.subs).push(Subscription {
            topic: topic.into(),
            ty,
            callback,
            connected: Vec::new(),
        });
        let i = &self.inner;
        let params = [i.name.clone(), topic.into(), ty.name.into(), i.api_uri.clone()].map(Value::Str);
        let pubs = call(&i.master_uri, "registerSubscriber", &params)?;
        connect_publishers(&self.inner, topic, pubs.as_array().unwrap_or(&[]));
        Ok(())
    }
}

impl Drop for Node {
    fn drop(&mut self) {
        let i = &self.inner;
        let unregister = |method: &str, topic: &str| {
            let _ = call(
                &i.master_uri,
                method,
                &[i.name.clone(), topic.into(), i.api_uri.clone()].map(Value::Str),
            );
        };
        let pubs: Vec<String> = lock(&i.pubs).iter().map(|p| p.topic.clone()).collect();
        let subs: Vec<String> = lock(&i.subs).iter().map(|s| s.topic.clone()).collect();
        pubs.iter().for_each(|t| unregister("unregisterPublisher", t));
        subs.iter().for_each(|t| unregister("unregisterSubscriber", t));
        i.stop.store(true, Ordering::Release);
        for s in lock(&i.sockets).drain(..) {
            let _ = s.shutdown(Shutdown::Both);
        }
        for p in lock(&i.pubs).iter() {
            p.conns.iter().for_each(|c| drop(c.shutdown(Shutdown::Both)));
        }
        for t in self.servers.drain(..).chain(std::mem::take(&mut *lock(&i.readers))) {
            let _ = t.join();
        }
    }
}

/// Accepts until the node stops, handing each connection to `handle`.
fn accept_loop(inner: &Arc<Inner>, l: TcpListener, handle: fn(&Arc<Inner>, TcpStream)) {
    while !inner.stop.load(Ordering::Acquire) {
        match l.accept() {
            Ok((s, _)) => {
                let _ = s.set_nonblocking(false);
                handle(inner, s);
            }
            Err(e) if e.kind() == ErrorKind::WouldBlock => std::thread::sleep(Duration::from_millis(5)),
            Err(_) => std::thread::sleep(Duration::from_millis(50)),
        }
    }
}

/// One slave API request.
fn serve_api(inner: &Arc<Inner>, s: TcpStream) {
    let _ = http::serve(s, |body| match parse_call(body) {
        Ok((method, params)) => match slave_method(inner, &method, &params) {
            Ok(v) => encode_response(&Value::Array(vec![Value::Int(1), Value::Str(String::new()), v])),
            Err(e) => encode_response(&Value::Array(vec![Value::Int(-1), Value::Str(e), Value::Int(0)])),
        },
        Err(e) => encode_fault(-32700, &e),
    });
}

fn topic_types<T>(items: &[T], f: impl Fn(&T) -> (&str, &str)) -> Value {
    Value::Array(
        items
            .iter()
            .map(f)
            .map(|(t, n)| Value::Array(vec![Value::Str(t.into()), Value::Str(n.into())]))
            .collect(),
    )
}

fn slave_method(inner: &Arc<Inner>, method: &str, params: &[Value]) -> Result<Value, String> {
    let arg = |k: usize| {
        params.get(k).and_then(Value::as_str).ok_or_else(|| format!("{method}: parameter {k} missing"))
    };
    match method {
        "getPid" => Ok(Value::Int(std::process::id() as i32)),
        "getMasterUri" => Ok(Value::Str(inner.master_uri.clone())),
        "getBusStats" => {
            Ok(Value::Array(vec![Value::Array(vec![]), Value::Array(vec![]), Value::Array(vec![])]))
        }
        "getBusInfo" => Ok(Value::Array(vec![])),
        "paramUpdate" => Ok(Value::Int(0)),
        // The master asks a node to go when another takes its name. Its topics are then
        // unregistered and the state streams stop, which the backend already reports as the
        // robot link lost: nothing more to do here.
        "shutdown" => Ok(Value::Int(0)),
        "getPublications" => Ok(topic_types(&lock(&inner.pubs), |p| (&p.topic, p.ty.name))),
        "getSubscriptions" => Ok(topic_types(&lock(&inner.subs), |s| (&s.topic, s.ty.name))),
        "publisherUpdate" => {
            let topic = arg(1)?;
            let pubs = params.get(2).and_then(Value::as_array).ok_or("publisherUpdate: no publisher list")?;
            connect_publishers(inner, topic, pubs);
            Ok(Value::Int(0))
        }
        "requestTopic" => {
            let topic = arg(1)?;
            if !lock(&inner.pubs).iter().any(|p| p.topic == topic) {
                return Err(format!("{} does not publish {topic}", inner.name));
            }
            let tcpros = params.get(2).and_then(Value::as_array).is_some_and(|ps| {
                ps.iter()
                    .any(|p| p.as_array().and_then(|a| a.first()).and_then(Value::as_str) == Some("TCPROS"))
            });
            if !tcpros {
                return Err("only TCPROS is supported".into());
            }
            let host = Value::Str(inner.bind_ip.to_string());
            Ok(Value::Array(vec![Value::Str("TCPROS".into()), host, Value::Int(inner.tcpros_port as i32)]))
        }
        m => Err(format!("unknown method {m}")),
    }
}

/// A subscriber connecting to one of our publications: check its header, answer with ours.
fn accept_subscriber(inner: &Arc<Inner>, mut s: TcpStream) {
    let _ = s.set_read_timeout(Some(http::TIMEOUT));
    let Ok(h) = tcpros::read_header(&mut s) else { return };
    let topic = field(&h, "topic").unwrap_or("");
    let md5 = field(&h, "md5sum").unwrap_or("");
    let mut pubs = lock(&inner.pubs);
    let Some(p) = pubs.iter_mut().find(|p| p.topic == topic) else {
        let err = format!("{} does not publish {topic:?}", inner.name);
        let _ = std::io::Write::write_all(&mut s, &tcpros::encode_header(&[("error", &err)]));
        return;
    };
    if md5 != p.ty.md5 && md5 != "*" {
        let err = format!("{topic}: md5sum {md5} does not match {} ({})", p.ty.md5, p.ty.name);
        let _ = std::io::Write::write_all(&mut s, &tcpros::encode_header(&[("error", &err)]));
        return;
    }
    let reply = tcpros::encode_header(&[
        ("callerid", &inner.name),
        ("topic", topic),
        ("type", p.ty.name),
        ("md5sum", p.ty.md5),
        ("message_definition", p.ty.definition),
        ("latching", "0"),
    ]);
    let _ = s.set_nodelay(true);
    let _ = s.set_write_timeout(Some(Duration::from_millis(200)));
    if std::io::Write::write_all(&mut s, &reply).is_ok() {
        p.conns.push(s);
    }
}

/// Connects to every publisher in `uris` of `topic` not connected yet.
fn connect_publishers(inner: &Arc<Inner>, topic: &str, uris: &[Value]) {
    let mut subs = lock(&inner.subs);
    let Some(sub) = subs.iter_mut().find(|s| s.topic == topic) else { return };
    for uri in uris.iter().filter_map(Value::as_str) {
        if sub.connected.iter().any(|c| c == uri) {
            continue;
        }
        sub.connected.push(uri.to_string());
        let (inner2, uri, topic, ty, cb) =
            (inner.clone(), uri.to_string(), topic.to_string(), sub.ty, sub.callback.clone());
        let t = std::thread::Builder::new().name("ros-sub".into()).spawn(move || {
            if let Err(e) = read_publisher(&inner2, &uri, &topic, ty, &cb)
                && !inner2.stop.load(Ordering::Acquire)
            {
                eprintln!("strokerd: ros1: {topic} from {uri}: {e}");
            }
            // A later publisherUpdate may list it again (it restarted).
            let mut subs = lock(&inner2.subs);
            if let Some(s) = subs.iter_mut().find(|s| s.topic == topic) {
                s.connected.retain(|c| *c != uri);
            }
        });
        if let Ok(t) = t {
            lock(&inner.readers).push(t);
        }
    }
}

/// Asks the publisher at `uri` for `topic` over TCPROS and reads its messages until it or the
/// node stops.
fn read_publisher(inner: &Inner, uri: &str, topic: &str, ty: MsgType, cb: &Callback) -> Result<(), String> {
    let proto = Value::Array(vec![Value::Array(vec![Value::Str("TCPROS".into())])]);
    let r = call(uri, "requestTopic", &[Value::Str(inner.name.clone()), Value::Str(topic.into()), proto])?;
    let (host, port) = match r.as_array() {
        Some([p, h, port]) if p.as_str() == Some("TCPROS") => {
            (h.as_str().unwrap_or_default().to_string(), port.as_int().unwrap_or(0))
        }
        _ => return Err(format!("requestTopic answered {r:?}")),
    };
    let port = u16::try_from(port).map_err(|_| format!("bad TCPROS port {port}"))?;
    let mut s =
        TcpStream::connect((host.as_str(), port)).map_err(|e| format!("connecting to {host}:{port}: {e}"))?;
    lock(&inner.sockets).push(s.try_clone().map_err(|e| e.to_string())?);
    if inner.stop.load(Ordering::Acquire) {
        return Ok(());
    }
    let _ = s.set_nodelay(true);
    let header = tcpros::encode_header(&[
        ("callerid", &inner.name),
        ("topic", topic),
        ("type", ty.name),
        ("md5sum", ty.md5),
        ("tcp_nodelay", "1"),
    ]);
    std::io::Write::write_all(&mut s, &header).map_err(|e| e.to_string())?;
    let h = tcpros::read_header(&mut s)?;
    if let Some(e) = field(&h, "error") {
        return Err(format!("the publisher refused: {e}"));
    }
    let mut buf = Vec::new();
    while !inner.stop.load(Ordering::Acquire) {
        tcpros::read_frame(&mut s, &mut buf)?;
        cb(&buf);
    }
    Ok(())
}
