//! The C^3 6-point kernel of Bao, Kaye and Peskin (J. Comput. Phys. 316, 139, 2016; arXiv
//! 1505.07529): Gaussian-like, with three continuous derivatives and a much smaller
//! variation of the self mobility over the cell than the 4-point kernel.

use super::{Kernel, Moment};

/// K = 59/60 - sqrt(29)/20: the smallest second moment for which the kernel is
/// non-negative everywhere, and the one that makes it C^3.
pub const BKP_K: f64 = 0.714_075_092_976_608_1;

/// The constant sum of squares, 2 (K/8 - 1/16)^2 + 1/8 + (5/8 - K/4)^2 (its value at
/// r = 0, where the outermost weight vanishes).
pub const BKP_SUM_SQUARES: f64 = 0.325_777_615_390_186_4;

/// phi on the six nodes around a particle: with r = t - floor(t) in [0, 1), the weights
/// of the nodes floor(t) - 2 .. floor(t) + 3 (distances r + 2 .. r - 3) follow from the
/// root phi(r - 3) of a quadratic (alpha = 28) and five linear relations (the moment
/// conditions): sum phi = 1, equal even and odd sums, sum (r-j) phi = 0, sum (r-j)^2 phi = K,
/// sum (r-j)^3 phi = 0, sum phi^2 constant.
#[derive(Clone, Copy, Debug, Default)]
pub struct Bkp6;

impl Bkp6 {
    /// The six weights for r in [0, 1], nodes floor(t) - 2 .. floor(t) + 3.
    #[inline]
    fn weights(r: f64) -> [f64; 6] {
        let k = BKP_K;
        let (r2, r3) = (r * r, r * r * r);
        let alpha = 28.0;
        let beta = 9.0 / 4.0 - 1.5 * (k + r2) + (22.0 / 3.0 - 7.0 * k) * r - (7.0 / 3.0) * r3;
        let gamma = 0.25
            * ((161.0 / 36.0 - (59.0 / 6.0) * k + 5.0 * k * k) * 0.5 * r2
                + (-(109.0 / 24.0) + 5.0 * k) * (1.0 / 3.0) * r2 * r2
                + (5.0 / 18.0) * r3 * r3);
        // sign(3/2 - K) = +1
        let disc = (beta * beta - 4.0 * alpha * gamma).max(0.0);
        let pm3 = (-beta + disc.sqrt()) / (2.0 * alpha);
        let pm2 = -3.0 * pm3 - 1.0 / 16.0 + (k + r2) / 8.0 + (3.0 * k - 1.0) * r / 12.0 + r3 / 12.0;
        let pm1 = 2.0 * pm3 + 0.25 + (4.0 - 3.0 * k) * r / 6.0 - r3 / 6.0;
        let p0 = 2.0 * pm3 + 5.0 / 8.0 - (k + r2) / 4.0;
        let pp1 = -3.0 * pm3 + 0.25 - (4.0 - 3.0 * k) * r / 6.0 + r3 / 6.0;
        let pp2 = pm3 - 1.0 / 16.0 + (k + r2) / 8.0 - (3.0 * k - 1.0) * r / 12.0 - r3 / 12.0;
        // distances r + 2, r + 1, r, r - 1, r - 2, r - 3
        [pp2, pp1, p0, pm1, pm2, pm3]
    }
}

impl Kernel<6> for Bkp6 {
    // the Hasimoto fit of docs/physics.md's kernel table
    const HYDRODYNAMIC_RADIUS: f64 = 1.4685;
    const SELF_MOBILITY_VARIATION: f64 = 0.001;
    const MOMENTS: &'static [Moment] = &[
        Moment::Sum,
        Moment::First,
        Moment::Second(BKP_K),
        Moment::Third,
        Moment::SquareSum(BKP_SUM_SQUARES),
        Moment::EvenOdd,
    ];

    fn phi(r: f64) -> f64 {
        if r.abs() >= 3.0 {
            return 0.0;
        }
        // r = node-relative distance: phi(r) is the weight of distance r for the particle
        // at fraction r - floor(r) ... found from the six weights of that fraction
        let fl = r.floor();
        let f = r - fl;
        // distance r = f + (2 - k) for the k-th weight: k = 2 - fl
        let k = (2.0 - fl) as usize;
        Self::weights(f)[k]
    }

    #[inline]
    fn stencil(t: f64) -> (i64, [f64; 6]) {
        let fl = t.floor();
        (fl as i64 - 2, Self::weights(t - fl))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constants_are_the_closed_forms() {
        let k = 59.0 / 60.0 - 29f64.sqrt() / 20.0;
        assert!((BKP_K - k).abs() < 1e-16);
        let c = 2.0 * (k / 8.0 - 1.0 / 16.0).powi(2) + 0.125 + (5.0 / 8.0 - k / 4.0).powi(2);
        assert!((BKP_SUM_SQUARES - c).abs() < 1e-16);
    }

    #[test]
    fn non_negative_continuous_and_phi_agrees_with_the_stencil() {
        let mut last = Bkp6::phi(-3.0);
        for i in 0..=6000 {
            let r = -3.0 + i as f64 / 1000.0;
            let v = Bkp6::phi(r);
            assert!(v >= -1e-16, "phi({r}) = {v}");
            assert!((v - last).abs() < 2e-3, "jump at {r}");
            assert!((v - Bkp6::phi(-r)).abs() < 1e-14, "symmetric at {r}");
            last = v;
        }
        for i in 0..100 {
            let t = 7.0 + i as f64 / 100.0;
            let (first, w) = Bkp6::stencil(t);
            for k in 0..6 {
                let slow = Bkp6::phi(t - (first + k as i64) as f64);
                assert!((w[k] - slow).abs() < 1e-15, "{t} {k}");
            }
        }
    }
}
