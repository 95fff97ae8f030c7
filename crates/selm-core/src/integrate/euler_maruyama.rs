//! The Euler-Maruyama scheme of the paper (PHYSICS-NOTES sec. 4; eqs. 7.1, 7.14 in Regime II):
//! X(t + dt) = X + d + integral of u_inf over the step, with d the regime's displacement of
//! the step under the forces at X and this step's noise (Regime II: dt H F + sqrt(2 k_B T dt)
//! R xi; Regime I: the interpolated time integral of the fluid velocity, advanced exactly).

use super::{Scheme, StepContext};
use crate::forces::ForceError;
use crate::geom::Vec3;

/// One solve per step at the start-of-step positions.
#[derive(Clone, Copy, Debug, Default)]
pub struct EulerMaruyama;

impl Scheme for EulerMaruyama {
    fn name(&self) -> &'static str {
        "euler_maruyama"
    }

    fn advance(
        &mut self,
        ctx: &mut StepContext<'_>,
        displacement: &mut [Vec3],
    ) -> Result<(), ForceError> {
        let (x, cell, noise) = (ctx.positions, ctx.cell, ctx.noise);
        let forces = ctx.forced.then_some(ctx.forces);
        ctx.displace(x, cell, forces, noise, displacement);
        Ok(())
    }
}
