//! A soft repulsion: a harmonic penalty on the overlap of two spheres of diameter d,
//! continuous with its force at r = d. Finite at r = 0, so it can start from overlapping
//! configurations (a "push-off" before WCA).

use super::PairPotential;
use super::spec::{arithmetic, pair_table, Mixing, PairParams};
use crate::error::{positive_keys, KeyError};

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

impl PairParams for SoftRepulsion {
    const EXAMPLE: (Self, f64) = (SoftRepulsion { stiffness: 5.0, diameter: 3.0 }, 0.5);

    fn check(&self, path: &str) -> Result<(), KeyError> {
        positive_keys(
            path,
            &[
                ("stiffness", self.stiffness, "give K [amu/ns^2]"),
                ("diameter", self.diameter, "give the diameter d [nm]"),
            ],
        )
    }
    fn mix(a: &Self, b: &Self, rule: Mixing, _: &str) -> Result<Self, KeyError> {
        Ok(SoftRepulsion {
            stiffness: (a.stiffness * b.stiffness).sqrt(),
            diameter: arithmetic(a.diameter, b.diameter, rule),
        })
    }
}

pair_table! {
    /// `type = "soft"`: stiffness, diameter.
    SoftPairs => SoftRepulsion { stiffness, diameter }
}
