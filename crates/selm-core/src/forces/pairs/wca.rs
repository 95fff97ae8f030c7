//! Weeks-Chandler-Andersen: the Lennard-Jones potential cut at its minimum r_c = 2^(1/6)
//! sigma and shifted up by epsilon, purely repulsive; phi and its force are continuous at
//! r_c (the force is zero there). The excluded volume of Kremer-Grest chains.

use super::PairPotential;
use super::spec::{arithmetic, pair_table, Mixing, PairParams};
use crate::error::{positive_keys, KeyError};

/// phi = 4 eps [(sigma/r)^12 - (sigma/r)^6] + eps for r < 2^(1/6) sigma.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Wca {
    /// eps [amu nm^2 ns^-2].
    pub epsilon: f64,
    /// sigma [nm].
    pub sigma: f64,
}

impl PairPotential for Wca {
    fn cutoff(&self) -> f64 {
        2f64.powf(1.0 / 6.0) * self.sigma
    }
    #[inline]
    fn eval(&self, r2: f64) -> (f64, f64) {
        let s2 = self.sigma * self.sigma / r2;
        let s6 = s2 * s2 * s2;
        let e = 4.0 * self.epsilon * (s6 * s6 - s6) + self.epsilon;
        // dphi/dr = -(24 eps / r) (2 s^12 - s^6)
        (e, -24.0 * self.epsilon * (2.0 * s6 * s6 - s6) / r2)
    }
}

impl PairParams for Wca {
    const EXAMPLE: (Self, f64) = (Wca { epsilon: 2.0, sigma: 2.0 }, 1.8);

    fn check(&self, path: &str) -> Result<(), KeyError> {
        positive_keys(
            path,
            &[
                ("epsilon", self.epsilon, "give the energy eps [amu nm^2/ns^2]"),
                ("sigma", self.sigma, "give the diameter sigma [nm]"),
            ],
        )
    }
    fn mix(a: &Self, b: &Self, rule: Mixing, _: &str) -> Result<Self, KeyError> {
        Ok(Wca {
            epsilon: (a.epsilon * b.epsilon).sqrt(),
            sigma: arithmetic(a.sigma, b.sigma, rule),
        })
    }
}

pair_table! {
    /// `type = "wca"`: eps, sigma.
    WcaPairs => Wca { epsilon, sigma }
}
