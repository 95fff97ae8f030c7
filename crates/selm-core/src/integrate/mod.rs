//! Time-stepping schemes: how particles are advanced over a step, given the fluid of the run
//! (the regime, seen through [`Hydrodynamics`]) and the force terms.
//!
//! The step loop ([`crate::Simulation::step`]) builds the step's context ([`StepContext`]:
//! the positions and the forces at them, the frames at both ends of the step, this step's
//! noise) and asks the scheme to [`Scheme::advance`]: the scheme asks the hydrodynamics for
//! displacements ([`StepContext::displace`]), may evaluate forces at other positions
//! ([`StepContext::forces_at`], [`StepContext::moved`]) and returns the displacement of each
//! particle over the step, relative to the background flow. The loop then moves the
//! particles (the background flow over the step added exactly), checks them and updates the
//! topology and forces.
//!
//! The thermal drift ([`drift`]) is an option of every scheme (`integrator.drift`):
//! Euler-Maruyama with it is Delong et al.'s simple midpoint scheme (one solve), and the
//! [`Midpoint`] scheme (two solves, forces at the midpoint) always has it.
//!
//! Adding a scheme: a file beside `euler_maruyama.rs` with a type implementing [`Scheme`]
//! and [`SchemeFacts`] (its default drift, the regimes and drifts it takes, what it needs
//! reserved), and one line in the `schemes!` registry below.

pub mod drift;
mod euler_maruyama;
mod leimkuhler_matthews;
mod midpoint;

pub use drift::{Drift, RandomFiniteDifference, RFD_SCALE};
pub use euler_maruyama::EulerMaruyama;
pub use leimkuhler_matthews::LeimkuhlerMatthews;
pub use midpoint::Midpoint;

use crate::error::SimError;
use crate::forces::{Force, ForceError};
use crate::geom::{Cell, Vec3};
use crate::hydro::{Hydrodynamics, Solve, StepNoise};
use crate::timers::{Stage, StageTimers};

/// One step as a scheme sees it.
pub struct StepContext<'a> {
    pub dt: f64,
    /// The step being made (the noise is keyed by it).
    pub step: u64,
    /// The time at the start of the step.
    pub time: f64,
    /// The frame at the start of the step (wrapped positions are in it).
    pub cell: &'a Cell,
    /// The frame at the end of the step (after a remap, if one falls in the step).
    pub end_cell: &'a Cell,
    /// The strain increment of the step, s(t + dt) - s(t) (the closed form at both ends).
    pub strain_increment: f64,
    /// The frame at the middle of the step: the start frame's strain plus
    /// s(t + dt/2) - s(t), not remapped (a remap inside the step leaves the mesh's nodes
    /// where they are, so the frame of a midpoint is the start frame, sheared on).
    pub mid_cell: Cell,
    /// s(t + dt/2) - s(t).
    pub half_strain_increment: f64,
    /// Whether the scheme adds the thermal drift.
    pub drift: Drift,
    /// The positions at the start of the step.
    pub positions: &'a [Vec3],
    /// The forces at `positions` (evaluated at the end of the previous step).
    pub forces: &'a [Vec3],
    /// Whether any force term exists (without, the solves skip the forward transform).
    pub forced: bool,
    /// This step's thermal noise (`None` without fluctuations).
    pub noise: Option<StepNoise>,
    hydro: &'a mut dyn Hydrodynamics,
    terms: &'a [Box<dyn Force>],
    timers: &'a mut StageTimers,
}

impl<'a> StepContext<'a> {
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        dt: f64,
        step: u64,
        time: f64,
        cells: (&'a Cell, &'a Cell),
        strain_increments: (f64, f64),
        drift: Drift,
        positions: &'a [Vec3],
        forces: &'a [Vec3],
        noise: Option<StepNoise>,
        hydro: &'a mut dyn Hydrodynamics,
        terms: &'a [Box<dyn Force>],
        timers: &'a mut StageTimers,
    ) -> Self {
        StepContext {
            dt,
            step,
            time,
            cell: cells.0,
            end_cell: cells.1,
            strain_increment: strain_increments.0,
            mid_cell: Cell::new(cells.0.lengths, cells.0.strain + strain_increments.1),
            half_strain_increment: strain_increments.1,
            drift,
            positions,
            forces,
            forced: !terms.is_empty(),
            noise,
            hydro,
            terms,
            timers,
        }
    }

    /// The displacement over a step of dt of particles at `positions` in the frame `cell`,
    /// under `forces` (`None`: none) and with `noise`, from the run's hydrodynamics.
    pub fn displace(
        &mut self,
        positions: &[Vec3],
        cell: &Cell,
        forces: Option<&[Vec3]>,
        noise: Option<StepNoise>,
        out: &mut [Vec3],
    ) {
        self.hydro
            .displace(positions, cell, forces, self.dt, noise, out, self.timers);
    }

    /// One solve of the run's hydrodynamics (any positions, frame, forces, sources, dt and
    /// noise).
    pub fn solve(&mut self, solve: Solve<'_>, out: &mut [Vec3]) {
        self.hydro.solve(solve, out, self.timers);
    }

    /// The last solve's displacement field interpolated at `positions` in the frame `cell`.
    pub fn interpolate_last(&mut self, positions: &[Vec3], cell: &Cell, out: &mut [Vec3]) {
        self.hydro
            .interpolate_last(positions, cell, out, self.timers);
    }

    /// The mesh spacing [nm].
    pub fn dx(&self) -> f64 {
        self.hydro.grid().dx
    }

    /// The forces of every term at `positions` in the frame `cell` (overwriting `out`) and
    /// their energy.
    pub fn forces_at(
        &mut self,
        positions: &[Vec3],
        cell: &Cell,
        out: &mut [Vec3],
    ) -> Result<f64, ForceError> {
        let terms = self.terms;
        self.timers.time(Stage::Forces, || {
            evaluate_forces(terms, positions, cell, out)
        })
    }

    /// Where a particle at `x` (start of the step) is after moving by `d` relative to the
    /// background flow: the flow over the step added, wrapped into the end frame (see
    /// [`advect`]).
    pub fn moved(&self, x: Vec3, d: Vec3) -> Vec3 {
        self.end_cell.wrap(advect(x, d, self.strain_increment))
    }

    /// Where a particle at `x` is after moving by `d` relative to the background flow over
    /// the first half of the step, wrapped into [`StepContext::mid_cell`].
    pub fn moved_half(&self, x: Vec3, d: Vec3) -> Vec3 {
        self.mid_cell.wrap(advect(x, d, self.half_strain_increment))
    }
}

/// x + d plus the background flow over a step with strain increment ds, at the mean height
/// of the step, x3 + d3/2 (the trapezoid along the straight path of the step: the left-point
/// height would bias <dx1 dx3> of a diffusing tracer by -1/n after n steps). Not wrapped.
#[inline]
pub fn advect(x: Vec3, d: Vec3, ds: f64) -> Vec3 {
    let mid = 0.5 * d[2];
    [x[0] + d[0] + ds * (x[2] + mid), x[1] + d[1], x[2] + d[2]]
}

/// Zeroes `out`, lets every term accumulate into it, and returns the total energy.
pub fn evaluate_forces(
    terms: &[Box<dyn Force>],
    positions: &[Vec3],
    cell: &Cell,
    out: &mut [Vec3],
) -> Result<f64, ForceError> {
    out.iter_mut().for_each(|f| *f = [0.0; 3]);
    let mut energy = 0.0;
    for t in terms {
        energy += t.accumulate(positions, cell, out)?;
    }
    Ok(energy)
}

/// A time-stepping scheme.
pub trait Scheme: Send {
    /// Writes into `displacement` how far each particle moves over the step, relative to
    /// the background flow (which the step loop adds exactly).
    fn advance(
        &mut self,
        ctx: &mut StepContext<'_>,
        displacement: &mut [Vec3],
    ) -> Result<(), ForceError>;
    /// Room for the scheme's buffers for `particles` particles, reserved fallibly (the
    /// steps then allocate nothing).
    fn reserve(&mut self, _particles: usize) -> Result<(), SimError> {
        Ok(())
    }
}

/// What a scheme is, besides how it steps: read from its type by the registry, so that the
/// rules of the run (which regimes and drifts it takes, what it needs reserved) live in the
/// scheme's own file.
pub trait SchemeFacts {
    /// The drift a case gets when it names none.
    const DEFAULT_DRIFT: Drift;
    /// Whether it runs in Regime I, whose fluid velocity is a state advanced over the whole
    /// step with the forces at its start.
    const REGIME_ONE: bool;
    /// Whether it interpolates at positions other than the step's start, in a second
    /// coupling as large as the drift's sources (reserved and estimated for it).
    const SECOND_COUPLING: bool;
    /// How the noise of its step's displacement is drawn.
    const DRAWS: StepDraws;
    /// A drift it refuses, and why (the message of the case's error).
    const REFUSED_DRIFT: Option<(Drift, &'static str)> = None;
}

/// How a scheme draws the noise of its step's displacement from the step's
/// [`StepNoise`] (keyed by the step k).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepDraws {
    /// One draw keyed k, of the whole step's covariance.
    One,
    /// Two half steps' draws keyed 2k and 2k + 1, each of half the covariance, summed (the
    /// midpoint scheme; its predictor draws the first alone).
    Halves,
    /// The average of this step's draw and the next's, keyed k and k + 1, each of a quarter
    /// of the covariance (Leimkuhler-Matthews: consecutive steps share a draw).
    Averaged,
}

impl StepDraws {
    /// The noise of the whole step's displacement.
    pub fn of(self, nz: StepNoise) -> StepNoise {
        let k = nz.step;
        let (step, also, share) = match self {
            StepDraws::One => (k, None, 1.0),
            StepDraws::Halves => (2 * k, Some(2 * k + 1), 0.5),
            StepDraws::Averaged => (k, Some(k + 1), 0.25),
        };
        StepNoise {
            step,
            also,
            share,
            ..nz
        }
    }
}

/// A buffer of `n` positions, sized within what was reserved.
pub(crate) fn sized(v: &mut Vec<Vec3>, n: usize) -> &mut [Vec3] {
    v.resize(n, [0.0; 3]);
    v
}

/// Reserves `n` positions in each of `bufs`, fallibly.
pub(crate) fn reserve_all(bufs: &mut [&mut Vec<Vec3>], n: usize) -> Result<(), SimError> {
    for b in bufs.iter_mut() {
        b.try_reserve_exact(n.saturating_sub(b.len()))
            .map_err(|_| SimError::OutOfMemory {
                what: "the scheme's buffers",
                bytes: 24 * n as u64,
            })?;
    }
    Ok(())
}

macro_rules! schemes {
    ($($(#[$doc:meta])* $variant:ident = $name:literal => $ty:ty),+ $(,)?) => {
        /// The schemes a case can name (`integrator.scheme`).
        #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
        #[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
        pub enum SchemeKind {
            $($(#[$doc])* #[cfg_attr(feature = "serde", serde(rename = $name))] $variant,)+
        }

        impl SchemeKind {
            /// Every registered scheme.
            pub const ALL: &'static [SchemeKind] = &[$(SchemeKind::$variant),+];

            /// The drift a case gets when it names none ([`SchemeFacts::DEFAULT_DRIFT`]).
            pub fn default_drift(self) -> Drift {
                match self {
                    $(SchemeKind::$variant => <$ty as SchemeFacts>::DEFAULT_DRIFT,)+
                }
            }

            /// Whether it runs in Regime I ([`SchemeFacts::REGIME_ONE`]).
            pub fn regime_one(self) -> bool {
                match self {
                    $(SchemeKind::$variant => <$ty as SchemeFacts>::REGIME_ONE,)+
                }
            }

            /// Whether it needs a second coupling ([`SchemeFacts::SECOND_COUPLING`]).
            pub fn second_coupling(self) -> bool {
                match self {
                    $(SchemeKind::$variant => <$ty as SchemeFacts>::SECOND_COUPLING,)+
                }
            }

            /// How its step's noise is drawn ([`SchemeFacts::DRAWS`]).
            pub fn draws(self) -> StepDraws {
                match self {
                    $(SchemeKind::$variant => <$ty as SchemeFacts>::DRAWS,)+
                }
            }

            /// The drift it refuses, and why ([`SchemeFacts::REFUSED_DRIFT`]).
            pub fn refused_drift(self) -> Option<(Drift, &'static str)> {
                match self {
                    $(SchemeKind::$variant => <$ty as SchemeFacts>::REFUSED_DRIFT,)+
                }
            }

            /// A new instance of the scheme.
            pub fn make(self) -> Box<dyn Scheme> {
                match self {
                    $(SchemeKind::$variant => Box::new(<$ty>::default()),)+
                }
            }

            /// The name in case files.
            pub fn name(self) -> &'static str {
                match self {
                    $(SchemeKind::$variant => $name,)+
                }
            }
        }
    };
}

schemes! {
    /// Euler-Maruyama (the paper's scheme, the default).
    #[default]
    EulerMaruyama = "euler_maruyama" => EulerMaruyama,
    /// The improved midpoint scheme of Delong et al. 2014 (two solves a step, forces at
    /// the midpoint, the thermal drift built in; Regime II).
    Midpoint = "midpoint" => Midpoint,
    /// Leimkuhler-Matthews: one solve a step, the noise of two steps averaged, forces at
    /// the configurations only, the thermal drift built in (Regime II).
    LeimkuhlerMatthews = "leimkuhler_matthews" => LeimkuhlerMatthews,
}

#[cfg(test)]
mod exact;
#[cfg(test)]
mod tests;
