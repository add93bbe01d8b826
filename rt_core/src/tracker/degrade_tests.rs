//! Degrade, never refuse: a model frame without an optional term's data builds a tracker that
//! reports the term off with its reason and tracks without it; what no term can do without (the
//! ICP's model) still fails.

use super::{Tracker, TrackerConfig};
use crate::camera::{Distortion, Intrinsics};
use crate::clock::NoClock;
use crate::degraded::{DegradedTerm, Reason, Term};
use crate::error::Error;
use crate::extract::{DepthFrame, TORSO_BACK};
use crate::icp::{IcpConfig, Objective};
use crate::segmented::{Axis, SegmentedConfig};
use crate::synthetic_depth::raycast;
use crate::{Point, Real, Vector};

/// A back curved both ways (a surface with a direction it can slide along would leave point to
/// plane undetermined).
fn surface(x: Real, y: Real) -> Real {
    1.0 + 0.8 * x * x + 0.4 * y * y - 0.15 * y
}

/// A quarter-resolution D435.
fn intr() -> Intrinsics {
    Intrinsics {
        width: 212,
        height: 120,
        ppx: 105.5,
        ppy: 59.5,
        fx: 106.25,
        fy: 106.25,
        model: Distortion::BrownConrady,
        coeffs: [0.0; 5],
    }
}

/// The back (labelled) over a background of depth `room_mm` (0: nothing behind it has depth),
/// shifted sideways by `dx` and away by `dz` (m).
fn frame(room_mm: u16, dx: Real, dz: Real) -> (Vec<u16>, Vec<i8>) {
    let i = intr();
    let n = (i.width * i.height) as usize;
    let (mut depth, mut labels) = (vec![room_mm; n], vec![-1i8; n]);
    let inside = |x: Real, y: Real| (x - dx).abs() <= 0.2 && y.abs() <= 0.25;
    raycast(&i, |x, y| surface(x - dx, y) + dz, inside, TORSO_BACK, &mut depth, &mut labels);
    (depth, labels)
}

/// P: a 1 cm grid on the back, with the surface's normals (toward the camera).
fn model() -> (Vec<Point>, Vec<Vector>) {
    let (mut p, mut n) = (Vec::new(), Vec::new());
    for j in 0..51 {
        for i in 0..41 {
            let (x, y) = (-0.2 + 0.01 * i as Real, -0.25 + 0.01 * j as Real);
            p.push(Point::new(x, y, surface(x, y)));
            n.push(Vector::new(1.6 * x, 0.8 * y - 0.15, -1.0).normalize());
        }
    }
    (p, n)
}

/// The spine: down the middle of the back.
fn spine() -> Axis {
    Axis::new(Point::new(0.0, -0.25, 1.0), Vector::new(0.0, 1.0, 0.0)).unwrap()
}

fn bands(seg: SegmentedConfig) -> TrackerConfig {
    TrackerConfig { segmented: SegmentedConfig { enabled: true, ..seg }, ..TrackerConfig::default() }
}

/// Steps a few frames of the back moved 5 mm sideways and 1 cm away: ICP follows it (left
/// where it was, the inliers' RMSE is 11 mm; aligned, the 1 cm grid's own ~4 mm).
fn tracks(t: &mut Tracker, rgb: Option<&[u8]>) -> crate::tracker::TrackReport {
    let (depth, labels) = frame(0, 0.005, 0.01);
    let f = DepthFrame { depth: &depth, labels: Some(&labels) };
    let mut rep = t.step_coloured(&f, rgb, &NoClock).unwrap();
    for _ in 0..3 {
        rep = t.step_coloured(&f, rgb, &NoClock).unwrap();
    }
    let icp = &rep.icp;
    assert!(icp.iterations > 0 && icp.fitness > 0.9 && icp.inlier_rmse < 6e-3, "{icp:?}");
    assert!(icp.transform.translation.vector.z > 5e-3, "followed the back away: {icp:?}");
    rep
}

#[test]
fn no_room_behind_the_back_switches_the_outline_off_and_the_bands_track_without_it() {
    let cfg = bands(SegmentedConfig { outline_weight: 10.0, ..SegmentedConfig::default() });
    let (p, n) = model();
    // With a wall behind the back the model frame has an edge: the term is on.
    let (depth, labels) = frame(2000, 0.0, 0.0);
    let mut walled = Tracker::new(&cfg, Some(&intr()), &p, &n).unwrap();
    walled.set_spine(&spine()).unwrap();
    walled.set_outline(&DepthFrame { depth: &depth, labels: Some(&labels) }).unwrap();
    assert!(walled.disabled_terms().is_empty(), "{:?}", walled.disabled_terms());

    // Nothing with depth behind it (a room beyond the camera's range), or no labels at all.
    let (depth, labels) = frame(0, 0.0, 0.0);
    for labels in [Some(labels.as_slice()), None] {
        let mut t = Tracker::new(&cfg, Some(&intr()), &p, &n).unwrap();
        t.set_spine(&spine()).unwrap();
        t.set_outline(&DepthFrame { depth: &depth, labels }).unwrap();
        let off = DegradedTerm { term: Term::Outline, reason: Reason::NoOutline };
        assert_eq!(t.disabled_terms(), &[off]);
        let rep = tracks(&mut t, None);
        let (_, bands) = rep.segmented.expect("the bands still run");
        assert!(bands.iterations > 0 && bands.fitness > 0.9, "{bands:?}");
    }
}

#[test]
fn no_texture_or_no_colour_switches_the_photometric_term_off() {
    let cfg = TrackerConfig {
        icp: IcpConfig { objective: Objective::PointToPlane, ..IcpConfig::default() },
        ..bands(SegmentedConfig { photo_weight: 0.02, ..SegmentedConfig::default() })
    };
    let (p, n) = model();
    let (depth, labels) = frame(0, 0.0, 0.0);
    let model_frame = DepthFrame { depth: &depth, labels: Some(&labels) };
    let plain = vec![128u8; 3 * depth.len()];
    for (rgb, reason) in [(Some(plain.as_slice()), Reason::NoTexture), (None, Reason::NoColour)] {
        let mut t = Tracker::new(&cfg, Some(&intr()), &p, &n).unwrap();
        t.set_spine(&spine()).unwrap();
        t.set_appearance(&model_frame, rgb).unwrap();
        assert_eq!(t.disabled_terms(), &[DegradedTerm { term: Term::Photometric, reason }]);
        assert_eq!(t.photo_points(), 0);
        let rep = tracks(&mut t, rgb);
        let (_, bands) = rep.segmented.expect("the bands still run");
        assert_eq!(bands.photo.residuals, 0, "no photometric rows");
    }
    // A colour image that does not fit the intrinsics is still an error, not a degrade.
    let mut t = Tracker::new(&cfg, Some(&intr()), &p, &n).unwrap();
    t.set_spine(&spine()).unwrap();
    let short = &plain[3..];
    assert!(matches!(t.set_appearance(&model_frame, Some(short)), Err(Error::InputSize { .. })));
}

#[test]
fn too_few_points_for_the_bands_switches_them_off_and_icp_tracks_alone() {
    let (p, n) = model();
    // 2 091 model points over 4 bands: ~520 a band, fewer than the 1 000 each must hold.
    let cfg = bands(SegmentedConfig {
        min_points: 1_000,
        outline_weight: 10.0,
        photo_weight: 0.02,
        ..SegmentedConfig::default()
    });
    let mut t = Tracker::new(&cfg, Some(&intr()), &p, &n).unwrap();
    t.set_spine(&spine()).unwrap();
    let (depth, labels) = frame(0, 0.0, 0.0);
    let f = DepthFrame { depth: &depth, labels: Some(&labels) };
    // Their outline and photometric terms go with the bands: nothing more is recorded.
    t.set_outline(&f).unwrap();
    t.set_appearance(&f, None).unwrap();
    assert_eq!(t.disabled_terms(), &[DegradedTerm { term: Term::Bands, reason: Reason::TooFewPoints }]);
    let rep = tracks(&mut t, None);
    assert!(rep.segmented.is_none(), "rigid: no bands");

    // A model with no extent along the spine (one row across it) has no bands to lay.
    let row = &p[25 * 41..26 * 41];
    let mut t = Tracker::new(&cfg, Some(&intr()), row, &n[..row.len()]).unwrap();
    t.set_spine(&spine()).unwrap();
    assert_eq!(t.disabled_terms(), &[DegradedTerm { term: Term::Bands, reason: Reason::ShortAlongSpine }]);

    // Enough points (the default 30 a band): the bands are on.
    let mut t = Tracker::new(&bands(SegmentedConfig::default()), Some(&intr()), &p, &n).unwrap();
    t.set_spine(&spine()).unwrap();
    assert!(t.disabled_terms().is_empty());
}

#[test]
fn what_the_tracker_cannot_do_without_still_fails_and_clouds_only_says_so() {
    let cfg = bands(SegmentedConfig { outline_weight: 10.0, ..SegmentedConfig::default() });
    assert!(matches!(Tracker::new(&cfg, Some(&intr()), &[], &[]), Err(Error::Empty { .. })));
    let (p, n) = model();
    let mut t = Tracker::new(&cfg, None, &p, &n).unwrap();
    t.set_spine(&spine()).unwrap();
    let (depth, labels) = frame(2000, 0.0, 0.0);
    t.set_outline(&DepthFrame { depth: &depth, labels: Some(&labels) }).unwrap();
    let terms: Vec<(Term, Reason)> = t.disabled_terms().iter().map(|d| (d.term, d.reason)).collect();
    assert_eq!(terms, [(Term::Visibility, Reason::CloudsOnly), (Term::Outline, Reason::CloudsOnly)]);
}
