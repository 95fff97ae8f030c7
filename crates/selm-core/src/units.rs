//! The declared unit system (PHYSICS-NOTES sec. 1): mass amu, length nm, time ns,
//! temperature K. Every number the library takes or returns is in these units.

/// Boltzmann's constant [amu nm^2 ns^-2 K^-1].
pub const BOLTZMANN: f64 = 8.3145e3;
/// Dynamic viscosity of water [amu nm^-1 ns^-1].
pub const WATER_VISCOSITY: f64 = 6.0221e5;
/// Mass density of water [amu nm^-3].
pub const WATER_DENSITY: f64 = 602.21;
/// One stress unit, amu nm^-1 ns^-2, in pascal.
pub const STRESS_UNIT_PA: f64 = 1.6605;
/// Name of the unit system, written into outputs.
pub const UNIT_SYSTEM: &str = "amu-nm-ns-K";
