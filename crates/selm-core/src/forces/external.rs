//! A constant external force on a set of particles (for tests of drift and mobility). Its
//! total is not zero, so the periodic solve (which removes n = 0) answers with the
//! Hasimoto back-flow; cases must opt in to that explicitly.

use super::{Force, ForceError};
use crate::geom::{Cell, Vec3};

#[derive(Clone, Debug, PartialEq)]
pub struct ConstantForce {
    pub particles: Vec<usize>,
    /// Force on each listed particle [amu nm ns^-2].
    pub force: Vec3,
}

impl Force for ConstantForce {
    fn name(&self) -> &str {
        "external"
    }
    fn accumulate(&self, _: &[Vec3], _: &Cell, forces: &mut [Vec3]) -> Result<f64, ForceError> {
        for &i in &self.particles {
            for k in 0..3 {
                forces[i][k] += self.force[k];
            }
        }
        Ok(0.0)
    }
    fn net_force(&self) -> Vec3 {
        let n = self.particles.len() as f64;
        [self.force[0] * n, self.force[1] * n, self.force[2] * n]
    }
}
