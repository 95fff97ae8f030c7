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

/// Two thermal dimers on harmonic springs (stiffness 1, rest length 0) in an 8^3 cell with
/// dt = 0.05 (the stress-control and strain-function tests).
#[allow(dead_code)]
pub fn thermal_dimers(
    shear: ShearProtocol,
    regime: selm_core::hydro::Regime,
    seed: u64,
) -> selm_core::Simulation {
    use selm_core::forces::{Bonds, Force, Harmonic};
    let mut p = unit_params(8, 0.05, shear, true, seed);
    p.regime = regime;
    let positions = vec![
        [1.0, 2.0, 3.0],
        [2.0, 2.5, 4.0],
        [5.0, 5.0, 5.0],
        [6.0, 4.0, 5.5],
    ];
    let bonds: Vec<Box<dyn Force>> = vec![Box::new(Bonds::new(
        vec![[0, 1], [2, 3]],
        Harmonic {
            stiffness: 1.0,
            rest_length: 0.0,
        },
    ))];
    selm_core::Simulation::new(selm_core::System::new(p, positions, bonds)).unwrap()
}
