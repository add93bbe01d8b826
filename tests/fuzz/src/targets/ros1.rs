//! The ROS 1 client's parsers (ros1/): XML-RPC calls and responses (with an encode/parse
//! round-trip check on what parses), the HTTP message reader, the TCPROS connection header
//! reader, the three message decoders and the JointTrajectory encoder (driven by the input,
//! checked against the layout's length). Seeds come from our own encoders and rosmaster's
//! (Python xmlrpc.client's) formatting.

use crate::engine::Target;
use crate::outcome::{self, Outcome};
use strokerd::ros1::msgs::{
    decode_joint_state, decode_odometry_planar, decode_wrench_force, encode_single_point_trajectory,
};
use strokerd::ros1::tcpros::{encode_header, read_header};
use strokerd::ros1::xmlrpc::{Value, encode_call, encode_fault, encode_response, parse_call, parse_response};

/// The ROS 1 targets.
pub const TARGETS: &[Target] = &[
    Target {
        name: "xmlrpc_call",
        about: "xmlrpc::parse_call, round trip through encode_call",
        run: call,
        max_len: 8192,
        structured: None,
        seeds: xml_seeds,
    },
    Target {
        name: "xmlrpc_response",
        about: "xmlrpc::parse_response, round trip through encode_response",
        run: response,
        max_len: 8192,
        structured: None,
        seeds: xml_seeds,
    },
    Target {
        name: "http_message",
        about: "http::read_message on a byte stream",
        run: http,
        max_len: 8192,
        structured: None,
        seeds: http_seeds,
    },
    Target {
        name: "tcpros_header",
        about: "tcpros::read_header (frame length, then key=value fields)",
        run: tcpros,
        max_len: 8192,
        structured: None,
        seeds: tcpros_seeds,
    },
    Target {
        name: "ros1_joint_state",
        about: "sensor_msgs/JointState decode",
        run: |b| outcome::of_string(&decode_joint_state(b), "ok"),
        max_len: 4096,
        structured: None,
        seeds: || vec![joint_state(&["arm_lift_joint", "arm_flex_joint", "odom_x"], &[0.2, -0.5, 1.5])],
    },
    Target {
        name: "ros1_wrench",
        about: "geometry_msgs/WrenchStamped decode",
        run: |b| outcome::of_string(&decode_wrench_force(b), "ok"),
        max_len: 1024,
        structured: None,
        seeds: || vec![wrench()],
    },
    Target {
        name: "ros1_odometry",
        about: "nav_msgs/Odometry decode",
        run: |b| outcome::of_string(&decode_odometry_planar(b), "ok"),
        max_len: 2048,
        structured: None,
        seeds: || vec![odometry()],
    },
    Target {
        name: "ros1_trajectory",
        about: "JointTrajectory encoder on input-derived names and values, length checked",
        run: trajectory,
        max_len: 1024,
        structured: None,
        seeds: || {
            vec![
                b"\x03\x02\x02\x05arm_lift\x00\x00\x00\x00\x00\x00\xf0\x3f\x9a\x99\x99\x99\x99\x99\xb9\x3f"
                    .to_vec(),
            ]
        },
    },
];

fn text(input: &[u8]) -> std::borrow::Cow<'_, str> {
    // The HTTP reader hands the parser a String: any input bytes become valid UTF-8 here.
    String::from_utf8_lossy(input)
}

fn call(input: &[u8]) -> Outcome {
    match parse_call(&text(input)) {
        Ok((m, params)) => {
            let again = encode_call(&m, &params);
            let (m2, p2) = parse_call(&again).unwrap_or_else(|e| panic!("our own call does not parse: {e}"));
            assert_eq!(encode_call(&m2, &p2), again, "a parsed call round-trips");
            outcome::ok(&format!("call/{}", params.len().min(4)))
        }
        Err(e) => outcome::err(0, &e),
    }
}

fn response(input: &[u8]) -> Outcome {
    match parse_response(&text(input)) {
        Ok(v) => {
            let again = encode_response(&v);
            let v2 =
                parse_response(&again).unwrap_or_else(|e| panic!("our own response does not parse: {e}"));
            assert_eq!(encode_response(&v2), again, "a parsed response round-trips");
            outcome::ok(kind(&v))
        }
        // A fault's message is the whole fault value's Debug text: one outcome.
        Err(e) if e.starts_with("XML-RPC fault:") => outcome::err(0, "XML-RPC fault"),
        Err(e) => outcome::err(0, &e),
    }
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Int(_) => "int",
        Value::Bool(_) => "bool",
        Value::Double(_) => "double",
        Value::Str(_) => "str",
        Value::Array(_) => "array",
        Value::Struct(_) => "struct",
        Value::Nil => "nil",
    }
}

fn http(input: &[u8]) -> Outcome {
    let mut r = input;
    outcome::of_string(&strokerd::ros1::http::read_message(&mut r), "ok")
}

fn tcpros(input: &[u8]) -> Outcome {
    let mut r = input;
    outcome::of_string(&read_header(&mut r), "ok")
}

/// Names, positions and velocities from the input: byte 0 = name count (<= 8), byte 1 =
/// position count, byte 2 = velocity count, then per name a length byte and its bytes, then
/// f64s (zero when the input runs out), then the time from start as an f64.
fn trajectory(input: &[u8]) -> Outcome {
    let mut r = input.iter().copied();
    let mut byte = || r.next().unwrap_or(0);
    let (n, np, nv) = (byte() % 9, byte() % 9, byte() % 9);
    let mut names = Vec::new();
    for _ in 0..n {
        let len = byte() % 32;
        let raw: Vec<u8> = (0..len).map(|_| byte()).collect();
        names.push(String::from_utf8_lossy(&raw).into_owned());
    }
    let mut f = || f64::from_le_bytes(std::array::from_fn(|_| byte()));
    let pos: Vec<f64> = (0..np).map(|_| f()).collect();
    let vel: Vec<f64> = (0..nv).map(|_| f()).collect();
    let t = f();
    let refs: Vec<&str> = names.iter().map(String::as_str).collect();
    let mut out = Vec::new();
    encode_single_point_trajectory(&mut out, 9, &refs, &pos, &vel, t);
    let strings: usize = names.iter().map(|s| 4 + s.len()).sum();
    let want = 12 + 4 + 4 + strings + 4 + (4 + 8 * pos.len()) + (4 + 8 * vel.len()) + 4 + 4 + 8;
    assert_eq!(out.len(), want, "the trajectory has the ROS layout's length");
    outcome::ok(&format!("{n}/{np}/{nv}/{}", if t.is_finite() { "finite" } else { "non-finite time" }))
}

fn xml_seeds() -> Vec<Vec<u8>> {
    let caller = Value::Str("/strokerd".into());
    let protocols = Value::Array(vec![Value::Array(vec![Value::Str("TCPROS".into())])]);
    let calls = [
        encode_call(
            "registerSubscriber",
            &[
                caller.clone(),
                Value::Str("/hsrb/joint_states".into()),
                Value::Str("sensor_msgs/JointState".into()),
                Value::Str("http://127.0.0.1:4321/".into()),
            ],
        ),
        encode_call("requestTopic", &[caller.clone(), Value::Str("/hsrb/joint_states".into()), protocols]),
        encode_call(
            "publisherUpdate",
            &[caller.clone(), Value::Str("/t".into()), Value::Array(vec![Value::Str("http://h:1/".into())])],
        ),
        encode_call("getPid", &[caller]),
        encode_response(&Value::Array(vec![
            Value::Int(1),
            Value::Str("ok".into()),
            Value::Array(vec![
                Value::Str("TCPROS".into()),
                Value::Str("127.0.0.1".into()),
                Value::Int(40000),
            ]),
        ])),
        encode_response(&Value::Struct(vec![
            ("a".into(), Value::Double(0.25)),
            ("b".into(), Value::Bool(true)),
            ("c".into(), Value::Nil),
        ])),
        encode_fault(-1, "no such method <&>"),
    ];
    let mut v: Vec<Vec<u8>> = calls.iter().map(|s| s.as_bytes().to_vec()).collect();
    // rosmaster's formatting (Python xmlrpc.client): declaration, newlines, untyped strings, <int>.
    v.push(
        b"<?xml version='1.0'?>\n<methodResponse>\n<params>\n<param>\n<value><array><data>\n<value><int>1</int></value>\n\
<value><string>Registered [/strokerd] as subscriber of [/hsrb/joint_states]</string></value>\n\
<value><array><data>\n<value>http://127.0.0.1:4321/</value>\n</data></array></value>\n</data></array></value>\n\
</param>\n</params>\n</methodResponse>\n"
            .to_vec(),
    );
    v.push(b"<?xml version='1.0'?>\n<methodCall>\n<methodName>publisherUpdate</methodName>\n<params>\n<param>\n<value><string>/master</string></value>\n</param>\n<param>\n<value><string>/hsrb/joint_states</string></value>\n</param>\n<param>\n<value><array><data>\n<value><string>http://127.0.0.1:39123/</string></value>\n</data></array></value>\n</param>\n</params>\n</methodCall>\n".to_vec());
    v
}

fn http_seeds() -> Vec<Vec<u8>> {
    let body = encode_call("getPid", &[Value::Str("/rosout".into())]);
    vec![
        format!("POST /RPC2 HTTP/1.1\r\nHost: 127.0.0.1:11311\r\nUser-Agent: strokerd\r\nContent-Type: text/xml\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}", body.len()).into_bytes(),
        format!("HTTP/1.0 200 OK\r\nServer: BaseHTTP/0.6 Python/3.11\r\nContent-type: text/xml\r\ncontent-length: {}\r\n\r\n{body}", body.len()).into_bytes(),
        b"GET / HTTP/1.1\r\n\r\n".to_vec(),
    ]
}

fn tcpros_seeds() -> Vec<Vec<u8>> {
    vec![
        // What our subscriber sends, then what a rospy publisher answers.
        encode_header(&[
            ("callerid", "/strokerd"),
            ("topic", "/hsrb/joint_states"),
            ("md5sum", "3066dcd76a6cfaef579bd0f34173e9fd"),
            ("type", "sensor_msgs/JointState"),
            ("tcp_nodelay", "1"),
        ]),
        encode_header(&[
            ("callerid", "/hsrb"),
            ("latching", "0"),
            ("md5sum", "3066dcd76a6cfaef579bd0f34173e9fd"),
            ("message_definition", "Header header\nstring[] name\nfloat64[] position\n"),
            ("topic", "/hsrb/joint_states"),
            ("type", "sensor_msgs/JointState"),
        ]),
        encode_header(&[("error", "topic types do not match: [a] vs. [b]")]),
    ]
}

fn put(out: &mut Vec<u8>, v: u32) {
    out.extend_from_slice(&v.to_le_bytes());
}

fn put_str(out: &mut Vec<u8>, s: &str) {
    put(out, s.len() as u32);
    out.extend_from_slice(s.as_bytes());
}

fn put_f64s(out: &mut Vec<u8>, v: &[f64]) {
    v.iter().for_each(|x| out.extend_from_slice(&x.to_le_bytes()));
}

fn header(out: &mut Vec<u8>) {
    put(out, 7);
    put(out, 1_700_000_000);
    put(out, 5);
    put_str(out, "base_link");
}

fn joint_state(names: &[&str], pos: &[f64]) -> Vec<u8> {
    let mut m = Vec::new();
    header(&mut m);
    put(&mut m, names.len() as u32);
    names.iter().for_each(|n| put_str(&mut m, n));
    for v in [pos, pos, &[][..]] {
        put(&mut m, v.len() as u32);
        put_f64s(&mut m, v);
    }
    m
}

fn wrench() -> Vec<u8> {
    let mut m = Vec::new();
    header(&mut m);
    put_f64s(&mut m, &[0.5, -1.0, 9.81, 0.0, 0.01, -0.02]);
    m
}

fn odometry() -> Vec<u8> {
    let mut m = Vec::new();
    header(&mut m);
    put_str(&mut m, "base_footprint");
    put_f64s(&mut m, &[1.0, 2.0, 0.0, 0.0, 0.0, 0.3826834, 0.9238795]);
    put_f64s(&mut m, &[0.0; 36 + 6 + 36]);
    m
}
