//! The conversion-free arithmetic of the sensor model against the straightforward forms it
//! replaces, bit for bit.

use super::super::sensor::{round_mm, to_u16};
use super::*;

/// Rounding half away from zero by truncation (the reference).
fn round_by_truncation(x: f32) -> f32 {
    if x.is_nan() || x.abs() >= 8_388_608.0 {
        return x;
    }
    let t = x as i32 as f32;
    let f = x - t;
    t + (f >= 0.5) as u8 as f32 - (f <= -0.5) as u8 as f32
}

#[test]
fn rounding_matches_truncation_for_every_kind_of_input() {
    let check = |x: f32| {
        let (a, b) = (round_mm(x), round_by_truncation(x));
        assert!(a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()), "{x:e}: {a:e} vs {b:e}");
    };
    // Every 61st bit pattern (all exponents and signs, subnormals, inf and NaN among them) …
    for bits in (0..=u32::MAX).step_by(61) {
        check(f32::from_bits(bits));
    }
    // … every half-integer and quarter step of the depth range, and the special values.
    for k in -300_000..300_000 {
        check(k as f32 * 0.25);
    }
    for x in [0.0, -0.0, 0.5, -0.5, 0.49999997, -0.49999997, 4_194_303.5, 8_388_607.5, 8_388_608.0] {
        check(x);
        check(-x);
    }
}

#[test]
fn depth_to_z16_matches_the_saturating_cast() {
    for m in 0..=65_535u32 {
        assert_eq!(to_u16(m as f32), m as f32 as u16);
    }
    for x in [-0.0, -1.0, -65_535.0, f32::NAN, f32::NEG_INFINITY] {
        assert_eq!(to_u16(x), x as u16, "{x}");
    }
}

#[test]
fn table_position_by_shifts_matches_the_float_form() {
    let t = normal_table();
    for k in 0..1_000_000u64 {
        let bits = mix(k);
        let x = (bits >> 40) as f32 * (TABLE as f32 / (1u64 << 24) as f32);
        let i = (x as usize).min(TABLE - 1);
        let f = x - i as f32;
        let reference = t[i] + f * (t[i + 1] - t[i]);
        assert_eq!(standard_normal(t, bits).to_bits(), reference.to_bits(), "{bits:#x}");
    }
}
