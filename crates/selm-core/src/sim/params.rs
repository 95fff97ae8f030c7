//! The parameters of a run besides particles and forces, and their validation: the one
//! place the physical ranges are checked, with errors that name the case's key path.

use super::guards::Guards;
use crate::forces::ForceError;
use crate::geom::Vec3;
use crate::hydro::{FluidParams, Regime};
use crate::integrate::SchemeKind;
use crate::kernel::KernelKind;
use crate::mesh::Grid;
use crate::shear::ShearProtocol;

/// Everything a run needs besides particles and forces.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimulationParams {
    pub grid: Grid,
    /// The immersed-boundary kernel of the coupling.
    pub kernel: KernelKind,
    pub fluid: FluidParams,
    /// How the fluid is treated.
    pub regime: Regime,
    /// How the particles are advanced.
    pub scheme: SchemeKind,
    /// Time step [ns].
    pub dt: f64,
    /// Seed of all random streams.
    pub seed: u64,
    /// How the frame is sheared in time.
    pub shear: ShearProtocol,
    /// Per-step checks.
    pub guards: Guards,
}

/// Why parameters were refused or a run stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// A parameter out of range; `path` is its key path in a case.
    #[error("{path}: {value} is not allowed: {reason}")]
    Param {
        path: String,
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

impl SimError {
    pub(crate) fn param(path: &str, value: impl ToString, reason: impl Into<String>) -> Self {
        SimError::Param {
            path: path.to_string(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }
}

impl SimulationParams {
    /// Regime II with Euler-Maruyama, the default kernel and its default guards, no shear.
    pub fn new(grid: Grid, fluid: FluidParams, dt: f64, seed: u64) -> Self {
        SimulationParams {
            grid,
            kernel: KernelKind::default(),
            fluid,
            regime: Regime::QuasiSteady,
            scheme: SchemeKind::default(),
            dt,
            seed,
            shear: ShearProtocol::None,
            guards: Guards::default(),
        }
    }

    /// Checks the physical ranges; errors name the case's key path.
    pub fn validate(&self) -> Result<(), SimError> {
        let width = self.kernel.width();
        for (a, &n) in self.grid.n.iter().enumerate() {
            if n < width {
                return Err(SimError::param(
                    ["mesh.cells[0]", "mesh.cells[1]", "mesh.cells[2]"][a],
                    n,
                    format!(
                        "the {width}-point kernel \"{}\" spans {width} nodes, so the mesh needs \
                         at least {width} per axis (use {} or more)",
                        self.kernel.name(),
                        2 * width
                    ),
                ));
            }
        }
        let positive = [
            (
                "mesh.spacing",
                self.grid.dx,
                "give the mesh spacing dx [nm]",
            ),
            (
                "fluid.viscosity",
                self.fluid.viscosity,
                "water is 6.0221e5 amu/(nm ns)",
            ),
            (
                "fluid.density",
                self.fluid.density,
                "water is 602.21 amu/nm^3",
            ),
            (
                "fluid.temperature",
                self.fluid.temperature,
                "give T [K]; to switch thermal noise off set fluid.fluctuations = false",
            ),
            ("integrator.dt", self.dt, "give the time step [ns]"),
        ];
        for (f, v, fix) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(SimError::param(
                    f,
                    v,
                    format!("must be a finite number > 0; {fix}"),
                ));
            }
        }
        if let Err((field, v, reason)) = self.shear.validate() {
            let fix = match field {
                "shear.rate" => {
                    "give gamma_dot [1/ns] > 0: the flow is +x1 at x3 > 0 (to shear the other \
                     way, mirror the case along x1); for no shear use protocol = \"none\""
                }
                "shear.amplitude" => "give the strain amplitude gamma0 > 0",
                "shear.omega" => "give the angular frequency w [rad/ns] > 0",
                _ => "the shear starts at that time (0: with the first step)",
            };
            return Err(SimError::param(field, v, format!("{reason}; {fix}")));
        }
        if self.shear.is_sheared() {
            let [n1, _, n3] = self.grid.n;
            if n1 % n3 != 0 {
                return Err(SimError::Param {
                    path: "mesh.cells".into(),
                    value: format!("{:?}", self.grid.n),
                    reason: format!(
                        "under shear N1 must be a multiple of N3 (row m3 of a field moves by \
                         m3 N1/N3 cells at a remap, which must be whole); use mesh.cells[0] = \
                         {} or {}",
                        (n1 / n3).max(1) * n3,
                        (n1 / n3 + 1) * n3
                    ),
                });
            }
            let cells = self.face_cells_per_step();
            let limit = self.max_face_cells_per_step();
            if cells > limit {
                return Err(SimError::param(
                    "integrator.dt",
                    self.dt,
                    format!(
                        "at the largest shear rate the sheared face moves {cells:.3} mesh cells \
                         per step (rate x L3 x dt / dx), past the limit of {limit} (the \
                         kernel's width); use dt <= {:.4e} or a smaller rate",
                        limit * self.dt / cells
                    ),
                ));
            }
        }
        if let Err((field, v, reason)) = self.guards.check() {
            return Err(SimError::param(field, v, reason));
        }
        Ok(())
    }

    /// Displacement of the top face relative to the bottom per step at the largest rate,
    /// in mesh cells: max |gamma_dot| L3 dt / dx.
    pub fn face_cells_per_step(&self) -> f64 {
        self.shear.max_rate() * self.grid.n[2] as f64 * self.dt
    }

    /// The largest face displacement per step accepted, in cells: the kernel's support. Past
    /// it a particle next to the face and its neighbour across it pass each other by more
    /// than a kernel width in one step, so their hydrodynamic coupling is not resolved in
    /// time (above one cell the front ends warn).
    pub fn max_face_cells_per_step(&self) -> f64 {
        self.kernel.width() as f64
    }
}
