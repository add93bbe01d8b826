//! The undeformed back: a parametric surface drawn from a seed around adult averages.
//!
//! Body frame: x right, y down, z away from the camera (the person faces away from it), origin
//! at the back's centre. The surface is a depth field over (u, v): u is the lateral coordinate
//! (m, + right; a projection, not arc length), v runs from the top of the back (0) down to the
//! waist line (`height`). The point is (u, v − height/2, w(u, v)) with w(0, height/2) = 0.

use crate::synth::SplitMix64;
use rt_core::{Point, Vector};

/// The cross-section is cut at this fraction of the half-width, where the sides are already
/// about 65° from facing the camera and w stays finite.
pub const EDGE: f64 = 0.98;

/// One sinusoidal fold of the gown: fixed on the body, so it moves with the back.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wrinkle {
    /// Amplitude (m).
    pub amplitude: f64,
    /// Wave vector (rad/m) along (u, v).
    pub k: [f64; 2],
    /// Phase (rad).
    pub phase: f64,
}

/// The u-only factors of the back's depth at one grid column.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ColumnTerms {
    w: f64,
    wu: f64,
    blade: [[f64; 2]; 2],
    wrinkle: [[f64; 2]; 2],
}

/// The v-only factors of the back's depth at one grid row.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RowTerms {
    w: f64,
    wv: f64,
    blade: [f64; 2],
    wrinkle: [[f64; 2]; 2],
}

/// Shape parameters of one back (metres unless said otherwise).
#[derive(Debug, Clone, PartialEq)]
pub struct BackShape {
    /// Half the back's width: adults 0.19–0.22 (width 0.38–0.44 between the posterior axillary
    /// lines).
    pub half_width: f64,
    /// Neck-to-waist length of the back, 0.50–0.60.
    pub height: f64,
    /// How far the sides curve away from the spine line at the cut edge, 0.09–0.12.
    pub side_depth: f64,
    /// Superellipse exponent of the cross-section (2 = ellipse; larger = flatter back), 2.0–2.6.
    pub section_exponent: f64,
    /// Drop of the top edge at the sides (sloping shoulders), 0.04–0.06.
    pub shoulder_drop: f64,
    /// Thoracic convexity: depth gained half a back height from its apex, 0.018–0.03.
    pub kyphosis: f64,
    /// v of the thoracic apex (nearest the camera), 0.30–0.40 of the height.
    pub apex_v: f64,
    /// Forward/backward inclination of the whole back (dw/dv), ±0.04.
    pub lean: f64,
    /// Depth of the lumbar hollow (lordosis), 0.008–0.016.
    pub lumbar: f64,
    /// v of the lumbar hollow's centre, 0.78–0.88 of the height.
    pub lumbar_v: f64,
    /// Vertical spread (σ) of the lumbar hollow, 0.05–0.07.
    pub lumbar_sigma: f64,
    /// Depth of the spine groove, 0.003–0.006 (a few mm).
    pub groove: f64,
    /// Lateral spread (σ) of the groove, 0.010–0.014.
    pub groove_sigma: f64,
    /// Height of each shoulder blade toward the camera, 0.008–0.013.
    pub blade: f64,
    /// Lateral offset of each blade's centre from the spine, 0.40–0.46 of the half-width.
    pub blade_u: f64,
    /// v of the blades' centres, 0.24–0.32 of the height.
    pub blade_v: f64,
    /// Lateral spread (σ) of a blade, 0.040–0.050.
    pub blade_sigma_u: f64,
    /// Vertical spread (σ) of a blade, 0.055–0.070.
    pub blade_sigma_v: f64,
    /// Gown folds (≈1 mm in all).
    pub wrinkles: [Wrinkle; 2],
    /// Subtracted from every depth so the back's centre is the body origin; see [`BackShape::recentre`].
    pub centre_depth: f64,
    /// The gown's print (what the colour image shows).
    pub print: super::gown::GownPrint,
}

impl BackShape {
    /// Draws an adult back; `wrinkle_m` is the total gown-fold amplitude (default 0.001).
    pub fn random(seed: u64, wrinkle_m: f64) -> Self {
        let mut r = SplitMix64::new(seed);
        let half_width = r.range(0.19, 0.22);
        let height = r.range(0.50, 0.60);
        let wrinkle = |share: f64, r: &mut SplitMix64| {
            let k = std::f64::consts::TAU / r.range(0.04, 0.09);
            // Mostly vertical folds (the gown hangs), tilted up to ±35°.
            let dir = r.range(-0.6, 0.6);
            Wrinkle {
                amplitude: share * wrinkle_m,
                k: [k * dir.cos(), k * dir.sin()],
                phase: r.range(0.0, 6.3),
            }
        };
        let wrinkles = [wrinkle(0.6, &mut r), wrinkle(0.4, &mut r)];
        let mut s = Self {
            half_width,
            height,
            side_depth: r.range(0.09, 0.12),
            section_exponent: r.range(2.0, 2.6),
            shoulder_drop: r.range(0.04, 0.06),
            kyphosis: r.range(0.018, 0.03),
            apex_v: height * r.range(0.30, 0.40),
            lean: r.range(-0.04, 0.04),
            lumbar: r.range(0.008, 0.016),
            lumbar_v: height * r.range(0.78, 0.88),
            lumbar_sigma: r.range(0.05, 0.07),
            groove: r.range(0.003, 0.006),
            groove_sigma: r.range(0.010, 0.014),
            blade: r.range(0.008, 0.013),
            blade_u: half_width * r.range(0.40, 0.46),
            blade_v: height * r.range(0.24, 0.32),
            blade_sigma_u: r.range(0.040, 0.050),
            blade_sigma_v: r.range(0.055, 0.070),
            wrinkles,
            centre_depth: 0.0,
            print: super::gown::GownPrint::new(seed),
        };
        s.recentre();
        s
    }

    /// A flat rectangle in the plane z = 0: for tests that need an analytic answer.
    pub fn flat(half_width: f64, height: f64) -> Self {
        let none = Wrinkle { amplitude: 0.0, k: [0.0, 0.0], phase: 0.0 };
        Self {
            half_width,
            height,
            side_depth: 0.0,
            section_exponent: 2.0,
            shoulder_drop: 0.0,
            kyphosis: 0.0,
            apex_v: 0.5 * height,
            lean: 0.0,
            lumbar: 0.0,
            lumbar_v: 0.8 * height,
            lumbar_sigma: 0.06,
            groove: 0.0,
            groove_sigma: 0.012,
            blade: 0.0,
            blade_u: 0.4 * half_width,
            blade_v: 0.3 * height,
            blade_sigma_u: 0.045,
            blade_sigma_v: 0.06,
            wrinkles: [none, none],
            centre_depth: 0.0,
            print: super::gown::GownPrint::new(0),
        }
    }

    /// Resets `centre_depth` after editing fields, so point(0, height/2) is the origin again.
    pub fn recentre(&mut self) {
        self.centre_depth = 0.0;
        self.centre_depth = self.depth(0.0, 0.5 * self.height).0;
    }

    /// True on the back: inside the cut edges, below the sloping shoulder line, above the waist.
    pub fn contains(&self, u: f64, v: f64) -> bool {
        let r = u / self.half_width;
        r.abs() <= EDGE && v <= self.height && v >= self.shoulder_drop * r.powi(4)
    }

    /// The (u, v) rectangle enclosing the back, for the renderer's grid: ([u0, u1], [v0, v1]).
    pub fn uv_bounds(&self) -> ([f64; 2], [f64; 2]) {
        let u = EDGE * self.half_width;
        ([-u, u], [0.0, self.height])
    }

    /// Depth w(u, v) and its gradient (∂w/∂u, ∂w/∂v); (u, v) outside the edges is clamped laterally.
    pub fn depth(&self, u: f64, v: f64) -> (f64, f64, f64) {
        self.combine(&self.column_terms(u), &self.row_terms(v))
    }

    /// The u-only factors of [`BackShape::depth`]: a tessellated grid computes them once per
    /// column (the superellipse's `powf`s and the Gaussians are most of a vertex's cost).
    pub fn column_terms(&self, u: f64) -> ColumnTerms {
        let a = self.half_width;
        let r = (u / a).clamp(-EDGE, EDGE);
        let n = self.section_exponent;
        // Superellipse |r|^n + |1 − z/b|^n = 1: the sides curve away from the camera.
        let rn = r.abs().powf(n);
        let s = (1.0 - rn).powf(1.0 / n);
        let mut w = self.side_depth * (1.0 - s);
        let mut wu = if r == 0.0 { 0.0 } else { self.side_depth * s / (1.0 - rn) * rn / r / a };
        // Spine groove.
        let gs = self.groove * (-0.5 * (u / self.groove_sigma).powi(2)).exp();
        w += gs;
        wu -= gs * u / (self.groove_sigma * self.groove_sigma);
        // Shoulder blades: the u factor of each separable Gaussian.
        let blade = [-1.0, 1.0].map(|side| {
            let du = (u - side * self.blade_u) / self.blade_sigma_u;
            [(-0.5 * du * du).exp(), du]
        });
        let wrinkle = self.wrinkles.map(|k| {
            let (sn, cs) = (k.k[0] * u).sin_cos();
            [sn, cs]
        });
        ColumnTerms { w, wu, blade, wrinkle }
    }

    /// The v-only factors of [`BackShape::depth`], once per grid row.
    pub fn row_terms(&self, v: f64) -> RowTerms {
        // Thoracic convexity about the apex, flattening toward the waist, and a lean.
        let hh = 0.5 * self.height;
        let t = (v - self.apex_v) / hh;
        let q = 1.0 + 0.3 * t * t;
        let mut w = self.kyphosis * t * t / q + self.lean * (v - hh);
        let mut wv = 2.0 * self.kyphosis * t / (q * q * hh) + self.lean;
        // Lumbar hollow.
        let dl = (v - self.lumbar_v) / self.lumbar_sigma;
        let gl = self.lumbar * (-0.5 * dl * dl).exp();
        w += gl;
        wv -= gl * dl / self.lumbar_sigma;
        let dv = (v - self.blade_v) / self.blade_sigma_v;
        let wrinkle = self.wrinkles.map(|k| {
            let (sn, cs) = (k.k[1] * v + k.phase).sin_cos();
            [sn, cs]
        });
        RowTerms { w, wv, blade: [(-0.5 * dv * dv).exp(), dv], wrinkle }
    }

    /// Depth and gradient from a column's and a row's factors (separable Gaussians and the
    /// angle-addition form of the folds).
    #[inline]
    pub fn combine(&self, c: &ColumnTerms, r: &RowTerms) -> (f64, f64, f64) {
        let (mut w, mut wu, mut wv) = (c.w + r.w, c.wu, r.wv);
        for [eu, du] in c.blade {
            let g = self.blade * eu * r.blade[0];
            w -= g;
            wu += g * du / self.blade_sigma_u;
            wv += g * r.blade[1] / self.blade_sigma_v;
        }
        for ((k, [sa, ca]), [sb, cb]) in self.wrinkles.iter().zip(c.wrinkle).zip(r.wrinkle) {
            let (sn, cs) = (sa * cb + ca * sb, ca * cb - sa * sb); // sin, cos of k0·u + k1·v + φ
            w += k.amplitude * sn;
            wu += k.amplitude * k.k[0] * cs;
            wv += k.amplitude * k.k[1] * cs;
        }
        (w - self.centre_depth, wu, wv)
    }

    /// The undeformed surface point in the body frame.
    pub fn point(&self, u: f64, v: f64) -> Point {
        Point::new(u, v - 0.5 * self.height, self.depth(u, v).0)
    }

    /// The undeformed outward unit normal (toward the camera, −z at the centre), body frame.
    pub fn normal(&self, u: f64, v: f64) -> Vector {
        let (_, wu, wv) = self.depth(u, v);
        Vector::new(wu, wv, -1.0).normalize()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_back_and_adult_sizes() {
        let (a, b, c) =
            (BackShape::random(7, 0.001), BackShape::random(7, 0.001), BackShape::random(8, 0.001));
        assert_eq!(a, b);
        assert_ne!(a, c);
        for seed in 0..50 {
            let s = BackShape::random(seed, 0.001);
            assert!((0.38..=0.44).contains(&(2.0 * s.half_width)) && (0.50..=0.60).contains(&s.height));
            assert!(s.point(0.0, 0.5 * s.height).coords.norm() < 1e-12);
            // The sides curve away from the camera.
            assert!(s.point(0.18, 0.3).z > s.point(0.0, 0.3).z + 0.015);
        }
        let p = a.point(0.05, 0.2);
        assert_eq!(p.coords.map(f64::to_bits), b.point(0.05, 0.2).coords.map(f64::to_bits));
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let s = BackShape::random(3, 0.001);
        let h = 1e-6;
        for &(u, v) in &[(0.0, 0.1), (0.03, 0.25), (-0.12, 0.4), (0.17, 0.5), (-0.185, 0.05)] {
            let (_, wu, wv) = s.depth(u, v);
            let fu = (s.depth(u + h, v).0 - s.depth(u - h, v).0) / (2.0 * h);
            let fv = (s.depth(u, v + h).0 - s.depth(u, v - h).0) / (2.0 * h);
            assert!((wu - fu).abs() < 1e-5 && (wv - fv).abs() < 1e-5, "{u} {v}: {wu} {fu} {wv} {fv}");
        }
    }

    #[test]
    fn domain_slopes_at_the_shoulders() {
        let s = BackShape::random(1, 0.001);
        assert!(s.contains(0.0, 0.0) && s.contains(0.0, s.height) && !s.contains(0.0, s.height + 0.01));
        assert!(!s.contains(0.9 * s.half_width, 0.0) && s.contains(0.9 * s.half_width, 0.06));
        assert!(!s.contains(s.half_width, 0.3));
    }
}
