//! A soft repulsion: a harmonic penalty on the overlap of two spheres of diameter d,
//! continuous with its force at r = d. Finite at r = 0, so it can start from overlapping
//! configurations (a "push-off" before WCA).

use super::PairPotential;

/// phi = K/2 (d - r)^2 for r < d.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct SoftRepulsion {
    /// K [amu ns^-2].
    pub stiffness: f64,
    /// d [nm].
    pub diameter: f64,
}

impl PairPotential for SoftRepulsion {
    fn cutoff(&self) -> f64 {
        self.diameter
    }
    #[inline]
    fn eval(&self, r2: f64) -> (f64, f64) {
        let r = r2.sqrt();
        let overlap = self.diameter - r;
        let e = 0.5 * self.stiffness * overlap * overlap;
        if r == 0.0 {
            // no direction to push along
            return (e, 0.0);
        }
        (e, -self.stiffness * overlap / r)
    }
}
