//! What a running simulation reports: the observables of a state, the state a checkpoint
//! keeps, and the record of topology changes.

use crate::forces::{BondStats, BrokenTuple, Mat3};
use crate::geom::Vec3;

/// Observables of the current state (cheap: O(M)).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Observables {
    pub step: u64,
    pub time: f64,
    /// Total strain s(t) of the protocol.
    pub strain: f64,
    /// Strain of the frame after remaps, s - c k, in [-c/2, c/2].
    pub frame_strain: f64,
    /// gamma_dot(t) [ns^-1].
    pub shear_rate: f64,
    /// Remaps performed so far.
    pub remaps: u64,
    /// Potential energy of all terms [amu nm^2 ns^-2].
    pub potential_energy: f64,
    /// Potential energy over k_B T per particle.
    pub energy_per_particle_kt: f64,
    /// Bond statistics over all bond terms.
    pub bonds: BondStats,
    /// Mean over particles of |X(t) - X(0)|^2, X unwrapped (under shear this includes the
    /// advection by u_inf) [nm^2].
    pub msd: f64,
    /// Mean over all active pair bonds of r r^T [nm^2] (the dimers' <z z^T>, fig. 8.2).
    pub extension: Mat3,
    /// Tuples broken so far.
    pub broken: u64,
    /// Kinetic energy of the fluid (Regime I; 0 in Regime II) [amu nm^2 ns^-2].
    pub fluid_kinetic_energy: f64,
}

impl Observables {
    /// The first observable that is not finite: (name, value, the inputs that set its
    /// scale). A run stops on it rather than write it.
    pub fn first_non_finite(&self) -> Option<(&'static str, f64, &'static str)> {
        const SHEAR: &str = "the [shear] table (rate, amplitude, omega)";
        const BONDS: &str = "the stiffnesses and lengths of [bonds] and [angles], or \
                             particles placed on top of each other";
        let e = &self.extension;
        [
            ("strain", self.strain, SHEAR),
            ("frame_strain", self.frame_strain, SHEAR),
            ("shear_rate", self.shear_rate, SHEAR),
            ("potential_energy", self.potential_energy, BONDS),
            (
                "energy_per_particle_kT",
                self.energy_per_particle_kt,
                "fluid.temperature against the bond energies",
            ),
            ("mean_bond_length_sq", self.bonds.mean_length_sq, BONDS),
            ("max_bond_ratio", self.bonds.max_ratio, BONDS),
            (
                "msd",
                self.msd,
                "integrator.dt and the forces (the particles ran away)",
            ),
            ("extension_xx", e[0][0], BONDS),
            ("extension_yy", e[1][1], BONDS),
            ("extension_zz", e[2][2], BONDS),
            ("extension_xz", e[0][2], BONDS),
            (
                "fluid_kinetic_energy",
                self.fluid_kinetic_energy,
                "fluid.density and fluid.temperature (Regime I)",
            ),
        ]
        .into_iter()
        .find(|x| !x.1.is_finite())
    }
}

/// Everything the dynamical state holds besides what the parameters and the initial
/// structure determine: with it a run continues bit for bit (the random streams are
/// counter-based, keyed by the step, so the step number is their position).
#[derive(Clone, Debug, PartialEq)]
pub struct SimState {
    pub step: u64,
    /// Wrapped positions.
    pub positions: Vec<Vec3>,
    /// Unwrapped origin and displacement.
    pub origin: Vec<Vec3>,
    pub displacement: Vec<Vec3>,
    /// Remap state: whole remaps applied, and counted.
    pub images: i64,
    pub remaps: u64,
    /// Active tuples of every term (empty for fixed topologies).
    pub topology: Vec<Vec<bool>>,
    /// Tuples broken so far.
    pub broken: u64,
    /// Regime I: the fluid's velocity state, (re, im) of the three component spectra in
    /// turn; empty in Regime II.
    pub fluid: Vec<f64>,
    /// Stress control (creep): the total strain and the last step's rate.
    pub shear_control: Option<[f64; 2]>,
}

/// A change of topology: a tuple left its term.
#[derive(Clone, Debug, PartialEq)]
pub struct TopologyEvent {
    pub step: u64,
    pub time: f64,
    pub broken: BrokenTuple,
}
