//! Lennard-Jones, cut at r_c and shifted so that phi(r_c) = 0 (continuous energy; the force
//! jumps by phi'(r_c), small for the usual r_c = 2.5 sigma).

use super::PairPotential;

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
