//! Renderer tests: determinism, the noise formula on flat targets, geometry, Min-Z.

use super::*;
use crate::camera::sim::curved_back::CurvedBack;
use rt_core::camera::deproject_pixel_to_point;
use rt_core::extract::TORSO_BACK;

/// The plane z = z0 + slope·x over |x|, |y| ≤ half, labelled torso_back.
pub(super) struct Plane {
    pub z0: Real,
    pub slope: Real,
    pub half: Real,
}

impl Patch for Plane {
    fn domain(&self) -> [Real; 4] {
        [-self.half, self.half, -self.half, self.half]
    }
    fn point(&self, u: Real, v: Real) -> Point {
        Point::new(u, v, self.z0 + self.slope * u)
    }
    fn label(&self, _: Real, _: Real) -> i8 {
        TORSO_BACK
    }
}

pub(super) fn images(cfg: &RenderConfig) -> (Vec<u16>, Vec<i8>) {
    let n = (cfg.intrinsics.width * cfg.intrinsics.height) as usize;
    (vec![0; n], vec![0; n])
}

/// Measured RMS of (depth − true z) over valid pixels of a fronto-parallel plane.
fn measured_rms(cfg: &RenderConfig, z0: Real) -> (f64, u32) {
    let mut r = DepthRenderer::new(cfg);
    let (mut d, mut l) = images(cfg);
    let (mut s2, mut n) = (0.0, 0u32);
    for seed in 0..3 {
        r.render(&[&Plane { z0, slope: 0.0, half: 0.3 * z0 }], &[], seed, &mut d, &mut l);
        for &v in d.iter().filter(|&&v| v > 0) {
            s2 += (v as f64 * 1e-3 - z0).powi(2);
            n += 1;
        }
    }
    ((s2 / n as f64).sqrt(), n)
}

#[test]
fn flat_target_noise_matches_intels_formula_within_ten_percent() {
    for cfg in [RenderConfig::d435_848x480(), RenderConfig::d435_640x480()] {
        let cfg = RenderConfig { noise: NoiseConfig::gaussian_only(), ..cfg };
        for z in [1.0, 0.6] {
            let expect = cfg.noise.rms_m(z as f32, cfg.intrinsics.fx) as f64;
            let (rms, n) = measured_rms(&cfg, z);
            assert!(n > 50_000, "{n}");
            assert!((rms / expect - 1.0).abs() < 0.10, "z {z}: measured {rms} vs formula {expect}");
        }
    }
    // The documented default figure at 1 m.
    let c = RenderConfig::default();
    assert!((c.noise.rms_m(1.0, c.intrinsics.fx) - 0.003765).abs() < 1e-5);
}

#[test]
fn same_seed_same_images_other_seed_other_noise() {
    let cfg = RenderConfig { labels: LabelNoiseConfig::typical(), ..Default::default() };
    let mut r = DepthRenderer::new(&cfg);
    let plane = Plane { z0: 1.0, slope: 0.4, half: 0.3 };
    let prims = [
        Primitive::wall(2.5),
        Primitive::Sphere { centre: Point::new(0.1, 0.0, 0.7), radius: 0.05, label: -1 },
    ];
    let run = |r: &mut DepthRenderer, seed| {
        let (mut d, mut l) = images(&cfg);
        let rep = r.render(&[&plane], &prims, seed, &mut d, &mut l);
        (d, l, rep)
    };
    let (a, b, c) = (run(&mut r, 7), run(&mut DepthRenderer::new(&cfg), 7), run(&mut r, 8));
    assert!(a == b, "same seed must give bit-identical frames");
    assert!(a.0 != c.0 && a.1 != c.1);
    let rep = a.2;
    assert!(rep.dropped_iid > 0 && rep.dropped_edge > 0 && rep.valid_pixels > 300_000, "{rep:?}");
    let total = rep.valid_pixels
        + rep.no_surface
        + rep.dropped_iid
        + rep.dropped_grazing
        + rep.dropped_edge
        + rep.too_close
        + rep.too_far;
    assert_eq!(total, 848 * 480);
    assert_eq!(rep.label_pixels_per_part.iter().sum::<u32>(), 848 * 480);
}

#[test]
fn deprojected_pixels_lie_on_the_analytic_surface() {
    let plane = Plane { z0: 0.9, slope: 0.5, half: 0.3 };
    for extra in [0.0, 1.0] {
        let mut cfg = RenderConfig::default();
        cfg.noise.extra_factor = extra;
        let intr = cfg.intrinsics;
        let mut r = DepthRenderer::new(&cfg);
        let (mut d, mut l) = images(&cfg);
        r.render(&[&plane], &[], 11, &mut d, &mut l);
        let (mut s2, mut n, mut outside3) = (0.0, 0, 0);
        for (i, &v) in d.iter().enumerate().filter(|(_, v)| **v > 0) {
            let px = [(i % 848) as f32, (i / 848) as f32];
            let p = deproject_pixel_to_point(&intr, px, v as f32 * 1e-3);
            // Distance along z to the surface at the same (x/z, y/z) ray: the plane's z at that ray.
            let zs = plane.z0 / (1.0 - plane.slope * (p[0] / p[2]) as Real);
            let e = p[2] as Real - zs;
            let sigma = cfg.noise.rms_m(zs as f32, intr.fx) as Real;
            s2 += (e / sigma.max(1e-9)).powi(2);
            n += 1;
            if extra == 0.0 {
                assert!(e.abs() <= 0.0005 + 1e-6, "quantisation only, got {e} at {px:?}");
            } else if e.abs() > 3.0 * sigma + 0.0005 {
                outside3 += 1;
            }
        }
        assert!(n > 40_000);
        if extra > 0.0 {
            assert!((s2 / n as f64).sqrt() < 1.1, "normalised RMS {}", (s2 / n as f64).sqrt());
            assert!((outside3 as f64) < 0.005 * n as f64, "{outside3} of {n} beyond 3 sigma");
        }
    }
}

#[test]
fn nothing_nearer_than_min_z() {
    let cfg = RenderConfig::default();
    let min_mm = (cfg.noise.min_z(cfg.intrinsics.fx) * 1000.0).round() as u16;
    assert_eq!(min_mm, 169); // 425 px × 50 mm / 126 = 168.65 mm
    let mut r = DepthRenderer::new(&cfg);
    let (mut d, mut l) = images(&cfg);
    let near = Primitive::Sphere { centre: Point::new(0.0, 0.0, 0.25), radius: 0.12, label: -1 };
    let rep = r.render(&[&Plane { z0: 0.17, slope: 0.0, half: 0.05 }], &[near], 3, &mut d, &mut l);
    assert!(rep.too_close > 1000 && rep.valid_pixels > 1000, "{rep:?}");
    assert!(d.iter().all(|&v| v == 0 || v as f32 >= cfg.noise.min_z(cfg.intrinsics.fx) * 1000.0));
}

#[test]
fn label_noise_erodes_dilates_and_scatters_blobs() {
    let torso = |k: i32, blobs: u32| {
        let labels = LabelNoiseConfig { torso_grow_px: k, blobs, blob_radius_px: [3.0, 6.0] };
        let cfg = RenderConfig { labels, noise: NoiseConfig::gaussian_only(), ..Default::default() };
        let (mut d, mut l) = images(&cfg);
        let rep = DepthRenderer::new(&cfg).render(
            &[&Plane { z0: 1.0, slope: 0.0, half: 0.2 }],
            &[],
            5,
            &mut d,
            &mut l,
        );
        (rep.label_pixels_per_part[14], l)
    };
    let (c0, l0) = torso(0, 0);
    // A square of side s pixels: eroding by 2 leaves (s − 4)², dilating gives (s + 4)².
    let s = (c0 as f64).sqrt();
    assert!((torso(-2, 0).0 as f64 - (s - 4.0).powi(2)).abs() < 2.0 * s);
    assert!((torso(2, 0).0 as f64 - (s + 4.0).powi(2)).abs() < 2.0 * s);
    let (_, lb) = torso(0, 4);
    let changed = l0.iter().zip(&lb).filter(|(a, b)| a != b).count();
    assert!(changed > 0 && changed < 4 * 120, "{changed}");
}

/// FNV-1a over a byte stream (stable across Rust versions, unlike `DefaultHasher`).
fn fnv(h: &mut u64, bytes: &[u8]) {
    for &b in bytes {
        *h = (*h ^ b as u64).wrapping_mul(0x0100_0000_01B3);
    }
}

/// Hashes of the depth, label, clean z / label / incidence images and the report of a moving
/// scene with robot occluders (capsules, a sphere, an inheriting link, a tilted wall, a link
/// reaching behind the camera). Pinned to the values of the reference renderer, so any
/// optimisation of the renderer must reproduce its images bit for bit.
#[test]
fn moving_scene_with_occluders_renders_bit_identical_to_reference() {
    let cfg = RenderConfig { labels: LabelNoiseConfig::typical(), ..Default::default() };
    let mut r = DepthRenderer::new(&cfg);
    let (mut d, mut l) = images(&cfg);
    let mut hashes = Vec::new();
    for k in 0..6u64 {
        let t = k as Real * 0.4;
        let back = CurvedBack { yaw: 0.05 * t - 0.1, side_label: 12 };
        let flat = Plane { z0: 1.3, slope: 0.3, half: 0.25 };
        let sx = -0.3 + 0.12 * t;
        let view = nalgebra::Isometry3::rotation(rt_core::Vector::new(0.02 * t, -0.03, 0.01));
        let prims = [
            Primitive::Capsule {
                a: Point::new(-0.25, 0.1 + 0.02 * t, 0.95),
                b: Point::new(-0.35, 0.3, 1.0),
                radius: 0.045,
                label: 2,
            },
            Primitive::Sphere { centre: Point::new(0.0, -0.38, 1.05), radius: 0.10, label: 0 },
            Primitive::wall(2.5).transformed(&view),
            Primitive::Capsule {
                a: Point::new(sx, 0.35, 0.75),
                b: Point::new(sx + 0.1, -0.05, 0.8),
                radius: 0.04,
                label: -1,
            },
            Primitive::Capsule {
                a: Point::new(sx + 0.1, -0.05, 0.8),
                b: Point::new(sx + 0.3, -0.2, 0.6),
                radius: 0.035,
                label: crate::camera::sim::raster::INHERIT_LABEL,
            },
            Primitive::Sphere { centre: Point::new(sx + 0.32, -0.21, 0.58), radius: 0.03, label: -1 },
            // Reaches behind the camera: no image rectangle, ray-cast over the whole image.
            Primitive::Capsule {
                a: Point::new(0.6, 0.2, -0.2),
                b: Point::new(0.35, 0.1, 0.5 + 0.05 * t),
                radius: 0.05,
                label: -1,
            },
        ];
        let rep = r.render(&[&back, &flat], &prims, 100 + k, &mut d, &mut l);
        let mut h = 0xCBF2_9CE4_8422_2325u64;
        fnv(&mut h, &d.iter().flat_map(|v| v.to_le_bytes()).collect::<Vec<_>>());
        fnv(&mut h, &l.iter().map(|&v| v as u8).collect::<Vec<_>>());
        let clean = r.clean();
        fnv(&mut h, &clean.z.iter().flat_map(|v| v.to_bits().to_le_bytes()).collect::<Vec<_>>());
        fnv(&mut h, &clean.label.iter().map(|&v| v as u8).collect::<Vec<_>>());
        fnv(&mut h, &clean.cos.iter().flat_map(|v| v.to_bits().to_le_bytes()).collect::<Vec<_>>());
        fnv(&mut h, format!("{rep:?}").as_bytes());
        hashes.push(h);
    }
    let expect: [u64; 6] = [
        0x90fb_720e_e442_7910,
        0x3f3a_20a4_4932_1c45,
        0x73f3_1b4b_abc0_42f9,
        0x7a18_cb68_34f0_80cb,
        0x094d_521f_0b55_2e44,
        0xc410_20fb_75b0_7c85,
    ];
    assert_eq!(hashes, expect, "rendered images differ from the reference renderer's: {hashes:#018x?}");
}
