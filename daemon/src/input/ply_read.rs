//! PLY point clouds in: ASCII, binary little- and big-endian, any scalar types, any layout.
//!
//! The whole body is walked with bounds checks, every element in order, so a property this reader
//! does not use (colours, confidences, face lists before or after the vertices) is skipped by its
//! exact size, and a file shorter than its header says is reported with how many elements are
//! complete. Non-finite coordinates are an error naming the vertex: P must be clean.

use std::path::Path;

use rt_core::{Point, Vector};

use super::error::InputError;
use super::ply_header::{Element, Format, Header, PropKind, Scalar, parse_header};

/// Points of a PLY vertex element, with their normals when the file has nx, ny and nz.
#[derive(Debug, Clone, PartialEq)]
pub struct PlyCloud {
    /// Vertex positions (metres, as stored).
    pub points: Vec<Point>,
    /// Per-vertex normals, when all of nx, ny, nz are vertex properties.
    pub normals: Option<Vec<Vector>>,
}

/// Reads only the positions, for the callers that estimate normals themselves.
pub fn read_ply_points(path: impl AsRef<Path>) -> Result<Vec<Point>, InputError> {
    Ok(read_ply_cloud(path)?.points)
}

/// Reads the vertex positions and, when present, the normals of a PLY file.
pub fn read_ply_cloud(path: impl AsRef<Path>) -> Result<PlyCloud, InputError> {
    let path = path.as_ref();
    let bytes =
        std::fs::read(path).map_err(|source| InputError::Io { path: path.into(), op: "read", source })?;
    parse_ply(path, &bytes)
}

/// Decodes PLY bytes already in memory; `path` only names the source in errors.
pub fn parse_ply(path: &Path, bytes: &[u8]) -> Result<PlyCloud, InputError> {
    if bytes.is_empty() {
        return Err(InputError::Empty { path: path.into() });
    }
    let header = parse_header(path, bytes)?;
    let vi = header.elements.iter().position(|e| e.name == "vertex").ok_or_else(|| {
        InputError::PlyMissing { path: path.into(), what: "the header declares no vertex element".into() }
    })?;
    let vertex = &header.elements[vi];
    let find = |name: &str| vertex.scalar_index(name);
    let (Some(ix), Some(iy), Some(iz)) = (find("x"), find("y"), find("z")) else {
        return Err(InputError::PlyMissing {
            path: path.into(),
            what: "the vertex element lacks a scalar x, y or z property".into(),
        });
    };
    let normal_idx = match (find("nx"), find("ny"), find("nz")) {
        (Some(a), Some(b), Some(c)) => Some([a, b, c]),
        _ => None,
    };
    let mut body = Body::new(&header, bytes);
    let mut cloud = PlyCloud { points: Vec::new(), normals: None };
    for (ei, element) in header.elements.iter().enumerate() {
        if ei != vi {
            body.skip_element(path, element)?;
            continue;
        }
        let cap = usize::try_from(element.count)
            .unwrap_or(usize::MAX)
            .min(body.remaining() / element.min_record_bytes(header.format));
        let mut points = Vec::with_capacity(cap);
        let mut normals = normal_idx.map(|_| Vec::with_capacity(cap));
        let mut values = vec![0.0f64; element.props.len()];
        for index in 0..element.count {
            body.record(path, element, index, &mut values)?;
            let p = Point::new(values[ix], values[iy], values[iz]);
            if !rt_core::cloud::is_finite(&p) {
                return Err(InputError::NonFinite { path: path.into(), index, what: "coordinate" });
            }
            points.push(p);
            if let (Some(ns), Some([a, b, c])) = (normals.as_mut(), normal_idx) {
                let n = Vector::new(values[a], values[b], values[c]);
                if !(n.x.is_finite() && n.y.is_finite() && n.z.is_finite()) {
                    return Err(InputError::NonFinite { path: path.into(), index, what: "normal" });
                }
                ns.push(n);
            }
        }
        cloud = PlyCloud { points, normals };
    }
    Ok(cloud)
}

/// A bounds-checked cursor over the body, in the header's format.
struct Body<'a> {
    format: Format,
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Body<'a> {
    fn new(header: &Header, bytes: &'a [u8]) -> Self {
        Self { format: header.format, bytes, pos: header.body_start }
    }

    fn remaining(&self) -> usize {
        self.bytes.len() - self.pos
    }

    /// Walks every record of an element this reader does not keep.
    fn skip_element(&mut self, path: &Path, element: &Element) -> Result<(), InputError> {
        let fixed: Option<usize> = element
            .props
            .iter()
            .map(|p| match p.kind {
                PropKind::Scalar(s) => Some(s.size()),
                PropKind::List { .. } => None,
            })
            .sum();
        if let (Some(size), false) = (fixed, self.format == Format::Ascii) {
            // All scalars: the length check alone skips the element.
            let need = (size as u64).saturating_mul(element.count);
            if need > self.remaining() as u64 {
                let complete = (self.remaining() / size.max(1)) as u64;
                return Err(truncated(path, element, complete.min(element.count)));
            }
            self.pos += need as usize;
            return Ok(());
        }
        let mut scratch = vec![0.0f64; element.props.len()];
        for index in 0..element.count {
            self.record(path, element, index, &mut scratch)?;
        }
        Ok(())
    }

    /// Reads one record; scalar property values land in `values` (list properties are skipped).
    fn record(
        &mut self,
        path: &Path,
        el: &Element,
        index: u64,
        values: &mut [f64],
    ) -> Result<(), InputError> {
        for (k, prop) in el.props.iter().enumerate() {
            match prop.kind {
                PropKind::Scalar(s) => values[k] = self.value(path, el, index, s)?,
                PropKind::List { count, item } => {
                    let n = self.value(path, el, index, count)?;
                    if n < 0.0 || n.fract() != 0.0 {
                        let what = format!("list {} has count {n}", prop.name);
                        return Err(InputError::PlyValue {
                            path: path.into(),
                            element: el.name.clone(),
                            index,
                            what,
                        });
                    }
                    if self.format == Format::Ascii {
                        for _ in 0..n as u64 {
                            self.value(path, el, index, item)?;
                        }
                    } else {
                        let need = (n as u64).saturating_mul(item.size() as u64);
                        if need > self.remaining() as u64 {
                            return Err(truncated(path, el, index));
                        }
                        self.pos += need as usize;
                    }
                }
            }
        }
        Ok(())
    }

    /// Reads one scalar as f64 (exact for every PLY type).
    fn value(&mut self, path: &Path, el: &Element, index: u64, s: Scalar) -> Result<f64, InputError> {
        if self.format == Format::Ascii {
            return self.ascii_value(path, el, index, s);
        }
        let size = s.size();
        if self.remaining() < size {
            return Err(truncated(path, el, index));
        }
        let mut b = [0u8; 8];
        b[..size].copy_from_slice(&self.bytes[self.pos..self.pos + size]);
        self.pos += size;
        if self.format == Format::BinaryBigEndian {
            b[..size].reverse();
        }
        let [b0, b1, b2, b3, ..] = b;
        Ok(match s {
            Scalar::I8 => b0 as i8 as f64,
            Scalar::U8 => b0 as f64,
            Scalar::I16 => i16::from_le_bytes([b0, b1]) as f64,
            Scalar::U16 => u16::from_le_bytes([b0, b1]) as f64,
            Scalar::I32 => i32::from_le_bytes([b0, b1, b2, b3]) as f64,
            Scalar::U32 => u32::from_le_bytes([b0, b1, b2, b3]) as f64,
            Scalar::F32 => f32::from_le_bytes([b0, b1, b2, b3]) as f64,
            Scalar::F64 => f64::from_le_bytes(b),
        })
    }

    /// Reads the next whitespace-separated token and checks it against the declared type.
    fn ascii_value(&mut self, path: &Path, el: &Element, index: u64, s: Scalar) -> Result<f64, InputError> {
        let rest = &self.bytes[self.pos..];
        let Some(start) = rest.iter().position(|b| !b.is_ascii_whitespace()) else {
            return Err(truncated(path, el, index));
        };
        let len = rest[start..].iter().position(|b| b.is_ascii_whitespace()).unwrap_or(rest.len() - start);
        let token = &rest[start..start + len];
        self.pos += start + len;
        let bad =
            |what: String| InputError::PlyValue { path: path.into(), element: el.name.clone(), index, what };
        let text = std::str::from_utf8(token).map_err(|_| bad("a value contains non-text bytes".into()))?;
        let v: f64 = text.parse().map_err(|_| bad(format!("{:?} is not a number", clip(text))))?;
        if s.is_integer() && !(v.fract() == 0.0 && v >= int_min(s) && v <= int_max(s)) {
            return Err(bad(format!("{:?} is not a valid {s:?}", clip(text))));
        }
        Ok(v)
    }
}

fn int_min(s: Scalar) -> f64 {
    match s {
        Scalar::I8 => i8::MIN as f64,
        Scalar::I16 => i16::MIN as f64,
        Scalar::I32 => i32::MIN as f64,
        _ => 0.0,
    }
}

fn int_max(s: Scalar) -> f64 {
    match s {
        Scalar::I8 => i8::MAX as f64,
        Scalar::U8 => u8::MAX as f64,
        Scalar::I16 => i16::MAX as f64,
        Scalar::U16 => u16::MAX as f64,
        Scalar::I32 => i32::MAX as f64,
        _ => u32::MAX as f64,
    }
}

fn truncated(path: &Path, el: &Element, complete: u64) -> InputError {
    InputError::PlyTruncated { path: path.into(), element: el.name.clone(), declared: el.count, complete }
}

fn clip(s: &str) -> String {
    s.chars().take(40).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> &'static Path {
        Path::new("mem.ply")
    }

    #[test]
    fn ascii_with_extra_properties_and_a_face_list_first() {
        let f = b"ply\nformat ascii 1.0\nelement face 2\nproperty list uchar int vertex_indices\n\
element vertex 2\nproperty uchar red\nproperty float z\nproperty double x\nproperty int y\n\
end_header\n3 0 1 2\n4 0 1 2 3\n255 1.5 -2 7\n0 2.5e0 3 -8\n";
        let c = parse_ply(p(), f).unwrap();
        assert_eq!(c.points, vec![Point::new(-2.0, 7.0, 1.5), Point::new(3.0, -8.0, 2.5)]);
        assert_eq!(c.normals, None);
    }

    #[test]
    fn binary_big_endian_with_normals() {
        let mut f = b"ply\nformat binary_big_endian 1.0\nelement vertex 1\nproperty double x\n\
property float y\nproperty short z\nproperty float nx\nproperty float ny\nproperty float nz\nend_header\n"
            .to_vec();
        f.extend(0.25f64.to_be_bytes());
        f.extend((-1.5f32).to_be_bytes());
        f.extend((-3i16).to_be_bytes());
        for n in [0.0f32, 0.6, -0.8] {
            f.extend(n.to_be_bytes());
        }
        let c = parse_ply(p(), &f).unwrap();
        assert_eq!(c.points, vec![Point::new(0.25, -1.5, -3.0)]);
        let n = c.normals.unwrap()[0];
        assert_eq!([n.x, n.y, n.z], [0.0, 0.6f32 as f64, -0.8f32 as f64]);
    }

    #[test]
    fn truncation_names_declared_and_complete_counts() {
        let mut f = b"ply\nformat binary_little_endian 1.0\nelement vertex 1000\nproperty float x\n\
property float y\nproperty float z\nend_header\n"
            .to_vec();
        f.extend(vec![0u8; 412 * 12 + 5]);
        let e = parse_ply(p(), &f).unwrap_err();
        assert_eq!(
            e.to_string(),
            "mem.ply: header declares 1000 vertex elements but the file ends after 412"
        );
        let a = b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
property float z\nend_header\n1 2 3\n4 5 6\n7 8";
        let e = parse_ply(p(), a).unwrap_err();
        assert!(matches!(e, InputError::PlyTruncated { declared: 3, complete: 2, .. }), "{e}");
    }

    #[test]
    fn rejects_non_finite_bad_tokens_and_missing_axes() {
        let a = b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n\
property float z\nend_header\n1 2 3\n4 nan 6\n";
        let e = parse_ply(p(), a).unwrap_err();
        assert_eq!(e.to_string(), "mem.ply: vertex 1 has a non-finite coordinate");
        let b = b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n\
property uchar z\nend_header\n1 2 300\n";
        assert!(matches!(parse_ply(p(), b), Err(InputError::PlyValue { index: 0, .. })));
        let c =
            b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n";
        assert!(matches!(parse_ply(p(), c), Err(InputError::PlyMissing { .. })));
        assert!(matches!(parse_ply(p(), b""), Err(InputError::Empty { .. })));
    }

    #[test]
    fn hostile_counts_do_not_allocate() {
        let f = b"ply\nformat binary_little_endian 1.0\nelement vertex 18446744073709551615\n\
property float x\nproperty float y\nproperty float z\nelement face 1\n\
property list uint int vertex_indices\nend_header\n";
        assert!(matches!(parse_ply(p(), f), Err(InputError::PlyTruncated { complete: 0, .. })));
        let mut g = b"ply\nformat binary_little_endian 1.0\nelement face 1\n\
property list uint int vertex_indices\nelement vertex 0\nproperty float x\nproperty float y\n\
property float z\nend_header\n"
            .to_vec();
        g.extend(u32::MAX.to_le_bytes());
        assert!(matches!(parse_ply(p(), &g), Err(InputError::PlyTruncated { complete: 0, .. })));
    }

    #[test]
    fn every_prefix_and_byte_flip_is_ok_or_err() {
        let pts: Vec<Point> =
            (0..40).map(|i| Point::new(i as f64 * 0.01, 0.5, 1.0 + i as f64 * 1e-3)).collect();
        let dir = std::env::temp_dir().join(format!("strokerd-plyr-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("m.ply");
        crate::input::write_ply_mesh(&f, &pts, None, &[[0, 1, 2], [3, 4, 5]]).unwrap();
        let bin = std::fs::read(&f).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        let mut ascii = b"ply\nformat ascii 1.0\nelement vertex 40\nproperty float x\nproperty float y\n\
property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
            .to_vec();
        for p in &pts {
            ascii.extend(format!("{} {} {}\n", p.x, p.y, p.z).bytes());
        }
        ascii.extend(b"3 0 1 2\n");
        for file in [&bin, &ascii] {
            assert_eq!(parse_ply(p(), file).unwrap().points.len(), 40);
            for cut in 0..file.len() {
                if let Ok(c) = parse_ply(p(), &file[..cut]) {
                    // Only an ASCII cut inside the last face line or a number's digits can pass.
                    assert_eq!(c.points.len(), 40, "cut {cut}");
                }
            }
            for at in 0..file.len() {
                let mut b = file.clone();
                b[at] ^= 0x5A;
                let _ = parse_ply(p(), &b);
            }
        }
    }
}
