//! The Leimkuhler-Matthews scheme for overdamped dynamics in Regime II, one solve a step:
//! the noise of a step is the average of two steps' draws, so that consecutive steps share
//! one (Leimkuhler and Matthews, Appl. Math. Res. Express 2013, 34; Leimkuhler, Matthews
//! and Stoltz, IMA J. Numer. Anal. 36, 13, 2016: the "BAOAB limit" of Langevin dynamics):
//!
//!   U = L^-1 [S(X) F(X) + (the drift's sources at X)] dt + (w_n + w_(n+1)) / 2,
//!   Y = X + J(X) U / 2 (with the background flow of the first half step),
//!   d = J(Y) U,
//!
//! w_k the mesh noise of step k (covariance 2 k_B T dt L^-1; each half of the average
//! carries a quarter of it, `StepNoise::share`). With a constant mobility it is
//! X' = X + dt M F(X) + sqrt(2 k_B T dt M) (xi_n + xi_(n+1)) / 2: second order in the
//! sampled distribution for any smooth potential and exact for the harmonic one, with the
//! forces only ever evaluated at the configurations themselves (the midpoint scheme's
//! corrector evaluates them at a predicted point displaced by noise, which a steep
//! repulsion punishes: docs/physics.md).
//!
//! The thermal drift k_B T div_X H = k_B T [(div_X J) : (L^-1 S) + J L^-1 (div_X S)]:
//! - the second term is the random finite difference spread at X ([`super::drift`]);
//! - the first comes in two halves from the correlation of J with the noise w_n: X itself
//!   carries J w_n / 2 from the previous step, so E[J(X) w_n / 2] gives k_B T dt / 2 of it,
//!   and the predictor Y carries J U / 2, whose correlation with U's noise (covariance
//!   k_B T dt L^-1) gives the other k_B T dt / 2.
//!
//! Without the drift the first half would remain alone, a distribution that is neither the
//! paper's nor Boltzmann's: `drift = "none"` is refused. The first step has no previous
//! step (half of the first term is missing once, an O(dt) error of one step), and under
//! shear a remap re-indexes the mesh modes, so the shared draw of that step is not the same
//! field on both sides of it (likewise once per remap). Regime I has no such scheme (see
//! `midpoint.rs`).

use super::euler_maruyama::one_solve_with_drift;
use super::StepDraws;
use super::{reserve_all, Drift, RandomFiniteDifference, Scheme, SchemeFacts, StepContext};
use crate::error::SimError;
use crate::forces::ForceError;
use crate::geom::Vec3;

/// One solve a step with the noise of two steps averaged.
#[derive(Debug, Default)]
pub struct LeimkuhlerMatthews {
    /// J(X) U, then the predictor Y.
    first: Vec<Vec3>,
    mid: Vec<Vec3>,
    rfd: RandomFiniteDifference,
}

impl SchemeFacts for LeimkuhlerMatthews {
    /// The random finite difference: half the drift without it is no scheme at all.
    const DEFAULT_DRIFT: Drift = Drift::Rfd;
    /// Overdamped: the quasi-steady fluid.
    const REGIME_ONE: bool = false;
    /// The predictor's interpolation.
    const SECOND_COUPLING: bool = true;
    const DRAWS: StepDraws = StepDraws::Averaged;
    const REFUSED_DRIFT: Option<(Drift, &'static str)> = Some((
        Drift::None,
        "the Leimkuhler-Matthews scheme shares each step's noise with the next, which \
         carries a part of the thermal drift by itself; without the rest (the random finite \
         difference) it samples a wrong distribution: use drift = \"rfd\" (or leave it out), \
         or scheme = \"euler_maruyama\" for the paper's scheme without drift",
    ));
}

impl Scheme for LeimkuhlerMatthews {
    fn advance(
        &mut self,
        ctx: &mut StepContext<'_>,
        displacement: &mut [Vec3],
    ) -> Result<(), ForceError> {
        let (x, cell) = (ctx.positions, ctx.cell);
        let forces = ctx.forced.then_some(ctx.forces);
        let Some(nz) = ctx.noise else {
            // without fluctuations: Euler's step
            ctx.displace(x, cell, forces, None, displacement);
            return Ok(());
        };
        let noise = Self::DRAWS.of(nz);
        let buffers = (&mut self.first, &mut self.mid);
        one_solve_with_drift(ctx, noise, &mut self.rfd, buffers, displacement);
        Ok(())
    }

    fn reserve(&mut self, particles: usize) -> Result<(), SimError> {
        reserve_all(&mut [&mut self.first, &mut self.mid], particles)?;
        self.rfd.reserve(particles)
    }
}
