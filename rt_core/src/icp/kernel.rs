//! Robust kernels: the weight an ICP residual gets in the next least-squares solve (IRLS).
//!
//! `None` is the paper's plain least squares (Eq. 1): every inlier has weight 1.

use crate::Real;

/// Which robust kernel weights the residuals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kernel {
    /// Weight 1 (plain least squares, the paper's Eq. 1).
    None,
    /// Huber with threshold `k` (m): quadratic below k, linear above.
    Huber {
        /// Residual (m) where the loss turns linear.
        k: Real,
    },
    /// Geman-McClure with scale `sigma` (m): redescending, outliers fade out smoothly.
    GemanMcClure {
        /// Residual scale (m).
        sigma: Real,
    },
}

/// IRLS weight w(r) = ρ'(r) / r, normalised to w(0) = 1.
#[inline]
pub fn weight(kernel: &Kernel, r: Real) -> Real {
    match *kernel {
        Kernel::None => 1.0,
        // ρ(r) = r²/2 for |r| ≤ k, k|r| − k²/2 beyond.
        Kernel::Huber { k } => {
            let a = r.abs();
            if a <= k { 1.0 } else { k / a }
        }
        // ρ(r) = (r²/2) / (σ² + r²) · σ²… weight σ⁴ / (σ² + r²)².
        Kernel::GemanMcClure { sigma } => {
            let s2 = sigma * sigma;
            let d = s2 + r * r;
            s2 * s2 / (d * d)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_are_one_at_zero_and_fall_off() {
        for k in [Kernel::None, Kernel::Huber { k: 0.01 }, Kernel::GemanMcClure { sigma: 0.01 }] {
            assert_eq!(weight(&k, 0.0), 1.0);
        }
        assert_eq!(weight(&Kernel::Huber { k: 0.01 }, 0.02), 0.5);
        assert!((weight(&Kernel::GemanMcClure { sigma: 0.01 }, 0.01) - 0.25).abs() < 1e-12);
        assert!(weight(&Kernel::GemanMcClure { sigma: 0.01 }, 0.05) < 0.002);
    }
}
