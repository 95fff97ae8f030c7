//! The improved midpoint scheme of Delong, Balboa Usabiaga, Delgado-Buscalioni, Griffith
//! and Donev (J. Chem. Phys. 140, 134110, 2014, sec. III.C) for overdamped dynamics in
//! Regime II, two solves a step:
//!
//! 1. predictor: d1 = the displacement over dt/2 under the forces at X and the noise W1 of
//!    the first half step (covariance 2 k_B T (dt/2) H); X* = X + d1 with the background
//!    flow of the first half step, in the frame of the step's middle;
//! 2. corrector: d = the displacement over dt at X*, in that frame, under the forces at X*
//!    and the drift's sources at X* (see [`super::drift`]), with the noise W1 + W2 of both
//!    half steps (each of covariance 2 k_B T (dt/2) H, together that of dt). The step is
//!    X + d with the background flow of the whole step.
//!
//! Deterministically it is the explicit midpoint rule (second order); the noise of the
//! predictor reappears in the corrector, which makes J(X*) carry the (div_X J) part of the
//! drift, and the spread random finite difference carries the rest. Without fluctuations
//! it is the midpoint rule alone. Regime I has no such scheme: its fluid velocity is a state
//! advanced exactly over the step with the forces frozen at its start, and the overdamped
//! drift this scheme is built around is not a term of the inertial dynamics.

use super::StepDraws;
use super::{reserve_all, sized, Drift, RandomFiniteDifference, Scheme, SchemeFacts, StepContext};
use crate::error::SimError;
use crate::forces::ForceError;
use crate::geom::Vec3;
use crate::hydro::{Solve, StepNoise};

/// Predictor-corrector with forces at the midpoint.
#[derive(Debug, Default)]
pub struct Midpoint {
    half: Vec<Vec3>,
    mid: Vec<Vec3>,
    forces: Vec<Vec3>,
    rfd: RandomFiniteDifference,
}

impl SchemeFacts for Midpoint {
    /// The random finite difference: the scheme is built around it.
    const DEFAULT_DRIFT: Drift = Drift::Rfd;
    /// Its half-step solve needs the quasi-steady fluid.
    const REGIME_ONE: bool = false;
    /// The midpoint's interpolation.
    const SECOND_COUPLING: bool = true;
    const DRAWS: StepDraws = StepDraws::Halves;
    const REFUSED_DRIFT: Option<(Drift, &'static str)> = Some((
        Drift::None,
        "the midpoint scheme re-interpolates at its midpoint, which carries half of the \
         thermal drift; without the other half (the spread random finite difference) it \
         samples a wrong distribution: use drift = \"rfd\" (or leave it out), or scheme = \
         \"euler_maruyama\" for the paper's scheme without drift",
    ));
}

impl Scheme for Midpoint {
    fn advance(
        &mut self,
        ctx: &mut StepContext<'_>,
        displacement: &mut [Vec3],
    ) -> Result<(), ForceError> {
        let (x, cell, noise, step) = (ctx.positions, ctx.cell, ctx.noise, ctx.step);
        let m = x.len();
        let forces = ctx.forced.then_some(ctx.forces);
        // the two half steps' draws, keyed 2 step and 2 step + 1
        let first = noise.map(|nz| StepNoise {
            step: 2 * step,
            also: None,
            share: 1.0,
            ..nz
        });
        let half = sized(&mut self.half, m);
        let predictor = Solve::new(x, cell, forces, 0.5 * ctx.dt, first);
        ctx.solve(predictor, half);
        let mid = sized(&mut self.mid, m);
        for ((p, xi), d) in mid.iter_mut().zip(x).zip(half.iter()) {
            *p = ctx.moved_half(*xi, *d);
        }
        let mid_cell = ctx.mid_cell;
        let f = sized(&mut self.forces, m);
        let mid_forces = if ctx.forced {
            ctx.forces_at(mid, &mid_cell, f)?;
            Some(&*f)
        } else {
            None
        };
        let sources = noise.map(|nz| {
            self.rfd
                .sources(nz.streams, step, nz.kt, ctx.dx(), mid, &mid_cell)
        });
        let both = noise.map(|nz| Self::DRAWS.of(nz));
        let corrector = Solve {
            positions: mid,
            cell: &mid_cell,
            forces: mid_forces,
            sources,
            dt: ctx.dt,
            noise: both,
            interpolate_again: false,
        };
        ctx.solve(corrector, displacement);
        Ok(())
    }

    fn reserve(&mut self, particles: usize) -> Result<(), SimError> {
        reserve_all(
            &mut [&mut self.half, &mut self.mid, &mut self.forces],
            particles,
        )?;
        self.rfd.reserve(particles)
    }
}
