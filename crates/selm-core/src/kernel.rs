//! Immersed-boundary kernels (paper App. C, eqs. C.1-C.2). A kernel is a 1-D function phi(r)
//! of the distance in mesh units; the 3-D weight is the tensor product evaluated in sheared-frame
//! coordinates q (PHYSICS-NOTES sec. 2): w_m(X) = prod_i phi(Q_i/dx - m_i) / dx^3.

/// A 1-D immersed-boundary kernel with a support of four mesh nodes.
pub trait Kernel: Copy + Send + Sync + 'static {
    /// Nodes per axis that a particle touches.
    const SUPPORT: usize = 4;
    /// Name used in case files and outputs.
    const NAME: &'static str;
    /// phi(r), r in mesh units.
    fn phi(r: f64) -> f64;
    /// Weights of the nodes floor(t)-1 .. floor(t)+2 for a particle at t = floor(t) + frac
    /// (mesh units), frac in [0, 1).
    fn weights(frac: f64) -> [f64; 4] {
        [
            Self::phi(frac + 1.0),
            Self::phi(frac),
            Self::phi(frac - 1.0),
            Self::phi(frac - 2.0),
        ]
    }
}

/// Peskin's 4-point function (App. C, eq. C.1). It satisfies sum_j phi(r-j) = 1,
/// sum_j (r-j) phi(r-j) = 0, sum_j phi(r-j)^2 = 3/8 and equal even and odd sums for every r.
#[derive(Clone, Copy, Debug, Default)]
pub struct Peskin4;

impl Kernel for Peskin4 {
    const NAME: &'static str = "peskin4";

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

    /// The four weights share one square root (C.1 rewritten in terms of frac).
    #[inline]
    fn weights(f: f64) -> [f64; 4] {
        let q = (1.0 + 4.0 * f - 4.0 * f * f).sqrt();
        [
            (3.0 - 2.0 * f - q) / 8.0,
            (3.0 - 2.0 * f + q) / 8.0,
            (1.0 + 2.0 * f + q) / 8.0,
            (1.0 + 2.0 * f - q) / 8.0,
        ]
    }
}

/// Largest error of the App. C moment conditions over `samples` offsets in [0, 1):
/// returns [sum phi - 1, sum r phi, sum phi^2 - 3/8, even - odd sums].
pub fn moment_errors<K: Kernel>(samples: usize) -> [f64; 4] {
    let mut err = [0.0f64; 4];
    for i in 0..samples {
        let f = (i as f64 + 0.5) / samples as f64;
        let w = K::weights(f);
        let r = [f + 1.0, f, f - 1.0, f - 2.0];
        let s0: f64 = w.iter().sum();
        let s1: f64 = w.iter().zip(r).map(|(w, r)| w * r).sum();
        let s2: f64 = w.iter().map(|w| w * w).sum();
        let even_odd = (w[0] + w[2]) - (w[1] + w[3]);
        for (e, v) in err.iter_mut().zip([s0 - 1.0, s1, s2 - 0.375, even_odd]) {
            *e = e.max(v.abs());
        }
    }
    err
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn peskin4_moments_hold_to_round_off() {
        let e = moment_errors::<Peskin4>(1000);
        assert!(e.iter().all(|v| *v < 1e-14), "{e:?}");
    }

    #[test]
    fn fast_weights_equal_the_formula() {
        for i in 0..100 {
            let f = i as f64 / 100.0;
            let fast = Peskin4::weights(f);
            let slow = [
                Peskin4::phi(f + 1.0),
                Peskin4::phi(f),
                Peskin4::phi(f - 1.0),
                Peskin4::phi(f - 2.0),
            ];
            for k in 0..4 {
                assert!((fast[k] - slow[k]).abs() < 1e-14);
            }
        }
        assert_eq!(Peskin4::phi(2.5), 0.0);
        assert!((Peskin4::phi(0.0) - 0.5).abs() < 1e-15);
    }
}
