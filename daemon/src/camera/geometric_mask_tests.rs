use super::*;
use crate::camera::sim::occluder::Primitive;
use crate::camera::sim::scene::{SimCamera, SimConfig};
use crate::camera::{CameraBackend, FrameSlot};
use rt_core::Point;
use rt_core::camera::Distortion;
use rt_core::extract::TORSO_BACK;

fn cfg() -> GeometricConfig {
    GeometricConfig { max_step_m: 0.02, min_pixels: 10, min_area_m2: 0.05, max_area_m2: 0.7, label: 13 }
}

/// The daemon's defaults (`[mask] geometric_*`).
fn defaults() -> GeometricConfig {
    GeometricConfig { min_pixels: 2000, ..cfg() }
}

/// A pinhole camera of `w` x `h` pixels and focal length `f` pixels.
fn camera(w: u32, h: u32, f: f32) -> Intrinsics {
    let (ppx, ppy) = (w as f32 / 2.0 - 0.5, h as f32 / 2.0 - 0.5);
    Intrinsics { width: w, height: h, ppx, ppy, fx: f, fy: f, model: Distortion::None, coeffs: [0.0; 5] }
}

/// A 40x30 image (f = 60 px: a pixel at 1 m is 1/3600 m²): wall at 2.5 m (out of range), a
/// "back" at 1.0 m over x 5..30 (0.19 m²), an "arm" at 0.8 m over x 12..16 across it, a small
/// box at 1.2 m in a corner.
fn scene() -> Vec<u16> {
    let (w, h) = (40, 30);
    let mut d = vec![2500u16; w * h];
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            if (5..30).contains(&x) {
                d[i] = 1000 + (x as u16 % 3); // a smooth, slightly rough surface
            }
            if (12..16).contains(&x) && y < 20 {
                d[i] = 800;
            }
            if x >= 35 && y >= 26 {
                d[i] = 1200;
            }
        }
    }
    d
}

#[test]
fn the_back_sized_smooth_region_in_range_is_the_back() {
    let d = scene();
    let mut g = GeometricMask::new(cfg(), &ExtractConfig::default(), &camera(40, 30, 60.0));
    let mut labels = vec![0i8; d.len()];
    let rep = g.step(&d, 0.001, &mut labels);
    // Back: 25 columns x 30 rows less the arm's 4 x 20; the arm and the box are regions too.
    assert_eq!(rep.labelled, 25 * 30 - 4 * 20);
    assert_eq!((rep.regions, rep.pieces, rep.no_back), (3, 1, None));
    assert!((rep.area_m2 - 670.0 / 3600.0).abs() < 0.01, "{}", rep.area_m2);
    assert_eq!(labels[10 * 40 + 6], 13, "back");
    assert_eq!(labels[10 * 40 + 13], -1, "arm in front");
    assert_eq!(labels[10 * 40 + 2], -1, "wall out of range");
    assert_eq!(labels[28 * 40 + 37], -1, "box");
    // Allocation-free after construction: no buffer's capacity moves (the counting allocator
    // proves it on the simulated camera, daemon/tests/sim_camera.rs).
    let caps = (g.queue.capacity(), g.regions.capacity());
    g.step(&d, 0.001, &mut labels);
    assert_eq!((g.queue.capacity(), g.regions.capacity()), caps);
}

#[test]
fn a_too_small_region_or_a_wrong_size_labels_nothing() {
    let d = scene();
    let small = GeometricConfig { min_pixels: 10_000, ..cfg() };
    let mut g = GeometricMask::new(small, &ExtractConfig::default(), &camera(40, 30, 60.0));
    let mut labels = vec![0i8; d.len()];
    let rep = g.step(&d, 0.001, &mut labels);
    assert_eq!(rep.labelled, 0);
    assert_eq!(rep.no_back.map(|e| e.code()), Some(612), "back-sized but too few pixels");
    assert!(labels.iter().all(|&l| l == -1));
    let mut short = vec![0i8; 10];
    assert_eq!(g.step(&d[..10], 0.001, &mut short), GeometricReport::default());
}

/// The simulator's person (back at 1 m, arms at its sides, head above) in front of a wall
/// `wall_m` away, with `occluders`; one frame.
fn simulated(wall_m: f64, occluders: &[Primitive]) -> (Intrinsics, FrameSlot) {
    let mut c = SimConfig { wall_m, ..SimConfig::default() };
    for o in occluders {
        c.occluders.push(*o).unwrap();
    }
    let mut cam = SimCamera::new(&c);
    let i = cam.intrinsics();
    let mut slot = FrameSlot::new(i.width, i.height);
    cam.next_frame(&mut slot).unwrap();
    (i, slot)
}

/// Of the pixels labelled, the share the simulator labels as the back, and of the simulator's
/// back pixels in range, the share labelled.
fn precision_recall(labels: &[i8], truth: &FrameSlot) -> (f64, f64) {
    let ours = labels.iter().filter(|&&l| l == 13).count() as f64;
    let theirs = truth.labels.iter().zip(&truth.depth).filter(|&(&l, &d)| l == TORSO_BACK && d != 0).count();
    let both = labels.iter().zip(&truth.labels).filter(|&(&a, &t)| a == 13 && t == TORSO_BACK).count() as f64;
    (both / ours.max(1.0), both / (theirs as f64).max(1.0))
}

#[test]
fn a_geometric_back_at_1_m_before_a_wall_at_1_6_m_is_chosen_not_the_wall() {
    // The user's recording: the wall 1.6 m away is in range (2 m) and the largest region.
    let (intr, frame) = simulated(1.6, &[]);
    let mut g = GeometricMask::new(defaults(), &ExtractConfig::default(), &intr);
    let mut labels = vec![0i8; frame.len()];
    let rep = g.step(&frame.depth, 0.001, &mut labels);
    assert_eq!(rep.no_back, None);
    let wall_px = labels.iter().zip(&frame.depth).filter(|&(&l, &d)| l == 13 && d > 1500).count();
    assert_eq!(wall_px, 0, "no pixel of the wall is labelled: {rep:?}");
    let (precision, recall) = precision_recall(&labels, &frame);
    assert!(precision > 0.95 && recall > 0.95, "precision {precision:.3}, recall {recall:.3}: {rep:?}");
    assert!((0.1..=0.7).contains(&rep.area_m2), "{rep:?}");
}

/// A bar (an arm) 0.8 m from the camera, straight across the back's middle, 8 cm thick.
fn bar() -> Primitive {
    Primitive::Capsule {
        a: Point::new(-0.7, 0.0, 0.8),
        b: Point::new(0.7, 0.0, 0.8),
        radius: 0.04,
        label: -1,
    }
}

#[test]
fn a_geometric_back_split_by_a_bar_keeps_both_pieces_after_the_whole_back() {
    let (intr, whole) = simulated(1.6, &[]);
    let (_, split) = simulated(1.6, &[bar()]);
    let mut g = GeometricMask::new(defaults(), &ExtractConfig::default(), &intr);
    let mut labels = vec![0i8; whole.len()];
    let first = g.step(&whole.depth, 0.001, &mut labels);
    assert_eq!((first.pieces, first.continued), (1, false), "{first:?}");
    let rep = g.step(&split.depth, 0.001, &mut labels);
    assert!(rep.continued && rep.pieces >= 2, "both pieces of the back: {rep:?}");
    let w = intr.width as usize;
    let row = |v: f32| (v.round() as usize) * w + w / 2;
    // Above and below the bar (it covers rows ~215-265 at the image's centre column).
    let (above, below) = (row(intr.ppy - 80.0), row(intr.ppy + 80.0));
    assert_eq!((labels[above], labels[below]), (13, 13), "{rep:?}");
    assert_eq!(labels[row(intr.ppy)], -1, "the bar is not the back");
    let bar_px = labels.iter().zip(&split.depth).filter(|&(&l, &d)| l == 13 && d < 900).count();
    assert_eq!(bar_px, 0, "no pixel of the bar is labelled");
    let (precision, recall) = precision_recall(&labels, &split);
    assert!(precision > 0.95 && recall > 0.95, "precision {precision:.3}, recall {recall:.3}: {rep:?}");
}

#[test]
fn a_geometric_frame_of_a_wall_alone_says_no_back_sized_surface_in_words() {
    let intr = camera(848, 480, 425.0);
    let wall: Vec<u16> = (0..848 * 480).map(|i| 1600 + (i % 3) as u16).collect();
    let mut g = GeometricMask::new(defaults(), &ExtractConfig::default(), &intr);
    let mut labels = vec![0i8; wall.len()];
    let rep = g.step(&wall, 0.001, &mut labels);
    assert_eq!(rep.labelled, 0);
    let why = rep.no_back.expect("a reason");
    assert_eq!(why.code(), 611);
    let text = why.to_string();
    assert!(text.starts_with("no back-sized surface in range: largest region 5.78 m² at 1.60 m"), "{text}");
    let nothing = vec![0u16; wall.len()];
    let why = g.step(&nothing, 0.001, &mut labels).no_back.expect("a reason");
    assert_eq!(why.code(), 610, "{why}");
}

#[test]
fn a_geometric_roi_beyond_the_image_searches_nothing_there_and_never_panics() {
    use rt_core::extract::Roi;
    let d = scene();
    for roi in [Roi { x0: 100, y0: 0, x1: 200, y1: 30 }, Roi { x0: 20, y0: 50, x1: 10, y1: 60 }] {
        let e = ExtractConfig { roi: Some(roi), ..ExtractConfig::default() };
        let mut g = GeometricMask::new(cfg(), &e, &camera(40, 30, 60.0));
        let mut labels = vec![0i8; d.len()];
        let rep = g.step(&d, 0.001, &mut labels);
        assert_eq!((rep.candidates, rep.no_back.map(|e| e.code())), (0, Some(610)), "{roi:?}");
    }
}
