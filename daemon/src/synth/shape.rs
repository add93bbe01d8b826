//! The scene's surfaces: a parametric back height field, arm cylinders, a head ellipsoid.
//!
//! The back is described as a depth offset w(u, v) (metres, + = away from the camera) over
//! lateral u and vertical v (+ down) measured from the back's centre; its analytic gradient gives
//! both the Newton steps of the ray cast and the incidence angle of the dropout model.

use super::rng::SplitMix64;

/// Half of the back's height: the stroking region runs from the shoulders at −HALF_HEIGHT to
/// the waist at +HALF_HEIGHT.
pub const HALF_HEIGHT: f64 = 0.25;
/// The torso_back label continues below the waist to the hips, as BodyPix labels it.
pub const HIPS: f64 = 0.35;
/// The lateral cross-section is cut at this fraction of its half-width, where it is already
/// nearly tangent to the rays (and w stays finite).
const EDGE: f64 = 0.995;

/// Shape parameters of one synthetic back, drawn around adult averages by the seed.
///
/// The patch is about 0.40 m wide and 0.50 m from shoulders to waist, plus 0.10 m to the hips.
#[derive(Debug, Clone)]
pub struct BackShape {
    /// Half-width of the elliptic torso cross-section (m).
    pub half_width: f64,
    /// Depth of that cross-section from the spine line to the sides (m).
    pub side_depth: f64,
    kyphosis: f64,
    apex_v: f64,
    lean: f64,
    lumbar: f64,
    lumbar_v: f64,
    lumbar_s: f64,
    groove: f64,
    groove_s: f64,
    blade_h: f64,
    blade_u: f64,
    blade_v: f64,
    blade_su: f64,
    blade_sv: f64,
    ripple: f64,
    ripple_k: [f64; 2],
    ripple_phase: f64,
}

impl BackShape {
    /// Draws a back; `ripple_m` is the clothes-wrinkle amplitude.
    pub fn random(rng: &mut SplitMix64, ripple_m: f64) -> Self {
        let wavelength = rng.range(0.05, 0.09);
        let dir = rng.range(-0.6, 0.6);
        let k = std::f64::consts::TAU / wavelength;
        Self {
            half_width: rng.range(0.195, 0.215),
            side_depth: rng.range(0.10, 0.13),
            kyphosis: rng.range(0.018, 0.03),
            apex_v: rng.range(-0.10, -0.04),
            lean: rng.range(-0.04, 0.04),
            lumbar: rng.range(0.008, 0.016),
            lumbar_v: rng.range(0.13, 0.18),
            lumbar_s: rng.range(0.05, 0.07),
            groove: rng.range(0.003, 0.006),
            groove_s: rng.range(0.010, 0.014),
            blade_h: rng.range(0.008, 0.013),
            blade_u: rng.range(0.08, 0.095),
            blade_v: rng.range(-0.13, -0.09),
            blade_su: rng.range(0.04, 0.05),
            blade_sv: rng.range(0.055, 0.07),
            ripple: ripple_m,
            ripple_k: [k * dir.sin(), k * dir.cos()],
            ripple_phase: rng.range(0.0, std::f64::consts::TAU),
        }
    }

    /// True when (u, v) lies on the back patch (below the sloping shoulder line, above the waist).
    pub fn contains(&self, u: f64, v: f64) -> bool {
        let r = u / self.half_width;
        r.abs() < EDGE && v <= HIPS && v >= -HALF_HEIGHT + 0.05 * r.powi(4)
    }

    /// w(u, v) and its gradient (∂w/∂u, ∂w/∂v).
    pub fn eval(&self, u: f64, v: f64) -> (f64, f64, f64) {
        let r = (u / self.half_width).clamp(-EDGE, EDGE);
        let s = (1.0 - r * r).sqrt();
        // Elliptic cross-section: the sides curve away from the camera.
        let mut w = self.side_depth * (1.0 - s);
        let mut wu = self.side_depth * r / (self.half_width * s);
        // Thoracic convexity (nearest at the apex), flattening toward the hips, and a lean.
        let t = (v - self.apex_v) / HALF_HEIGHT;
        let q = 1.0 + 0.3 * t * t;
        w += self.kyphosis * t * t / q + self.lean * v;
        let mut wv = 2.0 * self.kyphosis * t / (q * q * HALF_HEIGHT) + self.lean;
        // Lumbar hollow.
        let dl = (v - self.lumbar_v) / self.lumbar_s;
        let gl = (-0.5 * dl * dl).exp();
        w += self.lumbar * gl;
        wv -= self.lumbar * gl * dl / self.lumbar_s;
        // Spine groove.
        let gs = (-0.5 * (u / self.groove_s).powi(2)).exp();
        w += self.groove * gs;
        wu -= self.groove * gs * u / (self.groove_s * self.groove_s);
        // Shoulder blades, bulging toward the camera.
        for side in [-1.0, 1.0] {
            let du = (u - side * self.blade_u) / self.blade_su;
            let dv = (v - self.blade_v) / self.blade_sv;
            let g = self.blade_h * (-0.5 * (du * du + dv * dv)).exp();
            w -= g;
            wu += g * du / self.blade_su;
            wv += g * dv / self.blade_sv;
        }
        // Clothes wrinkles.
        let phase = self.ripple_k[0] * u + self.ripple_k[1] * v + self.ripple_phase;
        w += self.ripple * phase.sin();
        wu += self.ripple * self.ripple_k[0] * phase.cos();
        wv += self.ripple * self.ripple_k[1] * phase.cos();
        (w, wu, wv)
    }
}

/// A ray hit: depth along the optical axis and |cos| of the incidence angle.
#[derive(Debug, Clone, Copy)]
pub struct Hit {
    /// z of the hit point (m); the ray is t·(dx, dy, 1), so this is also t.
    pub z: f64,
    /// |cos| of the angle between the ray and the surface normal.
    pub cos: f64,
}

/// Casts the pixel ray (dx, dy, 1) at the back centred at (cx, cy, cz); Newton on
/// f(z) = z − cz − w(z·dx − cx, z·dy − cy).
pub fn hit_back(b: &BackShape, centre: [f64; 3], dx: f64, dy: f64) -> Option<Hit> {
    let [cx, cy, cz] = centre;
    let mut z = cz;
    for _ in 0..20 {
        let (u, v) = (z * dx - cx, z * dy - cy);
        let (w, wu, wv) = b.eval(u, v);
        let f = z - cz - w;
        let df = 1.0 - (dx * wu + dy * wv);
        if df < 0.05 {
            return None; // Ray nearly tangent: the silhouette, where no stable hit exists.
        }
        let step = f / df;
        z -= step;
        if step.abs() < 1e-9 {
            let (u, v) = (z * dx - cx, z * dy - cy);
            if !b.contains(u, v) {
                return None;
            }
            let (_, wu, wv) = b.eval(u, v);
            let dot = 1.0 - wu * dx - wv * dy;
            let norm = (wu * wu + wv * wv + 1.0).sqrt() * (dx * dx + dy * dy + 1.0).sqrt();
            return Some(Hit { z, cos: dot.abs() / norm });
        }
    }
    None
}

/// Nearest hit of the ray with a vertical (y-axis) cylinder of radius r at (cx, cz), y in [y0, y1].
pub fn hit_cylinder(cx: f64, cz: f64, r: f64, y0: f64, y1: f64, dx: f64, dy: f64) -> Option<Hit> {
    // (z·dx − cx)² + (z − cz)² = r²
    let a = dx * dx + 1.0;
    let bh = dx * cx + cz;
    let c = cx * cx + cz * cz - r * r;
    let disc = bh * bh - a * c;
    if disc < 0.0 {
        return None;
    }
    let z = (bh - disc.sqrt()) / a;
    let y = z * dy;
    if z <= 0.0 || y < y0 || y > y1 {
        return None;
    }
    let (nx, nz) = ((z * dx - cx) / r, (z - cz) / r);
    let cos = (nx * dx + nz).abs() / (dx * dx + dy * dy + 1.0).sqrt();
    Some(Hit { z, cos })
}

/// Nearest hit of the ray with an axis-aligned ellipsoid (centre c, semi-axes s).
pub fn hit_ellipsoid(c: [f64; 3], s: [f64; 3], dx: f64, dy: f64) -> Option<Hit> {
    let d = [dx / s[0], dy / s[1], 1.0 / s[2]];
    let o = [-c[0] / s[0], -c[1] / s[1], -c[2] / s[2]];
    let a: f64 = d.iter().map(|v| v * v).sum();
    let bh: f64 = d.iter().zip(&o).map(|(d, o)| d * o).sum();
    let cc: f64 = o.iter().map(|v| v * v).sum::<f64>() - 1.0;
    let disc = bh * bh - a * cc;
    if disc < 0.0 {
        return None;
    }
    let z = (-bh - disc.sqrt()) / a;
    if z <= 0.0 {
        return None;
    }
    let p = [z * dx, z * dy, z];
    let n: [f64; 3] = std::array::from_fn(|k| (p[k] - c[k]) / (s[k] * s[k]));
    let nn = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    let cos = (n[0] * dx + n[1] * dy + n[2]).abs() / (nn * (dx * dx + dy * dy + 1.0).sqrt());
    Some(Hit { z, cos })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gradient_matches_finite_differences() {
        let b = BackShape::random(&mut SplitMix64::new(3), 0.001);
        for (u, v) in [(0.0, 0.0), (0.05, -0.1), (-0.15, 0.2), (0.18, -0.2), (0.1, 0.33)] {
            let (_, wu, wv) = b.eval(u, v);
            let h = 1e-6;
            let fu = (b.eval(u + h, v).0 - b.eval(u - h, v).0) / (2.0 * h);
            let fv = (b.eval(u, v + h).0 - b.eval(u, v - h).0) / (2.0 * h);
            assert!((wu - fu).abs() < 1e-5 && (wv - fv).abs() < 1e-5, "{u} {v}: {wu} {fu} {wv} {fv}");
        }
    }

    #[test]
    fn central_ray_hits_the_back_head_on() {
        let b = BackShape::random(&mut SplitMix64::new(1), 0.0);
        let h = hit_back(&b, [0.0, 0.0, 1.0], 0.0, 0.0).unwrap();
        assert!((h.z - 1.0 - b.eval(0.0, 0.0).0).abs() < 1e-9);
        assert!(h.cos > 0.95);
        let c = hit_cylinder(0.0, 1.0, 0.1, -1.0, 1.0, 0.0, 0.0).unwrap();
        assert!((c.z - 0.9).abs() < 1e-12 && (c.cos - 1.0).abs() < 1e-12);
        let e = hit_ellipsoid([0.0, 0.0, 2.0], [0.1, 0.2, 0.3], 0.0, 0.0).unwrap();
        assert!((e.z - 1.7).abs() < 1e-12 && (e.cos - 1.0).abs() < 1e-12);
    }
}
