//! `selm-core`: the Stochastic Eulerian-Lagrangian Method (Atzberger) on a periodic FFT mesh.
//!
//! The library knows no file formats. A validated [`sim::SimulationParams`] plus particles and
//! force terms is bound into a [`sim::Simulation`] that owns the mesh buffers, FFT plans and
//! random streams. See `docs/ARCHITECTURE.md` for the module map and the data flow of a step.

// Index loops over the three components read like the formulas they implement.
#![allow(clippy::needless_range_loop)]

pub mod builders;
pub mod coupling;
pub mod forces;
pub mod geom;
pub mod hydro;
pub mod kernel;
pub mod mesh;
pub mod noise;
pub mod rheology;
pub mod shear;
pub mod sim;
pub mod simd;
pub mod stokes;
pub mod stress;
pub mod theory;
pub mod timers;
pub mod units;
pub mod validate;

pub use geom::{Cell, Vec3};
pub use hydro::QuasiSteady;
pub use mesh::Grid;
pub use shear::{ShearFrame, ShearProtocol};
pub use sim::{
    FluidParams, GuardWarning, Guards, Observables, Regime, SimError, SimState, Simulation,
    SimulationParams, TopologyEvent,
};
