//! Peskin's 4-point kernel (paper App. C, eq. C.1).

use super::{Kernel, Moment};

/// Peskin's 4-point function. It satisfies sum_j phi(r-j) = 1, sum_j (r-j) phi(r-j) = 0,
/// sum_j phi(r-j)^2 = 3/8 and equal even and odd sums for every r.
#[derive(Clone, Copy, Debug, Default)]
pub struct Peskin4;

impl Kernel<4> for Peskin4 {
    // the Hasimoto fit of docs/physics.md's kernel table
    const HYDRODYNAMIC_RADIUS: f64 = 1.2546;
    const SELF_MOBILITY_VARIATION: f64 = 0.02;
    const MOMENTS: &'static [Moment] = &[
        Moment::Sum,
        Moment::First,
        Moment::SquareSum(0.375),
        Moment::EvenOdd,
    ];

    fn phi(r: f64) -> f64 {
        let r = r.abs();
        if r < 1.0 {
            (3.0 - 2.0 * r + (1.0 + 4.0 * r - 4.0 * r * r).sqrt()) / 8.0
        } else if r < 2.0 {
            (5.0 - 2.0 * r - (-7.0 + 12.0 * r - 4.0 * r * r).max(0.0).sqrt()) / 8.0
        } else {
            0.0
        }
    }

    /// The four weights of the nodes floor(t) - 1 .. floor(t) + 2 share one square root
    /// (C.1 rewritten in terms of frac = t - floor(t)).
    #[inline]
    fn stencil(t: f64) -> (i64, [f64; 4]) {
        let fl = t.floor();
        let f = t - fl;
        let q = (1.0 + 4.0 * f - 4.0 * f * f).sqrt();
        (
            fl as i64 - 1,
            [
                (3.0 - 2.0 * f - q) / 8.0,
                (3.0 - 2.0 * f + q) / 8.0,
                (1.0 + 2.0 * f + q) / 8.0,
                (1.0 + 2.0 * f - q) / 8.0,
            ],
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_weights_equal_the_formula() {
        for i in 0..100 {
            let t = 3.0 + i as f64 / 100.0;
            let (first, fast) = Peskin4::stencil(t);
            assert_eq!(first, 2);
            for k in 0..4 {
                let slow = Peskin4::phi(t - (first + k as i64) as f64);
                assert!((fast[k] - slow).abs() < 1e-14, "{t} {k}");
            }
        }
        assert_eq!(Peskin4::phi(2.5), 0.0);
        assert!((Peskin4::phi(0.0) - 0.5).abs() < 1e-15);
    }
}
