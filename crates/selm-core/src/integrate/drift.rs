//! The thermal drift k_B T div_X H of overdamped dynamics whose mobility depends on the
//! configuration (H = J L^-1 S: interpolation J, the solve L^-1, spreading S; PHYSICS-NOTES
//! sec. 4), by random finite differences in the fluctuating-immersed-boundary form of
//! Delong, Balboa Usabiaga, Delgado-Buscalioni, Griffith and Donev (J. Chem. Phys. 140,
//! 134110, 2014):
//!
//!   div_X H = (div_X J) : (L^-1 S) + J L^-1 (div_X S).
//!
//! - The second term: k_B T/delta [S(X + delta/2 W) - S(X - delta/2 W)] W, with W a
//!   standard normal per particle and axis, is spread as point forces beside the step's own
//!   forces: two more spreads into the step's solve, no further solve. Its mean over W is
//!   k_B T div_X S + O(delta^2).
//! - The first term comes from interpolating the step's field at a point correlated with
//!   its noise: the midpoint of a predictor (see `euler_maruyama.rs` and `midpoint.rs`).
//!
//! W is keyed by (seed, step, particle) on its own stream ([`Purpose::Drift`]): independent
//! of the thread count, and regenerated from the step on a resume (nothing to checkpoint).
//! The scale delta = [`RFD_SCALE`] dx: the truncation error is O(delta^2) of a kernel that
//! varies on dx, the rounding error O(eps x / delta) with x up to the box length; at
//! 1e-5 dx both are below 1e-8 of the drift for boxes up to 10^4 dx.

use crate::error::SimError;
use crate::geom::{Cell, Vec3};
use crate::hydro::Sources;
use crate::noise::{Purpose, Streams};
use rayon::prelude::*;

/// Whether a scheme adds the thermal drift (`integrator.drift`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum Drift {
    /// No drift: the paper's scheme, which over-samples the cell centres (the default of
    /// Euler-Maruyama, so that version-1 cases keep their numbers).
    #[default]
    None,
    /// The random finite difference above.
    Rfd,
}

impl Drift {
    pub const ALL: &'static [Drift] = &[Drift::None, Drift::Rfd];

    pub fn name(self) -> &'static str {
        match self {
            Drift::None => "none",
            Drift::Rfd => "rfd",
        }
    }
}

/// delta / dx of the random finite difference.
pub const RFD_SCALE: f64 = 1e-5;

/// The sources of one step's random finite difference: particle i's pair at 2i, 2i + 1.
#[derive(Debug, Default)]
pub struct RandomFiniteDifference {
    positions: Vec<Vec3>,
    forces: Vec<Vec3>,
}

impl RandomFiniteDifference {
    /// Room for the sources of `particles` particles, reserved fallibly.
    pub fn reserve(&mut self, particles: usize) -> Result<(), SimError> {
        let n = 2 * particles;
        let oom = || SimError::OutOfMemory {
            what: "the thermal drift's sources",
            bytes: 48 * n as u64,
        };
        self.positions
            .try_reserve_exact(n.saturating_sub(self.positions.len()))
            .map_err(|_| oom())?;
        self.forces
            .try_reserve_exact(n.saturating_sub(self.forces.len()))
            .map_err(|_| oom())
    }

    /// X +- delta/2 W (wrapped into `cell`) with the forces +- k_B T/delta W, for the
    /// particles at `positions` and the draw of `step`; dx is the mesh spacing.
    pub fn sources(
        &mut self,
        streams: Streams,
        step: u64,
        kt: f64,
        dx: f64,
        positions: &[Vec3],
        cell: &Cell,
    ) -> Sources<'_> {
        let delta = RFD_SCALE * dx;
        let scale = kt / delta;
        let n = 2 * positions.len();
        self.positions.resize(n, [0.0; 3]);
        self.forces.resize(n, [0.0; 3]);
        let key = streams.step_key(Purpose::Drift, step);
        self.positions
            .par_chunks_mut(2)
            .zip(self.forces.par_chunks_mut(2))
            .zip(positions.par_iter())
            .enumerate()
            .with_min_len(512)
            .for_each(|(i, ((x, f), p))| {
                let mut r = crate::noise::Draws::from_key(Streams::item_key(key, i as u64));
                let w = [r.normal(), r.normal(), r.normal()];
                let h = w.map(|v| 0.5 * delta * v);
                x[0] = cell.wrap([p[0] + h[0], p[1] + h[1], p[2] + h[2]]);
                x[1] = cell.wrap([p[0] - h[0], p[1] - h[1], p[2] - h[2]]);
                f[0] = w.map(|v| scale * v);
                f[1] = w.map(|v| -scale * v);
            });
        Sources {
            positions: &self.positions,
            forces: &self.forces,
        }
    }
}
