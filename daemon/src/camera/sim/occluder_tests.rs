//! Occluder tests: a capsule hides exactly its analytic footprint; labels and depth agree.

use super::tests::{Plane, images};
use super::*;
use rt_core::Vector;
use rt_core::camera::pixel_to_ray;
use rt_core::extract::TORSO_BACK;

/// Distance from the line through the origin along unit `d` to the segment a–b (closed form).
fn ray_segment_distance(d: &Vector, a: &Vector, b: &Vector) -> Real {
    let dist2 = |p: &Vector| p.norm_squared() - p.dot(d).powi(2);
    let ba = b - a;
    // dist2(a + s·ba) = A s² + 2 B s + C with A = |ba|² − (ba·d)², B = a·ba − (a·d)(ba·d).
    let qa = ba.norm_squared() - ba.dot(d).powi(2);
    let qb = a.dot(&ba) - a.dot(d) * ba.dot(d);
    let s = if qa > 0.0 { (-qb / qa).clamp(0.0, 1.0) } else { 0.0 };
    [0.0, 1.0, s].iter().map(|&s| dist2(&(a + ba * s))).fold(Real::INFINITY, Real::min).max(0.0).sqrt()
}

#[test]
fn a_capsule_hides_exactly_its_footprint() {
    let mut cfg = RenderConfig { noise: NoiseConfig::gaussian_only(), ..Default::default() };
    cfg.noise.dropout = 0.01;
    let intr = cfg.intrinsics;
    let (a, b, radius) = (Point::new(-0.2, -0.1, 0.7), Point::new(0.15, 0.12, 0.8), 0.04);
    let arm = Primitive::Capsule { a, b, radius, label: -1 };
    let back = Plane { z0: 1.0, slope: 0.2, half: 0.35 };
    let mut r = DepthRenderer::new(&cfg);
    let ((mut d0, mut l0), (mut d1, mut l1)) = (images(&cfg), images(&cfg));
    r.render(&[&back], &[Primitive::wall(2.5)], 9, &mut d0, &mut l0);
    r.render(&[&back], &[Primitive::wall(2.5), arm], 9, &mut d1, &mut l1);
    // The capsule lies over the back, so every covered pixel changes label (13 → −1) even where
    // the same i.i.d. dropout removes its depth in both renders.
    let mut footprint = 0;
    for i in 0..d0.len() {
        let ray = pixel_to_ray(&intr, [(i % 848) as f32, (i / 848) as f32]);
        let d = Vector::new(ray[0] as Real, ray[1] as Real, 1.0).normalize();
        let covered = ray_segment_distance(&d, &a.coords, &b.coords) <= radius;
        let changed = d0[i] != d1[i] || l0[i] != l1[i];
        assert_eq!(covered, changed, "pixel {i}: covered {covered}, changed {changed}");
        if covered {
            footprint += 1;
            assert_eq!(l1[i], -1);
            assert!(d1[i] == 0 || (650..=850).contains(&d1[i]), "{}", d1[i]);
        }
    }
    assert!(footprint > 3000, "{footprint}");
}

#[test]
fn labels_and_depth_agree_pixel_for_pixel() {
    let cfg = RenderConfig::default();
    let fx = cfg.intrinsics.fx;
    let back = Plane { z0: 1.0, slope: 0.0, half: 0.25 };
    let prims = [
        Primitive::wall(2.5),
        Primitive::Capsule {
            a: Point::new(-0.6, -0.3, 1.6),
            b: Point::new(-0.55, 0.2, 1.6),
            radius: 0.05,
            label: 3,
        },
        Primitive::Sphere { centre: Point::new(0.0, -0.38, 1.3), radius: 0.1, label: 0 },
        Primitive::Capsule {
            a: Point::new(0.3, 0.2, 0.6),
            b: Point::new(0.0, 0.0, 0.6),
            radius: 0.03,
            label: -1,
        },
    ];
    let mut r = DepthRenderer::new(&cfg);
    let (mut d, mut l) = images(&cfg);
    let rep = r.render(&[&back], &prims, 21, &mut d, &mut l);
    let clean = r.clean();
    let mut seen = [0u32; 25];
    for i in 0..d.len() {
        // Without label noise the label is the visible surface's, depth or not (BodyPix sees colour).
        assert_eq!(l[i], clean.label[i]);
        seen[(l[i] + 1) as usize] += 1;
        let z = clean.z[i];
        // Which surface the clean depth belongs to, from its depth alone (the depth ranges are disjoint).
        let expect = match z {
            z if (z - 2.5).abs() < 0.01 => -1,
            z if (z - 1.0).abs() < 1e-4 => TORSO_BACK,
            z if (1.19..1.40).contains(&z) => 0,
            z if (1.54..1.66).contains(&z) => 3,
            z if (0.57..=0.6).contains(&z) => -1,
            _ => panic!("pixel {i}: unexpected clean depth {z}"),
        };
        assert_eq!(l[i], expect, "pixel {i} z {z}");
        if d[i] > 0 {
            let sigma = noise::NoiseConfig::default().rms_m(z, fx);
            assert!((d[i] as f32 * 1e-3 - z).abs() <= 6.0 * sigma + 5e-4, "pixel {i}: {} vs {z}", d[i]);
        }
    }
    assert_eq!(seen, rep.label_pixels_per_part);
    assert!(seen[1] > 1000 && seen[4] > 1000 && seen[14] > 30_000, "{seen:?}");
}
