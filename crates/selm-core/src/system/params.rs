//! The parameters of a run besides particles and forces, and their validation: the one
//! place the physical ranges are checked, with errors that name the case's key path.

use super::guards::Guards;
use crate::error::SimError;
use crate::hydro::{FluidParams, Regime};
use crate::integrate::{Drift, SchemeKind};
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
    /// Whether the scheme adds the thermal drift k_B T div_X H.
    pub drift: Drift,
    /// Time step [ns].
    pub dt: f64,
    /// Seed of all random streams.
    pub seed: u64,
    /// How the frame is sheared in time.
    pub shear: ShearProtocol,
    /// Per-step checks.
    pub guards: Guards,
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
            drift: Drift::None,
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
                "shear.segment.duration" => "give the segment's duration [ns] > 0",
                "shear.segment.omega" => "give the segment's angular frequency w [rad/ns] > 0",
                "shear.segment.decay" => "give the amplitude's decay rate [1/ns] >= 0",
                "shear.stress" => {
                    "give the target shear stress sigma0 [amu nm^-1 ns^-2] (negative shears \
                     the other way)"
                }
                "shear.duration" => "give the creep's duration [ns] > 0",
                "shear.recovery" => "give the recovery's duration [ns] (0: none)",
                "shear.rate_cap" => "give the largest |gamma_dot| [1/ns] > 0",
                "shear.max_rate" => "give the largest |gamma_dot| [1/ns] the function reaches",
                "shear.response_time" => "give the controller's response time [ns] > 0",
                f if f.starts_with("shear.segment") => "give a finite number",
                _ => "the shear starts at that time (0: with the first step)",
            };
            return Err(SimError::param(field, v, format!("{reason}; {fix}")));
        }
        if let crate::shear::ShearProtocol::Schedule(sch) = &self.shear {
            if sch.has_step() && !matches!(self.regime, crate::hydro::Regime::QuasiSteady) {
                return Err(SimError::param(
                    "shear.segment",
                    "a step",
                    "a step strain moves every point affinely in one step, which Regime I's \
                     fluid velocity state does not follow (its affine jump is not implemented); \
                     use integrator.regime = \"quasi_steady\", or a short steady segment",
                ));
            }
        }
        self.check_integrator()?;
        self.check_derived()?;
        if self.shear.is_sheared() {
            let [n1, _, n3] = self.grid.n;
            if n1 % n3 != 0 {
                return Err(SimError::param(
                    "mesh.cells",
                    format!("{:?}", self.grid.n),
                    format!(
                        "under shear N1 must be a multiple of N3 (row m3 of a field moves by \
                         m3 N1/N3 cells at a remap, which must be whole); use mesh.cells[0] = \
                         {} or {}",
                        (n1 / n3).max(1) * n3,
                        (n1 / n3 + 1) * n3
                    ),
                ));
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

    /// The scheme and the drift against the regime: both are built for overdamped dynamics
    /// (Regime II); the midpoint scheme carries the drift in its construction.
    fn check_integrator(&self) -> Result<(), SimError> {
        let inertial = matches!(self.regime, Regime::TimeDependent { .. });
        if inertial && !self.scheme.regime_one() {
            let takes: Vec<String> = SchemeKind::ALL
                .iter()
                .filter(|s| s.regime_one())
                .map(|s| format!("scheme = \"{}\"", s.name()))
                .collect();
            return Err(SimError::param(
                "integrator.scheme",
                format!("\"{}\"", self.scheme.name()),
                format!(
                    "Regime I (integrator.regime = \"time_dependent\") advances the fluid \
                     velocity as a state over the whole step with the forces at its start, so \
                     it takes only {}; the {} scheme needs integrator.regime = \"quasi_steady\"",
                    takes.join(" or "),
                    self.scheme.name()
                ),
            ));
        }
        if inertial && self.drift == Drift::Rfd {
            return Err(SimError::param(
                "integrator.drift",
                "\"rfd\"",
                "the thermal drift k_B T div_X H is a term of the overdamped dynamics of \
                 Regime II; Regime I (integrator.regime = \"time_dependent\") moves the \
                 particles with the interpolated fluid velocity and has no such term: use \
                 drift = \"none\" (supported: \"none\", \"rfd\" with \"quasi_steady\")",
            ));
        }
        if let Some((refused, why)) = self.scheme.refused_drift() {
            if self.drift == refused {
                return Err(SimError::param(
                    "integrator.drift",
                    format!("\"{}\"", refused.name()),
                    why,
                ));
            }
        }
        Ok(())
    }

    /// Every quantity the run derives from the inputs, finite and in the normal range (not
    /// overflowing to inf, not underflowing to 0 or a subnormal): cell lengths and volume,
    /// the mass of a mesh cell rho dx^3, the velocity variance of a node k_B T/(rho dx^3),
    /// mu lam at the slowest and fastest mode, the noise amplitudes and the forced response
    /// there, the face displacement per step. The error names the input, its value, the
    /// derived quantity and the fix.
    fn check_derived(&self) -> Result<(), SimError> {
        let g = self.grid;
        let (dx, dt, mu, rho) = (g.dx, self.dt, self.fluid.viscosity, self.fluid.density);
        let kt = self.fluid.kt();
        let n = g.len() as f64;
        let longest = *g.n.iter().max().expect("three axes") as f64;
        // mu lam at the slowest mode (4 sin^2(pi/N) / dx^2 along the longest axis) and at the
        // fastest (12 / dx^2)
        let lam_min = 4.0 * (std::f64::consts::PI / longest).sin().powi(2) / (dx * dx);
        let lam_max = 12.0 / (dx * dx);
        let scale_fix = "the inputs are out of the range a double-precision run can hold; \
                         use units where the mesh spacing, viscosity, density and time step \
                         are within a few hundred orders of magnitude of 1";
        let lengths = g.lengths();
        let mut checks: Vec<(&'static str, f64, &'static str, f64)> = vec![
            ("mesh.spacing", dx, "the cell length L1 = N1 dx", lengths[0]),
            ("mesh.spacing", dx, "the cell length L3 = N3 dx", lengths[2]),
            (
                "mesh.spacing",
                dx,
                "the cell volume L1 L2 L3",
                lengths[0] * lengths[1] * lengths[2],
            ),
            (
                "mesh.spacing",
                dx,
                "the mesh cell volume dx^3",
                g.cell_volume(),
            ),
            (
                "mesh.spacing",
                dx,
                "the fastest mode's lam = 12/dx^2",
                lam_max,
            ),
            ("mesh.spacing", dx, "the slowest mode's lam", lam_min),
            (
                "fluid.viscosity",
                mu,
                "mu lam at the fastest mode",
                mu * lam_max,
            ),
            (
                "fluid.viscosity",
                mu,
                "mu lam at the slowest mode",
                mu * lam_min,
            ),
            (
                "integrator.dt",
                dt,
                "the forced response dt/(N mu lam) at the slowest mode",
                dt / (n * mu * lam_min),
            ),
            (
                "integrator.dt",
                dt,
                "the forced response dt/(N mu lam) at the fastest mode",
                dt / (n * mu * lam_max),
            ),
        ];
        if !matches!(self.regime, crate::hydro::Regime::QuasiSteady) {
            let cell_mass = rho * g.cell_volume();
            checks.push((
                "fluid.density",
                rho,
                "the mass of a mesh cell rho dx^3",
                cell_mass,
            ));
            checks.push((
                "fluid.density",
                rho,
                "the viscous rate mu lam / rho at the fastest mode",
                mu * lam_max / rho,
            ));
            if self.fluid.fluctuations {
                checks.push((
                    "fluid.density",
                    rho,
                    "the velocity variance of a node k_B T/(rho dx^3)",
                    kt / cell_mass,
                ));
                checks.push((
                    "fluid.density",
                    rho,
                    "the kinetic energy scale N k_B T of the fluid",
                    n * kt,
                ));
                // the velocity state is kept as unnormalised transforms: N modes of variance
                // N k_B T/(rho dx^3) each, summed for the kinetic energy
                checks.push((
                    "fluid.density",
                    rho,
                    "the velocity state's sum of squares N^2 k_B T/(rho dx^3)",
                    n * n * (kt / cell_mass),
                ));
            }
        }
        if self.fluid.fluctuations {
            let b2 = 2.0 * kt * dt / (g.cell_volume() * n);
            checks.push((
                "fluid.temperature",
                self.fluid.temperature,
                "the noise variance 2 k_B T dt/(dx^3 N) of a mode",
                b2,
            ));
            checks.push((
                "fluid.temperature",
                self.fluid.temperature,
                "the noise variance of the slowest mode's displacement",
                b2 / (mu * lam_min),
            ));
            checks.push((
                "fluid.temperature",
                self.fluid.temperature,
                "the noise variance of the fastest mode's displacement",
                b2 / (mu * lam_max),
            ));
        }
        for (path, value, what, q) in checks {
            if let Some(how) = crate::error::abnormal(q) {
                return Err(SimError::param(
                    path,
                    value,
                    format!("{what} {how} ({q:e}); {scale_fix}"),
                ));
            }
        }
        let face = self.face_cells_per_step();
        if !face.is_finite() {
            return Err(SimError::param(
                "integrator.dt",
                dt,
                format!(
                    "the sheared face's displacement per step (max rate x N3 x dt) overflows                      ({face:e}); give a smaller dt or shear rate"
                ),
            ));
        }
        Ok(())
    }

    /// Displacement of the top face relative to the bottom per step at the largest rate,
    /// in mesh cells: max |gamma_dot| L3 dt / dx.
    pub fn face_cells_per_step(&self) -> f64 {
        self.shear.max_rate(self.fluid.viscosity) * self.grid.n[2] as f64 * self.dt
    }

    /// The largest face displacement per step accepted, in cells: the kernel's support. Past
    /// it a particle next to the face and its neighbour across it pass each other by more
    /// than a kernel width in one step, so their hydrodynamic coupling is not resolved in
    /// time (above one cell the front ends warn).
    pub fn max_face_cells_per_step(&self) -> f64 {
        self.kernel.width() as f64
    }
}
