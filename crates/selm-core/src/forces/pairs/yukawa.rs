//! Yukawa (screened Coulomb, Debye-Hueckel): phi = A exp(-r / lambda_D) / r, cut at r_c and
//! shifted so that phi(r_c) = 0. For charges Z_i e in an electrolyte of Bjerrum length l_B,
//! A = k_B T l_B Z_i Z_j (times the DLVO size factor for finite colloids).

use super::PairPotential;

/// phi = A exp(-r / lambda) / r - (the same at r_c), r < r_c.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Yukawa {
    /// A [amu nm^3 ns^-2] (an energy times a length; negative: attraction).
    pub strength: f64,
    /// lambda_D [nm].
    pub debye_length: f64,
    /// r_c [nm].
    pub cutoff: f64,
}

impl Yukawa {
    fn bare(&self, r: f64) -> f64 {
        self.strength * (-r / self.debye_length).exp() / r
    }
}

impl PairPotential for Yukawa {
    fn cutoff(&self) -> f64 {
        self.cutoff
    }
    #[inline]
    fn eval(&self, r2: f64) -> (f64, f64) {
        let r = r2.sqrt();
        let e = self.bare(r);
        // dphi/dr = -phi (1/r + 1/lambda)
        let d = -e * (1.0 / r + 1.0 / self.debye_length);
        (e - self.bare(self.cutoff), d / r)
    }
}
