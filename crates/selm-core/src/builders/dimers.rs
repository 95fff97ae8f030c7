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

/// Samples r from P(r) ~ r^2 exp(-phi(r)/k_B T) by rejection in log space on the support
/// where the log-density is within 40 of its maximum (found on a grid of 4000 points), so
/// no parameter overflows it. A density narrower than the grid (a bond too stiff to have any
/// thermal spread at this resolution) is not sampled: after 10^5 rejections the bond takes
/// its most probable length.
struct LengthSampler {
    lo: f64,
    hi: f64,
    log_max: f64,
    mode: f64,
}

impl LengthSampler {
    fn log_density<P: BondPotential>(pot: &P, kt: f64, r: f64) -> f64 {
        match pot.eval(r * r) {
            Some((e, _)) if r > 0.0 => {
                let v = 2.0 * r.ln() - e / kt;
                if v.is_nan() {
                    f64::NEG_INFINITY
                } else {
                    v
                }
            }
            _ => f64::NEG_INFINITY,
        }
    }

    fn new<P: BondPotential>(pot: &P, kt: f64) -> Self {
        let mut r_max = pot.reference_length().max(f64::MIN_POSITIVE);
        if !(kt > 0.0 && r_max.is_finite()) {
            return LengthSampler {
                lo: 0.0,
                hi: 0.0,
                log_max: 0.0,
                mode: 0.0,
            };
        }
        // grow the range until the tail is negligible (or the potential ends, FENE)
        for _ in 0..60 {
            let tail = Self::log_density(pot, kt, r_max);
            let mid = Self::log_density(pot, kt, 0.5 * r_max);
            if pot.eval(r_max * r_max).is_none() || tail < mid - 40.0 {
                break;
            }
            r_max *= 1.5;
        }
        let grid = 4000;
        let h = r_max / grid as f64;
        let logs: Vec<f64> = (0..=grid)
            .map(|k| Self::log_density(pot, kt, h * k as f64))
            .collect();
        let (kmax, log_max) =
            logs.iter()
                .enumerate()
                .fold(
                    (0, f64::NEG_INFINITY),
                    |acc, (k, &v)| if v > acc.1 { (k, v) } else { acc },
                );
        if !log_max.is_finite() {
            return LengthSampler {
                lo: 0.0,
                hi: 0.0,
                log_max: 0.0,
                mode: 0.0,
            };
        }
        let inside: Vec<usize> = (0..=grid).filter(|&k| logs[k] > log_max - 40.0).collect();
        let lo = h * inside.first().copied().unwrap_or(kmax).saturating_sub(1) as f64;
        let hi = (h * (inside.last().copied().unwrap_or(kmax) + 1) as f64).min(r_max);
        LengthSampler {
            lo,
            hi,
            // 5 % margin for a maximum between grid points
            log_max: log_max + 0.05,
            mode: h * kmax as f64,
        }
    }

    fn sample<P: BondPotential>(&self, pot: &P, kt: f64, u: &mut impl FnMut() -> f64) -> f64 {
        if self.hi <= self.lo {
            return self.mode; // T = 0 or no density: the bond at its minimum
        }
        for _ in 0..100_000 {
            let r = self.lo + u() * (self.hi - self.lo);
            if u().ln() < Self::log_density(pot, kt, r) - self.log_max {
                return r;
            }
        }
        self.mode
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::forces::{Fene, GaussianWell, Harmonic};

    /// The sampled bond lengths follow r^2 exp(-phi/kT): <r^2> of a FENE spring is
    /// 3 r0^2/(b + 5), of a harmonic spring with rest length 0 3 kT/K; 20000 draws give
    /// <r^2> to about sqrt(2/3 / 20000) = 0.6 % (4 s.e. = 2.3 %). Stiff and extreme
    /// parameters do not hang.
    #[test]
    fn lengths_follow_the_boltzmann_distribution() {
        let kt = 2.0;
        let cell = Cell::new([1000.0; 3], 0.0);
        let st = Streams::new(3);
        let fene = Fene {
            stiffness: 8.0,
            max_extension: 6.0,
        }; // b = 144
        let (pos, pairs) = random_dimers(20_000, &fene, kt, &cell, &st, 0);
        let mean = |pos: &[Vec3], pairs: &[[usize; 2]]| {
            pairs
                .iter()
                .map(|&[i, j]| crate::geom::norm2(cell.separation(pos[i], pos[j])))
                .sum::<f64>()
                / pairs.len() as f64
        };
        let b = 8.0 * 36.0 / kt;
        let want = 3.0 * 36.0 / (b + 5.0);
        let got = mean(&pos, &pairs);
        assert!(
            (got / want - 1.0).abs() < 0.023,
            "FENE <r^2> {got} vs {want}"
        );
        let h = Harmonic {
            stiffness: 0.5,
            rest_length: 0.0,
        };
        let (pos, pairs) = random_dimers(20_000, &h, kt, &cell, &st, 0);
        let got = mean(&pos, &pairs);
        assert!(
            (got / (3.0 * kt / 0.5) - 1.0).abs() < 0.023,
            "harmonic <r^2> {got}"
        );
        // a spring far too stiff to sample, and an overflowing well: no hang, finite lengths
        let stiff = Harmonic {
            stiffness: 1e30,
            rest_length: 3.0,
        };
        let (pos, _) = random_dimers(3, &stiff, kt, &cell, &st, 0);
        assert!(pos.iter().all(|p| p.iter().all(|v| v.is_finite())));
        let well = GaussianWell {
            stiffness: 1e300,
            rest_length: 30.0,
            width: 5.0,
            break_at: 3.0,
        };
        let (pos, _) = random_dimers(3, &well, kt, &cell, &st, 0);
        assert!(pos.iter().all(|p| p.iter().all(|v| v.is_finite())));
    }
}
