//! Analytic primitives ray-cast per pixel: the robot's arm links and the ball (capsules, spheres)
//! and the wall behind the person (a plane). They write depth and labels like any surface, so they
//! hide whatever is behind them exactly where their image falls.

use super::raster::Frame;
use rt_core::{Point, Real, Vector};

/// A shape the renderer intersects exactly with each pixel's ray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Primitive {
    /// All points within `radius` of the segment a–b (an arm link; a person's limb).
    Capsule {
        /// One end of the axis (camera frame, m).
        a: Point,
        /// The other end of the axis.
        b: Point,
        /// Radius (m).
        radius: Real,
        /// BodyPix id, or −1 for anything that is not a person.
        label: i8,
    },
    /// A ball (the stroking tool; a head).
    Sphere {
        /// Centre (camera frame, m).
        centre: Point,
        /// Radius (m).
        radius: Real,
        /// BodyPix id, or −1.
        label: i8,
    },
    /// An infinite plane (the wall, label −1).
    Plane {
        /// Any point on the plane.
        point: Point,
        /// Its normal (need not be unit length).
        normal: Vector,
        /// BodyPix id, or −1.
        label: i8,
    },
}

impl Primitive {
    /// The same primitive in another frame (`t` maps the frame it is given in to the new one).
    pub fn transformed(&self, t: &nalgebra::Isometry3<Real>) -> Self {
        match *self {
            Self::Capsule { a, b, radius, label } => Self::Capsule { a: t * a, b: t * b, radius, label },
            Self::Sphere { centre, radius, label } => Self::Sphere { centre: t * centre, radius, label },
            Self::Plane { point, normal, label } => {
                Self::Plane { point: t * point, normal: t.rotation * normal, label }
            }
        }
    }

    /// A fronto-parallel wall `depth_m` ahead of the camera.
    pub fn wall(depth_m: Real) -> Self {
        Self::Plane { point: Point::new(0.0, 0.0, depth_m), normal: Vector::z(), label: -1 }
    }

    /// Distance along the unit ray `d` from the camera to the first hit, and the unit normal there.
    pub fn intersect(&self, d: &Vector) -> Option<(Real, Vector)> {
        match *self {
            Self::Sphere { centre, radius, .. } => sphere(&centre.coords, radius, d),
            Self::Capsule { a, b, radius, .. } => capsule(&a.coords, &b.coords, radius, d),
            Self::Plane { point, normal, .. } => {
                let den = normal.dot(d);
                let t = normal.dot(&point.coords) / den;
                (den != 0.0 && t > 0.0 && t.is_finite()).then(|| (t, normal.normalize()))
            }
        }
    }

    /// The primitive's label.
    pub fn label(&self) -> i8 {
        match *self {
            Self::Capsule { label, .. } | Self::Sphere { label, .. } | Self::Plane { label, .. } => label,
        }
    }

    /// Ray-casts the pixels of its (conservative) image rectangle; `rays` holds each pixel's
    /// undistorted (x/z, y/z).
    pub fn draw(&self, frame: &mut Frame, rays: &[[f32; 2]], fx: Real, fy: Real, pp: [Real; 2]) {
        let (w, h) = (frame.width, frame.height);
        let rect = match *self {
            Self::Sphere { centre, radius, .. } => sphere_rect(&centre, radius),
            Self::Capsule { a, b, radius, .. } => sphere_rect(&a, radius)
                .zip(sphere_rect(&b, radius))
                .map(|(p, q)| [p[0].min(q[0]), p[1].max(q[1]), p[2].min(q[2]), p[3].max(q[3])]),
            Self::Plane { .. } => None,
        };
        // Normalised-ray rectangle → pixel rectangle (one pixel of margin); None = whole image.
        let (x0, x1, y0, y1) = match rect {
            Some([a, b, c, d]) => (
                ((fx * a + pp[0]).floor() - 1.0).clamp(0.0, w as Real) as usize,
                ((fx * b + pp[0]).ceil() + 2.0).clamp(0.0, w as Real) as usize,
                ((fy * c + pp[1]).floor() - 1.0).clamp(0.0, h as Real) as usize,
                ((fy * d + pp[1]).ceil() + 2.0).clamp(0.0, h as Real) as usize,
            ),
            None => (0, w, 0, h),
        };
        let label = self.label();
        if let Self::Plane { point, normal, .. } = *self {
            // Along the unnormalised ray (x/z, y/z, 1) the hit parameter is z itself. Single
            // precision (2.4e-7 m at 2.5 m, far below the 1 mm depth unit): the plane covers
            // most of the image, so this loop is a good part of a frame.
            let nn = normal.normalize();
            let num = nn.dot(&point.coords) as f32;
            let n = [nn.x as f32, nn.y as f32, nn.z as f32];
            for (i, r) in rays.iter().enumerate().take(frame.z.len()) {
                let den = n[0] * r[0] + n[1] * r[1] + n[2];
                let z = num / den;
                // The incidence (a square root) only for pixels the plane wins.
                if z > 0.0 && z.is_finite() && z < frame.z[i] {
                    let norm = (r[0] * r[0] + r[1] * r[1] + 1.0).sqrt();
                    frame.write(i, z, label, den.abs() / norm);
                }
            }
            return;
        }
        // Most of the rectangle of a slanted link lies outside its image: a cheap 2-D distance
        // test skips those pixels before the exact ray cast (which would miss them anyway).
        let cull = match *self {
            Self::Sphere { centre, radius, .. } => ImageBound::new(&centre, &centre, radius),
            Self::Capsule { a, b, radius, .. } => ImageBound::new(&a, &b, radius),
            Self::Plane { .. } => None,
        };
        for y in y0..y1 {
            for x in x0..x1 {
                let i = y * w + x;
                let (rx, ry) = (rays[i][0] as Real, rays[i][1] as Real);
                if cull.as_ref().is_some_and(|c| c.outside(rx, ry)) {
                    continue;
                }
                let r = Vector::new(rx, ry, 1.0);
                let d = r.normalize();
                if let Some((t, n)) = self.intersect(&d) {
                    frame.write(i, (t * d.z) as f32, label, n.dot(&d).abs() as f32);
                }
            }
        }
    }
}

/// A conservative image of a capsule (a sphere when both ends coincide) in normalised ray
/// coordinates (x/z, y/z): every ray that hits it passes within `rho` of the projected axis.
///
/// A capsule point is P = q + e with q on the axis and |e| ≤ r; its projection differs from q's by
/// |e.xy q.z − q.xy e.z| / (q.z (q.z + e.z)) ≤ r |q| / (q.z (q.z − r)) (Cauchy–Schwarz), and the
/// projection of the segment is the segment between the projected ends (both ends in front).
/// `rho` takes the largest |q| and the smallest q.z, plus a 1 % margin, so a pixel it rejects is
/// a clear miss of the exact test, far from any rounding at the silhouette.
struct ImageBound {
    a: [Real; 2],
    ab: [Real; 2],
    inv_abab: Real,
    rho2: Real,
}

impl ImageBound {
    fn new(a: &Point, b: &Point, r: Real) -> Option<Self> {
        let zmin = a.z.min(b.z);
        if zmin - r <= 0.01 || r <= 0.0 {
            return None;
        }
        let qmax = a.coords.norm().max(b.coords.norm());
        let rho = r * qmax / (zmin * (zmin - r)) * 1.01 + 1e-6;
        let (pa, pb) = ([a.x / a.z, a.y / a.z], [b.x / b.z, b.y / b.z]);
        let ab = [pb[0] - pa[0], pb[1] - pa[1]];
        let abab = ab[0] * ab[0] + ab[1] * ab[1];
        let inv_abab = if abab > 1e-18 { 1.0 / abab } else { 0.0 };
        (rho.is_finite() && pa.iter().chain(&pb).all(|v| v.is_finite())).then_some(Self {
            a: pa,
            ab,
            inv_abab,
            rho2: rho * rho,
        })
    }

    /// Whether the ray (x, y, 1) certainly misses the primitive.
    #[inline]
    fn outside(&self, x: Real, y: Real) -> bool {
        let ap = [x - self.a[0], y - self.a[1]];
        let s = ((ap[0] * self.ab[0] + ap[1] * self.ab[1]) * self.inv_abab).clamp(0.0, 1.0);
        let (dx, dy) = (ap[0] - s * self.ab[0], ap[1] - s * self.ab[1]);
        dx * dx + dy * dy > self.rho2
    }
}

/// Bounds of x/z and y/z over a ball in front of the camera; None if it reaches behind z = 0.01.
fn sphere_rect(c: &Point, r: Real) -> Option<[Real; 4]> {
    let (zn, zf) = (c.z - r, c.z + r);
    if zn <= 0.01 {
        return None;
    }
    let lo = |v: Real| ((v - r) / zn).min((v - r) / zf);
    let hi = |v: Real| ((v + r) / zn).max((v + r) / zf);
    Some([lo(c.x), hi(c.x), lo(c.y), hi(c.y)])
}

/// Nearest positive hit of the unit ray `d` from the origin with a ball.
fn sphere(c: &Vector, r: Real, d: &Vector) -> Option<(Real, Vector)> {
    let b = d.dot(c);
    let h = b * b - (c.norm_squared() - r * r);
    if h < 0.0 {
        return None;
    }
    let t = b - h.sqrt();
    (t > 0.0).then(|| (t, (d * t - c) / r))
}

/// Nearest positive hit with a capsule: the cylinder's side between the ends, else an end ball.
fn capsule(a: &Vector, b: &Vector, r: Real, d: &Vector) -> Option<(Real, Vector)> {
    let ba = b - a;
    let (baba, bard) = (ba.norm_squared(), ba.dot(d));
    let oa = -a;
    let (baoa, rdoa) = (ba.dot(&oa), d.dot(&oa));
    let qa = baba - bard * bard;
    let qb = baba * rdoa - baoa * bard;
    let qc = baba * oa.norm_squared() - baoa * baoa - r * r * baba;
    let h = qb * qb - qa * qc;
    if qa > 1e-12 && h >= 0.0 {
        let t = (-qb - h.sqrt()) / qa;
        let y = baoa + t * bard;
        if t > 0.0 && y > 0.0 && y < baba {
            let p = d * t;
            return Some((t, (p - a - ba * (y / baba)) / r));
        }
    }
    match (sphere(a, r, d), sphere(b, r, d)) {
        (Some(p), Some(q)) => Some(if p.0 <= q.0 { p } else { q }),
        (p, q) => p.or(q),
    }
}
