//! A validated description bound into a running simulation: [`SimulationParams`] plus
//! particles and force terms become a [`Simulation`] that owns the mesh buffers, FFT plans and
//! random streams. One step of the Euler-Maruyama scheme of Regime II (PHYSICS-NOTES sec. 4):
//!
//!   X(t+dt) = X + dt (H F + u_inf(X)) + sqrt(2 k_B T dt) R xi,
//!
//! 1. forces (evaluated at the end of the previous step, or at binding): zero the buffer,
//!    every term accumulates (a FENE bond at or past r0 stops the run there);
//! 2. hydrodynamics: spread, FFT, fused solve + noise, inverse FFT, interpolate
//!    ([`QuasiSteady::solve`]);
//! 3. update: add displacements and u_inf dt, wrap into the cell, check for non-finite values.
//!
//! The step loop allocates nothing. Time is `step * dt`, never an accumulated sum.

use crate::forces::{BondStats, Force, ForceError};
use crate::geom::{add, is_finite, norm2, Cell, Vec3};
use crate::hydro::QuasiSteady;
use crate::mesh::Grid;
use crate::noise::Streams;
use crate::stokes::NoiseDraw;
use crate::timers::{Stage, StageTimers};
use crate::units::BOLTZMANN;

/// Solvent properties.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FluidParams {
    /// Dynamic viscosity mu [amu nm^-1 ns^-1].
    pub viscosity: f64,
    /// Mass density rho [amu nm^-3] (enters Regime I only; validated and recorded).
    pub density: f64,
    /// Temperature T [K].
    pub temperature: f64,
    /// Thermal fluctuations on (k_B T > 0 drives the noise).
    pub fluctuations: bool,
}

impl FluidParams {
    pub fn kt(&self) -> f64 {
        BOLTZMANN * self.temperature
    }
}

/// Everything a run needs besides particles and forces.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimulationParams {
    pub grid: Grid,
    pub fluid: FluidParams,
    /// Time step [ns].
    pub dt: f64,
    /// Seed of all random streams.
    pub seed: u64,
    /// Strain of the frame (fixed in this version: shear protocols come later) [1].
    pub strain: f64,
}

/// Why parameters were refused or a run stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    #[error("{field} = {value}: {reason}")]
    Param {
        field: &'static str,
        value: String,
        reason: String,
    },
    #[error("step {step} (t = {time} ns): {source}")]
    Force {
        step: u64,
        time: f64,
        #[source]
        source: ForceError,
    },
    #[error(
        "step {step} (t = {time} ns): particle {particle} has a non-finite {what} {value:?}; \
         the run is unstable (reduce dt, or check forces and parameters)"
    )]
    NonFinite {
        step: u64,
        time: f64,
        particle: usize,
        what: &'static str,
        value: Vec3,
    },
}

impl SimulationParams {
    /// Checks the physical ranges (the case layer reports the same with key paths).
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |field, value: String, reason: &str| {
            Err(SimError::Param {
                field,
                value,
                reason: reason.to_string(),
            })
        };
        for (a, &n) in self.grid.n.iter().enumerate() {
            if n < 4 {
                return bad(
                    ["mesh.cells[0]", "mesh.cells[1]", "mesh.cells[2]"][a],
                    n.to_string(),
                    "the 4-point kernel needs at least 4 nodes per axis",
                );
            }
        }
        let positive = [
            ("mesh.spacing", self.grid.dx),
            ("fluid.viscosity", self.fluid.viscosity),
            ("fluid.density", self.fluid.density),
            ("fluid.temperature", self.fluid.temperature),
            ("integrator.dt", self.dt),
        ];
        for (f, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(f, v.to_string(), "must be a finite number > 0");
            }
        }
        if !(self.strain.is_finite() && self.strain.abs() <= 0.5) {
            return bad("strain", self.strain.to_string(), "must lie in [-1/2, 1/2]");
        }
        Ok(())
    }
}

/// Observables of the current state (cheap: O(M)).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Observables {
    pub step: u64,
    pub time: f64,
    pub strain: f64,
    pub shear_rate: f64,
    /// Potential energy of all terms [amu nm^2 ns^-2].
    pub potential_energy: f64,
    /// Potential energy over k_B T per particle.
    pub energy_per_particle_kt: f64,
    /// Bond statistics over all bond terms.
    pub bonds: BondStats,
    /// Mean over particles of |X(t) - X(0)|^2 (unwrapped) [nm^2].
    pub msd: f64,
}

/// The bound state of a run.
pub struct Simulation {
    params: SimulationParams,
    cell: Cell,
    solver: QuasiSteady,
    streams: Streams,
    positions: Vec<Vec3>,
    displacement: Vec<Vec3>,
    forces: Vec<Vec3>,
    delta: Vec<Vec3>,
    terms: Vec<Box<dyn Force>>,
    step: u64,
    energy: f64,
    timers: StageTimers,
}

impl Simulation {
    /// Binds parameters, initial positions and force terms. Positions are wrapped into the
    /// cell; the initial forces are evaluated (so an overstretched FENE bond is refused here).
    pub fn new(
        params: SimulationParams,
        positions: Vec<Vec3>,
        terms: Vec<Box<dyn Force>>,
    ) -> Result<Self, SimError> {
        params.validate()?;
        let cell = Cell::new(params.grid.lengths(), params.strain);
        for (i, p) in positions.iter().enumerate() {
            if !is_finite(*p) {
                return Err(SimError::NonFinite {
                    step: 0,
                    time: 0.0,
                    particle: i,
                    what: "initial position",
                    value: *p,
                });
            }
        }
        let positions: Vec<Vec3> = positions.iter().map(|p| cell.wrap(*p)).collect();
        let m = positions.len();
        let mut sim = Simulation {
            params,
            cell,
            solver: QuasiSteady::new(params.grid, params.fluid.viscosity),
            streams: Streams::new(params.seed),
            positions,
            displacement: vec![[0.0; 3]; m],
            forces: vec![[0.0; 3]; m],
            delta: vec![[0.0; 3]; m],
            terms,
            step: 0,
            energy: 0.0,
            timers: StageTimers::default(),
        };
        sim.compute_forces()?;
        Ok(sim)
    }

    pub fn params(&self) -> &SimulationParams {
        &self.params
    }
    pub fn cell(&self) -> &Cell {
        &self.cell
    }
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }
    /// Forces at the current positions.
    pub fn forces(&self) -> &[Vec3] {
        &self.forces
    }
    /// Accumulated physical displacement of each particle since the start.
    pub fn displacements(&self) -> &[Vec3] {
        &self.displacement
    }
    pub fn terms(&self) -> &[Box<dyn Force>] {
        &self.terms
    }
    pub fn step_count(&self) -> u64 {
        self.step
    }
    pub fn time(&self) -> f64 {
        self.step as f64 * self.params.dt
    }
    pub fn timers(&self) -> &StageTimers {
        &self.timers
    }
    pub fn reset_timers(&mut self) {
        self.timers.reset();
    }
    /// The mesh velocity (displacement) field of the last step.
    pub fn mesh_field(&self) -> &[Vec<f64>; 3] {
        self.solver.field()
    }

    fn compute_forces(&mut self) -> Result<(), SimError> {
        let (step, time) = (self.step, self.time());
        let Simulation {
            forces,
            terms,
            positions,
            cell,
            timers,
            energy,
            ..
        } = self;
        timers.time(Stage::Forces, || {
            forces.iter_mut().for_each(|f| *f = [0.0; 3]);
            *energy = 0.0;
            for t in terms.iter() {
                *energy += t
                    .accumulate(positions, cell, forces)
                    .map_err(|source| SimError::Force { step, time, source })?;
            }
            Ok(())
        })
    }

    /// Advances one Euler-Maruyama step.
    pub fn step(&mut self) -> Result<(), SimError> {
        let p = self.params;
        let kt = p.fluid.kt();
        let noise = (p.fluid.fluctuations && kt > 0.0).then(|| NoiseDraw {
            streams: self.streams,
            step: self.step,
            amplitude: (2.0 * kt * p.dt / (p.grid.cell_volume() * p.grid.len() as f64)).sqrt(),
        });
        let forced = !self.terms.is_empty();
        let forces = forced.then_some(&self.forces[..]);
        self.solver.solve(
            &self.positions,
            &self.cell,
            forces,
            p.dt,
            noise,
            &mut self.delta,
            &mut self.timers,
        );
        let (step, time) = (self.step, self.time());
        let Simulation {
            positions,
            displacement,
            delta,
            cell,
            timers,
            ..
        } = self;
        timers.time(Stage::Update, || {
            // u_inf = gamma_dot x3 e1 is zero while the frame is not sheared in time.
            for (i, ((x, d), acc)) in positions
                .iter_mut()
                .zip(delta.iter())
                .zip(displacement.iter_mut())
                .enumerate()
            {
                if !is_finite(*d) {
                    return Err(SimError::NonFinite {
                        step,
                        time,
                        particle: i,
                        what: "displacement",
                        value: *d,
                    });
                }
                *x = cell.wrap(add(*x, *d));
                *acc = add(*acc, *d);
            }
            Ok(())
        })?;
        self.step += 1;
        // Forces always belong to the current positions: a bond driven past r0 by this
        // step is reported with this step's number.
        self.compute_forces()
    }

    /// Observables of the current state.
    pub fn observables(&self) -> Observables {
        let mut bonds = BondStats::default();
        let mut weighted = 0.0;
        for t in &self.terms {
            if let Some(b) = t.bond_stats(&self.positions, &self.cell) {
                weighted += b.mean_length_sq * b.count as f64;
                bonds.count += b.count;
                bonds.max_ratio = bonds.max_ratio.max(b.max_ratio);
            }
        }
        if bonds.count > 0 {
            bonds.mean_length_sq = weighted / bonds.count as f64;
        }
        let m = self.positions.len().max(1) as f64;
        let msd = self.displacement.iter().map(|d| norm2(*d)).sum::<f64>() / m;
        Observables {
            step: self.step,
            time: self.time(),
            strain: self.cell.strain,
            shear_rate: 0.0,
            potential_energy: self.energy,
            energy_per_particle_kt: self.energy / (self.params.fluid.kt() * m),
            bonds,
            msd,
        }
    }
}
