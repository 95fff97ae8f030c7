//! `random_dimers`: first bead uniform in the cell, bond vector with a
//! uniformly random orientation and a length drawn from the equilibrium distribution
//! P(r) dr ~ r^2 exp(-phi(r)/k_B T) dr of the bond potential (rejection sampling against its
//! maximum located on a fine grid), so a run starts at equilibrium.

use crate::forces::BondPotential;
use crate::geom::{add, Cell, Vec3};
use crate::noise::{Purpose, Streams};

/// Positions (two per dimer, consecutive) and bond pairs of `count` dimers.
pub fn random_dimers<P: BondPotential>(
    count: usize,
    potential: &P,
    kt: f64,
    cell: &Cell,
    streams: &Streams,
    first_index: usize,
) -> (Vec<Vec3>, Vec<[usize; 2]>) {
    let sampler = LengthSampler::new(potential, kt);
    let mut pos = Vec::with_capacity(2 * count);
    let mut pairs = Vec::with_capacity(count);
    for d in 0..count {
        let mut rng = streams.rng(Purpose::Builder, first_index as u64, d as u64);
        let q = [
            rng.uniform() * cell.lengths[0],
            rng.uniform() * cell.lengths[1],
            rng.uniform() * cell.lengths[2],
        ];
        let x0 = cell.to_physical(q);
        let r = sampler.sample(potential, kt, &mut || rng.uniform());
        // uniform direction: z = cos(theta) uniform in [-1, 1]
        let z = 2.0 * rng.uniform() - 1.0;
        let ph = 2.0 * std::f64::consts::PI * rng.uniform();
        let s = (1.0 - z * z).max(0.0).sqrt();
        let v = [r * s * ph.cos(), r * s * ph.sin(), r * z];
        let i = first_index + 2 * d;
        pos.push(cell.wrap(x0));
        pos.push(cell.wrap(add(x0, v)));
        pairs.push([i, i + 1]);
    }
    (pos, pairs)
}

struct LengthSampler {
    r_max: f64,
    p_max: f64,
}

impl LengthSampler {
    fn new<P: BondPotential>(pot: &P, kt: f64) -> Self {
        if kt <= 0.0 {
            return LengthSampler {
                r_max: 0.0,
                p_max: 0.0,
            };
        }
        // the support: up to where the Boltzmann factor is negligible (or r0 for FENE)
        let mut r_max = pot.reference_length();
        let density = |r: f64| match pot.eval(r * r) {
            Some((e, _)) => r * r * (-e / kt).exp(),
            None => 0.0,
        };
        // grow the range until the tail is negligible
        for _ in 0..60 {
            let d = density(r_max);
            if pot.eval(r_max * r_max).is_none() || d < 1e-12 * density(0.5 * r_max).max(1e-300) {
                break;
            }
            r_max *= 1.5;
        }
        let grid = 4000;
        let mut p_max: f64 = 0.0;
        for k in 0..=grid {
            p_max = p_max.max(density(r_max * k as f64 / grid as f64));
        }
        LengthSampler {
            r_max,
            p_max: p_max * 1.05,
        }
    }

    fn sample<P: BondPotential>(&self, pot: &P, kt: f64, u: &mut impl FnMut() -> f64) -> f64 {
        if self.p_max <= 0.0 {
            return 0.0; // T = 0: the bond at its minimum (zero length for FENE)
        }
        loop {
            let r = u() * self.r_max;
            if let Some((e, _)) = pot.eval(r * r) {
                if u() * self.p_max < r * r * (-e / kt).exp() {
                    return r;
                }
            }
        }
    }
}
