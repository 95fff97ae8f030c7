//! Lennard-Jones, cut at r_c and shifted so that phi(r_c) = 0 (continuous energy; the force
//! jumps by phi'(r_c), small for the usual r_c = 2.5 sigma).

use super::PairPotential;
use super::spec::{arithmetic, pair_table, Mixing, PairParams};
use crate::error::{positive_keys, KeyError};

/// phi = 4 eps [(sigma/r)^12 - (sigma/r)^6] - phi_LJ(r_c) for r < r_c.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct LennardJones {
    /// eps [amu nm^2 ns^-2].
    pub epsilon: f64,
    /// sigma [nm].
    pub sigma: f64,
    /// r_c [nm].
    pub cutoff: f64,
}

impl LennardJones {
    fn bare(&self, r2: f64) -> (f64, f64) {
        let s2 = self.sigma * self.sigma / r2;
        let s6 = s2 * s2 * s2;
        (
            4.0 * self.epsilon * (s6 * s6 - s6),
            -24.0 * self.epsilon * (2.0 * s6 * s6 - s6) / r2,
        )
    }
}

impl PairPotential for LennardJones {
    fn cutoff(&self) -> f64 {
        self.cutoff
    }
    #[inline]
    fn eval(&self, r2: f64) -> (f64, f64) {
        let (e, f) = self.bare(r2);
        (e - self.bare(self.cutoff * self.cutoff).0, f)
    }
}

impl PairParams for LennardJones {
    const EXAMPLE: (Self, f64) = (LennardJones { epsilon: 2.0, sigma: 1.5, cutoff: 3.75 }, 1.4);

    fn check(&self, path: &str) -> Result<(), KeyError> {
        positive_keys(
            path,
            &[
                ("epsilon", self.epsilon, "give the energy eps [amu nm^2/ns^2]"),
                ("sigma", self.sigma, "give sigma [nm]"),
                ("cutoff", self.cutoff, "give r_c [nm] (2.5 sigma is usual)"),
            ],
        )
    }
    fn mix(a: &Self, b: &Self, rule: Mixing, _: &str) -> Result<Self, KeyError> {
        Ok(LennardJones {
            epsilon: (a.epsilon * b.epsilon).sqrt(),
            sigma: arithmetic(a.sigma, b.sigma, rule),
            cutoff: arithmetic(a.cutoff, b.cutoff, rule),
        })
    }
}

pair_table! {
    /// `type = "lennard_jones"`: eps, sigma, cutoff (cut and shifted).
    LennardJonesPairs => LennardJones { epsilon, sigma, cutoff }
}
