//! HTTP/1.x as XML-RPC needs it: one POST per connection (`Connection: close`), the body sized
//! by Content-Length. Bounded: headers and bodies past [`MAX_BODY`] are refused, and every
//! socket has a timeout, so a stuck peer cannot hold a thread forever.

use std::io::{BufRead, BufReader, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::time::Duration;

/// Largest request or response body accepted (the ROS APIs exchange a few kB).
pub const MAX_BODY: usize = 1 << 20;
/// Socket timeout of every XML-RPC exchange.
pub const TIMEOUT: Duration = Duration::from_secs(3);

/// `http://host:port/path` split into the address and the path.
pub fn split_uri(uri: &str) -> Result<(String, String), String> {
    let rest = uri.strip_prefix("http://").ok_or_else(|| format!("{uri:?} is not an http:// URI"))?;
    let (hostport, path) =
        rest.split_once('/').map_or((rest, "/".to_string()), |(h, p)| (h, format!("/{p}")));
    if !hostport.contains(':') {
        return Err(format!("{uri:?} has no port"));
    }
    Ok((hostport.to_string(), path))
}

/// Reads a header block and a Content-Length body from `r`; returns the first line and the body.
pub fn read_message(r: &mut impl BufRead) -> Result<(String, String), String> {
    let mut first = String::new();
    let mut len = None;
    let mut header_bytes = 0;
    loop {
        let mut line = String::new();
        let n = r.read_line(&mut line).map_err(|e| format!("reading HTTP headers: {e}"))?;
        header_bytes += n;
        if n == 0 {
            return Err("connection closed inside the HTTP headers".into());
        }
        if header_bytes > 64 * 1024 {
            return Err("HTTP headers longer than 64 kB".into());
        }
        let line = line.trim_end();
        if line.is_empty() {
            break;
        }
        if first.is_empty() {
            first = line.to_string();
        } else if let Some((k, v)) = line.split_once(':')
            && k.trim().eq_ignore_ascii_case("content-length")
        {
            len = Some(v.trim().parse::<usize>().map_err(|_| format!("bad Content-Length {v:?}"))?);
        }
    }
    let len = len.ok_or("HTTP message without Content-Length")?;
    if len > MAX_BODY {
        return Err(format!("HTTP body of {len} bytes, at most {MAX_BODY}"));
    }
    let mut body = vec![0u8; len];
    r.read_exact(&mut body).map_err(|e| format!("reading the HTTP body: {e}"))?;
    let body = String::from_utf8(body).map_err(|_| "HTTP body is not UTF-8".to_string())?;
    Ok((first, body))
}

/// POSTs `body` (an XML-RPC document) to `uri` and returns the response body.
pub fn post(uri: &str, body: &str) -> Result<String, String> {
    let (hostport, path) = split_uri(uri)?;
    let addr = hostport
        .to_socket_addrs()
        .map_err(|e| format!("{hostport}: {e}"))?
        .next()
        .ok_or_else(|| format!("{hostport}: no address"))?;
    let mut s =
        TcpStream::connect_timeout(&addr, TIMEOUT).map_err(|e| format!("connecting to {uri}: {e}"))?;
    s.set_read_timeout(Some(TIMEOUT))
        .and_then(|_| s.set_write_timeout(Some(TIMEOUT)))
        .map_err(|e| e.to_string())?;
    let req = format!(
        "POST {path} HTTP/1.1\r\nHost: {hostport}\r\nUser-Agent: strokerd\r\nContent-Type: text/xml\r\n\
         Content-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    );
    s.write_all(req.as_bytes()).map_err(|e| format!("sending to {uri}: {e}"))?;
    let (status, resp) = read_message(&mut BufReader::new(s)).map_err(|e| format!("{uri}: {e}"))?;
    if !status.contains(" 200") {
        return Err(format!("{uri} answered {status:?}"));
    }
    Ok(resp)
}

/// Answers one request on `s` with `handler(body)` (an XML-RPC response document).
pub fn serve(s: TcpStream, handler: impl FnOnce(&str) -> String) -> Result<(), String> {
    s.set_read_timeout(Some(TIMEOUT))
        .and_then(|_| s.set_write_timeout(Some(TIMEOUT)))
        .map_err(|e| e.to_string())?;
    let mut r = BufReader::new(s.try_clone().map_err(|e| e.to_string())?);
    let (first, body) = read_message(&mut r)?;
    if !first.starts_with("POST ") {
        let mut s = s;
        let _ =
            s.write_all(b"HTTP/1.1 405 Method Not Allowed\r\nContent-Length: 0\r\nConnection: close\r\n\r\n");
        return Err(format!("refused {first:?}: only POST"));
    }
    let out = handler(&body);
    let mut s = s;
    let head = format!(
        "HTTP/1.1 200 OK\r\nContent-Type: text/xml\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
        out.len()
    );
    s.write_all(head.as_bytes()).and_then(|_| s.write_all(out.as_bytes())).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uris_split_and_messages_are_bounded() {
        assert_eq!(split_uri("http://127.0.0.1:11311/").unwrap(), ("127.0.0.1:11311".into(), "/".into()));
        assert_eq!(split_uri("http://h:1").unwrap(), ("h:1".into(), "/".into()));
        assert!(split_uri("https://h:1/").is_err() && split_uri("http://h/").is_err());
        let ok = "POST / HTTP/1.1\r\nContent-Length: 3\r\n\r\nabc";
        assert_eq!(read_message(&mut ok.as_bytes()).unwrap(), ("POST / HTTP/1.1".into(), "abc".into()));
        let huge = format!("POST / HTTP/1.1\r\nContent-Length: {}\r\n\r\n", MAX_BODY + 1);
        assert!(read_message(&mut huge.as_bytes()).unwrap_err().contains("at most"));
        assert!(read_message(&mut "POST / HTTP/1.1\r\n\r\n".as_bytes()).is_err());
        assert!(read_message(&mut "POST / HTTP/1.1\r\nContent-Length: 9\r\n\r\nabc".as_bytes()).is_err());
    }
}
