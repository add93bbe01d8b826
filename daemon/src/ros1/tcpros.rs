//! TCPROS: the connection header (`u32` length, then `u32`-prefixed `key=value` fields) and the
//! message frames (`u32` length, then the serialized message). Bounded reads: a peer announcing
//! more than [`MAX_FRAME`] bytes is refused before anything is allocated for it.

use std::io::{Read, Write};

/// Largest header or message accepted (a JointState of the HSR is ~1 kB).
pub const MAX_FRAME: u32 = 1 << 22;

/// Serializes a connection header.
pub fn encode_header(fields: &[(&str, &str)]) -> Vec<u8> {
    let mut body = Vec::new();
    for (k, v) in fields {
        let f = format!("{k}={v}");
        body.extend_from_slice(&(f.len() as u32).to_le_bytes());
        body.extend_from_slice(f.as_bytes());
    }
    let mut out = (body.len() as u32).to_le_bytes().to_vec();
    out.extend_from_slice(&body);
    out
}

/// Parses a connection header body (without its leading length).
pub fn decode_header(mut b: &[u8]) -> Result<Vec<(String, String)>, String> {
    let mut out = Vec::new();
    while !b.is_empty() {
        let Some((len, rest)) = b.split_first_chunk::<4>() else {
            return Err("header field length cut off".into());
        };
        let len = u32::from_le_bytes(*len) as usize;
        if len > rest.len() {
            return Err(format!("header field of {len} bytes, {} left", rest.len()));
        }
        let (f, rest) = rest.split_at(len);
        b = rest;
        let f = std::str::from_utf8(f).map_err(|_| "header field is not UTF-8".to_string())?;
        let (k, v) = f.split_once('=').ok_or_else(|| format!("header field {f:?} has no '='"))?;
        out.push((k.to_string(), v.to_string()));
    }
    Ok(out)
}

/// The value of `key` in a decoded header.
pub fn field<'a>(h: &'a [(String, String)], key: &str) -> Option<&'a str> {
    h.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
}

/// Reads one length-prefixed frame into `buf` (reused; grows only to the largest frame seen).
pub fn read_frame(r: &mut impl Read, buf: &mut Vec<u8>) -> Result<(), String> {
    let mut len = [0u8; 4];
    r.read_exact(&mut len).map_err(|e| format!("reading a frame length: {e}"))?;
    let len = u32::from_le_bytes(len);
    if len > MAX_FRAME {
        return Err(format!("frame of {len} bytes announced, at most {MAX_FRAME}"));
    }
    buf.resize(len as usize, 0);
    r.read_exact(buf).map_err(|e| format!("reading a {len}-byte frame: {e}"))
}

/// Writes one frame (length prefix and bytes) with a single write call.
pub fn write_frame(w: &mut impl Write, msg: &[u8], scratch: &mut Vec<u8>) -> std::io::Result<()> {
    scratch.clear();
    scratch.extend_from_slice(&(msg.len() as u32).to_le_bytes());
    scratch.extend_from_slice(msg);
    w.write_all(scratch)
}

/// Reads a connection header (its length, then the fields).
pub fn read_header(r: &mut impl Read) -> Result<Vec<(String, String)>, String> {
    let mut buf = Vec::new();
    read_frame(r, &mut buf)?;
    decode_header(&buf)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn headers_and_frames_round_trip_and_are_bounded() {
        let h = encode_header(&[("callerid", "/strokerd"), ("topic", "/a=b")]);
        let got = read_header(&mut h.as_slice()).unwrap();
        assert_eq!(field(&got, "topic"), Some("/a=b"));
        assert_eq!(field(&got, "callerid"), Some("/strokerd"));
        let mut scratch = Vec::new();
        let mut wire = Vec::new();
        write_frame(&mut wire, b"hello", &mut scratch).unwrap();
        let mut buf = Vec::new();
        read_frame(&mut wire.as_slice(), &mut buf).unwrap();
        assert_eq!(buf, b"hello");
        let huge = (MAX_FRAME + 1).to_le_bytes();
        assert!(read_frame(&mut huge.as_slice(), &mut buf).unwrap_err().contains("at most"));
        assert!(decode_header(&[9, 0, 0, 0, b'a']).is_err());
        assert!(decode_header(&[1, 0, 0, 0, b'a']).unwrap_err().contains("no '='"));
    }
}
