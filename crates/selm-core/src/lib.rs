//! `selm-core`: the Stochastic Eulerian-Lagrangian Method (Atzberger) on a periodic FFT mesh.
//!
//! The library knows no file formats. A validated [`System`] (parameters, particles, force
//! terms; built by hand or from a [`model::Model`] description) is bound into a
//! [`Simulation`] that owns the mesh buffers, FFT plans, the time-stepping scheme and the
//! random streams. See `docs/ARCHITECTURE.md` for the module map and the data flow of a step.

// The engine's modules (coupling, hydro, mesh, noise, stokes, timers) are public for the
// benchmarks, the validation and the front ends' tools, and hidden from the docs.
// Index loops over the three components read like the formulas they implement.
#![allow(clippy::needless_range_loop)]

pub mod analysis;
pub mod builders;
pub mod correlator;
#[doc(hidden)]
pub mod coupling;
pub mod error;
pub mod forces;
pub mod geom;
#[doc(hidden)]
pub mod hydro;
pub mod integrate;
pub mod kernel;
#[doc(hidden)]
pub mod mesh;
pub mod model;
#[doc(hidden)]
pub mod noise;
pub mod rheology;
pub mod segments;
pub mod shear;
pub mod sim;
pub(crate) mod simd;
#[doc(hidden)]
pub mod stokes;
pub mod stress;
pub mod system;
pub(crate) mod tagged;
pub mod theory;
#[doc(hidden)]
pub mod timers;
pub mod units;
#[cfg(feature = "validate")]
pub mod validate;

pub use error::SimError;
pub use geom::{Cell, Vec3};
pub use hydro::{FluidParams, Hydrodynamics, QuasiSteady, Regime, StepNoise};
pub use integrate::{Drift, SchemeKind};
pub use kernel::KernelKind;
pub use mesh::Grid;
pub use shear::{ShearFrame, ShearProtocol};
pub use sim::{GuardWarning, Observables, SimState, Simulation, TopologyEvent};
pub use system::{GuardKind, Guards, Particles, SimulationParams, Species, System};
