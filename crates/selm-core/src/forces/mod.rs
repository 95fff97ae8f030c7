//! Forces on the Lagrangian degrees of freedom (paper sec. 8, eqs. 8.8, 8.11-8.12,
//! 8.17-8.20). Every term implements [`Force`] and *accumulates* into the force buffer (it
//! never overwrites), returning its energy; the integrator zeroes the buffer once per step
//! and owns the order of the terms.
//!
//! Internal terms are sets of index tuples (pairs, triples) with a potential each; they
//! expose each tuple's member positions (unwrapped consistently within the tuple by the
//! minimum image in the sheared frame, PHYSICS-NOTES sec. 6) and member forces through
//! [`Force::for_each_tuple`], from which the stress estimator of eq. 8.6 is built
//! ([`Force::virial`]). Topology can change: a breakable bond leaves its term when stretched
//! past its limit ([`Force::break_tuples`]), and terms that depend on it (the bond angles of
//! the gel) drop their tuples with it ([`Force::on_broken`]).

mod bonds;
mod external;
pub mod pairs;
mod triples;

pub use bonds::{BondPotential, Bonds, Fene, GaussianWell, Harmonic};
pub use external::ConstantForce;
pub use pairs::potentials::*;
pub use pairs::{PairPotential, PairTable, Pairs};
pub use triples::{CosineAngle, TangentBending, TriplePotential, Triples};

pub use crate::error::ForceError;
use crate::geom::{Cell, Vec3};

/// Called with (member indices, member positions unwrapped within the tuple, member forces)
/// for each tuple of a term.
pub type TupleVisitor<'a> = &'a mut dyn FnMut(&[usize], &[Vec3], &[Vec3]);

/// A 3x3 tensor, row index first.
pub type Mat3 = [[f64; 3]; 3];

/// A tuple that left its term because it broke.
#[derive(Debug, Clone, PartialEq)]
pub struct BrokenTuple {
    /// Name of the term it belonged to.
    pub term: String,
    /// Its index in the term.
    pub tuple: usize,
    /// Its particles.
    pub particles: Vec<usize>,
    /// Its length when it broke [nm].
    pub length: f64,
}

/// One term of the potential energy (or an external force).
pub trait Force: Send + Sync {
    /// Name used in outputs ("fene", "harmonic", "external", or the name a case gives).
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
    /// Calls `visit(members, positions, forces)` for every active tuple: the member
    /// indices, their positions unwrapped within the tuple (the first member's wrapped
    /// position plus minimum-image separations) and the force on each member. Terms that
    /// are not sums over tuples of internal forces (external forces) visit nothing.
    fn for_each_tuple(
        &self,
        _positions: &[Vec3],
        _cell: &Cell,
        _visit: TupleVisitor<'_>,
    ) -> Result<(), ForceError> {
        Ok(())
    }
    /// Whether this term is a sum of internal tuple forces (and so has a virial).
    fn has_virial(&self) -> bool {
        false
    }
    /// The virial W = -sum over tuples sum_j f_j (x) x_j of eq. 8.6 in its periodic
    /// form (PHYSICS-NOTES sec. 7): W[l][z] with l the force component and z the position
    /// component; the stress is W / V. Translation invariant because each tuple's forces
    /// sum to zero.
    fn virial(&self, positions: &[Vec3], cell: &Cell) -> Result<Mat3, ForceError> {
        let mut w = [[0.0; 3]; 3];
        self.for_each_tuple(positions, cell, &mut |_, x, f| {
            for (xj, fj) in x.iter().zip(f) {
                for l in 0..3 {
                    for z in 0..3 {
                        w[l][z] -= fj[l] * (xj[z] - x[0][z]);
                    }
                }
            }
        })?;
        Ok(w)
    }
    /// Removes the tuples that break at these positions, reporting each one.
    fn break_tuples(&mut self, _positions: &[Vec3], _cell: &Cell, _out: &mut Vec<BrokenTuple>) {}
    /// Another term lost a tuple: terms that depend on it drop their tuples with it.
    fn on_broken(&mut self, _broken: &BrokenTuple) {}
    /// Whether its tuples are bonded topology (a list fixed at the start, which may only
    /// lose tuples), as opposed to neighbours found by distance (non-bonded pairs): the
    /// outputs draw and list the former only.
    fn bonded(&self) -> bool {
        true
    }
    /// Whether it can lose tuples during a run (breakable bonds, triples on them): the
    /// outputs then record its tuples frame by frame.
    fn may_break(&self) -> bool {
        false
    }
    /// Number of active tuples (0 for terms without tuples).
    fn active_tuples(&self) -> usize {
        0
    }
    /// The bond closest to its maximum extension, for terms that have one (FENE): its
    /// length over r0, its index and particles.
    fn max_extension_ratio(
        &self,
        _positions: &[Vec3],
        _cell: &Cell,
    ) -> Option<(f64, usize, [usize; 2])> {
        None
    }
    /// Which tuples are still active (the topology a checkpoint keeps); empty for terms
    /// whose topology cannot change.
    fn active_flags(&self) -> Vec<bool> {
        Vec::new()
    }
    /// Restores the flags of [`Force::active_flags`]; false if they do not fit this term.
    fn set_active_flags(&mut self, flags: &[bool]) -> bool {
        flags.is_empty()
    }
}

/// Which tuples of a term are still present: all at the start, fewer as bonds break (and
/// angles go with them). Shared by the tuple terms; a checkpoint keeps the flags.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Active(Vec<bool>);

impl Active {
    pub(crate) fn all(n: usize) -> Self {
        Active(vec![true; n])
    }
    #[inline]
    pub(crate) fn is(&self, t: usize) -> bool {
        self.0[t]
    }
    pub(crate) fn remove(&mut self, t: usize) {
        self.0[t] = false;
    }
    pub(crate) fn count(&self) -> usize {
        self.0.iter().filter(|a| **a).count()
    }
    pub(crate) fn flags(&self) -> Vec<bool> {
        self.0.clone()
    }
    /// False (and nothing changed) if the flags are for another number of tuples.
    pub(crate) fn set(&mut self, flags: &[bool]) -> bool {
        if flags.len() != self.0.len() {
            return false;
        }
        self.0.copy_from_slice(flags);
        true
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
    /// Sum over the bonds of r r^T [nm^2] (the extension moments <z z^T> of dimers, fig. 8.2,
    /// are this over the count).
    pub extension_sum: Mat3,
}

/// Forces equal minus the central-difference gradient of the energy, and each term's forces
/// sum to zero: the check every term's tests run (positions perturbed one coordinate at a
/// time by +-h; the tolerance is relative to the force scale, h^2 truncation and round-off
/// e/h both far below it for the smooth potentials here).
#[cfg(test)]
pub(crate) fn check_gradient(term: &dyn Force, pos: &[Vec3], cell: &Cell, h: f64, rtol: f64) {
    let m = pos.len();
    let mut f = vec![[0.0; 3]; m];
    term.accumulate(pos, cell, &mut f).unwrap();
    let scale = f
        .iter()
        .flat_map(|v| v.iter())
        .fold(0.0f64, |a, b| a.max(b.abs()))
        .max(1e-12);
    for p in 0..m {
        for k in 0..3 {
            let mut a = pos.to_vec();
            let mut b = pos.to_vec();
            a[p][k] += h;
            b[p][k] -= h;
            let mut sink = vec![[0.0; 3]; m];
            let ea = term.accumulate(&a, cell, &mut sink).unwrap();
            let eb = term.accumulate(&b, cell, &mut sink).unwrap();
            let fd = -(ea - eb) / (2.0 * h);
            assert!(
                (fd - f[p][k]).abs() < rtol * scale,
                "{}: particle {p} component {k}: -dE/dx {fd} vs force {}",
                term.name(),
                f[p][k]
            );
        }
    }
    for k in 0..3 {
        let sum: f64 = f.iter().map(|v| v[k]).sum();
        assert!(sum.abs() < 1e-10 * scale * m as f64, "net force {sum}");
    }
}
