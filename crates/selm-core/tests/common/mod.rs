//! Shared by the integration tests: a cubic mesh with dx = 1 in units where mu = rho = 1
//! and k_B T = 1.

use selm_core::{FluidParams, Grid, ShearProtocol, SimulationParams};

pub fn unit_params(
    n: usize,
    dt: f64,
    shear: ShearProtocol,
    thermal: bool,
    seed: u64,
) -> SimulationParams {
    let fluid = FluidParams {
        viscosity: 1.0,
        density: 1.0,
        temperature: 1.0 / selm_core::units::BOLTZMANN,
        fluctuations: thermal,
    };
    SimulationParams {
        shear,
        ..SimulationParams::new(Grid::new([n, n, n], 1.0), fluid, dt, seed)
    }
}
