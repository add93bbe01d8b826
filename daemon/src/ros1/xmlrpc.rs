//! The XML-RPC subset the ROS 1 master and slave APIs use: int, boolean, double, string, array,
//! struct (read and skipped by the callers), nil. Written here because the ROS client around it
//! is (see [`super`]); a small recursive parser with a depth and size bound, so a hostile peer
//! gets an error, never a stack overflow.

use std::fmt::Write as _;

/// One XML-RPC value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// `<int>` / `<i4>`.
    Int(i32),
    /// `<boolean>`.
    Bool(bool),
    /// `<double>`.
    Double(f64),
    /// `<string>` or untyped text.
    Str(String),
    /// `<array>`.
    Array(Vec<Value>),
    /// `<struct>` (member name, value).
    Struct(Vec<(String, Value)>),
    /// `<nil/>`.
    Nil,
}

impl Value {
    /// The string, if this is one.
    pub fn as_str(&self) -> Option<&str> {
        if let Value::Str(s) = self { Some(s) } else { None }
    }

    /// The int, if this is one.
    pub fn as_int(&self) -> Option<i32> {
        if let Value::Int(i) = self { Some(*i) } else { None }
    }

    /// The items, if this is an array.
    pub fn as_array(&self) -> Option<&[Value]> {
        if let Value::Array(a) = self { Some(a) } else { None }
    }
}

/// Deepest nesting accepted (the ROS APIs nest 3-4 levels).
const MAX_DEPTH: usize = 16;

fn escape(s: &str, out: &mut String) {
    for c in s.chars() {
        match c {
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '&' => out.push_str("&amp;"),
            c => out.push(c),
        }
    }
}

fn encode_value(v: &Value, out: &mut String) {
    out.push_str("<value>");
    match v {
        Value::Int(i) => {
            let _ = write!(out, "<i4>{i}</i4>");
        }
        Value::Bool(b) => {
            let _ = write!(out, "<boolean>{}</boolean>", u8::from(*b));
        }
        Value::Double(d) => {
            let _ = write!(out, "<double>{d}</double>");
        }
        Value::Str(s) => {
            out.push_str("<string>");
            escape(s, out);
            out.push_str("</string>");
        }
        Value::Array(a) => {
            out.push_str("<array><data>");
            a.iter().for_each(|v| encode_value(v, out));
            out.push_str("</data></array>");
        }
        Value::Struct(m) => {
            out.push_str("<struct>");
            for (k, v) in m {
                out.push_str("<member><name>");
                escape(k, out);
                out.push_str("</name>");
                encode_value(v, out);
                out.push_str("</member>");
            }
            out.push_str("</struct>");
        }
        Value::Nil => out.push_str("<nil/>"),
    }
    out.push_str("</value>");
}

/// A `<methodCall>` document.
pub fn encode_call(method: &str, params: &[Value]) -> String {
    let mut out = String::from("<?xml version=\"1.0\"?><methodCall><methodName>");
    escape(method, &mut out);
    out.push_str("</methodName><params>");
    for p in params {
        out.push_str("<param>");
        encode_value(p, &mut out);
        out.push_str("</param>");
    }
    out.push_str("</params></methodCall>");
    out
}

/// A `<methodResponse>` document with one value.
pub fn encode_response(v: &Value) -> String {
    let mut out = String::from("<?xml version=\"1.0\"?><methodResponse><params><param>");
    encode_value(v, &mut out);
    out.push_str("</param></params></methodResponse>");
    out
}

/// A `<methodResponse>` fault.
pub fn encode_fault(code: i32, message: &str) -> String {
    let v = Value::Struct(vec![
        ("faultCode".into(), Value::Int(code)),
        ("faultString".into(), Value::Str(message.into())),
    ]);
    let mut out = String::from("<?xml version=\"1.0\"?><methodResponse><fault>");
    encode_value(&v, &mut out);
    out.push_str("</fault></methodResponse>");
    out
}

/// A cursor over the document.
struct Parser<'a> {
    s: &'a str,
    pos: usize,
}

impl<'a> Parser<'a> {
    fn err<T>(&self, what: &str) -> Result<T, String> {
        let around: String = self.s[self.pos..].chars().take(40).collect();
        Err(format!("XML-RPC: {what} at byte {} (near {around:?})", self.pos))
    }

    fn skip_ws(&mut self) {
        let rest = &self.s[self.pos..];
        self.pos += rest.len() - rest.trim_start().len();
    }

    /// Skips whitespace, the XML declaration and comments.
    fn skip_misc(&mut self) {
        loop {
            self.skip_ws();
            let rest = &self.s[self.pos..];
            let end = if rest.starts_with("<?") {
                rest.find("?>").map(|i| i + 2)
            } else if rest.starts_with("<!--") {
                rest.find("-->").map(|i| i + 3)
            } else {
                return;
            };
            match end {
                Some(e) => self.pos += e,
                None => return,
            }
        }
    }

    /// The next tag's name (`<name>`, `</name>` as "/name", `<name/>` as "name/"), consumed.
    fn tag(&mut self) -> Result<&'a str, String> {
        self.skip_misc();
        let rest = &self.s[self.pos..];
        if !rest.starts_with('<') {
            return self.err("expected a tag");
        }
        let Some(end) = rest.find('>') else { return self.err("unterminated tag") };
        self.pos += end + 1;
        Ok(rest[1..end].trim())
    }

    fn expect(&mut self, name: &str) -> Result<(), String> {
        let t = self.tag()?;
        if t == name { Ok(()) } else { self.err(&format!("expected <{name}>, found <{t}>")) }
    }

    /// Text up to the next `<`, unescaped.
    fn text(&mut self) -> Result<String, String> {
        let rest = &self.s[self.pos..];
        let end = rest.find('<').unwrap_or(rest.len());
        self.pos += end;
        // The quote is cut by characters: a byte cut could split one (a panic).
        unescape(&rest[..end]).ok_or_else(|| {
            let quote: String = rest[..end].chars().take(40).collect();
            format!("XML-RPC: bad entity in {quote:?}")
        })
    }

    fn peek_tag(&mut self) -> Result<&'a str, String> {
        let save = self.pos;
        let t = self.tag();
        self.pos = save;
        t
    }

    /// Parses `<value>...</value>` (the opening tag already consumed).
    fn value_body(&mut self, depth: usize) -> Result<Value, String> {
        if depth > MAX_DEPTH {
            return self.err("values nested too deep");
        }
        let save = self.pos;
        let text = self.text()?;
        if self.s[self.pos..].starts_with("</value>") {
            self.pos += "</value>".len();
            return Ok(Value::Str(text));
        }
        if !text.trim().is_empty() {
            self.pos = save;
            return self.err("text before a typed value");
        }
        let t = self.tag()?;
        let v = match t {
            "i4" | "int" => {
                let x = self.text()?;
                let v = x.trim().parse().map(Value::Int).or_else(|_| self.err("bad int"))?;
                self.expect(&format!("/{t}"))?;
                v
            }
            "boolean" => {
                let x = self.text()?;
                let v = match x.trim() {
                    "1" => Value::Bool(true),
                    "0" => Value::Bool(false),
                    _ => return self.err("bad boolean"),
                };
                self.expect("/boolean")?;
                v
            }
            "double" => {
                let x = self.text()?;
                let v = x.trim().parse().map(Value::Double).or_else(|_| self.err("bad double"))?;
                self.expect("/double")?;
                v
            }
            "string" => {
                let v = Value::Str(self.text()?);
                self.expect("/string")?;
                v
            }
            "string/" => Value::Str(String::new()),
            "nil/" => Value::Nil,
            "array" => {
                self.expect("data")?;
                let mut items = Vec::new();
                loop {
                    match self.tag()? {
                        "value" => items.push(self.value_body(depth + 1)?),
                        "/data" => break,
                        t => return self.err(&format!("unexpected <{t}> in an array")),
                    }
                }
                self.expect("/array")?;
                Value::Array(items)
            }
            "data/" => Value::Array(Vec::new()),
            "struct" => {
                let mut members = Vec::new();
                loop {
                    match self.tag()? {
                        "member" => {
                            self.expect("name")?;
                            let name = self.text()?;
                            self.expect("/name")?;
                            self.expect("value")?;
                            members.push((name, self.value_body(depth + 1)?));
                            self.expect("/member")?;
                        }
                        "/struct" => break,
                        t => return self.err(&format!("unexpected <{t}> in a struct")),
                    }
                }
                Value::Struct(members)
            }
            t => return self.err(&format!("unknown value type <{t}>")),
        };
        self.expect("/value")?;
        Ok(v)
    }

    fn params(&mut self) -> Result<Vec<Value>, String> {
        let mut out = Vec::new();
        if self.peek_tag()? == "params/" {
            self.tag()?;
            return Ok(out);
        }
        self.expect("params")?;
        loop {
            match self.tag()? {
                "param" => {
                    self.expect("value")?;
                    out.push(self.value_body(0)?);
                    self.expect("/param")?;
                }
                "/params" => return Ok(out),
                t => return self.err(&format!("unexpected <{t}> in params")),
            }
        }
    }
}

fn unescape(s: &str) -> Option<String> {
    if !s.contains('&') {
        return Some(s.to_string());
    }
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    while let Some(i) = rest.find('&') {
        out.push_str(&rest[..i]);
        let end = rest[i..].find(';')? + i;
        out.push(match &rest[i + 1..end] {
            "lt" => '<',
            "gt" => '>',
            "amp" => '&',
            "quot" => '"',
            "apos" => '\'',
            e if e.starts_with("#x") => char::from_u32(u32::from_str_radix(&e[2..], 16).ok()?)?,
            e if e.starts_with('#') => char::from_u32(e[1..].parse().ok()?)?,
            _ => return None,
        });
        rest = &rest[end + 1..];
    }
    out.push_str(rest);
    Some(out)
}

/// Parses a `<methodCall>`: the method name and its parameters.
pub fn parse_call(xml: &str) -> Result<(String, Vec<Value>), String> {
    let mut p = Parser { s: xml, pos: 0 };
    p.expect("methodCall")?;
    p.expect("methodName")?;
    let name = p.text()?;
    p.expect("/methodName")?;
    let params = p.params()?;
    p.expect("/methodCall")?;
    Ok((name.trim().to_string(), params))
}

/// Parses a `<methodResponse>`: its value, or the fault as an error.
pub fn parse_response(xml: &str) -> Result<Value, String> {
    let mut p = Parser { s: xml, pos: 0 };
    p.expect("methodResponse")?;
    if p.peek_tag()? == "fault" {
        p.tag()?;
        p.expect("value")?;
        let f = p.value_body(0)?;
        return Err(format!("XML-RPC fault: {f:?}"));
    }
    let mut params = p.params()?;
    p.expect("/methodResponse")?;
    if params.len() != 1 {
        return Err(format!("XML-RPC: a response has {} values, expected 1", params.len()));
    }
    Ok(params.remove(0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn calls_and_responses_round_trip() {
        let params = vec![
            Value::Str("/strokerd <&>".into()),
            Value::Array(vec![Value::Int(-3), Value::Bool(true), Value::Double(0.25), Value::Array(vec![])]),
            Value::Struct(vec![("a".into(), Value::Nil)]),
        ];
        let (m, p) = parse_call(&encode_call("requestTopic", &params)).unwrap();
        assert_eq!((m.as_str(), p), ("requestTopic", params.clone()));
        assert_eq!(parse_response(&encode_response(&params[1])).unwrap(), params[1]);
        let e = parse_response(&encode_fault(-1, "no such method")).unwrap_err();
        assert!(e.contains("no such method"), "{e}");
    }

    #[test]
    fn python_formatting_parses() {
        // What Python's xmlrpc.client sends (rosmaster, rospy): untyped strings, newlines, <int>.
        let xml = "<?xml version='1.0'?>\n<methodResponse>\n<params>\n<param>\n<value><array><data>\n\
                   <value><int>1</int></value>\n<value><string>Registered</string></value>\n\
                   <value><array><data>\n<value>http://127.0.0.1:4321/</value>\n</data></array></value>\n\
                   </data></array></value>\n</param>\n</params>\n</methodResponse>\n";
        let v = parse_response(xml).unwrap();
        let a = v.as_array().unwrap();
        assert_eq!(a[0].as_int(), Some(1));
        assert_eq!(a[2].as_array().unwrap()[0].as_str(), Some("http://127.0.0.1:4321/"));
    }

    #[test]
    fn hostile_documents_are_errors() {
        let deep = format!("<methodResponse><params><param><value>{}", "<array><data><value>".repeat(40));
        for bad in ["", "<methodCall>", "<methodResponse><params><param><value><int>x</int>", &deep] {
            assert!(parse_response(bad).is_err() || parse_call(bad).is_err(), "{bad}");
        }
        assert!(parse_call("<methodCall><methodName>m</methodName><params><param><value>&bogus;</value></param></params></methodCall>").is_err());
        // A bad entity whose quote would end inside a multi-byte character (found by the fuzzer,
        // tests/fuzz/crashes/xmlrpc_call/).
        let wide = format!("<methodCall><methodName>a{}&bogus;</methodName></methodCall>", "é".repeat(30));
        assert!(parse_call(&wide).unwrap_err().contains("bad entity"));
    }
}
