//! The stroke path's last resampling: each sample exactly one step (chord) from the one
//! before, walking along the polyline, the end point last.
//!
//! Why not by arc length: the trajectory ([`crate::trajectory::uniform_step`]) needs samples
//! evenly spaced in the arc length it recomputes from the samples themselves (chord sums).
//! Resampling by arc length along a polyline that folds back within a step (a path built on a
//! mesh with holes, e.g. at 8 % depth dropout) gives a chord much shorter than the step, and the
//! path was refused at start-up (error 1202, "not an evenly resampled path": measured 2.27 mm
//! against a 4.9 mm step at the start of a sweep stroke). A chord walk has that spacing by
//! construction and cuts straight across a fold shorter than a step; on a smooth path each
//! chord step covers h³/(24 R²) more arc than an arc step (0.23 µm for a 5 mm step on a
//! 0.15 m radius), 14 µm over a 0.3 m stroke.

use crate::Real;
use crate::error::Error;
use crate::path::{PathSample, arc_lengths, nlerp, push};

/// Where the walk leaves the sphere of radius `h` about `p` on the segment a→b, as the segment
/// parameter t ∈ [t0, 1] (the larger root of |a + t (b − a) − p|² = h²), when b is outside.
fn exit_on_segment(a: &PathSample, b: &PathSample, p: &PathSample, h: Real, t0: Real) -> Option<Real> {
    let d = b.position - a.position;
    let f = a.position - p.position;
    if (b.position - p.position).norm() < h {
        return None;
    }
    let (qa, qb, qc) = (d.dot(&d), 2.0 * f.dot(&d), f.dot(&f) - h * h);
    if qa <= 0.0 {
        return None;
    }
    let disc = (qb * qb - 4.0 * qa * qc).max(0.0);
    Some(((-qb + disc.sqrt()) / (2.0 * qa)).clamp(t0, 1.0))
}

/// Samples `src` so that consecutive samples are `h` apart (straight-line), from its first
/// point; its end point is appended unless it is within 1e-9 m of the last sample. Fills
/// `arc_length` (then i·h up to the end). `out` keeps its capacity (no allocation).
pub fn resample_by_chord(src: &[PathSample], h: Real, out: &mut Vec<PathSample>) -> Result<(), Error> {
    out.clear();
    let Some(first) = src.first() else { return Err(Error::Empty { what: "stroke path" }) };
    push(out, *first)?;
    let (mut seg, mut t0) = (0usize, 0.0);
    'walk: loop {
        let p = out[out.len() - 1];
        while seg + 1 < src.len() {
            let (a, b) = (&src[seg], &src[seg + 1]);
            if let Some(t) = exit_on_segment(a, b, &p, h, t0) {
                let position = a.position + (b.position - a.position) * t;
                push(out, PathSample { position, normal: nlerp(&a.normal, &b.normal, t), arc_length: 0.0 })?;
                t0 = t;
                continue 'walk;
            }
            seg += 1;
            t0 = 0.0;
        }
        break;
    }
    let last = src[src.len() - 1];
    if (last.position - out[out.len() - 1].position).norm() > 1e-9 {
        push(out, last)?;
    }
    arc_lengths(out);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::uniform_step;
    use crate::{Point, Vector};

    fn polyline(points: &[Point]) -> Vec<PathSample> {
        let mut v: Vec<PathSample> = points
            .iter()
            .map(|&position| PathSample { position, normal: -Vector::z(), arc_length: 0.0 })
            .collect();
        arc_lengths(&mut v);
        v
    }

    #[test]
    fn a_fold_shorter_than_a_step_is_cut_across_and_the_spacing_stays_even() {
        // Out 3 mm and back 2 mm at the start (a fold on a holey mesh), then 10 cm straight.
        let mut pts =
            vec![Point::new(0.0, 0.0, 1.0), Point::new(0.0, 0.003, 1.0), Point::new(0.0, 0.001, 1.0)];
        pts.extend((1..=20).map(|i| Point::new(0.0, 0.001 + i as Real * 0.005, 1.0)));
        let src = polyline(&pts);
        let mut out = Vec::with_capacity(256);
        crate::path::resample(&src, 0.005, &mut out).unwrap();
        assert!(uniform_step(&out).is_err(), "by arc length the first chord is short");
        resample_by_chord(&src, 0.005, &mut out).unwrap();
        let step = uniform_step(&out).expect("evenly spaced");
        assert!((step - 0.005).abs() < 1e-12, "{step}");
        for w in out.windows(2).take(out.len() - 2) {
            assert!(((w[1].position - w[0].position).norm() - 0.005).abs() < 1e-12);
        }
        assert_eq!(out[0].position, pts[0]);
        assert_eq!(out.last().unwrap().position, *pts.last().unwrap());
    }

    #[test]
    fn a_smooth_arc_matches_the_arc_length_samples_to_the_sagitta() {
        // A 0.15 m radius arc over 0.3 m (the back's curvature), every 1 mm.
        let pts: Vec<Point> = (0..=300)
            .map(|i| {
                let a = i as Real * 0.001 / 0.15;
                Point::new(0.15 * a.sin(), 0.0, 1.15 - 0.15 * a.cos())
            })
            .collect();
        let src = polyline(&pts);
        let (mut by_arc, mut by_chord) = (Vec::with_capacity(512), Vec::with_capacity(512));
        crate::path::resample(&src, 0.005, &mut by_arc).unwrap();
        resample_by_chord(&src, 0.005, &mut by_chord).unwrap();
        assert_eq!(by_arc.len(), by_chord.len());
        let worst =
            by_arc.iter().zip(&by_chord).map(|(a, b)| (a.position - b.position).norm()).fold(0.0, Real::max);
        // 60 steps × h³/(24 R²) = 14 µm.
        assert!(worst < 2e-5, "{worst}");
        assert!(uniform_step(&by_chord).is_ok());
    }

    #[test]
    fn an_empty_path_or_a_full_buffer_is_an_error() {
        let mut out = Vec::with_capacity(2);
        assert!(matches!(resample_by_chord(&[], 0.005, &mut out), Err(Error::Empty { .. })));
        let src = polyline(&[Point::new(0.0, 0.0, 1.0), Point::new(0.0, 0.1, 1.0)]);
        assert!(matches!(resample_by_chord(&src, 0.005, &mut out), Err(Error::Capacity { .. })));
    }
}
