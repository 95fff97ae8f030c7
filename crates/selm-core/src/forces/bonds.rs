//! Pair bonds: the harmonic spring (paper eq. 8.11, phi = K/2 (r - l)^2) and the FENE spring
//! (eq. 8.8 with the sign fixed in PHYSICS-NOTES sec. 8: phi = -(1/2) K r0^2 ln(1 - r^2/r0^2)).
//! Bond vectors use the minimum image in the sheared frame (PHYSICS-NOTES sec. 6).

use super::{BondStats, Force, ForceError};
use crate::geom::{norm2, Cell, Vec3};

/// A pair potential phi(r).
pub trait BondPotential: Send + Sync {
    const NAME: &'static str;
    /// Energy and dphi/dr / r at separation r (r2 = r^2); `None` where undefined.
    fn eval(&self, r2: f64) -> Option<(f64, f64)>;
    /// The length that `BondStats::max_ratio` divides by.
    fn reference_length(&self) -> f64;
}

/// phi = K/2 (r - l)^2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Harmonic {
    /// Stiffness K [amu ns^-2].
    pub stiffness: f64,
    /// Rest length l [nm].
    pub rest_length: f64,
}

impl BondPotential for Harmonic {
    const NAME: &'static str = "harmonic";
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
pub struct Fene {
    /// Stiffness K [amu ns^-2].
    pub stiffness: f64,
    /// Maximum extension r0 [nm].
    pub max_extension: f64,
}

impl BondPotential for Fene {
    const NAME: &'static str = "fene";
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

/// A set of pair bonds with one potential.
#[derive(Clone, Debug)]
pub struct Bonds<P: BondPotential> {
    pub pairs: Vec<[usize; 2]>,
    pub potential: P,
}

impl<P: BondPotential> Bonds<P> {
    pub fn new(pairs: Vec<[usize; 2]>, potential: P) -> Self {
        Bonds { pairs, potential }
    }
}

impl<P: BondPotential> Force for Bonds<P> {
    fn name(&self) -> &str {
        P::NAME
    }

    fn accumulate(
        &self,
        positions: &[Vec3],
        cell: &Cell,
        forces: &mut [Vec3],
    ) -> Result<f64, ForceError> {
        let mut energy = 0.0;
        for (b, &[i, j]) in self.pairs.iter().enumerate() {
            let r = cell.separation(positions[i], positions[j]);
            let r2 = norm2(r);
            let (e, g) = self
                .potential
                .eval(r2)
                .ok_or_else(|| ForceError::FeneOverstretched {
                    bond: b,
                    i,
                    j,
                    length: r2.sqrt(),
                    r0: self.potential.reference_length(),
                })?;
            energy += e;
            for k in 0..3 {
                // force on j is -dphi/dr r_hat = -g r
                forces[i][k] += g * r[k];
                forces[j][k] -= g * r[k];
            }
        }
        Ok(energy)
    }

    fn bond_stats(&self, positions: &[Vec3], cell: &Cell) -> Option<BondStats> {
        let mut st = BondStats {
            count: self.pairs.len(),
            ..Default::default()
        };
        if self.pairs.is_empty() {
            return Some(st);
        }
        let refl = self.potential.reference_length();
        for &[i, j] in &self.pairs {
            let r2 = norm2(cell.separation(positions[i], positions[j]));
            st.mean_length_sq += r2;
            st.max_ratio = st.max_ratio.max(r2.sqrt() / refl);
        }
        st.mean_length_sq /= self.pairs.len() as f64;
        Some(st)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Forces equal minus the central-difference gradient of the energy, including for a
    /// bond that straddles the sheared face, and the forces sum to zero.
    fn check_fd<P: BondPotential + Clone>(pot: P) {
        for &s in &[-0.49, 0.0, 0.3] {
            let cell = Cell::new([40.0, 40.0, 40.0], s);
            let pos = vec![[3.0, 5.0, 39.0], [6.0, 3.0, 2.5], [12.0, 9.0, 6.0]];
            let bonds = Bonds::new(vec![[0, 1], [1, 2]], pot.clone());
            let mut f = vec![[0.0; 3]; 3];
            bonds.accumulate(&pos, &cell, &mut f).unwrap();
            let h = 1e-5;
            for p in 0..3 {
                for k in 0..3 {
                    let mut a = pos.clone();
                    let mut b = pos.clone();
                    a[p][k] += h;
                    b[p][k] -= h;
                    let mut sink = vec![[0.0; 3]; 3];
                    let ea = bonds.accumulate(&a, &cell, &mut sink).unwrap();
                    let eb = bonds.accumulate(&b, &cell, &mut sink).unwrap();
                    let fd = -(ea - eb) / (2.0 * h);
                    let scale = f[p][k].abs().max(1.0);
                    assert!(
                        (fd - f[p][k]).abs() < 1e-6 * scale,
                        "{p} {k}: {fd} vs {}",
                        f[p][k]
                    );
                }
            }
            for k in 0..3 {
                let sum: f64 = f.iter().map(|v| v[k]).sum();
                assert!(sum.abs() < 1e-9);
            }
        }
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
