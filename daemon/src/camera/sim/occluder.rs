//! Analytic primitives ray-cast per pixel: the robot's arm links and the ball (capsules, spheres)
//! and the wall behind the person (a plane). They write depth and labels like any surface, so they
//! hide whatever is behind them exactly where their image falls.

use super::cast::{Caster, LANES, unit_rays_lanes};
use super::plane::plane;
use super::raster::Frame;
use super::rays::RayTable;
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
            Self::Plane { point, normal, .. } => {
                let den = normal.dot(d);
                let t = normal.dot(&point.coords) / den;
                (den != 0.0 && t > 0.0 && t.is_finite()).then(|| (t, normal.normalize()))
            }
            _ => {
                let c = self.caster()?;
                c.hit(d).map(|(t, part)| (t, c.normal(d, t, part)))
            }
        }
    }

    /// The exact ray cast of a ball or a capsule (None for a plane).
    fn caster(&self) -> Option<Caster> {
        match *self {
            Self::Sphere { centre, radius, .. } => Some(Caster::ball(centre.coords, radius)),
            Self::Capsule { a, b, radius, .. } => Some(Caster::capsule(a.coords, b.coords, radius)),
            Self::Plane { .. } => None,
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
    pub fn draw(&self, frame: &mut Frame, rays: &RayTable, fx: Real, fy: Real, pp: [Real; 2]) {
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
        let caster = match *self {
            Self::Plane { point, normal, .. } => return plane(frame, rays, &point, &normal, label),
            _ => self.caster(),
        };
        let Some(caster) = caster else { return };
        // Most of the rectangle of a slanted link lies outside its image: a cheap 2-D distance
        // test skips those pixels before the exact ray cast (which would miss them anyway).
        let cull = match *self {
            Self::Sphere { centre, radius, .. } => ImageBound::new(&centre, &centre, radius),
            Self::Capsule { a, b, radius, .. } => ImageBound::new(&a, &b, radius),
            Self::Plane { .. } => None,
        };
        for y in y0..y1 {
            let row = y * w;
            // The grid's short rows stay in cache; the table is megabytes (the same values).
            let ray = |x: usize| match &rays.grid {
                Some((cols, rows)) => (cols[x] as Real, rows[y] as Real),
                None => (rays.xy[row + x][0] as Real, rays.xy[row + x][1] as Real),
            };
            let culled = |x: usize| cull.as_ref().is_some_and(|c| c.outside(ray(x).0, ray(x).1));
            // With a grid of rays a row's rays lie on a line, x increasing, and the bound's
            // region is convex: what it keeps of a row is one run of pixels, found from both
            // ends. (Within the run a pixel the test would reject by rounding lies on the
            // bound's edge, a clear miss of the exact test, so testing it changes nothing.)
            let (xs, xe, per_pixel) = match (&cull, &rays.grid) {
                (Some(_), Some(_)) => {
                    let Some(first) = (x0..x1).find(|&x| !culled(x)) else { continue };
                    let last = (first..x1).rev().find(|&x| !culled(x)).unwrap_or(first);
                    (first, last + 1, false)
                }
                _ => (x0, x1, true),
            };
            // Four pixels at a time: their unit rays and casts in four lanes (the last pixel
            // repeated to fill them); the depth test and the write, per pixel.
            for x in (xs..xe).step_by(LANES) {
                let lanes: [usize; LANES] = std::array::from_fn(|k| (x + k).min(xe - 1));
                let r = lanes.map(ray);
                let d = unit_rays_lanes(r.map(|r| r.0), r.map(|r| r.1));
                let hits = caster.hit_lanes(&d);
                if !hits.any() {
                    continue;
                }
                // The normals in lanes too (their divisions were a scalar chain per pixel).
                let normals = caster.normal_lanes(&d, &hits);
                for (k, &x) in lanes.iter().enumerate().take((xe - x).min(LANES)) {
                    if per_pixel && culled(x) {
                        continue;
                    }
                    let i = row + x;
                    let d = Vector::new(d[0][k], d[1][k], d[2][k]);
                    if let Some((t, _)) = hits.get(k)
                        && ((t * d.z) as f32) < frame.z[i]
                    {
                        let n = Vector::new(normals[0][k], normals[1][k], normals[2][k]);
                        let grey = if frame.lit {
                            let facing = if n.dot(&d) > 0.0 { -n } else { n };
                            super::shading::primitive_albedo(label) * super::shading::shade(facing.into())
                        } else {
                            0.0
                        };
                        frame.write(i, (t * d.z) as f32, label, n.dot(&d).abs() as f32, grey);
                    }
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
