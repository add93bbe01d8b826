//! The photometric term on a printed flat sheet: depth cannot show a slide along it at all,
//! the print can.

use super::photometric::ColourInput;
use super::*;
use crate::camera::{Distortion, Intrinsics};
use crate::extract::{DepthFrame, ExtractConfig, Extractor, TORSO_BACK};
use crate::icp::{Kernel, Objective};

const W: u32 = 200;
const H: u32 = 160;

fn intr() -> Intrinsics {
    let coeffs = [0.0; 5];
    Intrinsics {
        width: W,
        height: H,
        ppx: 99.5,
        ppy: 79.5,
        fx: 200.0,
        fy: 200.0,
        model: Distortion::None,
        coeffs,
    }
}

/// The print at sheet coordinates (x, y) (m): a few centimetre-scale waves.
fn print(x: Real, y: Real) -> Real {
    let tau = std::f64::consts::TAU;
    0.5 + 0.2 * (tau * x / 0.04).sin() * (tau * y / 0.05).sin() + 0.1 * (tau * (x + 0.7 * y) / 0.03).cos()
}

/// A printed sheet 0.4 × 0.6 m at z = 1 m, slid by `d` (m) along itself, with an occluder
/// (nearer, unlabelled) over the columns `covered`: depth (mm), labels, RGB8.
fn render(d: [Real; 2], covered: std::ops::Range<u32>) -> (Vec<u16>, Vec<i8>, Vec<u8>) {
    let i = intr();
    let n = (W * H) as usize;
    let (mut depth, mut labels, mut rgb) = (vec![0u16; n], vec![-1i8; n], vec![0u8; 3 * n]);
    for v in 0..H {
        for u in 0..W {
            let k = (v * W + u) as usize;
            let (x, y) = ((u as Real - i.ppx as Real) / 200.0, (v as Real - i.ppy as Real) / 200.0);
            if covered.contains(&u) {
                depth[k] = 700;
                rgb[3 * k..3 * k + 3].fill(60);
                continue;
            }
            let (sx, sy) = (x - d[0], y - d[1]);
            if sx.abs() <= 0.2 && sy.abs() <= 0.3 {
                depth[k] = 1000;
                labels[k] = TORSO_BACK;
                rgb[3 * k..3 * k + 3].fill((print(sx, sy) * 255.0).round() as u8);
            }
        }
    }
    (depth, labels, rgb)
}

fn config() -> SegmentedConfig {
    SegmentedConfig {
        objective: Objective::PointToPlane,
        kernel: Kernel::GemanMcClure { sigma: 0.01 },
        segments: 4,
        smoothness: 0.0,
        photo_weight: 0.02,
        max_points: 20_000,
        ..SegmentedConfig::default()
    }
}

/// P and its normals from the model frame (the sheet unmoved).
fn model(ex: &mut Extractor, frame: &DepthFrame) -> (Vec<Point>, Vec<Vector>) {
    let mut cloud = crate::cloud::PointCloud::with_capacity((W * H) as usize);
    ex.step(frame, &mut cloud).unwrap();
    let p = cloud.points().to_vec();
    let n = vec![Vector::new(0.0, 0.0, -1.0); p.len()];
    (p, n)
}

#[test]
fn the_print_pins_a_slide_along_a_flat_sheet_and_an_occluder_is_left_out() {
    let mut ex = Extractor::new(&intr(), &ExtractConfig::default()).unwrap();
    let (d0, l0, c0) = render([0.0, 0.0], 0..0);
    let model_frame = DepthFrame { depth: &d0, labels: Some(&l0) };
    let (p, n) = model(&mut ex, &model_frame);
    let (o, dir) = (Point::new(0.0, -0.3, 1.0), Vector::new(0.0, 1.0, 0.0));
    let new = || SegmentedTracker::new(&config(), &p, &n, o, dir, &IndexConfig::default()).unwrap();
    let mut with = new();
    with.set_appearance(&ColourInput { rgb: &c0, frame: &model_frame, extractor: &ex }, &p).unwrap();
    assert!(
        with.photo_points() > 500 && with.photo_points() <= config().photo_max_points,
        "{}",
        with.photo_points()
    );
    let mut without = new();

    // Slid 6 mm right and 4 mm down, with an occluder over the right quarter of the image (its
    // edge is a strong brightness step at another depth: it must not pull the bands).
    let slide = [0.006, 0.004];
    let (d1, l1, c1) = render(slide, 150..W);
    let frame = DepthFrame { depth: &d1, labels: Some(&l1) };
    let mut cloud = crate::cloud::PointCloud::with_capacity((W * H) as usize);
    ex.step(&frame, &mut cloud).unwrap();
    let q = cloud.points();
    let colour = ColourInput { rgb: &c1, frame: &frame, extractor: &ex };
    let t = Isometry3::identity();
    let mut pose = SegmentedPose::default();
    let mut last = None;
    for _ in 0..15 {
        last = Some(with.step_coloured(q, &[], Some(&colour), &t, &mut pose).unwrap());
    }
    let rep = last.unwrap();
    let moved: Vec<Vector> = (0..4).map(|k| pose.transforms()[k].translation.vector).collect();
    without.step_coloured(q, &[], None, &t, &mut pose).unwrap();
    let still = pose.transforms()[1].translation.vector;
    println!(
        "slide (6, 4) mm: bands moved {:?} mm with the print ({} residuals, RMS {:.4}), {:.3} mm without",
        moved.iter().map(|m| [(m.x * 1e4).round() / 10.0, (m.y * 1e4).round() / 10.0]).collect::<Vec<_>>(),
        rep.photo.residuals,
        rep.photo.rmse,
        still.xy().norm() * 1e3
    );
    for m in &moved {
        assert!((m.x - slide[0]).abs() < 0.0015 && (m.y - slide[1]).abs() < 0.0015, "{m:?}");
        assert!(m.z.abs() < 0.001, "{m:?}");
    }
    assert!(still.xy().norm() < 1e-4, "without colour nothing shows the slide: {still:?}");
    // The occluded quarter gave no residuals: fewer than all the points' in both bands.
    assert!(rep.photo.residuals > 0 && rep.photo.residuals < 2 * with.photo_points());
    assert!(rep.photo.rmse < 0.05, "{}", rep.photo.rmse);

    // A colour image of the wrong size: refused naming it, nothing carried changed.
    let before = with.deformation();
    let short = ColourInput { rgb: &c1[3..], frame: &frame, extractor: &ex };
    assert!(matches!(with.step_coloured(q, &[], Some(&short), &t, &mut pose), Err(Error::InputSize { .. })));
    assert_eq!(with.deformation(), before);
    // A plain (untextured) model frame gives the term nothing to use: a clear error.
    let grey = vec![128u8; c0.len()];
    let plain = ColourInput { rgb: &grey, frame: &model_frame, extractor: &ex };
    assert!(matches!(new().set_appearance(&plain, &p), Err(Error::Empty { .. })));
}
