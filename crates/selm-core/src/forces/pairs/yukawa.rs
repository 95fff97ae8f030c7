//! Yukawa (screened Coulomb, Debye-Hueckel): phi = A exp(-r / lambda_D) / r, cut at r_c and
//! shifted so that phi(r_c) = 0. For charges Z_i e in an electrolyte of Bjerrum length l_B,
//! A = k_B T l_B Z_i Z_j (times the DLVO size factor for finite colloids).

use super::PairPotential;
use super::spec::{pair_table, Mixing, PairParams};
use crate::error::{err, positive_keys, KeyError};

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

impl PairParams for Yukawa {
    const EXAMPLE: (Self, f64) = (Yukawa { strength: 10.0, debye_length: 1.0, cutoff: 4.0 }, 0.8);

    fn check(&self, path: &str) -> Result<(), KeyError> {
        let a = self.strength;
        if !(a.is_finite() && a != 0.0) {
            return err(
                format!("{path}.strength"),
                format!(
                    "{a} is not allowed: give A = k_B T l_B Z_i Z_j [amu nm^3/ns^2], finite and \
                     not 0 (negative: attraction)"
                ),
            );
        }
        positive_keys(
            path,
            &[
                ("debye_length", self.debye_length, "give lambda_D [nm]"),
                ("cutoff", self.cutoff, "give r_c [nm] (a few lambda_D)"),
            ],
        )
    }
    fn mix(_: &Self, _: &Self, _: Mixing, path: &str) -> Result<Self, KeyError> {
        // A_ij = k_B T l_B Z_i Z_j carries the signs of the charges, which A_ii = c Z_i^2 lost
        err(
            path,
            "yukawa strengths are not mixed (A_ii = k_B T l_B Z_i^2 has lost the sign of the \
             charge): give the unlike pair in between.\"A:B\"",
        )
    }
}

pair_table! {
    /// `type = "yukawa"`: strength, debye_length, cutoff (cut and shifted; not mixed).
    YukawaPairs => Yukawa { strength, debye_length, cutoff }
}
