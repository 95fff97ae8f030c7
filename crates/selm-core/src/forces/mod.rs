//! Forces on the Lagrangian degrees of freedom. Every term implements [`Force`] and
//! *accumulates* into the force buffer (it never overwrites), returning its energy; the
//! integrator zeroes the buffer once per step and owns the order of the terms.

mod bonds;
mod external;

pub use bonds::{BondPotential, Bonds, Fene, Harmonic};
pub use external::ConstantForce;

use crate::geom::{Cell, Vec3};

/// A force term could not be evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ForceError {
    #[error(
        "FENE bond {bond} (particles {i} and {j}) has length {length:.6} >= its maximum \
         extension r0 = {r0}: the energy is infinite there. Reduce dt or the force on it, \
         or raise r0"
    )]
    FeneOverstretched {
        bond: usize,
        i: usize,
        j: usize,
        length: f64,
        r0: f64,
    },
}

/// One term of the potential energy (or an external force).
pub trait Force: Send + Sync {
    /// Name used in outputs ("fene", "harmonic", "external", ...).
    fn name(&self) -> &str;
    /// Adds this term's forces into `forces` and returns its energy.
    fn accumulate(
        &self,
        positions: &[Vec3],
        cell: &Cell,
        forces: &mut [Vec3],
    ) -> Result<f64, ForceError>;
    /// Sum of the forces this term exerts (zero for internal forces) [amu nm ns^-2].
    fn net_force(&self) -> Vec3 {
        [0.0; 3]
    }
    /// Bond statistics, if this term is a set of pair bonds.
    fn bond_stats(&self, _positions: &[Vec3], _cell: &Cell) -> Option<BondStats> {
        None
    }
}

/// Summary of a bond set for the thermodynamic output.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BondStats {
    pub count: usize,
    /// Mean of |r|^2 over the bonds [nm^2].
    pub mean_length_sq: f64,
    /// Largest |r| / r_max (FENE) or |r| / rest length.
    pub max_ratio: f64,
}
