//! The PLY header: format, elements and their properties, as the body reader needs them.
//!
//! Only the header is parsed here; [`super::ply_read`] walks the body. Anything this reader cannot
//! size exactly (an unknown type, a float list count) is an error, because one mis-sized property
//! would silently shift every later value.

use std::path::Path;

use super::error::InputError;

/// How the body is encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Format {
    Ascii,
    BinaryLittleEndian,
    BinaryBigEndian,
}

/// A PLY scalar type; the byte size decides how a binary body is walked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Self> {
        Some(match name {
            "char" | "int8" => Self::I8,
            "uchar" | "uint8" => Self::U8,
            "short" | "int16" => Self::I16,
            "ushort" | "uint16" => Self::U16,
            "int" | "int32" => Self::I32,
            "uint" | "uint32" => Self::U32,
            "float" | "float32" => Self::F32,
            "double" | "float64" => Self::F64,
            _ => return None,
        })
    }

    /// Bytes per value in a binary body.
    pub(crate) fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::F64 => 8,
        }
    }

    /// True for the integer types (the only ones allowed as list counts).
    pub(crate) fn is_integer(self) -> bool {
        !matches!(self, Self::F32 | Self::F64)
    }
}

/// A property: one scalar, or a list with a count type and an item type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum PropKind {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

/// A named property of an element.
#[derive(Debug, Clone)]
pub(crate) struct Property {
    pub name: String,
    pub kind: PropKind,
}

/// An element ("vertex", "face", …) with its declared count.
#[derive(Debug, Clone)]
pub(crate) struct Element {
    pub name: String,
    pub count: u64,
    pub props: Vec<Property>,
}

impl Element {
    /// Fewest body bytes one record can take, to cap allocations by what the file can hold.
    pub(crate) fn min_record_bytes(&self, format: Format) -> usize {
        let bytes: usize = self
            .props
            .iter()
            .map(|p| match (format, p.kind) {
                (Format::Ascii, _) => 2,
                (_, PropKind::Scalar(s)) => s.size(),
                (_, PropKind::List { count, .. }) => count.size(),
            })
            .sum();
        bytes.max(1)
    }

    /// Index of the scalar property called `name`, if any.
    pub(crate) fn scalar_index(&self, name: &str) -> Option<usize> {
        self.props.iter().position(|p| p.name == name && matches!(p.kind, PropKind::Scalar(_)))
    }
}

/// A parsed header and where the body starts.
#[derive(Debug, Clone)]
pub(crate) struct Header {
    pub format: Format,
    pub elements: Vec<Element>,
    pub body_start: usize,
}

/// Parses the header at the start of `bytes`.
pub(crate) fn parse_header(path: &Path, bytes: &[u8]) -> Result<Header, InputError> {
    let err = |line: usize, what: String| InputError::PlyHeader { path: path.to_path_buf(), line, what };
    let mut pos = 0usize;
    let mut line_no = 0usize;
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        let Some(nl) = bytes[pos..].iter().position(|&b| b == b'\n') else {
            return Err(err(0, "no end_header line: the file is not PLY or its header is cut off".into()));
        };
        let raw = &bytes[pos..pos + nl];
        pos += nl + 1;
        line_no += 1;
        let Ok(text) = std::str::from_utf8(raw) else {
            return Err(err(line_no, "the header contains non-text bytes".into()));
        };
        let text = text.trim_end_matches('\r');
        let mut words = text.split_ascii_whitespace();
        let keyword = words.next().unwrap_or("");
        if line_no == 1 {
            if text.trim() != "ply" {
                return Err(err(1, format!("the file does not start with \"ply\" (found {:?})", clip(text))));
            }
            continue;
        }
        match keyword {
            "" | "comment" | "obj_info" => {}
            "format" => {
                let f = match words.next() {
                    Some("ascii") => Format::Ascii,
                    Some("binary_little_endian") => Format::BinaryLittleEndian,
                    Some("binary_big_endian") => Format::BinaryBigEndian,
                    other => return Err(err(line_no, format!("unknown format {:?}", other.unwrap_or("")))),
                };
                format = Some(f);
            }
            "element" => {
                let (Some(name), Some(count)) = (words.next(), words.next()) else {
                    return Err(err(line_no, "an element line needs a name and a count".into()));
                };
                let Ok(count) = count.parse::<u64>() else {
                    return Err(err(line_no, format!("element {name} has count {count:?}, not a number")));
                };
                elements.push(Element { name: name.to_string(), count, props: Vec::new() });
            }
            "property" => {
                let Some(element) = elements.last_mut() else {
                    return Err(err(line_no, "a property line before any element line".into()));
                };
                let ws: Vec<&str> = words.collect();
                let kind_of = |t: &str| {
                    Scalar::parse(t).ok_or_else(|| err(line_no, format!("unknown property type {t:?}")))
                };
                let (kind, name) = match ws.as_slice() {
                    ["list", c, i, name] => {
                        let count = kind_of(c)?;
                        if !count.is_integer() {
                            return Err(err(line_no, format!("list {name} has non-integer count type {c}")));
                        }
                        (PropKind::List { count, item: kind_of(i)? }, *name)
                    }
                    [t, name] if *t != "list" => (PropKind::Scalar(kind_of(t)?), *name),
                    _ => return Err(err(line_no, format!("malformed property line {:?}", clip(text)))),
                };
                element.props.push(Property { name: name.to_string(), kind });
            }
            "end_header" => break,
            other => return Err(err(line_no, format!("unknown header keyword {:?}", clip(other)))),
        }
    }
    let format = format.ok_or_else(|| err(line_no, "the header has no format line".into()))?;
    Ok(Header { format, elements, body_start: pos })
}

/// At most 60 characters of a header line, for messages about hostile input.
fn clip(s: &str) -> String {
    s.chars().take(60).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_elements_and_lists() {
        let h = b"ply\r\nformat binary_little_endian 1.0\r\ncomment x\r\nelement vertex 3\r\n\
property float x\r\nproperty double y\r\nproperty uchar z\r\nelement face 1\r\n\
property list uchar int vertex_indices\r\nend_header\r\nBODY";
        let hd = parse_header(Path::new("t.ply"), h).unwrap();
        assert_eq!(hd.format, Format::BinaryLittleEndian);
        assert_eq!(hd.elements.len(), 2);
        assert_eq!(hd.elements[0].count, 3);
        assert_eq!(hd.elements[1].props[0].kind, PropKind::List { count: Scalar::U8, item: Scalar::I32 });
        assert_eq!(&h[hd.body_start..], b"BODY");
    }

    #[test]
    fn rejects_bad_headers_with_the_line() {
        let cases: [&[u8]; 6] = [
            b"plx\nformat ascii 1.0\nend_header\n",
            b"ply\nformat ascii 1.0\nelement vertex -3\nend_header\n",
            b"ply\nformat ascii 1.0\nproperty float x\nend_header\n",
            b"ply\nformat ascii 1.0\nelement vertex 1\nproperty list float int x\nend_header\n",
            b"ply\nelement vertex 1\nproperty float x\nend_header\n",
            b"ply\nformat ascii 1.0\nelement vertex 1\n",
        ];
        for c in cases {
            let e = parse_header(Path::new("t.ply"), c).unwrap_err();
            assert!(matches!(e, InputError::PlyHeader { .. }), "{e}");
            assert!(e.to_string().starts_with("t.ply: PLY header line"), "{e}");
        }
    }
}
