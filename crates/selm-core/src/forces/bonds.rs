//! Pair bonds: the harmonic spring (paper eqs. 8.11, 8.17: phi = K/2 (r - l)^2, with a rest
//! length per bond for the vesicle), the FENE spring (eq. 8.8 with the sign fixed in
//! PHYSICS-NOTES sec. 8: phi = -(1/2) K r0^2 ln(1 - r^2/r0^2)) and the breakable Gaussian
//! well of the gel (eq. 8.19, attractive: phi = -sigma^2 K exp(-(r - r0)^2 / (2 sigma^2)),
//! broken irreversibly once |r - r0| > 3 sigma). Bond vectors use the minimum image in the
//! sheared frame (PHYSICS-NOTES sec. 6).

use super::{Active, BondStats, BrokenTuple, Force, ForceError, TupleVisitor};
use crate::geom::{add, norm2, Cell, Vec3};

/// A pair potential phi(r).
pub trait BondPotential: Send + Sync {
    /// Energy and dphi/dr / r at separation r (r2 = r^2); `None` where undefined.
    fn eval(&self, r2: f64) -> Option<(f64, f64)>;
    /// The length that `BondStats::max_ratio` divides by.
    fn reference_length(&self) -> f64;
    /// Whether the potential has a maximum extension (its reference length), which the
    /// guards watch.
    const LIMITED: bool = false;
    /// Whether a bond of length r breaks (irreversibly).
    fn breaks(&self, _r: f64) -> bool {
        false
    }
    /// Whether [`BondPotential::breaks`] can return true.
    const BREAKABLE: bool = false;
}

/// phi = K/2 (r - l)^2.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Harmonic {
    /// Stiffness K [amu ns^-2].
    pub stiffness: f64,
    /// Rest length l [nm] (a case's default: 0).
    #[cfg_attr(feature = "serde", serde(default))]
    pub rest_length: f64,
}

impl BondPotential for Harmonic {
    #[inline]
    fn eval(&self, r2: f64) -> Option<(f64, f64)> {
        let r = r2.sqrt();
        let ext = r - self.rest_length;
        let e = 0.5 * self.stiffness * ext * ext;
        if self.rest_length == 0.0 {
            return Some((e, self.stiffness));
        }
        if r == 0.0 {
            // direction undefined, force magnitude K l: no preferred direction, take zero
            return Some((e, 0.0));
        }
        Some((e, self.stiffness * ext / r))
    }
    fn reference_length(&self) -> f64 {
        if self.rest_length > 0.0 {
            self.rest_length
        } else {
            1.0
        }
    }
}

/// phi = -(1/2) K r0^2 ln(1 - r^2/r0^2), r < r0.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Fene {
    /// Stiffness K [amu ns^-2].
    pub stiffness: f64,
    /// Maximum extension r0 [nm].
    pub max_extension: f64,
}

impl BondPotential for Fene {
    const LIMITED: bool = true;
    #[inline]
    fn eval(&self, r2: f64) -> Option<(f64, f64)> {
        let r02 = self.max_extension * self.max_extension;
        let x = 1.0 - r2 / r02;
        if x <= 0.0 || !x.is_finite() {
            return None;
        }
        Some((-0.5 * self.stiffness * r02 * x.ln(), self.stiffness / x))
    }
    fn reference_length(&self) -> f64 {
        self.max_extension
    }
}

/// phi = -sigma^2 K exp(-(r - r0)^2 / (2 sigma^2)): harmonic with stiffness K near r0,
/// a well of depth sigma^2 K; the bond breaks once |r - r0| > `break_at` sigma.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct GaussianWell {
    /// K [amu ns^-2].
    pub stiffness: f64,
    /// r0 [nm].
    pub rest_length: f64,
    /// sigma [nm].
    pub width: f64,
    /// Breaking threshold in units of sigma (the paper's 3, a case's default).
    #[cfg_attr(feature = "serde", serde(default = "three"))]
    pub break_at: f64,
}

#[cfg(feature = "serde")]
fn three() -> f64 {
    3.0
}

impl BondPotential for GaussianWell {
    #[inline]
    fn eval(&self, r2: f64) -> Option<(f64, f64)> {
        let r = r2.sqrt();
        let x = r - self.rest_length;
        let s2 = self.width * self.width;
        let ex = (-0.5 * x * x / s2).exp();
        let e = -s2 * self.stiffness * ex;
        if r == 0.0 {
            return Some((e, 0.0));
        }
        // dphi/dr = K (r - r0) exp(...)
        Some((e, self.stiffness * x * ex / r))
    }
    fn reference_length(&self) -> f64 {
        self.rest_length
    }
    fn breaks(&self, r: f64) -> bool {
        (r - self.rest_length).abs() > self.break_at * self.width
    }
    const BREAKABLE: bool = true;
}

/// A set of pair bonds, each with its own potential (of one kind); broken bonds stay in the
/// list, inactive, so bond indices are stable for the event log.
#[derive(Clone, Debug)]
pub struct Bonds<P: BondPotential> {
    name: String,
    pairs: Vec<[usize; 2]>,
    potentials: Vec<P>,
    active: Active,
}

impl<P: BondPotential + Clone> Bonds<P> {
    /// Bonds sharing one potential, named after it.
    pub fn new(pairs: Vec<[usize; 2]>, potential: P) -> Self {
        let n = pairs.len();
        Bonds::each(pairs, vec![potential; n])
    }
}

impl<P: BondPotential> Bonds<P> {
    /// Bonds with a potential each (e.g. the vesicle's rest lengths).
    pub fn each(pairs: Vec<[usize; 2]>, potentials: Vec<P>) -> Self {
        assert_eq!(pairs.len(), potentials.len(), "one potential per bond");
        let n = pairs.len();
        Bonds {
            name: "bonds".to_string(),
            pairs,
            potentials,
            active: Active::all(n),
        }
    }
    /// The name used in outputs (stress columns, events): a term is "bonds" until named
    /// (the model names each after its type).
    pub fn named(mut self, name: &str) -> Self {
        self.name = name.to_string();
        self
    }
    pub fn pairs(&self) -> &[[usize; 2]] {
        &self.pairs
    }
    pub fn potentials(&self) -> &[P] {
        &self.potentials
    }
    pub fn is_active(&self, bond: usize) -> bool {
        self.active.is(bond)
    }

    fn active_bonds(&self) -> impl Iterator<Item = (usize, [usize; 2], &P)> {
        self.pairs
            .iter()
            .zip(&self.potentials)
            .enumerate()
            .filter(|(b, _)| self.active.is(*b))
            .map(|(b, (pair, p))| (b, *pair, p))
    }

    /// r = x_j - x_i, its potential's (energy, dphi/dr / r), or the overstretch error.
    #[inline]
    fn eval(
        &self,
        b: usize,
        [i, j]: [usize; 2],
        p: &P,
        positions: &[Vec3],
        cell: &Cell,
    ) -> Result<(Vec3, f64, f64), ForceError> {
        let r = cell.separation(positions[i], positions[j]);
        let r2 = norm2(r);
        let (e, g) = p.eval(r2).ok_or_else(|| ForceError::FeneOverstretched {
            bond: b,
            i,
            j,
            length: r2.sqrt(),
            r0: p.reference_length(),
        })?;
        Ok((r, e, g))
    }
}

impl<P: BondPotential> Force for Bonds<P> {
    fn name(&self) -> &str {
        &self.name
    }

    fn accumulate(
        &self,
        positions: &[Vec3],
        cell: &Cell,
        forces: &mut [Vec3],
    ) -> Result<f64, ForceError> {
        let mut energy = 0.0;
        for (b, pair, p) in self.active_bonds() {
            let (r, e, g) = self.eval(b, pair, p, positions, cell)?;
            let [i, j] = pair;
            energy += e;
            for k in 0..3 {
                // force on i is +dphi/dr r_hat = g r, on j the opposite
                forces[i][k] += g * r[k];
                forces[j][k] -= g * r[k];
            }
        }
        Ok(energy)
    }

    fn bond_stats(&self, positions: &[Vec3], cell: &Cell) -> Option<BondStats> {
        let mut st = BondStats::default();
        for (_, [i, j], p) in self.active_bonds() {
            let r = cell.separation(positions[i], positions[j]);
            let r2 = norm2(r);
            st.count += 1;
            st.mean_length_sq += r2;
            st.max_ratio = st.max_ratio.max(r2.sqrt() / p.reference_length());
            for a in 0..3 {
                for c in 0..3 {
                    st.extension_sum[a][c] += r[a] * r[c];
                }
            }
        }
        if st.count > 0 {
            st.mean_length_sq /= st.count as f64;
        }
        Some(st)
    }

    fn for_each_tuple(
        &self,
        positions: &[Vec3],
        cell: &Cell,
        visit: TupleVisitor<'_>,
    ) -> Result<(), ForceError> {
        for (b, pair, p) in self.active_bonds() {
            let (r, _, g) = self.eval(b, pair, p, positions, cell)?;
            let xi = positions[pair[0]];
            let fi = [g * r[0], g * r[1], g * r[2]];
            visit(&pair, &[xi, add(xi, r)], &[fi, [-fi[0], -fi[1], -fi[2]]]);
        }
        Ok(())
    }

    fn has_virial(&self) -> bool {
        true
    }

    fn max_extension_ratio(
        &self,
        positions: &[Vec3],
        cell: &Cell,
    ) -> Option<(f64, usize, [usize; 2])> {
        if !P::LIMITED {
            return None;
        }
        let mut worst: Option<(f64, usize, [usize; 2])> = None;
        for (b, [i, j], p) in self.active_bonds() {
            let r = norm2(cell.separation(positions[i], positions[j])).sqrt();
            let ratio = r / p.reference_length();
            if worst.is_none_or(|w| ratio > w.0) {
                worst = Some((ratio, b, [i, j]));
            }
        }
        worst
    }

    fn break_tuples(&mut self, positions: &[Vec3], cell: &Cell, out: &mut Vec<BrokenTuple>) {
        for b in 0..self.pairs.len() {
            if !self.active.is(b) {
                continue;
            }
            let [i, j] = self.pairs[b];
            let r = norm2(cell.separation(positions[i], positions[j])).sqrt();
            if self.potentials[b].breaks(r) {
                self.active.remove(b);
                out.push(BrokenTuple {
                    term: self.name.clone(),
                    tuple: b,
                    particles: vec![i, j],
                    length: r,
                });
            }
        }
    }

    fn active_tuples(&self) -> usize {
        self.active.count()
    }

    fn may_break(&self) -> bool {
        P::BREAKABLE
    }

    fn active_flags(&self) -> Vec<bool> {
        self.active.flags()
    }

    fn set_active_flags(&mut self, flags: &[bool]) -> bool {
        self.active.set(flags)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::forces::check_gradient;

    /// Forces equal minus the central-difference gradient of the energy, including for a
    /// bond that straddles the sheared face, and the forces sum to zero.
    fn check_fd<P: BondPotential + Clone>(pot: P) {
        for &s in &[-0.49, 0.0, 0.3, 0.5] {
            let cell = Cell::new([40.0, 40.0, 40.0], s);
            let pos = vec![[3.0, 5.0, 39.0], [6.0, 3.0, 2.5], [12.0, 9.0, 6.0]];
            let bonds = Bonds::new(vec![[0, 1], [1, 2]], pot.clone());
            check_gradient(&bonds, &pos, &cell, 1e-5, 1e-7);
        }
    }

    #[test]
    fn gaussian_well_is_minus_gradient_and_breaks_past_three_widths() {
        let well = GaussianWell {
            stiffness: 2.0,
            rest_length: 3.0,
            width: 0.5,
            break_at: 3.0,
        };
        check_fd(well);
        // harmonic with stiffness K near r0: phi(r0 + x) + sigma^2 K ~ K x^2 / 2
        let (e0, _) = well.eval(9.0).unwrap();
        let (e1, _) = well.eval(3.01f64.powi(2)).unwrap();
        assert!(((e1 - e0) - 0.5 * 2.0 * 1e-4).abs() < 1e-7);
        let cell = Cell::new([40.0; 3], 0.2);
        let mut bonds = Bonds::new(vec![[0, 1], [1, 2]], well).named("link");
        // bond 0 at r0 + 1.4 (intact) across the sheared face x3 = L3, bond 1 at r0 + 1.6
        // > 3 sigma (breaks)
        let x0 = [1.0, 1.0, 39.0];
        let x1 = cell.wrap(add(x0, [0.0, 0.0, 4.4]));
        let pos = vec![x0, x1, add(x1, [4.6, 0.0, 0.0])];
        let r01 = norm2(cell.separation(x0, x1)).sqrt();
        assert!((r01 - 4.4).abs() < 1e-12, "{r01}");
        let mut out = Vec::new();
        bonds.break_tuples(&pos, &cell, &mut out);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].term, "link");
        assert_eq!(out[0].tuple, 1);
        assert_eq!(out[0].particles, vec![1, 2]);
        assert!((out[0].length - 4.6).abs() < 1e-12);
        assert_eq!(bonds.active_tuples(), 1);
        // broken for good: no force, no energy, even back at rest length
        let back = vec![pos[0], x1, add(x1, [3.0, 0.0, 0.0])];
        let mut f = vec![[0.0; 3]; 3];
        bonds.accumulate(&back, &cell, &mut f).unwrap();
        assert_eq!(f[2], [0.0; 3]);
        bonds.break_tuples(&back, &cell, &mut out);
        assert_eq!(out.len(), 1);
    }

    #[test]
    fn harmonic_force_is_minus_gradient() {
        check_fd(Harmonic {
            stiffness: 3.0,
            rest_length: 2.0,
        });
        check_fd(Harmonic {
            stiffness: 3.0,
            rest_length: 0.0,
        });
        // a rest length per bond
        let cell = Cell::new([40.0; 3], -0.3);
        let pos = vec![[3.0, 5.0, 39.0], [6.0, 3.0, 2.5], [12.0, 9.0, 6.0]];
        let each = Bonds::each(
            vec![[0, 1], [1, 2]],
            vec![
                Harmonic {
                    stiffness: 3.0,
                    rest_length: 1.0,
                },
                Harmonic {
                    stiffness: 5.0,
                    rest_length: 7.0,
                },
            ],
        );
        check_gradient(&each, &pos, &cell, 1e-5, 1e-7);
    }

    #[test]
    fn fene_force_is_minus_gradient_and_overstretch_is_an_error() {
        check_fd(Fene {
            stiffness: 3.0,
            max_extension: 30.0,
        });
        let cell = Cell::new([40.0, 40.0, 40.0], 0.0);
        let bonds = Bonds::new(
            vec![[0, 1]],
            Fene {
                stiffness: 1.0,
                max_extension: 5.0,
            },
        );
        let mut f = vec![[0.0; 3]; 2];
        let err = bonds
            .accumulate(&[[0.0; 3], [5.0, 0.0, 0.0]], &cell, &mut f)
            .unwrap_err();
        assert!(matches!(err, ForceError::FeneOverstretched { bond: 0, .. }));
        assert!(err.to_string().contains("maximum extension"));
    }
}
