//! Stress control ([`crate::shear::Creep`]; RHEOLOGY-NOTES "Stress control without a
//! gain"): the shear rate of each step from the balance of the target stress with the
//! solvent's and the microstructure's, sigma_target = mu gamma_dot + sigma_micro,13(X), and
//! the total strain as the running sum of the steps' rates (under stress control the strain
//! is the state, not a closed form of time).
//!
//! Regime II: the microstructure's stress is configurational (the virial of eq. 8.6 at the
//! step's start), so gamma_dot = (sigma_target - sigma_micro)/mu holds exactly at every step,
//! with no gain to tune (LF_DEM's approach). Regime I: the fluid carries a change of rate
//! across the cell only in its viscous time, so the rate relaxes to the balance with the
//! response time tau: gamma_dot += (1 - e^(-dt/tau)) (gamma_dot* - gamma_dot). Either way
//! |gamma_dot| <= the cap; a capped step is reported by the guards.

use crate::hydro::Regime;
use crate::shear::{Creep, ShearProtocol};
use crate::system::SimulationParams;

#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct StressControl {
    creep: Creep,
    viscosity: f64,
    cap: f64,
    /// The controller's response time; 0: the exact balance (Regime II).
    response: f64,
    /// The total strain and the rate of the last step.
    pub(crate) strain: f64,
    pub(crate) rate: f64,
}

impl StressControl {
    /// The control of a stress-controlled protocol (`None` for the others).
    pub(crate) fn of(p: &SimulationParams) -> Option<Self> {
        let ShearProtocol::Creep(creep) = p.shear else {
            return None;
        };
        let mu = p.fluid.viscosity;
        let response = match p.regime {
            Regime::QuasiSteady => 0.0,
            Regime::TimeDependent { .. } => {
                creep.response_time(p.fluid.density, mu, p.grid.lengths()[2])
            }
        };
        Some(StressControl {
            creep,
            viscosity: mu,
            cap: creep.rate_cap(mu),
            response,
            strain: 0.0,
            rate: 0.0,
        })
    }

    /// The rate of the step of length `dt` from `time` with the microstructure's shear stress
    /// `sigma13` at its start, and whether the cap cut it.
    pub(crate) fn rate_for(&self, time: f64, dt: f64, sigma13: f64) -> (f64, bool) {
        let Some(target) = self.creep.target(time) else {
            return (0.0, false);
        };
        let balance = (target - sigma13) / self.viscosity;
        let wanted = if self.response > 0.0 {
            self.rate + (1.0 - (-dt / self.response).exp()) * (balance - self.rate)
        } else {
            balance
        };
        let rate = wanted.clamp(-self.cap, self.cap);
        (rate, rate != wanted)
    }

    /// Whether the step from `time` needs the microstructure's stress (under a target).
    pub(crate) fn needs_stress(&self, time: f64) -> bool {
        self.creep.target(time).is_some()
    }

    pub(crate) fn cap(&self) -> f64 {
        self.cap
    }
}
