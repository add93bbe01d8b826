//! The prepared casts against casting every ray from scratch, bit for bit.

use super::*;
use crate::synth::SplitMix64;

/// Nearest positive hit of the unit ray `d` with a ball, from scratch (the reference).
fn sphere(c: &Vector, r: Real, d: &Vector) -> Option<(Real, Vector)> {
    let b = d.dot(c);
    let h = b * b - (c.norm_squared() - r * r);
    if h < 0.0 {
        return None;
    }
    let t = b - h.sqrt();
    (t > 0.0).then(|| (t, (d * t - c) / r))
}

/// Nearest positive hit with a capsule, from scratch (the reference).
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

fn bits(h: Option<(Real, Vector)>) -> Option<(u64, [u64; 3])> {
    h.map(|(t, n)| (t.to_bits(), [n.x.to_bits(), n.y.to_bits(), n.z.to_bits()]))
}

#[test]
fn prepared_casts_in_lanes_match_from_scratch() {
    let mut g = SplitMix64::new(17);
    let (mut hits, mut sides) = (0, 0);
    for _ in 0..2_000 {
        let mut p = || Vector::new(g.range(-0.6, 0.6), g.range(-0.6, 0.6), g.range(-0.3, 2.0));
        let (a, b, c) = (p(), p(), p());
        let r = g.range(0.01, 0.2);
        let (cap, ball) = (Caster::capsule(a, b, r), Caster::ball(c, r));
        for _ in 0..50 {
            let x: [Real; LANES] = std::array::from_fn(|_| g.range(-1.2, 1.2));
            let y: [Real; LANES] = std::array::from_fn(|_| g.range(-1.0, 1.0));
            let units = unit_rays_lanes(x, y);
            let (cap_lanes, ball_lanes) = (cap.hit_lanes(&units), ball.hit_lanes(&units));
            let normals = [cap.normal_lanes(&units, &cap_lanes), ball.normal_lanes(&units, &ball_lanes)];
            for k in 0..LANES {
                // The normals in lanes against the scalar one, for every lane that hit.
                for ((c, h), n) in [(&cap, &cap_lanes), (&ball, &ball_lanes)].into_iter().zip(&normals) {
                    if let Some((t, part)) = h.get(k) {
                        let want = c.normal(&Vector::new(units[0][k], units[1][k], units[2][k]), t, part);
                        assert_eq!(
                            [n[0][k], n[1][k], n[2][k]].map(Real::to_bits),
                            [want.x, want.y, want.z].map(Real::to_bits)
                        );
                    }
                }
                let d = Vector::new(x[k], y[k], 1.0).normalize();
                let unit = Vector::new(units[0][k], units[1][k], units[2][k]);
                assert_eq!(unit.map(Real::to_bits), d.map(Real::to_bits));
                let cast =
                    |c: &Caster, h: Option<(Real, Part)>| h.map(|(t, part)| (t, c.normal(&d, t, part)));
                // The lane against the scalar cast, and both against casting from scratch.
                assert_eq!(bits(cast(&cap, cap_lanes.get(k))), bits(cast(&cap, cap.hit(&d))));
                assert_eq!(bits(cast(&cap, cap_lanes.get(k))), bits(capsule(&a, &b, r, &d)));
                assert_eq!(bits(cast(&ball, ball_lanes.get(k))), bits(sphere(&c, r, &d)));
                hits += cap_lanes.get(k).is_some() as u32;
                sides += matches!(cap_lanes.get(k), Some((_, Part::Side { .. }))) as u32;
            }
        }
    }
    // Both surfaces of the capsule are exercised.
    assert!(hits > 10_000 && sides > 1_000 && hits - sides > 1_000, "{hits} {sides}");
}
