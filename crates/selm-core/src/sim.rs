//! A validated description bound into a running simulation: [`SimulationParams`] plus
//! particles and force terms become a [`Simulation`] that owns the mesh buffers, FFT plans and
//! random streams. One step of the Euler-Maruyama scheme of Regime II (PHYSICS-NOTES sec. 4):
//!
//!   X(t+dt) = X + dt H F + sqrt(2 k_B T dt) R xi + integral of u_inf over the step,
//!
//! 1. forces (evaluated at the end of the previous step, or at binding): zero the buffer,
//!    every term accumulates (a FENE bond at or past r0 stops the run there);
//! 2. hydrodynamics: spread, FFT, fused solve + noise, inverse FFT, interpolate
//!    ([`QuasiSteady::solve`]);
//! 3. update: add the displacements d and the background flow over the step,
//!    (s(t+dt) - s(t)) (x3 + d3/2) e1: the strain increment is exact (closed form), the
//!    height is the trapezoid along the step (= dt u_inf(X) at frozen x3 and constant rate);
//!    remap the frame if its strain left [-c/2, c/2]; wrap into the cell of the new frame
//!    with the Lees-Edwards shift; check for non-finite values;
//! 4. topology: breakable bonds past their limit leave (with the angles that depend on
//!    them), each breaking logged; then the forces of step 1 for the next step.
//!
//! The step loop allocates nothing (a breaking allocates its log record). Time is
//! `step * dt` and the strain the protocol's closed form at that time, never accumulated
//! sums. The stress ([`Simulation::stress`]) is computed only when asked for.

use crate::forces::{BondStats, BrokenTuple, Force, ForceError, Mat3};
use crate::geom::{add, is_finite, norm2, Cell, Vec3};
use crate::hydro::{QuasiSteady, TimeDependent};
use crate::mesh::Grid;
use crate::noise::Streams;
use crate::shear::{ShearFrame, ShearProtocol};
use crate::stokes::NoiseDraw;
use crate::stress::Stress;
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
    /// How the frame is sheared in time.
    pub shear: ShearProtocol,
}

/// The largest displacement of the sheared face relative to the opposite one per step, in
/// mesh cells, that is accepted: the kernel's support (4 dx). Past it a particle next to the
/// face and its neighbour across it pass each other by more than a kernel width in one step,
/// so their hydrodynamic coupling is not resolved in time. Above 1 cell the CLI warns.
pub const MAX_FACE_CELLS_PER_STEP: f64 = 4.0;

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
        "step {step} (t = {time} ns): particle {particle} moved {cells:.3} dx in one step, \
         past guards.step_stop = {limit} dx: the run is unstable (reduce dt, or check the \
         forces on it)"
    )]
    Unstable {
        step: u64,
        time: f64,
        particle: usize,
        cells: f64,
        limit: f64,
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
        if let Err((field, v, reason)) = self.shear.validate() {
            return bad(field, v.to_string(), reason);
        }
        if self.shear.is_sheared() {
            let [n1, _, n3] = self.grid.n;
            if n1 % n3 != 0 {
                return bad(
                    "mesh.cells",
                    format!("{:?}", self.grid.n),
                    &format!(
                        "under shear N1 must be a multiple of N3 so that remapped frames have \
                         aligned meshes; use N1 = {} or {}",
                        (n1 / n3).max(1) * n3,
                        (n1 / n3 + 1) * n3
                    ),
                );
            }
            let cells = self.face_cells_per_step();
            if cells > MAX_FACE_CELLS_PER_STEP {
                return bad(
                    "integrator.dt",
                    self.dt.to_string(),
                    &format!(
                        "the sheared face moves {cells:.3} mesh cells per step (max rate x L3 x dt \
                         / dx), more than the limit {MAX_FACE_CELLS_PER_STEP}; use dt <= {:.4e}",
                        MAX_FACE_CELLS_PER_STEP * self.dt / cells
                    ),
                );
            }
        }
        Ok(())
    }

    /// Displacement of the top face relative to the bottom per step at the largest rate,
    /// in mesh cells: max |gamma_dot| L3 dt / dx.
    pub fn face_cells_per_step(&self) -> f64 {
        self.shear.max_rate() * self.grid.n[2] as f64 * self.dt
    }
}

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
}

/// Per-step checks that cost almost nothing (they ride on passes the step makes anyway,
/// or one pass over the FENE bonds): thresholds for warnings, and for a clean stop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Guards {
    /// Warn when a particle's displacement in one step (without the background flow)
    /// exceeds this fraction of dx.
    pub step_warn: f64,
    /// Stop when it exceeds this fraction of dx (the scheme has lost the particle's
    /// coupling to its own mesh footprint; 4 dx is the kernel's width).
    pub step_stop: f64,
    /// Warn when a FENE bond's length exceeds this fraction of r0.
    pub fene_warn: f64,
    /// Warn when the potential energy changes in one step by more than this many k_B T per
    /// particle.
    pub energy_jump_warn: f64,
}

impl Default for Guards {
    fn default() -> Self {
        Guards {
            step_warn: 0.5,
            step_stop: 4.0,
            fene_warn: 0.95,
            energy_jump_warn: 10.0,
        }
    }
}

impl Guards {
    /// Checks the thresholds; errors name the field of the `[guards]` table.
    pub fn validate(&self) -> Result<(), SimError> {
        for (field, v) in [
            ("guards.step_warn", self.step_warn),
            ("guards.step_stop", self.step_stop),
            ("guards.fene_warn", self.fene_warn),
            ("guards.energy_jump_warn", self.energy_jump_warn),
        ] {
            if v.is_nan() || v <= 0.0 {
                return Err(SimError::Param {
                    field,
                    value: v.to_string(),
                    reason: "must be a number > 0 (inf switches the check off)".into(),
                });
            }
        }
        if self.step_stop < self.step_warn {
            return Err(SimError::Param {
                field: "guards.step_stop",
                value: self.step_stop.to_string(),
                reason: format!("must be >= guards.step_warn = {}", self.step_warn),
            });
        }
        Ok(())
    }
}

/// What a guard saw.
#[derive(Clone, Debug, PartialEq)]
pub struct GuardWarning {
    pub step: u64,
    pub time: f64,
    /// "step", "fene" or "energy".
    pub kind: &'static str,
    pub message: String,
}

/// Warnings of each kind reported in full; the rest are counted.
const WARNINGS_PER_KIND: u64 = 5;

/// The hydrodynamic regime of a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Regime {
    /// Regime II: quasi-steady Stokes (paper sec. 7).
    #[default]
    QuasiSteady,
    /// Regime I: time-dependent fluctuating Stokes with the fluid velocity as a state
    /// (paper secs. 5-6). `keep_mean`: a net force accelerates the mean flow (otherwise the
    /// mean is held at zero, the periodic back-flow).
    TimeDependent { keep_mean: bool },
}

/// The solver of the regime.
enum Hydro {
    QuasiSteady(QuasiSteady),
    TimeDependent(TimeDependent),
}

/// A change of topology: a tuple left its term.
#[derive(Clone, Debug, PartialEq)]
pub struct TopologyEvent {
    pub step: u64,
    pub time: f64,
    pub broken: BrokenTuple,
}

/// The bound state of a run.
pub struct Simulation {
    params: SimulationParams,
    cell: Cell,
    /// Remap bookkeeping; `None` without shear.
    frame: Option<ShearFrame>,
    solver: Hydro,
    streams: Streams,
    positions: Vec<Vec3>,
    /// Unwrapped start positions: the initial positions as given.
    origin: Vec<Vec3>,
    /// Unwrapped displacement since the start.
    displacement: Vec<Vec3>,
    forces: Vec<Vec3>,
    delta: Vec<Vec3>,
    terms: Vec<Box<dyn Force>>,
    step: u64,
    energy: f64,
    timers: StageTimers,
    /// Breakings not yet taken by the caller, and the running count.
    events: Vec<TopologyEvent>,
    broken_count: u64,
    broken_scratch: Vec<BrokenTuple>,
    guards: Guards,
    /// Warnings not yet taken by the caller, and the counts per kind (step, fene, energy).
    warnings: Vec<GuardWarning>,
    warning_counts: [u64; 3],
}

impl Simulation {
    /// Binds parameters, initial positions and force terms. Positions are wrapped into the
    /// cell; the initial forces are evaluated (so an overstretched FENE bond is refused here).
    pub fn new(
        params: SimulationParams,
        positions: Vec<Vec3>,
        terms: Vec<Box<dyn Force>>,
    ) -> Result<Self, SimError> {
        Self::with_regime(params, positions, terms, Regime::QuasiSteady)
    }

    /// As [`Simulation::new`], in the given hydrodynamic regime.
    pub fn with_regime(
        params: SimulationParams,
        positions: Vec<Vec3>,
        terms: Vec<Box<dyn Force>>,
        regime: Regime,
    ) -> Result<Self, SimError> {
        params.validate()?;
        let frame = if params.shear.is_sheared() {
            ShearFrame::new(params.grid)
        } else {
            None
        };
        let mut cell = Cell::new(params.grid.lengths(), params.shear.strain(0.0));
        if let Some(mut f) = frame {
            f.update(cell.strain);
            cell.strain = f.frame_strain(cell.strain);
        }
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
        // the positions as given are the unwrapped origin: a structure given whole stays
        // whole in the unwrapped positions, whichever faces it straddles
        let origin = positions;
        let positions: Vec<Vec3> = origin.iter().map(|p| cell.wrap(*p)).collect();
        let m = positions.len();
        let mut sim = Simulation {
            params,
            cell,
            frame,
            solver: match regime {
                Regime::QuasiSteady => {
                    Hydro::QuasiSteady(QuasiSteady::new(params.grid, params.fluid.viscosity))
                }
                Regime::TimeDependent { keep_mean } => Hydro::TimeDependent(TimeDependent::new(
                    params.grid,
                    params.fluid.viscosity,
                    params.fluid.density,
                    keep_mean,
                )),
            },
            streams: Streams::new(params.seed),
            origin,
            positions,
            displacement: vec![[0.0; 3]; m],
            forces: vec![[0.0; 3]; m],
            delta: vec![[0.0; 3]; m],
            terms,
            step: 0,
            energy: 0.0,
            timers: StageTimers::default(),
            events: Vec::new(),
            broken_count: 0,
            broken_scratch: Vec::new(),
            guards: Guards::default(),
            warnings: Vec::new(),
            warning_counts: [0; 3],
        };
        sim.update_topology();
        sim.compute_forces()?;
        Ok(sim)
    }

    pub fn params(&self) -> &SimulationParams {
        &self.params
    }
    pub fn cell(&self) -> &Cell {
        &self.cell
    }
    /// The remap state (`None` without shear).
    pub fn frame(&self) -> Option<&ShearFrame> {
        self.frame.as_ref()
    }
    /// Unwrapped positions: the initial positions as given plus the accumulated
    /// displacements (under shear, advected with u_inf at their unwrapped height).
    pub fn unwrapped_positions(&self) -> impl Iterator<Item = Vec3> + '_ {
        self.origin
            .iter()
            .zip(&self.displacement)
            .map(|(a, b)| add(*a, *b))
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
    /// Whether the mesh may work row by row where the particles are few (on by default;
    /// the same bits either way): off, every step spreads, transforms and interpolates whole
    /// fields, which benchmarks use to separate the particles' own cost.
    pub fn set_row_index(&mut self, on: bool) {
        match &mut self.solver {
            Hydro::QuasiSteady(qs) => qs.set_row_index(on),
            Hydro::TimeDependent(td) => td.set_row_index(on),
        }
    }

    /// The mesh displacement field of the last step (m1 fastest) [nm]; over dt, the mesh
    /// velocity averaged over the step.
    pub fn mesh_field(&mut self) -> &[Vec<f64>; 3] {
        match &mut self.solver {
            Hydro::QuasiSteady(qs) => qs.field(),
            Hydro::TimeDependent(td) => td.field(),
        }
    }

    /// The fluid velocity on the mesh now [nm/ns]: the state in Regime I; in Regime II the
    /// last step's displacement field over dt (the velocity averaged over that step).
    pub fn velocity_field(&mut self) -> [Vec<f64>; 3] {
        let dt = self.params.dt;
        match &mut self.solver {
            Hydro::QuasiSteady(qs) => qs
                .field()
                .clone()
                .map(|c| c.iter().map(|v| v / dt).collect()),
            Hydro::TimeDependent(td) => td.velocity_field(),
        }
    }

    /// Kinetic energy of the fluid's velocity field (Regime I; 0 in Regime II, where the
    /// fluid carries no state) [amu nm^2 ns^-2].
    pub fn fluid_kinetic_energy(&self) -> f64 {
        match &self.solver {
            Hydro::QuasiSteady(_) => 0.0,
            Hydro::TimeDependent(td) => td.kinetic_energy(),
        }
    }

    /// The Regime I solver, if this run has one (its state, spectrum, momentum).
    pub fn time_dependent(&self) -> Option<&TimeDependent> {
        match &self.solver {
            Hydro::QuasiSteady(_) => None,
            Hydro::TimeDependent(td) => Some(td),
        }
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
        match &mut self.solver {
            Hydro::QuasiSteady(qs) => qs.solve(
                &self.positions,
                &self.cell,
                forces,
                p.dt,
                noise,
                &mut self.delta,
                &mut self.timers,
            ),
            Hydro::TimeDependent(td) => td.step(
                &self.positions,
                &self.cell,
                forces,
                p.dt,
                noise.map(|nd| (nd.streams, nd.step, kt)),
                &mut self.delta,
                &mut self.timers,
            ),
        }
        let (step, time) = (self.step, self.time());
        // Background flow over the step at frozen x3: the exact strain increment (a closed
        // form at both ends, so a long run never accumulates rounded increments).
        let strain_end = p.shear.strain((self.step + 1) as f64 * p.dt);
        let ds = strain_end - p.shear.strain(time);
        let mut new_cell = self.cell;
        let mut remap = 0;
        if let Some(f) = self.frame.as_mut() {
            remap = f.update(strain_end);
            new_cell.strain = f.frame_strain(strain_end);
        }
        let Simulation {
            positions,
            origin,
            displacement,
            delta,
            timers,
            ..
        } = self;
        let mut fastest = (0.0f64, 0usize);
        timers.time(Stage::Update, || {
            for (i, (((x, d), acc), x0)) in positions
                .iter_mut()
                .zip(delta.iter())
                .zip(displacement.iter_mut())
                .zip(origin.iter())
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
                // Advection at the mean height of the step, x3 + d3/2 (trapezoid along the
                // straight path of the step): the left-point height would bias <dx1 dx3> of
                // a diffusing tracer by -1/n after n steps. u_inf acts on the wrapped height
                // here and on the unwrapped one below: they differ by whole periods L3, whose
                // images move by exactly ds L3 per step.
                let d2 = norm2(*d);
                if d2 > fastest.0 {
                    fastest = (d2, i);
                }
                let mid = 0.5 * d[2];
                let moved = [x[0] + d[0] + ds * (x[2] + mid), x[1] + d[1], x[2] + d[2]];
                let height = x0[2] + acc[2] + mid;
                *acc = [acc[0] + d[0] + ds * height, acc[1] + d[1], acc[2] + d[2]];
                *x = new_cell.wrap(moved);
            }
            Ok(())
        })?;
        let cells = fastest.0.sqrt() / p.grid.dx;
        if cells > self.guards.step_stop {
            return Err(SimError::Unstable {
                step,
                time,
                particle: fastest.1,
                cells,
                limit: self.guards.step_stop,
            });
        }
        if cells > self.guards.step_warn && self.count_warning(0) {
            let msg = format!(
                "particle {} moved {cells:.3} dx in one step (guards.step_warn = {}): dt \
                 may be too large for the forces on it",
                fastest.1, self.guards.step_warn
            );
            self.push_warning("step", msg);
        }
        self.cell = new_cell;
        if remap != 0 {
            if let Some(f) = &self.frame {
                match &mut self.solver {
                    Hydro::QuasiSteady(qs) => qs.reindex_field(f, remap),
                    Hydro::TimeDependent(td) => td.remap(f, remap),
                }
            }
        }
        self.step += 1;
        self.update_topology();
        // Forces always belong to the current positions: a bond driven past r0 by this
        // step is reported with this step's number.
        let before = self.energy;
        self.compute_forces()?;
        self.check_energy_and_bonds(before);
        Ok(())
    }

    /// The guards that look at the new state: the energy jump of the step and the FENE
    /// bonds closest to r0.
    fn check_energy_and_bonds(&mut self, before: f64) {
        let m = self.positions.len().max(1) as f64;
        let jump = (self.energy - before) / (self.params.fluid.kt() * m);
        if jump.abs() > self.guards.energy_jump_warn && self.count_warning(2) {
            let msg = format!(
                "the potential energy changed by {jump:+.3} kT per particle in one step \
                 (guards.energy_jump_warn = {}): a bond broke or the step is too large",
                self.guards.energy_jump_warn
            );
            self.push_warning("energy", msg);
        }
        if self.guards.fene_warn.is_infinite() {
            return;
        }
        // the worst bond over all terms: (ratio, term, bond, particles)
        let mut worst: Option<(f64, usize, usize, [usize; 2])> = None;
        for (k, t) in self.terms.iter().enumerate() {
            if let Some((ratio, bond, pair)) = t.max_extension_ratio(&self.positions, &self.cell) {
                if ratio > self.guards.fene_warn && worst.is_none_or(|w| ratio > w.0) {
                    worst = Some((ratio, k, bond, pair));
                }
            }
        }
        if let Some((ratio, k, bond, [i, j])) = worst {
            if self.count_warning(1) {
                let msg = format!(
                    "{} bond {bond} (particles {i} and {j}) is at {ratio:.4} of its maximum \
                     extension (guards.fene_warn = {})",
                    self.terms[k].name(),
                    self.guards.fene_warn
                );
                self.push_warning("fene", msg);
            }
        }
    }

    /// Counts a warning of one kind; true for the first few, which are reported in full (the
    /// message is formatted only then, so a guard firing every step allocates nothing).
    fn count_warning(&mut self, kind_index: usize) -> bool {
        self.warning_counts[kind_index] += 1;
        self.warning_counts[kind_index] <= WARNINGS_PER_KIND
    }

    fn push_warning(&mut self, kind: &'static str, message: String) {
        self.warnings.push(GuardWarning {
            step: self.step,
            time: self.time(),
            kind,
            message,
        });
    }

    /// Replaces the guard thresholds.
    pub fn set_guards(&mut self, guards: Guards) -> Result<(), SimError> {
        guards.validate()?;
        self.guards = guards;
        Ok(())
    }

    /// Guard warnings since the last call (the first few of each kind; see
    /// [`Simulation::warning_counts`]).
    pub fn take_warnings(&mut self) -> Vec<GuardWarning> {
        std::mem::take(&mut self.warnings)
    }

    /// How many times each guard fired: (step, fene, energy).
    pub fn warning_counts(&self) -> [u64; 3] {
        self.warning_counts
    }

    /// Breaks what the current positions break (irreversibly), drops the tuples that
    /// depended on it, and logs each breaking with this step's number and time.
    fn update_topology(&mut self) {
        let (step, time) = (self.step, self.time());
        let Simulation {
            terms,
            positions,
            cell,
            broken_scratch,
            events,
            broken_count,
            ..
        } = self;
        broken_scratch.clear();
        for t in terms.iter_mut() {
            t.break_tuples(positions, cell, broken_scratch);
        }
        for b in broken_scratch.drain(..) {
            for t in terms.iter_mut() {
                t.on_broken(&b);
            }
            *broken_count += 1;
            events.push(TopologyEvent {
                step,
                time,
                broken: b,
            });
        }
    }

    /// The state a checkpoint needs (see [`SimState`]).
    pub fn state(&self) -> SimState {
        SimState {
            step: self.step,
            positions: self.positions.clone(),
            origin: self.origin.clone(),
            displacement: self.displacement.clone(),
            images: self.frame.map_or(0, |f| f.images()),
            remaps: self.frame.map_or(0, |f| f.remaps()),
            topology: self.terms.iter().map(|t| t.active_flags()).collect(),
            broken: self.broken_count,
            fluid: match &self.solver {
                Hydro::QuasiSteady(_) => Vec::new(),
                Hydro::TimeDependent(td) => td.flat_state(),
            },
        }
    }

    /// Continues from a saved state: the same parameters and structure must have been bound
    /// (the caller checks the case); sizes that do not fit are refused. Forces are
    /// recomputed at the restored positions, as the uninterrupted run has them.
    pub fn restore(&mut self, s: SimState) -> Result<(), SimError> {
        let m = self.positions.len();
        let bad = |what: &str, got: usize, want: usize| SimError::Param {
            field: "checkpoint",
            value: format!("{what}: {got}"),
            reason: format!(
                "does not match this case ({want}); resume with the case that wrote it"
            ),
        };
        for (what, len) in [
            ("positions", s.positions.len()),
            ("origin", s.origin.len()),
            ("displacement", s.displacement.len()),
        ] {
            if len != m {
                return Err(bad(what, len, m));
            }
        }
        if s.topology.len() != self.terms.len() {
            return Err(bad("terms", s.topology.len(), self.terms.len()));
        }
        for (k, (t, flags)) in self.terms.iter_mut().zip(&s.topology).enumerate() {
            if !t.set_active_flags(flags) {
                return Err(bad(
                    &format!("topology of term {k}"),
                    flags.len(),
                    t.active_flags().len(),
                ));
            }
        }
        let fits = match &mut self.solver {
            Hydro::TimeDependent(td) => td.set_flat_state(&s.fluid),
            Hydro::QuasiSteady(_) => s.fluid.is_empty(),
        };
        if !fits {
            let want = match &self.solver {
                Hydro::TimeDependent(td) => td.flat_state().len(),
                Hydro::QuasiSteady(_) => 0,
            };
            return Err(bad("fluid state", s.fluid.len(), want));
        }
        self.step = s.step;
        self.positions = s.positions;
        self.origin = s.origin;
        self.displacement = s.displacement;
        self.broken_count = s.broken;
        self.events.clear();
        let total = self.params.shear.strain(self.time());
        if self.params.shear.is_sheared() {
            let f = ShearFrame::restored(self.params.grid, s.images, s.remaps)
                .expect("validated: N1 is a multiple of N3 under shear");
            self.cell.strain = f.frame_strain(total);
            self.frame = Some(f);
        }
        self.compute_forces()
    }

    /// The breakings since the last call (the event log's new records).
    pub fn take_events(&mut self) -> Vec<TopologyEvent> {
        std::mem::take(&mut self.events)
    }

    /// The microstructure stress at the current positions, split by term (eq. 8.6/8.16):
    /// computed only when asked for, O(tuples).
    pub fn stress(&self) -> Result<Stress, SimError> {
        crate::stress::stress(&self.terms, &self.positions, &self.cell).map_err(|source| {
            SimError::Force {
                step: self.step,
                time: self.time(),
                source,
            }
        })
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
                for a in 0..3 {
                    for c in 0..3 {
                        bonds.extension_sum[a][c] += b.extension_sum[a][c];
                    }
                }
            }
        }
        let mut extension = [[0.0; 3]; 3];
        if bonds.count > 0 {
            bonds.mean_length_sq = weighted / bonds.count as f64;
            extension = bonds
                .extension_sum
                .map(|row| row.map(|v| v / bonds.count as f64));
        }
        let m = self.positions.len().max(1) as f64;
        let msd = self.displacement.iter().map(|d| norm2(*d)).sum::<f64>() / m;
        Observables {
            step: self.step,
            time: self.time(),
            strain: self.params.shear.strain(self.time()),
            frame_strain: self.cell.strain,
            shear_rate: self.params.shear.rate(self.time()),
            remaps: self.frame.map_or(0, |f| f.remaps()),
            potential_energy: self.energy,
            energy_per_particle_kt: self.energy / (self.params.fluid.kt() * m),
            bonds,
            msd,
            extension,
            broken: self.broken_count,
            fluid_kinetic_energy: self.fluid_kinetic_energy(),
        }
    }
}
