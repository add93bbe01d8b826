//! The stroke path: the Dijkstra vertex chain turned into evenly spaced, smooth samples.
//!
//! A shortest path along mesh edges zig-zags at the scale of the edge length (it can only turn
//! at vertices), which a hand would feel as jitter and which makes it a few percent longer than
//! the true geodesic. So the chain is (1) resampled at a fixed arc-length step with normals
//! interpolated, (2) smoothed by a moving average whose displacement is projected onto each
//! sample's tangent plane (the sample slides along the surface instead of cutting inside it),
//! normals averaged the same way, then (3) resampled again at the step. Endpoints stay fixed.

use crate::error::{Error, check_range};
use crate::{Point, Real, Vector};

/// Resampling and smoothing parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathConfig {
    /// Arc-length step between samples (m); default 5 mm.
    pub step_m: Real,
    /// Half-width of the moving-average window, in samples (0 disables smoothing).
    pub smoothing_half_window: usize,
    /// Smoothing passes.
    pub smoothing_iterations: usize,
    /// Capacity of the sample buffers.
    pub max_samples: usize,
}

impl Default for PathConfig {
    fn default() -> Self {
        Self { step_m: 0.005, smoothing_half_window: 3, smoothing_iterations: 3, max_samples: 4096 }
    }
}

impl PathConfig {
    /// Checks every value, naming the key.
    pub fn validate(&self) -> Result<(), Error> {
        check_range("model.path.step_m", self.step_m, 1e-4, 0.1, "1e-4..=0.1 m")?;
        check_range(
            "model.path.smoothing_half_window",
            self.smoothing_half_window as f64,
            0.0,
            50.0,
            "0..=50",
        )?;
        check_range(
            "model.path.smoothing_iterations",
            self.smoothing_iterations as f64,
            0.0,
            100.0,
            "0..=100",
        )?;
        check_range("model.path.max_samples", self.max_samples as f64, 2.0, 1e6, "2..=1000000")
    }
}

/// One sample of the stroke path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathSample {
    /// Point on the back's surface (m, camera frame of P).
    pub position: Point,
    /// Unit surface normal, toward the camera.
    pub normal: Vector,
    /// Arc length from S (m).
    pub arc_length: Real,
}

/// What the path stage produced.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PathReport {
    /// Length of the raw vertex chain (m).
    pub raw_length: Real,
    /// Length after smoothing (m): the stroke's length.
    pub length: Real,
    /// Samples written.
    pub samples: usize,
}

/// Builds the sampled path; buffers sized from the config.
#[derive(Debug, Clone)]
pub struct PathBuilder {
    cfg: PathConfig,
    a: Vec<PathSample>,
    b: Vec<PathSample>,
}

impl PathBuilder {
    /// Validates the config and allocates the work buffers.
    pub fn new(cfg: &PathConfig) -> Result<Self, Error> {
        cfg.validate()?;
        Ok(Self { cfg: *cfg, a: Vec::with_capacity(cfg.max_samples), b: Vec::with_capacity(cfg.max_samples) })
    }

    /// Turns `chain` (vertex ids of the Dijkstra path) into samples in `out` (capacity ≥ max_samples).
    pub fn build(
        &mut self,
        vertices: &[Point],
        normals: &[Vector],
        chain: &[u32],
        out: &mut Vec<PathSample>,
    ) -> Result<PathReport, Error> {
        if chain.is_empty() {
            return Err(Error::Empty { what: "stroke vertex chain" });
        }
        if let Some(&bad) = chain.iter().find(|&&v| v as usize >= vertices.len().min(normals.len())) {
            return Err(Error::InputSize {
                what: "path vertex id",
                got: bad as usize,
                expected: vertices.len(),
            });
        }
        let h = self.cfg.step_m;
        self.b.clear();
        for &v in chain {
            push(&mut self.b, sample(vertices[v as usize], normals[v as usize]))?;
        }
        let raw_length = arc_lengths(&mut self.b);
        resample(&self.b, h, &mut self.a)?;
        for _ in 0..self.cfg.smoothing_iterations {
            smooth(&self.a, self.cfg.smoothing_half_window, &mut self.b)?;
            std::mem::swap(&mut self.a, &mut self.b);
        }
        arc_lengths(&mut self.a);
        if out.capacity() < self.cfg.max_samples {
            return Err(Error::Capacity {
                what: "stroke path output",
                got: self.cfg.max_samples,
                capacity: out.capacity(),
            });
        }
        // By chord, not arc: the trajectory needs even chord spacing (see `chord_resample`).
        crate::chord_resample::resample_by_chord(&self.a, h, out)?;
        let length = out.last().map_or(0.0, |s| s.arc_length);
        Ok(PathReport { raw_length, length, samples: out.len() })
    }
}

fn sample(position: Point, normal: Vector) -> PathSample {
    PathSample { position, normal, arc_length: 0.0 }
}

/// Pushes within the buffer's capacity (the path's buffers are sized once), else an error.
pub(crate) fn push(v: &mut Vec<PathSample>, s: PathSample) -> Result<(), Error> {
    if v.len() == v.capacity() {
        return Err(Error::Capacity {
            what: "stroke path samples",
            got: v.len() + 1,
            capacity: v.capacity(),
        });
    }
    v.push(s);
    Ok(())
}

/// Fills `arc_length` by summing segment lengths; returns the total.
pub fn arc_lengths(s: &mut [PathSample]) -> Real {
    let mut acc = 0.0;
    for i in 0..s.len() {
        if i > 0 {
            acc += (s[i].position - s[i - 1].position).norm();
        }
        s[i].arc_length = acc;
    }
    acc
}

/// Normalised linear interpolation of two unit normals (falls back to the nearer one when they
/// cancel).
#[inline]
pub fn nlerp(a: &Vector, b: &Vector, t: Real) -> Vector {
    let n = a * (1.0 - t) + b * t;
    let len = n.norm();
    if len > 1e-9 {
        n / len
    } else if t < 0.5 {
        *a
    } else {
        *b
    }
}

/// Samples `src` (with arc lengths filled) every `h` metres; the end point is always included.
pub fn resample(src: &[PathSample], h: Real, out: &mut Vec<PathSample>) -> Result<(), Error> {
    out.clear();
    let Some(first) = src.first() else { return Err(Error::Empty { what: "stroke path" }) };
    push(out, PathSample { arc_length: 0.0, ..*first })?;
    let total = src.last().map_or(0.0, |s| s.arc_length);
    let mut seg = 0;
    let mut k = 1;
    loop {
        let s = k as Real * h;
        if s >= total - 1e-9 * h.max(1.0) {
            break;
        }
        while seg + 1 < src.len() && src[seg + 1].arc_length < s {
            seg += 1;
        }
        let (a, b) = (&src[seg], &src[(seg + 1).min(src.len() - 1)]);
        let len = b.arc_length - a.arc_length;
        let t = if len > 0.0 { ((s - a.arc_length) / len).clamp(0.0, 1.0) } else { 0.0 };
        let position = a.position + (b.position - a.position) * t;
        push(out, PathSample { position, normal: nlerp(&a.normal, &b.normal, t), arc_length: s })?;
        k += 1;
    }
    if src.len() > 1 && total > 0.0 {
        let last = src[src.len() - 1];
        push(out, PathSample { arc_length: total, ..last })?;
    }
    arc_lengths(out);
    Ok(())
}

/// One moving-average pass; each sample moves only within its own tangent plane.
pub fn smooth(src: &[PathSample], half: usize, out: &mut Vec<PathSample>) -> Result<(), Error> {
    out.clear();
    let n = src.len();
    for i in 0..n {
        if i == 0 || i + 1 == n || half == 0 {
            push(out, src[i])?;
            continue;
        }
        // Shrink the window near the ends so it stays symmetric (no drift toward the middle).
        let w = half.min(i).min(n - 1 - i);
        let (mut p, mut nn) = (Vector::zeros(), Vector::zeros());
        for s in &src[i - w..=i + w] {
            p += s.position.coords;
            nn += s.normal;
        }
        let mean = p / (2 * w + 1) as Real;
        let me = &src[i];
        let d = mean - me.position.coords;
        let d_tangent = d - me.normal * d.dot(&me.normal);
        let normal = if nn.norm() > 1e-9 { nn.normalize() } else { me.normal };
        push(out, PathSample { position: me.position + d_tangent, normal, arc_length: 0.0 })?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_chain_resamples_to_exact_steps() {
        let v: Vec<Point> = (0..11).map(|i| Point::new(0.0, i as Real * 0.0123, 1.0)).collect();
        let n = vec![Vector::new(0.0, 0.0, -1.0); v.len()];
        let chain: Vec<u32> = (0..11).collect();
        let mut pb = PathBuilder::new(&PathConfig::default()).unwrap();
        let mut out = Vec::with_capacity(4096);
        let rep = pb.build(&v, &n, &chain, &mut out).unwrap();
        assert!((rep.length - 0.123).abs() < 1e-9 && (rep.raw_length - 0.123).abs() < 1e-9);
        assert_eq!(out.len(), 26); // 0, 5, …, 120 mm and the end at 123 mm
        for w in out.windows(2).take(24) {
            assert!(((w[1].position - w[0].position).norm() - 0.005).abs() < 1e-9);
        }
        assert_eq!(out.last().unwrap().position, v[10]);
    }

    #[test]
    fn smoothing_removes_zigzag_but_keeps_the_ends() {
        // A zig-zag of ±1 mm around a straight line on the plane z = 1.
        let v: Vec<Point> = (0..41)
            .map(|i| Point::new(if i % 2 == 0 { 0.001 } else { -0.001 }, i as Real * 0.004, 1.0))
            .collect();
        let n = vec![Vector::new(0.0, 0.0, -1.0); v.len()];
        let chain: Vec<u32> = (0..41).collect();
        let mut pb = PathBuilder::new(&PathConfig::default()).unwrap();
        let mut out = Vec::with_capacity(4096);
        let rep = pb.build(&v, &n, &chain, &mut out).unwrap();
        let straight = 0.16;
        assert!(rep.raw_length > straight * 1.05);
        assert!((rep.length - straight).abs() / straight < 0.01, "{}", rep.length);
        assert!(out.iter().all(|s| (s.position.z - 1.0).abs() < 1e-12), "left the plane");
        assert_eq!(out[0].position, v[0]);
        assert_eq!(out.last().unwrap().position, v[40]);
    }

    #[test]
    fn bad_input_is_an_error() {
        let mut pb = PathBuilder::new(&PathConfig::default()).unwrap();
        let mut out = Vec::with_capacity(4096);
        assert!(matches!(pb.build(&[], &[], &[], &mut out), Err(Error::Empty { .. })));
        let v = [Point::origin()];
        let n = [Vector::z()];
        assert!(matches!(pb.build(&v, &n, &[3], &mut out), Err(Error::InputSize { .. })));
        let mut small = Vec::with_capacity(3);
        assert!(matches!(pb.build(&v, &n, &[0], &mut small), Err(Error::Capacity { .. })));
        assert!(PathBuilder::new(&PathConfig { step_m: 0.0, ..Default::default() }).is_err());
        let long: Vec<Point> = (0..3).map(|i| Point::new(0.0, i as Real * 100.0, 1.0)).collect();
        let nn = vec![Vector::z(); 3];
        assert!(matches!(pb.build(&long, &nn, &[0, 1, 2], &mut out), Err(Error::Capacity { .. })));
    }
}
