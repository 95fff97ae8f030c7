//! The 3-point kernel of Roma, Peskin and Berger (J. Comput. Phys. 153, 509, 1999): the
//! narrowest kernel with the zeroth and first moment conditions and a constant sum of
//! squares.

use super::{Kernel, Moment};

/// phi(r) = (1 + sqrt(1 - 3 r^2))/3 for |r| <= 1/2, (5 - 3|r| - sqrt(1 - 3 (1 - |r|)^2))/6
/// for 1/2 <= |r| <= 3/2. It satisfies sum_j phi(r-j) = 1, sum_j (r-j) phi(r-j) = 0 and
/// sum_j phi(r-j)^2 = 1/2 for every r; it has no even-odd condition (its support is odd).
#[derive(Clone, Copy, Debug, Default)]
pub struct Peskin3;

impl Kernel<3> for Peskin3 {
    // the Hasimoto fit of docs/physics.md's kernel table
    const HYDRODYNAMIC_RADIUS: f64 = 0.9068;
    const SELF_MOBILITY_VARIATION: f64 = 0.06;
    const MOMENTS: &'static [Moment] = &[Moment::Sum, Moment::First, Moment::SquareSum(0.5)];

    fn phi(r: f64) -> f64 {
        let r = r.abs();
        if r <= 0.5 {
            (1.0 + (1.0 - 3.0 * r * r).sqrt()) / 3.0
        } else if r <= 1.5 {
            let s = 1.0 - r;
            (5.0 - 3.0 * r - (1.0 - 3.0 * s * s).max(0.0).sqrt()) / 6.0
        } else {
            0.0
        }
    }

    /// The nodes round(t) - 1 .. round(t) + 1 share one square root: with f = t - round(t)
    /// in [-1/2, 1/2), the weights are (2 - 3f - q)/6, (1 + q)/3, (2 + 3f - q)/6,
    /// q = sqrt(1 - 3 f^2).
    #[inline]
    fn stencil(t: f64) -> (i64, [f64; 3]) {
        let c = (t + 0.5).floor();
        let f = t - c;
        let q = (1.0 - 3.0 * f * f).max(0.0).sqrt();
        (
            c as i64 - 1,
            [
                (2.0 - 3.0 * f - q) / 6.0,
                (1.0 + q) / 3.0,
                (2.0 + 3.0 * f - q) / 6.0,
            ],
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_weights_equal_the_formula_and_round_to_the_nearest_node() {
        for i in 0..200 {
            let t = 5.0 + i as f64 / 200.0;
            let (first, fast) = Peskin3::stencil(t);
            assert_eq!(first, (t + 0.5).floor() as i64 - 1, "{t}");
            for k in 0..3 {
                let slow = Peskin3::phi(t - (first + k as i64) as f64);
                assert!((fast[k] - slow).abs() < 1e-15, "{t} {k}");
            }
        }
        assert_eq!(Peskin3::phi(1.6), 0.0);
        assert!((Peskin3::phi(0.0) - 2.0 / 3.0).abs() < 1e-15);
    }
}
