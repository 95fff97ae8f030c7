//! The Euler-Maruyama scheme of the paper (PHYSICS-NOTES sec. 4; eqs. 7.1, 7.14 in Regime II):
//! X(t + dt) = X + d + integral of u_inf over the step, with d the regime's displacement of
//! the step under the forces at X and this step's noise (Regime II: dt H F + sqrt(2 k_B T dt)
//! R xi; Regime I: the interpolated time integral of the fluid velocity, advanced exactly).
//!
//! With the thermal drift (`integrator.drift = "rfd"`, Regime II) it is the simple midpoint
//! scheme of Delong et al. 2014 (J. Chem. Phys. 140, 134110, sec. III.B), still one solve a
//! step: the field U of the step (forces and drift sources spread at X, the noise of dt) is
//! interpolated at X for a predictor X* = X + J(X) U / 2 (with the background flow of the
//! first half step), and again at X* for the step, d = J(X*) U. The correlation of J(X*)
//! with the noise in U gives (div_X J) : (L^-1 S) k_B T dt (see [`super::drift`]); the
//! forces stay those at X, so the scheme stays first order.

use super::StepDraws;
use super::{reserve_all, sized, Drift, RandomFiniteDifference, Scheme, SchemeFacts, StepContext};
use crate::error::SimError;
use crate::forces::ForceError;
use crate::geom::Vec3;
use crate::hydro::{Solve, StepNoise};

/// One solve per step at the start-of-step positions.
#[derive(Debug, Default)]
pub struct EulerMaruyama {
    /// With the drift: J(X) U, then the predictor X*.
    first: Vec<Vec3>,
    mid: Vec<Vec3>,
    rfd: RandomFiniteDifference,
}

impl SchemeFacts for EulerMaruyama {
    /// None: the paper's scheme, so version-1 cases keep their numbers.
    const DEFAULT_DRIFT: Drift = Drift::None;
    const REGIME_ONE: bool = true;
    /// Only with the drift (its predictor), which reserves the coupling anyway.
    const SECOND_COUPLING: bool = false;
    const DRAWS: StepDraws = StepDraws::One;
}

impl Scheme for EulerMaruyama {
    fn advance(
        &mut self,
        ctx: &mut StepContext<'_>,
        displacement: &mut [Vec3],
    ) -> Result<(), ForceError> {
        let (x, cell, noise) = (ctx.positions, ctx.cell, ctx.noise);
        let forces = ctx.forced.then_some(ctx.forces);
        let Some(nz) = noise.filter(|_| ctx.drift == Drift::Rfd) else {
            ctx.displace(x, cell, forces, noise, displacement);
            return Ok(());
        };
        one_solve_with_drift(
            ctx,
            nz,
            &mut self.rfd,
            (&mut self.first, &mut self.mid),
            displacement,
        );
        Ok(())
    }

    fn reserve(&mut self, particles: usize) -> Result<(), SimError> {
        reserve_all(&mut [&mut self.first, &mut self.mid], particles)?;
        self.rfd.reserve(particles)
    }
}

/// The one-solve step with the thermal drift (Euler-Maruyama's, and Leimkuhler-Matthews's
/// with its averaged noise): the field U of the forces and the drift's sources at X and
/// `noise` is interpolated at X, the predictor is X* = X + J(X) U / 2 with the background
/// flow of the first half step, and the step is d = J(X*) U. `buffers`: J(X) U and X*.
pub(super) fn one_solve_with_drift(
    ctx: &mut StepContext<'_>,
    noise: StepNoise,
    rfd: &mut RandomFiniteDifference,
    buffers: (&mut Vec<Vec3>, &mut Vec<Vec3>),
    displacement: &mut [Vec3],
) {
    let (x, cell) = (ctx.positions, ctx.cell);
    let forces = ctx.forced.then_some(ctx.forces);
    let m = x.len();
    let sources = rfd.sources(noise.streams, ctx.step, noise.kt, ctx.dx(), x, cell);
    let first = sized(buffers.0, m);
    let solve = Solve {
        positions: x,
        cell,
        forces,
        sources: Some(sources),
        dt: ctx.dt,
        noise: Some(noise),
        interpolate_again: true,
    };
    ctx.solve(solve, first);
    let mid = sized(buffers.1, m);
    for ((p, xi), d) in mid.iter_mut().zip(x).zip(first.iter()) {
        *p = ctx.moved_half(*xi, d.map(|v| 0.5 * v));
    }
    let mid_cell = ctx.mid_cell;
    ctx.interpolate_last(mid, &mid_cell, displacement);
}
