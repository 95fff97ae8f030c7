//! The "exponential of semicircle" kernel of Barnett, Magland and af Klinteberg (SIAM J.
//! Sci. Comput. 41, C479, 2019), phi(r) = exp(beta (sqrt(1 - (2r/w)^2) - 1)) on |r| < w/2,
//! with the widths and shape parameters tuned for Stokes by Hashemi et al. (J. Chem. Phys.
//! 158, 154101, 2023; libMobility's DPStokes): beta = 1.785 w for w = 4 and 1.714 w for
//! w = 6 (hydrodynamic radii 1.205 h and 1.554 h with their spectral solver), and
//! 1.886 w for w = 5 (from the same paper's table; not cross-checked against code here).
//!
//! The ES function meets no moment condition exactly: its discrete sums differ from its
//! integral by an aliasing error that falls exponentially with beta. So that the spread
//! force is the particle's force exactly (eq. 3.5) and spreading stays the adjoint of
//! interpolation, the W weights of a stencil are divided by their sum: sum phi = 1 holds
//! to round-off at every offset, and the weights stay as smooth in the position as phi.

use super::{Kernel, Moment};

/// The ES kernel of width `W` (4, 5 or 6 nodes) with its tuned beta.
#[derive(Clone, Copy, Debug, Default)]
pub struct Es<const W: usize>;

/// beta / w for each width.
const fn beta_over_w(w: usize) -> f64 {
    match w {
        4 => 1.785,
        5 => 1.886,
        _ => 1.714,
    }
}

impl<const W: usize> Es<W> {
    /// The unnormalised ES function of the node distance r.
    #[inline]
    fn shape(r: f64) -> f64 {
        let half = 0.5 * W as f64;
        let z = r / half;
        if z.abs() >= 1.0 {
            return 0.0;
        }
        let beta = beta_over_w(W) * W as f64;
        (beta * ((1.0 - z * z).sqrt() - 1.0)).exp()
    }

    /// The stencil's weights divided by their sum (see the module comment).
    #[inline]
    fn normalised(t: f64) -> (i64, [f64; W]) {
        let (first, raw) = super::stencil_of::<W>(t, Self::shape);
        let total: f64 = raw.iter().sum();
        (first, raw.map(|w| w / total))
    }
}

macro_rules! es_width {
    ($w:literal, radius $radius:literal, variation $variation:literal) => {
        impl Kernel<$w> for Es<$w> {
            const HYDRODYNAMIC_RADIUS: f64 = $radius;
            const SELF_MOBILITY_VARIATION: f64 = $variation;
            const MOMENTS: &'static [Moment] = &[Moment::Sum];

            /// The normalised weight of a node at distance r (its stencil's weight).
            fn phi(r: f64) -> f64 {
                // the particle at offset r from node 0: its stencil holds node 0 with the
                // weight of distance r
                let (first, w) = Self::normalised(r);
                let k = -first;
                if (0..$w as i64).contains(&k) {
                    w[k as usize]
                } else {
                    0.0
                }
            }

            #[inline]
            fn stencil(t: f64) -> (i64, [f64; $w]) {
                Self::normalised(t)
            }
        }
    };
}

// the Hasimoto fit of docs/physics.md's kernel table; variation measured 1.3 %, 0.16 %,
// 0.026 % (Quick)
es_width!(4, radius 1.1393, variation 0.02);
es_width!(5, radius 1.2842, variation 0.003);
es_width!(6, radius 1.5024, variation 0.0005);

#[cfg(test)]
mod tests {
    use super::*;

    /// The normalisation changes the ES function by its aliasing error only (small, and
    /// smaller for wider kernels), the weights are smooth across node crossings, and phi
    /// agrees with the stencil.
    #[test]
    fn normalised_weights_stay_close_to_the_es_function_and_match_phi() {
        fn check<const W: usize>(tol: f64)
        where
            Es<W>: Kernel<W>,
        {
            let mut sums = Vec::new();
            for i in 0..400 {
                let t = 3.0 + i as f64 / 400.0;
                let (first, w) = <Es<W> as Kernel<W>>::stencil(t);
                let raw: f64 = (0..W)
                    .map(|k| Es::<W>::shape(t - (first + k as i64) as f64))
                    .sum();
                sums.push(raw);
                for k in 0..W {
                    let r = t - (first + k as i64) as f64;
                    let p = <Es<W> as Kernel<W>>::phi(r);
                    assert!(
                        (p - w[k]).abs() < 1e-15,
                        "W={W} t={t} k={k}: {p} vs {}",
                        w[k]
                    );
                }
            }
            let (lo, hi) = sums
                .iter()
                .fold((f64::MAX, f64::MIN), |(a, b), &s| (a.min(s), b.max(s)));
            assert!((hi - lo) / hi < tol, "W={W}: raw sums {lo}..{hi}");
        }
        check::<4>(2e-2);
        check::<5>(1e-2);
        check::<6>(1e-2);
    }
}
