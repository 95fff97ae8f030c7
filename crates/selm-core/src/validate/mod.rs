//! Built-in physics checks (what `selm validate` runs; the test suite runs them at
//! `Size::Quick`). Each check returns what it measured, what theory expects, the tolerance
//! and the kind of comparison, with the statistical tolerances derived from the sample size
//! in the comments. Behind the `validate` feature: a plain build of the library carries
//! neither these checks nor their linear algebra (nalgebra).
//!
//! - [`coupling`]: kernel moments, adjointness and force conservation, divergence;
//! - [`mobility`]: H symmetric PSD, self mobility and hydrodynamic radius;
//! - [`noise`]: the noise covariance 2 k_B T dt H;
//! - [`dynamics`]: Boltzmann statistics, diffusion, a tracer in shear, Green-Kubo;
//! - [`drift`]: the sub-cell distribution of free particles with and without the drift;
//! - [`pairs`]: the WCA fluid of the pair statistics and its Monte Carlo.

pub mod coupling;
pub mod drift;
pub mod dynamics;
pub mod mobility;
pub mod noise;
pub mod pairs;

pub use coupling::{coupling_identities, divergence_free, kernel_moments};
pub use drift::sub_cell_histogram;
pub use dynamics::{
    fene_dimer_boltzmann, free_particle_msd, hookean_dumbbell_rheology, tracer_in_steady_shear,
};
pub use mobility::{kernel_checks, mobility_symmetric_psd, self_mobility_hasimoto};
pub use noise::noise_covariance;

use crate::geom::{Cell, Vec3};
use crate::hydro::FluidParams;
use crate::noise::{Purpose, Streams};

/// How long the checks may take.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Size {
    /// CI-sized (the test suite): seconds each.
    Quick,
    /// Larger samples and meshes: minutes in all.
    Full,
}

/// How a check compares what it measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CheckKind {
    /// |measured - expected| <= tolerance.
    Within,
    /// |measured| <= tolerance (expected 0).
    Below,
    /// measured >= expected (a lower bound; the tolerance is unused).
    AtLeast,
}

impl CheckKind {
    /// The comparison as the table prints it.
    pub fn symbol(self) -> &'static str {
        match self {
            CheckKind::Within => "+-",
            CheckKind::Below => "<=",
            CheckKind::AtLeast => ">=",
        }
    }
}

/// One line of the validation table.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    pub name: String,
    pub kind: CheckKind,
    pub measured: f64,
    pub expected: f64,
    pub tolerance: f64,
    pub pass: bool,
    /// What was compared, and how the tolerance was set.
    pub detail: String,
}

impl Check {
    pub(crate) fn abs(
        name: &str,
        measured: f64,
        expected: f64,
        tolerance: f64,
        detail: String,
    ) -> Self {
        Check {
            name: name.into(),
            kind: CheckKind::Within,
            measured,
            expected,
            tolerance,
            pass: (measured - expected).abs() <= tolerance && measured.is_finite(),
            detail,
        }
    }
    pub(crate) fn below(name: &str, measured: f64, tolerance: f64, detail: String) -> Self {
        Check {
            name: name.into(),
            kind: CheckKind::Below,
            measured,
            expected: 0.0,
            tolerance,
            pass: measured.abs() <= tolerance && measured.is_finite(),
            detail,
        }
    }
    pub(crate) fn at_least(name: &str, measured: f64, bound: f64, detail: String) -> Self {
        Check {
            name: name.into(),
            kind: CheckKind::AtLeast,
            measured,
            expected: bound,
            tolerance: 0.0,
            pass: measured >= bound,
            detail,
        }
    }
}

/// Reference cell-averaged 6 pi mu dx mu_self of the Peskin 4-point kernel
/// (PHYSICS-NOTES sec. 9).
pub const SELF_MOBILITY_REFERENCE: [(usize, f64); 4] = [
    (16, 0.621481),
    (32, 0.708632),
    (36, 0.718420),
    (64, 0.752775),
];
/// Hydrodynamic radius of the Peskin 4-point kernel, cell-averaged, in dx.
pub const HYDRODYNAMIC_RADIUS: f64 = 1.2546;

/// A fluid with mu = rho = 1 at temperature k_B T = kt.
pub(crate) fn unit_fluid(kt: f64) -> FluidParams {
    FluidParams {
        viscosity: 1.0,
        density: 1.0,
        temperature: kt / crate::units::BOLTZMANN,
        fluctuations: true,
    }
}

pub(crate) fn random_positions(n: usize, cell: &Cell, streams: &Streams, step: u64) -> Vec<Vec3> {
    (0..n)
        .map(|i| {
            let mut r = streams.rng(Purpose::Validation, step, i as u64);
            cell.to_physical([
                r.uniform() * cell.lengths[0],
                r.uniform() * cell.lengths[1],
                r.uniform() * cell.lengths[2],
            ])
        })
        .collect()
}

/// Runs every check.
pub fn run_all(size: Size) -> Vec<Check> {
    let mut out = kernel_moments();
    out.extend(coupling_identities());
    out.extend(divergence_free());
    out.extend(mobility_symmetric_psd(size));
    out.extend(self_mobility_hasimoto(size));
    out.extend(kernel_checks(size));
    out.extend(noise_covariance(size));
    out.extend(fene_dimer_boltzmann(size));
    out.extend(sub_cell_histogram(size));
    out.push(free_particle_msd(size));
    out.extend(tracer_in_steady_shear(size));
    out.extend(hookean_dumbbell_rheology(size));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::{Drift, SchemeKind};

    fn assert_pass(checks: &[Check]) {
        for c in checks {
            eprintln!(
                "{:<45} measured {:>12.6e} expected {:>12.6e} tol {:>10.3e} {} | {}",
                c.name, c.measured, c.expected, c.tolerance, c.pass, c.detail
            );
        }
        for c in checks {
            assert!(
                c.pass,
                "{}: measured {} expected {} tolerance {} ({})",
                c.name, c.measured, c.expected, c.tolerance, c.detail
            );
        }
    }

    #[test]
    #[ignore = "tier 2 (.ci/tier2): 64k steps of 100 dumbbells, a minute and a half"]
    fn hookean_dumbbells_green_kubo_matches_nemd() {
        assert_pass(&hookean_dumbbell_rheology(Size::Quick));
    }

    #[test]
    fn tracer_in_steady_shear_follows_foister_van_de_ven() {
        assert_pass(&tracer_in_steady_shear(Size::Quick));
    }

    /// Foister-van de Ven with every kernel and both schemes (with and without drift).
    #[test]
    #[ignore = "tier 2 (.ci/tier2): 9 tracer runs of 30k steps, a minute"]
    fn tracer_in_steady_shear_with_every_kernel_and_scheme() {
        for kernel in crate::kernel::KernelKind::ALL {
            for (scheme, drift) in [
                (SchemeKind::EulerMaruyama, Drift::None),
                (SchemeKind::EulerMaruyama, Drift::Rfd),
                (SchemeKind::Midpoint, Drift::Rfd),
            ] {
                assert_pass(&dynamics::tracer_in_steady_shear_with(
                    Size::Quick,
                    *kernel,
                    scheme,
                    drift,
                ));
            }
        }
    }

    #[test]
    fn kernel_and_coupling_identities() {
        let mut v = kernel_moments();
        v.extend(coupling_identities());
        v.extend(divergence_free());
        assert_pass(&v);
    }

    #[test]
    fn mobility_is_symmetric_positive_semidefinite() {
        assert_pass(&mobility_symmetric_psd(Size::Quick));
    }

    #[test]
    fn self_mobility_matches_hasimoto() {
        assert_pass(&self_mobility_hasimoto(Size::Quick));
    }

    #[test]
    fn noise_covariance_is_two_kt_dt_h() {
        assert_pass(&noise_covariance(Size::Quick));
    }

    #[test]
    #[ignore = "tier 2 (.ci/tier2): 64 dimers x 100k steps, a minute and a half"]
    fn fene_dimers_sample_boltzmann() {
        assert_pass(&fene_dimer_boltzmann(Size::Quick));
    }

    /// FENE dimers with the thermal drift: Euler-Maruyama at dt = 0.0625 and the midpoint
    /// and Leimkuhler-Matthews schemes at 8 times that dt sample the radial distribution
    /// (Leimkuhler-Matthews measured: <Q^2> -0.14 +- 0.49 %, distribution 0.42 % against a
    /// resolution of 0.91 %) to within what the run
    /// resolves (X^2/g - dof below 3 s.d. of its null spread), where Euler-Maruyama without
    /// the drift shows an error of 1.10 % equivalent at dt = 0.0625 (resolution 0.94 %) and
    /// 1.66 % at 0.25 (docs/physics.md, "Accuracy against dt"). The same simulated time
    /// (25 000) for both; fixed seed, so the same numbers on every machine.
    #[test]
    #[ignore = "tier 2 (.ci/tier2): 64 dimers x 400k steps, x 50k midpoint and x 50k Leimkuhler-Matthews steps, 4 minutes"]
    fn fene_dimers_sample_boltzmann_with_the_drift() {
        for (scheme, dt, steps) in [
            (SchemeKind::EulerMaruyama, 0.0625, 400_000),
            (SchemeKind::Midpoint, 0.5, 50_000),
            (SchemeKind::LeimkuhlerMatthews, 0.5, 50_000),
        ] {
            let (checks, e) = dynamics::fene_dimer_boltzmann_with(scheme, Drift::Rfd, dt, steps);
            assert_pass(&checks);
            eprintln!(
                "{} dt {dt}: <Q^2> {:+.3} % +- {:.3} %, distribution {:.3} % (resolution {:.3} %)",
                scheme.name(),
                100.0 * e.q2,
                100.0 * e.q2_se,
                100.0 * e.distribution,
                100.0 * e.resolution
            );
            assert!(
                e.distribution <= e.resolution,
                "{}: distribution error {} above the resolution {}",
                scheme.name(),
                e.distribution,
                e.resolution
            );
        }
    }

    #[test]
    fn every_kernel_follows_hasimoto_and_rpy_and_keeps_its_invariance() {
        assert_pass(&kernel_checks(Size::Quick));
    }

    /// Prints the kernel table of docs/physics.md (tier 2: minutes).
    #[test]
    #[ignore = "tier 2 (.ci/tier2): the kernel table, minutes"]
    fn kernel_table() {
        for k in crate::kernel::KernelKind::ALL {
            let p = mobility::kernel_properties(*k, Size::Full);
            eprintln!("{p}");
            // the radius the mobility operator reports is this fit's
            assert!(
                (p.radius - k.hydrodynamic_radius()).abs() < 5e-4,
                "{}: fit {} against the table's {}",
                k.name(),
                p.radius,
                k.hydrodynamic_radius()
            );
        }
    }

    #[test]
    #[ignore = "tier 2 (.ci/tier2): 5 runs of 2048 free particles x 12k-24k steps, 2 minutes"]
    fn free_particles_fill_the_cell_uniformly_only_with_the_drift() {
        assert_pass(&sub_cell_histogram(Size::Quick));
    }

    #[test]
    fn free_particle_diffuses_with_self_mobility() {
        assert_pass(&[free_particle_msd(Size::Quick)]);
    }
}
