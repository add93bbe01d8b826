//! Deterministic thinning of a cloud to a point cap: the tracker's bound on N_Q.
//!
//! Keeps `cap` of `n` points spread evenly over the input order — point i is kept when
//! ⌊i·cap/n⌋ steps — so the same input always gives the same subset, and (the voxel stage emits
//! points in voxel order) the kept points stay spread over the whole back.

use crate::Point;
use crate::cloud::PointCloud;

/// Copies at most `cap` points of `input` into `out` (cleared first); returns how many were dropped.
pub fn thin_to_cap(input: &[Point], cap: usize, out: &mut PointCloud) -> usize {
    out.clear();
    let n = input.len();
    let keep = cap.min(n).min(out.capacity());
    if keep == n {
        for p in input {
            let _ = out.push(*p);
        }
        return 0;
    }
    if keep == 0 {
        return n;
    }
    // Evenly spaced indices ⌊k·n/keep⌋, k = 0..keep (exact integer arithmetic).
    for k in 0..keep {
        let i = (k as u128 * n as u128 / keep as u128) as usize;
        let _ = out.push(input[i]);
    }
    n - keep
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_exactly_cap_points_evenly_and_deterministically() {
        let pts: Vec<Point> = (0..1000).map(|i| Point::new(i as f64, 0.0, 0.0)).collect();
        let mut out = PointCloud::with_capacity(1000);
        assert_eq!(thin_to_cap(&pts, 300, &mut out), 700);
        assert_eq!(out.len(), 300);
        let xs: Vec<f64> = out.points().iter().map(|p| p.x).collect();
        assert!(xs.windows(2).all(|w| (3.0..=4.0).contains(&(w[1] - w[0]))));
        let first = xs.clone();
        thin_to_cap(&pts, 300, &mut out);
        assert_eq!(out.points().iter().map(|p| p.x).collect::<Vec<_>>(), first);
        assert_eq!(thin_to_cap(&pts, 5000, &mut out), 0);
        assert_eq!(out.len(), 1000);
    }
}
