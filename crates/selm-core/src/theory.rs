//! Closed-form predictions the studies are compared with (paper sec. 7.1.1 and sec. 8;
//! PHYSICS-NOTES sec. 9):
//! - [`pair_tensor`]: the relative-motion tensor of two spheres under equal and opposite
//!   forces, Oseen and Rotne-Prager-Yamakawa (paper's fig. 7.1 formulas), as the parallel
//!   and perpendicular components in units of 2/(6 pi mu a);
//! - [`FeneP`]: the FENE-P dumbbell in steady shear (eta_p and Psi_1 against the rate);
//! - [`maxwell_moduli`]: G' and G'' of a single relaxation time.

use std::f64::consts::PI;

/// Which far-field model of hydrodynamic interaction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PairModel {
    Oseen,
    RotnePragerYamakawa,
}

/// (parallel, perpendicular) components of H_rel = 2 (mu_self I - mu_12), the mobility of
/// the separation z = X2 - X1 under forces (-F, F), in units of 2/(6 pi mu a), at
/// separation r and radius a (paper sec. 7.1.1):
/// Oseen: 1 - (3a/4r)(I + z z^T/r^2);
/// RPY, r >= 2a: 1 - (3a/4r)[(1 + 2a^2/3r^2) I + (1 - 2a^2/r^2) z z^T/r^2];
/// RPY, r < 2a: 1 - (3/8)[(8/3 - 3r/4a) I + (r/4a) z z^T/r^2].
pub fn pair_tensor(model: PairModel, r: f64, a: f64) -> (f64, f64) {
    match model {
        PairModel::Oseen => (1.0 - 1.5 * a / r, 1.0 - 0.75 * a / r),
        PairModel::RotnePragerYamakawa if r >= 2.0 * a => {
            let q = a * a / (r * r);
            (
                1.0 - 0.75 * a / r * (2.0 - 4.0 / 3.0 * q),
                1.0 - 0.75 * a / r * (1.0 + 2.0 / 3.0 * q),
            )
        }
        PairModel::RotnePragerYamakawa => (3.0 * r / (16.0 * a), 9.0 * r / (32.0 * a)),
    }
}

/// The unit of [`pair_tensor`]: 2/(6 pi mu a) [nm ns^-1 per amu nm ns^-2].
pub fn pair_tensor_unit(viscosity: f64, a: f64) -> f64 {
    2.0 / (6.0 * PI * viscosity * a)
}

/// The FENE-P dumbbell (Bird, Armstrong, Hassager, Dynamics of Polymeric Liquids vol. 2)
/// in steady shear v1 = rate x3: number density n, k_B T, relaxation time lambda and
/// b = H Q0^2 / k_B T. With the conformation a = <QQ> H/k_B T and Z = 1/(1 - tr a / b), the
/// steady moment equations give a33 = a22 = 1/Z, a13 = Wi/Z^2, a11 = 1/Z + 2 Wi^2/Z^3
/// (Wi = lambda rate), so u = 1/Z solves (b + 3) u + 2 Wi^2 u^3 = b, and
/// eta_p = n k_B T lambda u, Psi_1 = 2 n k_B T lambda^2 u^2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeneP {
    pub n_kt: f64,
    pub lambda: f64,
    pub b: f64,
}

impl FeneP {
    /// The root u in (0, b/(b+3)] of (b + 3) u + 2 Wi^2 u^3 = b (the left side is increasing,
    /// so the root is unique; Newton from the upper bound converges monotonically).
    pub fn u(&self, rate: f64) -> f64 {
        let wi2 = (self.lambda * rate).powi(2);
        let b = self.b;
        let mut u = b / (b + 3.0);
        for _ in 0..100 {
            let g = (b + 3.0) * u + 2.0 * wi2 * u * u * u - b;
            let step = g / ((b + 3.0) + 6.0 * wi2 * u * u);
            u -= step;
            if step.abs() <= 1e-15 * u {
                break;
            }
        }
        u
    }
    pub fn eta_p(&self, rate: f64) -> f64 {
        self.n_kt * self.lambda * self.u(rate)
    }
    pub fn psi_1(&self, rate: f64) -> f64 {
        2.0 * self.n_kt * (self.lambda * self.u(rate)).powi(2)
    }

    /// The lambda for which eta_p(rate) = eta (eta_p rises with lambda at fixed rate:
    /// lambda u is increasing in lambda), by bisection on a log scale; None when eta <= 0.
    pub fn fit_lambda(n_kt: f64, b: f64, rate: f64, eta: f64) -> Option<FeneP> {
        if !(eta > 0.0 && n_kt > 0.0 && b > 0.0 && rate > 0.0) {
            return None;
        }
        let model = |lambda: f64| FeneP { n_kt, lambda, b };
        // eta_p < n kT lambda, so lambda > eta/(n kT); and eta_p -> large as lambda grows
        let (mut lo, mut hi) = (eta / n_kt, eta / n_kt);
        while model(hi).eta_p(rate) < eta {
            hi *= 2.0;
            if hi > 1e300 {
                return None; // eta above the model's reach at this rate
            }
        }
        for _ in 0..200 {
            let mid = (lo * hi).sqrt();
            if model(mid).eta_p(rate) < eta {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(model((lo * hi).sqrt()))
    }
}

/// (G', G'') of one relaxation time: G w^2 tau^2/(1 + w^2 tau^2), G w tau/(1 + w^2 tau^2).
pub fn maxwell_moduli(g: f64, tau: f64, omega: f64) -> (f64, f64) {
    let x = omega * tau;
    let d = 1.0 + x * x;
    (g * x * x / d, g * x / d)
}

/// Hasimoto's coefficient of a/L for a simple cubic lattice of spheres.
pub const HASIMOTO_C1: f64 = 2.837297;
/// Hasimoto's coefficient of (a/L)^3.
pub const HASIMOTO_C3: f64 = 4.19;

/// Hasimoto's periodic correction of the self mobility of a sphere of radius a in a cubic
/// box of side L = N dx: 6 pi mu dx mu_self as a function of a/dx and N,
/// (1 - C1 a/L + C3 (a/L)^3) / (a/dx).
pub fn hasimoto(a_over_dx: f64, n: usize) -> f64 {
    let x = a_over_dx / n as f64;
    (1.0 - HASIMOTO_C1 * x + HASIMOTO_C3 * x * x * x) / a_over_dx
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The RPY tensor is continuous at r = 2a and tends to Oseen far away; Oseen and RPY
    /// are 1 - (3/2)(a/r) and 1 - (3/4)(a/r) to leading order.
    #[test]
    fn pair_tensors_join_and_agree_far_away() {
        let a = 1.3;
        let below = pair_tensor(PairModel::RotnePragerYamakawa, 2.0 * a * (1.0 - 1e-12), a);
        let above = pair_tensor(PairModel::RotnePragerYamakawa, 2.0 * a, a);
        assert!((below.0 - above.0).abs() < 1e-10 && (below.1 - above.1).abs() < 1e-10);
        let r = 1e4 * a;
        let (o, p) = (
            pair_tensor(PairModel::Oseen, r, a),
            pair_tensor(PairModel::RotnePragerYamakawa, r, a),
        );
        assert!((o.0 - p.0).abs() < 1e-8 && (o.1 - p.1).abs() < 1e-8);
        // touching at r = 0: no relative motion
        assert_eq!(
            pair_tensor(PairModel::RotnePragerYamakawa, 0.0, a),
            (0.0, 0.0)
        );
    }

    /// u solves its cubic; Wi -> 0 gives eta_p = n kT lambda b/(b+3); at high Wi
    /// eta_p ~ Wi^(-2/3); the fit of lambda inverts eta_p.
    #[test]
    fn fene_p_steady_shear() {
        let m = FeneP {
            n_kt: 2.0,
            lambda: 10.0,
            b: 50.0,
        };
        for rate in [1e-4, 0.1, 3.0, 100.0] {
            let u = m.u(rate);
            let wi = m.lambda * rate;
            assert!(((m.b + 3.0) * u + 2.0 * wi * wi * u * u * u - m.b).abs() < 1e-12 * m.b);
        }
        let low = m.eta_p(1e-9);
        assert!((low / (2.0 * 10.0 * 50.0 / 53.0) - 1.0).abs() < 1e-12);
        // slope of log eta_p against log rate between Wi = 1e4 and 1e5: -2/3
        let slope = (m.eta_p(1e4).ln() - m.eta_p(1e3).ln()) / 10f64.ln();
        assert!((slope + 2.0 / 3.0).abs() < 1e-3, "{slope}");
        let fit = FeneP::fit_lambda(2.0, 50.0, 0.3, m.eta_p(0.3)).unwrap();
        assert!((fit.lambda / 10.0 - 1.0).abs() < 1e-10);
    }

    #[test]
    fn maxwell_moduli_cross_at_one_over_tau() {
        let (gp, gpp) = maxwell_moduli(3.0, 2.0, 0.5);
        assert!((gp - gpp).abs() < 1e-15 && (gp - 1.5).abs() < 1e-15);
    }
}
