//! A system bound into a running simulation: a validated [`System`] becomes a
//! [`Simulation`] that owns the regime's mesh buffers and FFT plans, the scheme and the
//! random streams. One step (PHYSICS-NOTES sec. 4):
//!
//! 1. forces at the current positions were evaluated at the end of the previous step (or
//!    when the system was bound): zero the buffer, every term accumulates;
//! 2. the frame at the end of the step: s(t + dt) from the protocol's closed form, a remap
//!    if the frame strain leaves [-c/2, c/2];
//! 3. the scheme advances: it asks the regime for the displacement of the step under the
//!    forces and this step's noise (Euler-Maruyama: one solve, [`crate::integrate`]);
//! 4. update: add the displacements d and the background flow over the step,
//!    (s(t+dt) - s(t)) (x3 + d3/2) e1 (the strain increment is exact; the height is the
//!    trapezoid along the step); wrap into the cell of the new frame with the Lees-Edwards
//!    shift; check for non-finite values and runaway steps;
//! 5. topology: breakable bonds past their limit leave (with the angles that depend on
//!    them), each breaking logged; then the forces of step 1 for the next step.
//!
//! The step loop allocates nothing (a breaking allocates its log record). Time is
//! `step * dt` and the strain the protocol's closed form at that time, never accumulated
//! sums. The stress ([`Simulation::stress`]) is computed only when asked for.

mod control;
mod guards;
pub mod memory;
mod observe;

pub use guards::{GuardWarning, WARNINGS_PER_KIND};
pub use memory::MemoryEstimate;
pub use observe::{Observables, SimState, TopologyEvent};

use crate::error::SimError;
use crate::system::{GuardKind, Guards, SimulationParams};

use crate::forces::{BondStats, BrokenTuple, Force};
use crate::geom::{add, is_finite, norm2, Cell, Vec3};
use crate::hydro::{Hydrodynamics, Regime, StepNoise, UnsteadyFluid};
use crate::integrate::{advect, evaluate_forces, Drift, Scheme, StepContext};
use crate::noise::Streams;
use crate::shear::{ShearFrame, ShearProtocol, StrainFunction};
use crate::stress::Stress;
use crate::system::{Particles, System};
use crate::timers::{Stage, StageTimers};
use control::StressControl;
use guards::GuardLog;

/// The bound state of a run.
pub struct Simulation {
    params: SimulationParams,
    cell: Cell,
    /// Remap bookkeeping; `None` without shear.
    frame: Option<ShearFrame>,
    hydro: Box<dyn Hydrodynamics>,
    scheme: Box<dyn Scheme>,
    streams: Streams,
    /// Species, groups and triangles of the particles (positions are below).
    particles: Particles,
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
    guard_log: GuardLog,
    /// Stress control's state (creep): `None` under a strain-controlled protocol.
    control: Option<StressControl>,
    /// `protocol = "function"`: the function and its (strain, rate) at the current time.
    strain_fn: Option<Box<dyn StrainFunction>>,
    strain_now: (f64, f64),
}

impl Simulation {
    /// Binds a system. Positions are wrapped into the cell; the initial forces are evaluated
    /// (so an overstretched FENE bond is refused here).
    pub fn new(system: System) -> Result<Self, SimError> {
        Self::bind(system, None)
    }

    /// As [`Simulation::new`], with the hydrodynamics given instead of the regime's mesh:
    /// for the reference mobilities of [`crate::hydro::reference`], which hold the schemes
    /// to exact answers without the mesh. The system's regime must be Regime II (the
    /// references are overdamped); its mesh sets only the cell and the random finite
    /// difference's scale.
    pub fn with_hydrodynamics(
        system: System,
        hydro: Box<dyn Hydrodynamics>,
    ) -> Result<Self, SimError> {
        if system.params.regime != Regime::QuasiSteady {
            return Err(SimError::param(
                "integrator.regime",
                system.params.regime.name(),
                "the given hydrodynamics replace Regime II's: use \"quasi_steady\"",
            ));
        }
        Self::bind(system, Some(hydro))
    }

    fn bind(system: System, given: Option<Box<dyn Hydrodynamics>>) -> Result<Self, SimError> {
        system.validate()?;
        let System {
            params,
            mut particles,
            terms,
        } = system;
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
        // the positions as given are the unwrapped origin: a structure given whole stays
        // whole in the unwrapped positions, whichever faces it straddles
        let origin = std::mem::take(&mut particles.positions);
        let m = origin.len();
        let mut positions = crate::error::filled(0, [0.0; 3], "the particles' positions")?;
        positions
            .try_reserve_exact(m)
            .map_err(|_| SimError::OutOfMemory {
                what: "the particles' positions",
                bytes: 24 * m as u64,
            })?;
        positions.extend(origin.iter().map(|p| cell.wrap(*p)));
        let mut hydro = match given {
            Some(h) => h,
            None => params
                .regime
                .bind(params.kernel, params.grid, &params.fluid)?,
        };
        // the drift's sources (two a particle) and the re-interpolated positions share a
        // second coupling
        let extra = if params.drift == Drift::Rfd || params.scheme.second_coupling() {
            2 * m
        } else {
            0
        };
        hydro.reserve(m, extra)?;
        let mut scheme = params.scheme.make();
        scheme.reserve(m)?;
        let mut sim = Simulation {
            params,
            cell,
            frame,
            hydro,
            scheme,
            streams: Streams::new(params.seed),
            particles,
            origin,
            positions,
            displacement: crate::error::filled(m, [0.0; 3], "the particles' displacements")?,
            forces: crate::error::filled(m, [0.0; 3], "the particles' forces")?,
            delta: crate::error::filled(m, [0.0; 3], "the particles' step displacements")?,
            terms,
            step: 0,
            energy: 0.0,
            timers: StageTimers::default(),
            events: Vec::new(),
            broken_count: 0,
            broken_scratch: Vec::new(),
            guard_log: GuardLog::default(),
            control: StressControl::of(&params),
            strain_fn: None,
            strain_now: (0.0, 0.0),
        };
        sim.update_topology();
        sim.compute_forces()?;
        Ok(sim)
    }

    /// The total strain s(t): the protocol's closed form, under stress control the sum of
    /// the steps' rates, under a strain function its value.
    pub fn strain(&self) -> f64 {
        match (self.control, &self.params.shear) {
            (Some(c), _) => c.strain,
            (None, ShearProtocol::Function { .. }) => self.strain_now.0,
            (None, p) => p.strain(self.time()),
        }
    }

    /// The shear rate: the protocol's at the current time, under stress control the rate
    /// of the last step (0 before the first), under a strain function its rate.
    pub fn shear_rate(&self) -> f64 {
        match (self.control, &self.params.shear) {
            (Some(c), _) => c.rate,
            (None, ShearProtocol::Function { .. }) => self.strain_now.1,
            (None, p) => p.rate(self.time()),
        }
    }

    /// Gives `protocol = "function"` its strain history (a front end's, e.g. Python
    /// callables): evaluated now, the frame set to its strain; refused under any other
    /// protocol.
    pub fn set_strain_function(&mut self, f: Box<dyn StrainFunction>) -> Result<(), SimError> {
        if !matches!(self.params.shear, ShearProtocol::Function { .. }) {
            return Err(SimError::param(
                "shear.protocol",
                "a strain function",
                "is only taken by protocol = \"function\" (selm.FunctionShear)",
            ));
        }
        self.strain_fn = Some(f);
        self.strain_now = self.strain_function_at(self.time())?;
        let total = self.strain_now.0;
        if let Some(mut f) = self.frame {
            let shift = f.update(total);
            self.cell.strain = f.frame_strain(total);
            self.frame = Some(f);
            if shift != 0 {
                self.hydro.remap(&f, shift);
            }
        }
        self.positions = self.positions.iter().map(|p| self.cell.wrap(*p)).collect();
        self.compute_forces()
    }

    /// The strain function at `t`: 0 before the protocol's start; checked finite and within
    /// max_rate.
    fn strain_function_at(&mut self, t: f64) -> Result<(f64, f64), SimError> {
        let (step, now) = (self.step, self.time());
        let ShearProtocol::Function { max_rate, start } = self.params.shear else {
            return Ok((0.0, 0.0));
        };
        if t < start {
            return Ok((0.0, 0.0));
        }
        let fail = |message: String| SimError::StrainFunction {
            step,
            time: now,
            message,
        };
        let f = self.strain_fn.as_mut().ok_or_else(|| {
            fail(
                "protocol = \"function\" takes its strain and rate from functions a front end \
                 gives (selm.FunctionShear(strain=..., rate=...) in Python); a case file \
                 cannot: use a schedule"
                    .into(),
            )
        })?;
        let (s, r) = f.at(t).map_err(fail)?;
        if !(s.is_finite() && r.is_finite()) {
            return Err(fail(format!(
                "at t = {t} it gave strain {s} and rate {r}: both must be finite"
            )));
        }
        if r.abs() > max_rate {
            return Err(fail(format!(
                "at t = {t} the rate {r} is past shear.max_rate = {max_rate}: raise max_rate \
                 (with a dt the face's displacement per step allows) or slow the function"
            )));
        }
        Ok((s, r))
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
    /// Species, groups and triangles of the particles (their initial positions are the
    /// origin of [`Simulation::unwrapped_positions`]).
    pub fn particles(&self) -> &Particles {
        &self.particles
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
    /// The name of the scheme that advances the particles.
    pub fn scheme_name(&self) -> &'static str {
        self.params.scheme.name()
    }
    /// Whether the mesh may work row by row where the particles are few (on by default;
    /// the same bits either way): off, every step spreads, transforms and interpolates whole
    /// fields, which benchmarks use to separate the particles' own cost.
    pub fn set_row_index(&mut self, on: bool) {
        self.hydro.set_row_index(on);
    }

    /// The mesh displacement field of the last step (m1 fastest) [nm]; over dt, the mesh
    /// velocity averaged over the step.
    pub fn mesh_field(&mut self) -> &[Vec<f64>; 3] {
        self.hydro.displacement_field()
    }

    /// The fluid velocity on the mesh now [nm/ns]: the state in Regime I; in Regime II the
    /// last step's displacement field over dt (the velocity averaged over that step).
    pub fn velocity_field(&mut self) -> [Vec<f64>; 3] {
        self.hydro.velocity_field(self.params.dt)
    }

    /// Kinetic energy of the fluid's velocity field (Regime I; 0 in Regime II, where the
    /// fluid carries no state) [amu nm^2 ns^-2].
    pub fn fluid_kinetic_energy(&self) -> f64 {
        self.hydro.kinetic_energy()
    }

    /// Regime I's velocity state, if this run has one (its spectrum, momentum).
    pub fn unsteady_fluid(&self) -> Option<&dyn UnsteadyFluid> {
        self.hydro.unsteady()
    }
    pub fn unsteady_fluid_mut(&mut self) -> Option<&mut dyn UnsteadyFluid> {
        self.hydro.unsteady_mut()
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
        *energy = timers
            .time(Stage::Forces, || {
                evaluate_forces(terms, positions, cell, forces)
            })
            .map_err(|source| SimError::Force { step, time, source })?;
        if !energy.is_finite() {
            return Err(SimError::NonFiniteOutput {
                step,
                time,
                quantity: "the potential energy".into(),
                value: *energy,
                hint: "the stiffnesses and lengths of [bonds] and [angles], or particles \
                       placed on top of each other"
                    .into(),
            });
        }
        Ok(())
    }

    /// The thermal noise of the current step (`None` without fluctuations): the one place
    /// it is made.
    fn step_noise(&self) -> Option<StepNoise> {
        let kt = self.params.fluid.kt();
        (self.params.fluid.fluctuations && kt > 0.0).then_some(StepNoise::new(
            self.streams,
            self.step,
            kt,
        ))
    }

    /// Advances one step of the scheme.
    pub fn step(&mut self) -> Result<(), SimError> {
        let p = self.params;
        let (step, time) = (self.step, self.time());
        let noise = self.step_noise();
        // the frame at the end of the step; the strain increment is exact (a closed form at
        // both ends, so a long run never accumulates rounded increments); under stress
        // control the rate follows from the balance at the step's start (sim/control.rs)
        let mut controlled = None;
        let function = matches!(p.shear, ShearProtocol::Function { .. });
        let mut function_end = None;
        let (strain_end, ds, ds_half) = match self.control {
            None if function => {
                let half = self.strain_function_at((self.step as f64 + 0.5) * p.dt)?;
                let end = self.strain_function_at((self.step + 1) as f64 * p.dt)?;
                function_end = Some(end);
                let now = self.strain_now.0;
                (end.0, end.0 - now, half.0 - now)
            }
            None => {
                let strain_end = p.shear.strain((self.step + 1) as f64 * p.dt);
                let now = p.shear.strain(time);
                let half = p.shear.strain((self.step as f64 + 0.5) * p.dt);
                (strain_end, strain_end - now, half - now)
            }
            Some(c) => {
                let sigma13 = if c.needs_stress(time) {
                    let s = crate::stress::total(&self.terms, &self.positions, &self.cell)
                        .map_err(|source| SimError::Force { step, time, source })?;
                    0.5 * (s[0][2] + s[2][0])
                } else {
                    0.0
                };
                let (rate, capped) = c.rate_for(time, p.dt, sigma13);
                controlled = Some((rate, capped, sigma13));
                let ds = rate * p.dt;
                (c.strain + ds, ds, 0.5 * ds)
            }
        };
        let mut new_cell = self.cell;
        let mut frame = self.frame;
        let mut remap = 0;
        if let Some(f) = frame.as_mut() {
            remap = f.update(strain_end);
            new_cell.strain = f.frame_strain(strain_end);
        }
        let Simulation {
            positions,
            origin,
            displacement,
            forces,
            delta,
            terms,
            timers,
            hydro,
            scheme,
            cell,
            ..
        } = self;
        let mut ctx = StepContext::new(
            p.dt,
            step,
            time,
            (cell, &new_cell),
            (ds, ds_half),
            p.drift,
            positions,
            forces,
            noise,
            hydro.as_mut(),
            terms,
            timers,
        );
        scheme
            .advance(&mut ctx, delta)
            .map_err(|source| SimError::Force { step, time, source })?;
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
                let d2 = norm2(*d);
                if d2 > fastest.0 {
                    fastest = (d2, i);
                }
                // u_inf acts on the wrapped height here and on the unwrapped one below: they
                // differ by whole periods L3, whose images move by exactly ds L3 per step
                let height = x0[2] + acc[2] + 0.5 * d[2];
                *acc = [acc[0] + d[0] + ds * height, acc[1] + d[1], acc[2] + d[2]];
                *x = new_cell.wrap(advect(*x, *d, ds));
            }
            Ok(())
        })?;
        let cells = fastest.0.sqrt() / p.grid.dx;
        if cells > p.guards.step_stop {
            return Err(SimError::Unstable {
                step,
                time,
                particle: fastest.1,
                cells,
                limit: p.guards.step_stop,
            });
        }
        if cells > p.guards.step_warn && self.guard_log.count(GuardKind::Step) {
            let msg = format!(
                "particle {} moved {cells:.3} dx in one step (guards.step_warn = {}): dt \
                 may be too large for the forces on it",
                fastest.1, p.guards.step_warn
            );
            self.push_warning(GuardKind::Step, msg);
        }
        self.cell = new_cell;
        self.frame = frame;
        if let (Some(c), Some((rate, capped, sigma13))) = (self.control.as_mut(), controlled) {
            c.strain = strain_end;
            c.rate = rate;
            let cap = c.cap();
            if capped && self.guard_log.count(GuardKind::RateCap) {
                let msg = format!(
                    "stress control: the balance asked for |gamma_dot| > shear.rate_cap = \
                     {cap:.4e}/ns (microstructure sigma_13 = {sigma13:.4e}); the step took \
                     the cap. Raise shear.rate_cap, or lower dt if the stress oscillates"
                );
                self.push_warning(GuardKind::RateCap, msg);
            }
        }
        if let Some(end) = function_end {
            self.strain_now = end;
        }
        if remap != 0 {
            if let Some(f) = &self.frame {
                self.hydro.remap(f, remap);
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

    /// The guards that look at the new state: the energy jump of the step and the bonds
    /// closest to their maximum extension.
    fn check_energy_and_bonds(&mut self, before: f64) {
        let g = self.params.guards;
        let m = self.positions.len().max(1) as f64;
        let jump = (self.energy - before) / (self.params.fluid.kt() * m);
        if jump.abs() > g.energy_jump_warn && self.guard_log.count(GuardKind::Energy) {
            let msg = format!(
                "the potential energy changed by {jump:+.3} kT per particle in one step \
                 (guards.energy_jump_warn = {}): a bond broke or the step is too large",
                g.energy_jump_warn
            );
            self.push_warning(GuardKind::Energy, msg);
        }
        if g.fene_warn.is_infinite() {
            return;
        }
        // the worst bond over all terms: (ratio, term, bond, particles)
        let mut worst: Option<(f64, usize, usize, [usize; 2])> = None;
        for (k, t) in self.terms.iter().enumerate() {
            if let Some((ratio, bond, pair)) = t.max_extension_ratio(&self.positions, &self.cell) {
                if ratio > g.fene_warn && worst.is_none_or(|w| ratio > w.0) {
                    worst = Some((ratio, k, bond, pair));
                }
            }
        }
        if let Some((ratio, k, bond, [i, j])) = worst {
            if self.guard_log.count(GuardKind::Fene) {
                let msg = format!(
                    "{} bond {bond} (particles {i} and {j}) is at {ratio:.4} of its maximum \
                     extension (guards.fene_warn = {})",
                    self.terms[k].name(),
                    g.fene_warn
                );
                self.push_warning(GuardKind::Fene, msg);
            }
        }
    }

    fn push_warning(&mut self, kind: GuardKind, message: String) {
        self.guard_log.push(GuardWarning {
            step: self.step,
            time: self.time(),
            kind,
            message,
        });
    }

    /// Replaces the guard thresholds (checked as [`SimulationParams::validate`] checks them).
    pub fn set_guards(&mut self, guards: Guards) -> Result<(), SimError> {
        guards
            .check()
            .map_err(|(path, v, reason)| SimError::param(path, v, reason))?;
        self.params.guards = guards;
        Ok(())
    }

    /// Guard warnings since the last call (the first [`WARNINGS_PER_KIND`] of each kind;
    /// see [`Simulation::warning_count`]).
    pub fn take_warnings(&mut self) -> Vec<GuardWarning> {
        self.guard_log.take()
    }

    /// How many times a guard fired.
    pub fn warning_count(&self, kind: GuardKind) -> u64 {
        self.guard_log.count_of(kind)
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
            fluid: self.hydro.fluid_state(),
            shear_control: self.control.map(|c| [c.strain, c.rate]),
        }
    }

    /// Continues from a saved state: the same system must have been bound (the caller
    /// checks the case); sizes that do not fit are refused. Forces are recomputed at the
    /// restored positions, as the uninterrupted run has them.
    pub fn restore(&mut self, s: SimState) -> Result<(), SimError> {
        let m = self.positions.len();
        let bad = |what: &str, got: usize, want: usize| {
            SimError::param(
                "checkpoint",
                format!("{what}: {got}"),
                format!("does not match this case ({want}); resume with the case that wrote it"),
            )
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
        for (k, (t, flags)) in self.terms.iter().zip(&s.topology).enumerate() {
            if flags.len() != t.active_flags().len() {
                return Err(bad(
                    &format!("topology of term {k}"),
                    flags.len(),
                    t.active_flags().len(),
                ));
            }
        }
        if let Err(want) = self.hydro.set_fluid_state(&s.fluid) {
            return Err(bad("fluid state", s.fluid.len(), want));
        }
        for (t, flags) in self.terms.iter_mut().zip(&s.topology) {
            t.set_active_flags(flags);
        }
        self.step = s.step;
        self.positions = s.positions;
        self.origin = s.origin;
        self.displacement = s.displacement;
        self.broken_count = s.broken;
        self.events.clear();
        match (self.control.as_mut(), s.shear_control) {
            (Some(c), Some([strain, rate])) => {
                c.strain = strain;
                c.rate = rate;
            }
            (None, None) => {}
            (Some(_), None) => {
                return Err(SimError::param(
                    "checkpoint",
                    "no stress-control state",
                    "this case is stress-controlled (creep) and the checkpoint is not; \
                     resume with the case that wrote it",
                ))
            }
            (None, Some(_)) => {
                return Err(SimError::param(
                    "checkpoint",
                    "a stress-control state",
                    "the checkpoint is of a stress-controlled (creep) run and this case is \
                     not; resume with the case that wrote it",
                ))
            }
        }
        if self.strain_fn.is_some() {
            self.strain_now = self.strain_function_at(self.time())?;
        }
        let total = self.strain();
        if self.params.shear.is_sheared() {
            let f = ShearFrame::restored(self.params.grid, s.images, s.remaps)
                .expect("validated: N1 is a multiple of N3 under shear");
            self.cell.strain = f.frame_strain(total);
            self.frame = Some(f);
        }
        self.compute_forces()
    }

    /// Adds a force term between steps (a front end's own force), and evaluates the forces
    /// with it; refused (and not added) if it fails at the current positions.
    pub fn add_term(&mut self, term: Box<dyn Force>) -> Result<(), SimError> {
        self.terms.push(term);
        if let Err(e) = self.compute_forces() {
            self.terms.pop();
            self.compute_forces()?;
            return Err(e);
        }
        Ok(())
    }

    /// Places the particles at `positions` between steps (wrapped into the current frame's
    /// cell), as a new start of their unwrapped trajectories (the msd counts from here), and
    /// evaluates the forces there. Refused (nothing changed) for a wrong count or a
    /// non-finite coordinate.
    pub fn set_positions(&mut self, positions: &[Vec3]) -> Result<(), SimError> {
        let m = self.positions.len();
        if positions.len() != m {
            return Err(SimError::param(
                "positions",
                format!("{} particles", positions.len()),
                format!("this system has {m}; give one position per particle"),
            ));
        }
        if let Some((i, x, why)) = crate::geom::far_position(positions, self.cell.lengths) {
            return Err(SimError::param(
                &format!("positions[{i}]"),
                format!("{x:?}"),
                why,
            ));
        }
        self.positions = positions.iter().map(|&p| self.cell.wrap(p)).collect();
        self.origin = positions.to_vec();
        self.displacement.iter_mut().for_each(|d| *d = [0.0; 3]);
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

    /// [`Simulation::observables`], refused where one is not finite (with what it is and
    /// the inputs that set its scale).
    pub fn finite_observables(&self) -> Result<Observables, SimError> {
        let o = self.observables();
        match o.first_non_finite() {
            None => Ok(o),
            Some((q, v, hint)) => Err(self.non_finite_output(q, v, hint)),
        }
    }

    /// [`Simulation::stress`], refused where a component is not finite.
    pub fn finite_stress(&self) -> Result<Stress, SimError> {
        let s = self.stress()?;
        match s.first_non_finite() {
            None => Ok(s),
            Some((q, v)) => Err(self.non_finite_output(
                &format!("the stress {q}"),
                v,
                "the stiffnesses and lengths of [bonds] and [angles]",
            )),
        }
    }

    /// The error of a non-finite output at this step.
    pub fn non_finite_output(&self, quantity: &str, value: f64, hint: &str) -> SimError {
        SimError::NonFiniteOutput {
            step: self.step,
            time: self.time(),
            quantity: quantity.to_string(),
            value,
            hint: hint.to_string(),
        }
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
            strain: self.strain(),
            frame_strain: self.cell.strain,
            shear_rate: self.shear_rate(),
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
