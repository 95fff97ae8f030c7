//! The hydrodynamic regimes on one mesh: spread, forward FFT, a pass over the Fourier modes,
//! inverse FFT, interpolate.
//! - [`QuasiSteady`] (Regime II, paper sec. 7): the displacement dt H F + R xi with
//!   H = Gamma P (mu lam)^-1 P Lambda (eq. 7.3/7.15) and R xi of covariance 2 k_B T dt H
//!   (eqs. 7.10, 7.14), in O(N log N + M). The integrator and the `mobility` tools both go
//!   through [`QuasiSteady::solve`], so what the tools report is what the dynamics uses.
//! - [`TimeDependent`] (Regime I, paper secs. 5-6, notes sec. 5): the fluid velocity is a
//!   state kept in Fourier space, advanced exactly per mode with the particle forcing and
//!   the thermal noise ([`crate::stokes::Stokes::advance_unsteady`]); particles move by the
//!   interpolated time integral of the velocity over the step.
//!
//! Both share the mesh pipeline ([`Mesh`]): one model, two regimes. A time-stepping scheme
//! sees a regime through [`Hydrodynamics`] (bound once from a [`Regime`] and a kernel by
//! [`Regime::bind`]) and gets from it the displacement of a step; the noise of a step has
//! one shape, [`StepNoise`], from which each regime draws its own fluctuations.

mod mesh;
pub mod mobility;
mod quasi_steady;
pub mod reference;
mod time_dependent;

pub use quasi_steady::QuasiSteady;
pub use time_dependent::TimeDependent;

use crate::error::SimError;
use crate::geom::{Cell, Vec3};
use crate::kernel::{Kernel, KernelKind, KernelVisitor};
use crate::mesh::Grid;
use crate::noise::Streams;
use crate::shear::ShearFrame;
use crate::timers::StageTimers;
use rustfft::num_complex::Complex64;

/// The thermal noise of one step: the random streams, the step that keys them and k_B T.
/// Each regime derives its amplitudes from it and dt (Regime II: sqrt(2 k_B T dt / (dx^3 N))
/// per unnormalised mode; Regime I: the equilibrium variance N k_B T / (rho dx^3) of a mode).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepNoise {
    pub streams: Streams,
    /// The key of the draw: the step, for a scheme that solves once a step.
    pub step: u64,
    /// k_B T [amu nm^2 ns^-2].
    pub kt: f64,
    /// Regime II only: the key of a second, independent draw added to the first: the
    /// second half step of a midpoint step (whose predictor drew the first alone), or the
    /// next step's draw that the Leimkuhler-Matthews scheme averages with this one's.
    pub also: Option<u64>,
    /// The covariance each draw carries, as a fraction of 2 k_B T dt H for the solve's dt:
    /// 1 for one draw of the whole step, 1/2 for each half of a midpoint step, 1/4 for each
    /// of the two steps' draws the Leimkuhler-Matthews scheme averages.
    pub share: f64,
}

impl StepNoise {
    /// One draw keyed by `step`.
    pub fn new(streams: Streams, step: u64, kt: f64) -> Self {
        StepNoise {
            streams,
            step,
            kt,
            also: None,
            share: 1.0,
        }
    }
}

/// Point forces spread into a solve beside the particles' own, and not interpolated at:
/// the random finite difference of the thermal drift.
#[derive(Clone, Copy, Debug)]
pub struct Sources<'a> {
    pub positions: &'a [Vec3],
    pub forces: &'a [Vec3],
}

/// One solve as a scheme asks for it: particles at `positions` in the frame `cell`, under
/// `forces` (`None`: none; spreading and the forward FFT are skipped unless there are
/// sources) and `sources`, over a step of `dt`, with `noise`.
#[derive(Clone, Copy, Debug)]
pub struct Solve<'a> {
    pub positions: &'a [Vec3],
    pub cell: &'a Cell,
    pub forces: Option<&'a [Vec3]>,
    pub sources: Option<Sources<'a>>,
    pub dt: f64,
    pub noise: Option<StepNoise>,
    /// Whether the field will be interpolated again ([`Hydrodynamics::interpolate_last`]):
    /// then it is made whole at once (the same bits).
    pub interpolate_again: bool,
}

impl<'a> Solve<'a> {
    /// A solve without sources.
    pub fn new(
        positions: &'a [Vec3],
        cell: &'a Cell,
        forces: Option<&'a [Vec3]>,
        dt: f64,
        noise: Option<StepNoise>,
    ) -> Self {
        Solve {
            positions,
            cell,
            forces,
            sources: None,
            dt,
            noise,
            interpolate_again: false,
        }
    }
}

/// How the fluid is treated: the choice a case makes with `integrator.regime` (or the
/// version-1 `integrator.type`).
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

/// What the fluid of a run is to the scheme that moves the particles.
pub trait Hydrodynamics: Send {
    fn grid(&self) -> Grid;
    /// The displacement of each particle over a step of dt in the frame of `cell`: the
    /// response to `forces` (`None`: no forces this step; spreading and the forward FFT are
    /// skipped) plus the thermal fluctuations of `noise`.
    #[allow(clippy::too_many_arguments)]
    fn displace(
        &mut self,
        positions: &[Vec3],
        cell: &Cell,
        forces: Option<&[Vec3]>,
        dt: f64,
        noise: Option<StepNoise>,
        out: &mut [Vec3],
        timers: &mut StageTimers,
    ) {
        self.solve(Solve::new(positions, cell, forces, dt, noise), out, timers);
    }
    /// The displacement of each particle of one [`Solve`] (sources spread with the
    /// forces, not interpolated at).
    fn solve(&mut self, solve: Solve<'_>, out: &mut [Vec3], timers: &mut StageTimers);
    /// The displacement field of the last step interpolated at `positions` in the frame
    /// `cell` (the field stays attached to its mesh nodes).
    fn interpolate_last(
        &mut self,
        positions: &[Vec3],
        cell: &Cell,
        out: &mut [Vec3],
        timers: &mut StageTimers,
    );
    /// After a remap of the frame by `shift` images: what the regime keeps (the field of the
    /// last step, the velocity state) re-indexed to the new frame (exact: a permutation).
    fn remap(&mut self, frame: &ShearFrame, shift: i64);
    /// The mesh displacement field of the last step (m1 fastest) [nm].
    fn displacement_field(&mut self) -> &[Vec<f64>; 3];
    /// The fluid velocity on the mesh now [nm/ns] (Regime II: the last step's displacement
    /// field over dt, the velocity averaged over that step).
    fn velocity_field(&mut self, dt: f64) -> [Vec<f64>; 3];
    /// Kinetic energy of the fluid (by default 0: a fluid that carries no state).
    fn kinetic_energy(&self) -> f64 {
        0.0
    }
    /// The fluid's state as reals (what a checkpoint keeps; by default empty, as for
    /// Regime II).
    fn fluid_state(&self) -> Vec<f64> {
        Vec::new()
    }
    /// Restores [`Hydrodynamics::fluid_state`]; on a length that does not fit, the length
    /// it needs (and nothing changed). By default only the empty state fits.
    fn set_fluid_state(&mut self, flat: &[f64]) -> Result<(), usize> {
        if flat.is_empty() {
            Ok(())
        } else {
            Err(0)
        }
    }
    /// Whether the mesh may work row by row where the particles are few (on by default;
    /// the same bits either way).
    fn set_row_index(&mut self, on: bool);
    /// Room for the stencils (and row index) of `particles` particles and of `extra`
    /// further positions (sources and re-interpolations), reserved fallibly.
    fn reserve(&mut self, particles: usize, extra: usize) -> Result<(), SimError>;
    /// Regime I's velocity state, for its own outputs and checks.
    fn unsteady(&self) -> Option<&dyn UnsteadyFluid> {
        None
    }
    fn unsteady_mut(&mut self) -> Option<&mut dyn UnsteadyFluid> {
        None
    }
}

/// The velocity state of Regime I (unnormalised Fourier coefficients of the three
/// components, half spectrum, k1 fastest) and what is measured on it.
pub trait UnsteadyFluid {
    fn state(&self) -> &[Vec<Complex64>; 3];
    fn state_mut(&mut self) -> &mut [Vec<Complex64>; 3];
    /// Total fluid momentum rho dx^3 sum_m w_m (the n = 0 mode).
    fn momentum(&self) -> Vec3;
    /// The velocity spectrum by shells of |n|: (shell, stored modes, mean |w_k|^2 over its
    /// equilibrium value), 1 at equilibrium.
    fn shell_spectrum(&self, strain: f64, kt: f64) -> Vec<(usize, usize, f64)>;
}

/// The fluid of a run: density, viscosity and temperature as the regimes need them.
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
        crate::units::BOLTZMANN * self.temperature
    }
}

impl Regime {
    /// The regime's solver on `grid` with the kernel `kernel`.
    /// The regime's solver on `grid` with the kernel `kernel`; its large buffers are
    /// allocated fallibly (an error names what could not be had).
    pub fn bind(
        self,
        kernel: KernelKind,
        grid: Grid,
        fluid: &FluidParams,
    ) -> Result<Box<dyn Hydrodynamics>, SimError> {
        struct Bind(Regime, Grid, FluidParams);
        impl KernelVisitor for Bind {
            type Output = Result<Box<dyn Hydrodynamics>, SimError>;
            fn visit<K: Kernel<W>, const W: usize>(self) -> Self::Output {
                let Bind(regime, grid, fluid) = self;
                Ok(match regime {
                    Regime::QuasiSteady => {
                        Box::new(QuasiSteady::<K, W>::try_new(grid, fluid.viscosity)?)
                    }
                    Regime::TimeDependent { keep_mean } => {
                        Box::new(TimeDependent::<K, W>::try_new(
                            grid,
                            fluid.viscosity,
                            fluid.density,
                            keep_mean,
                        )?)
                    }
                })
            }
        }
        kernel.visit(Bind(self, grid, *fluid))
    }

    pub fn name(self) -> &'static str {
        match self {
            Regime::QuasiSteady => "quasi_steady",
            Regime::TimeDependent { .. } => "time_dependent",
        }
    }
}

/// Which axes the mesh pipeline transforms around the Fourier-space step.
#[derive(Clone, Copy)]
enum Axes {
    All,
    Planes,
}
