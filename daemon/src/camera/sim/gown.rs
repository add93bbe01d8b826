//! The gown's print: a random pattern on the back's surface coordinates (u, v), so it moves
//! with the skin as the person breathes, bows and twists. It is what the colour image shows
//! of a twist that depth alone barely sees (the skin sliding along itself).
//!
//! Two octaves of value noise (a random value per lattice node, smoothstep-interpolated), at
//! [`COARSE_M`] and [`FINE_M`]: a small irregular print of blotches a centimetre or two
//! across, the contrast of a printed hospital gown, no repetition a tracker could slip by.
//! The renderer reads it once per surface cell of every frame, so it is tabulated at
//! [`TABLE_M`] over every adult back's (u, v) range at construction and interpolated
//! bilinearly (the print's features are 7 mm and more: the table's error is a few thousandths).

use super::shading::mix;
use rt_core::Real;
use std::sync::Arc;

/// Spacing of the table (m).
pub const TABLE_M: Real = 0.001;
/// The table's u range (m): every back's half-width with its sides (±0.22 · 1.2 at most) fits.
const U_RANGE: [Real; 2] = [-0.3, 0.3];
/// The table's v range (m): from the neck to below the waist of the tallest back (0.60 m).
const V_RANGE: [Real; 2] = [-0.05, 0.7];

/// Lattice spacing of the coarse octave (m).
pub const COARSE_M: Real = 0.016;
/// Lattice spacing of the fine octave (m).
pub const FINE_M: Real = 0.007;
/// Mean albedo of the gown.
const MEAN: f32 = 0.5;
/// Peak deviation of the print from the mean albedo.
const CONTRAST: f32 = 0.3;

/// One coordinate's share of a [`GownPrint::albedo`] lookup: the table cell and the fraction
/// into it along that coordinate, and whether it lies inside the table.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PrintCoord {
    /// The coordinate (m).
    at: Real,
    /// The table column (or row) it falls in.
    c: usize,
    /// How far into it.
    fx: f32,
    /// Inside the table's range (else the exact print is evaluated).
    inside: bool,
}

/// One gown's print, tabulated (shared by the clones of a body).
#[derive(Debug, Clone, PartialEq)]
pub struct GownPrint {
    seed: u64,
    cols: usize,
    table: Arc<[f32]>,
}

impl GownPrint {
    /// The print drawn from `seed` (the body's: every person wears another gown); tabulates it
    /// (allocates 1.8 MB: a body is built once per scene).
    pub fn new(seed: u64) -> Self {
        let seed = mix(seed ^ 0x6A09_E667_F3BC_C908);
        let cols = ((U_RANGE[1] - U_RANGE[0]) / TABLE_M).round() as usize + 1;
        let rows = ((V_RANGE[1] - V_RANGE[0]) / TABLE_M).round() as usize + 1;
        let exact = Self { seed, cols, table: Arc::from([]) };
        let table = (0..rows * cols)
            .map(|i| {
                let (c, r) = ((i % cols) as Real, (i / cols) as Real);
                exact.exact(U_RANGE[0] + c * TABLE_M, V_RANGE[0] + r * TABLE_M)
            })
            .collect();
        Self { table, ..exact }
    }

    /// Albedo at (u, v) (metres on the surface), in [MEAN − CONTRAST, MEAN + CONTRAST]: the
    /// table's bilinear interpolation, the exact print outside its range.
    pub fn albedo(&self, u: Real, v: Real) -> f32 {
        self.albedo_at(&self.column(u), &self.row(v), v)
    }

    /// What [`GownPrint::albedo`] takes from u alone: a tessellation's cells share it down a
    /// column, so it is worked out once per column ([`GownPrint::albedo_row`]).
    pub fn column(&self, u: Real) -> PrintCoord {
        let x = (u - U_RANGE[0]) / TABLE_M;
        let c = x as usize;
        PrintCoord { at: u, c, fx: (x - c as Real) as f32, inside: x >= 0.0 && x < (self.cols - 1) as Real }
    }

    /// What [`GownPrint::albedo`] takes from v alone.
    fn row(&self, v: Real) -> PrintCoord {
        let y = (v - V_RANGE[0]) / TABLE_M;
        let rows = self.table.len() / self.cols.max(1);
        let r = y as usize;
        PrintCoord {
            at: v,
            c: r,
            fx: (y - r as Real) as f32,
            inside: y >= 0.0 && y < rows.saturating_sub(1) as Real,
        }
    }

    /// `out[i]` = [`GownPrint::albedo`] at (the u of `cols[i]`, v), to the bit: the per-row terms
    /// once, the per-column ones from [`GownPrint::column`].
    pub fn albedo_row(&self, cols: &[PrintCoord], v: Real, out: &mut [f32]) {
        let row = self.row(v);
        for (o, col) in out.iter_mut().zip(cols) {
            *o = self.albedo_at(col, &row, v);
        }
    }

    /// The table's bilinear interpolation at a column and a row, the exact print outside it.
    #[inline]
    fn albedo_at(&self, col: &PrintCoord, row: &PrintCoord, v: Real) -> f32 {
        if !(col.inside && row.inside) {
            return self.exact(col.at, v);
        }
        let (c, r, fx, fy) = (col.c, row.c, col.fx, row.fx);
        let i = r * self.cols + c;
        let t = &self.table;
        let top = t[i] + fx * (t[i + 1] - t[i]);
        let bottom = t[i + self.cols] + fx * (t[i + self.cols + 1] - t[i + self.cols]);
        top + fy * (bottom - top)
    }

    /// The print itself at (u, v).
    fn exact(&self, u: Real, v: Real) -> f32 {
        let coarse = value_noise(self.seed, u / COARSE_M, v / COARSE_M);
        let fine = value_noise(self.seed ^ 0xBB67_AE85_84CA_A73B, u / FINE_M, v / FINE_M);
        MEAN + CONTRAST * (2.0 * (0.65 * coarse + 0.35 * fine) - 1.0)
    }
}

/// Value noise in [0, 1] at lattice coordinates (x, y).
fn value_noise(seed: u64, x: Real, y: Real) -> f32 {
    let (i, j) = (x.floor(), y.floor());
    let (fx, fy) = (smooth((x - i) as f32), smooth((y - j) as f32));
    let (i, j) = (i as i64, j as i64);
    let node = |a: i64, b: i64| {
        let h = mix(seed
            ^ (a as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (b as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F));
        (h >> 40) as f32 / 16_777_216.0
    };
    let top = node(i, j) + fx * (node(i + 1, j) - node(i, j));
    let bottom = node(i, j + 1) + fx * (node(i + 1, j + 1) - node(i, j + 1));
    top + fy * (bottom - top)
}

/// 3t² − 2t³: continuous slope across lattice cells.
#[inline]
fn smooth(t: f32) -> f32 {
    t * t * (3.0 - 2.0 * t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_print_is_seeded_bounded_continuous_and_varies_on_the_centimetre_scale() {
        let (a, b) = (GownPrint::new(1), GownPrint::new(2));
        let mut diff = 0.0f32;
        let mut vals = Vec::new();
        for k in 0..2_000 {
            let (u, v) = (-0.2 + 0.0002 * k as Real, 0.1 + 0.00013 * k as Real);
            let x = a.albedo(u, v);
            assert!((MEAN - CONTRAST..=MEAN + CONTRAST).contains(&x));
            assert_eq!(x, a.albedo(u, v));
            diff += (x - b.albedo(u, v)).abs();
            vals.push(x);
        }
        assert!(diff / 2_000.0 > 0.03, "two seeds give two gowns");
        // Continuous: 0.24 mm steps change it little; over 4 cm it spans much of its range.
        assert!(vals.windows(2).all(|w| (w[0] - w[1]).abs() < 0.03));
        let (lo, hi) = vals.iter().fold((1.0f32, 0.0f32), |(l, h), &x| (l.min(x), h.max(x)));
        assert!(hi - lo > 0.25, "{lo} {hi}");
        // The table is the print to within a few thousandths, inside and at its edges.
        for k in 0..5_000 {
            let (u, v) = (-0.32 + 0.000_128 * k as Real, -0.06 + 0.000_152 * k as Real);
            assert!((a.albedo(u, v) - a.exact(u, v)).abs() < 0.005, "{u} {v}");
        }
    }
}
