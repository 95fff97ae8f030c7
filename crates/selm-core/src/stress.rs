//! The effective macroscopic stress of the microstructure (paper sec. 8.1, eqs. 8.1-8.7,
//! 8.16; PHYSICS-NOTES sec. 7): for every n-body term, the plane-averaged force transmitted
//! across cuts of the periodic cell, eq. 8.6, which for internal forces equals the virial
//! sigma = -(1/V) sum over tuples sum_j f_j (x) x_j with the members of each tuple unwrapped
//! consistently (the minimum image in the sheared frame, so Lees-Edwards images are
//! handled). sigma[l][z]: force component l across planes of normal z; tension positive.
//! Split by term (eq. 8.16); the isotropic -n k_B T I is not included (it does not enter
//! shear stress or normal-stress differences).

use crate::forces::{Force, ForceError, Mat3};
use crate::geom::{Cell, Vec3};

/// The stress of each term with a virial, and their sum [amu nm^-1 ns^-2].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Stress {
    /// (term name, sigma) for every internal term, in the order of the terms.
    pub parts: Vec<(String, Mat3)>,
    pub total: Mat3,
}

impl Stress {
    /// The first component that is not finite: ("TERM_COMPONENT", value).
    pub fn first_non_finite(&self) -> Option<(String, f64)> {
        self.parts
            .iter()
            .map(|(n, m)| (n.as_str(), m))
            .chain([("total", &self.total)])
            .find_map(|(n, m)| {
                voigt(m)
                    .iter()
                    .zip(VOIGT)
                    .find(|(v, _)| !v.is_finite())
                    .map(|(v, c)| (format!("{n}_{c}"), *v))
            })
    }
}

/// The names of the six components [`voigt`] returns, in its order (outputs use them).
pub const VOIGT: [&str; 6] = ["xx", "yy", "zz", "xy", "xz", "yz"];

/// The terms that have a stress of their own (a virial), in the order [`Stress::parts`]
/// lists them: what a stress output's columns are.
pub fn stress_terms(terms: &[Box<dyn Force>]) -> impl Iterator<Item = &dyn Force> + '_ {
    terms.iter().filter(|t| t.has_virial()).map(|t| t.as_ref())
}

/// The six independent components in the order xx, yy, zz, xy, xz, yz (11, 22, 33, 12, 13,
/// 23), each the symmetric part (the potentials here are rotation invariant, so sigma is
/// symmetric to round-off).
pub fn voigt(s: &Mat3) -> [f64; 6] {
    let sym = |a: usize, b: usize| 0.5 * (s[a][b] + s[b][a]);
    [s[0][0], s[1][1], s[2][2], sym(0, 1), sym(0, 2), sym(1, 2)]
}

/// Each stress term's sigma = W/V at these positions, handed to `each`, and their sum.
fn term_stresses(
    terms: &[Box<dyn Force>],
    positions: &[Vec3],
    cell: &Cell,
    mut each: impl FnMut(&dyn Force, Mat3),
) -> Result<Mat3, ForceError> {
    let v = cell.volume();
    let mut total = [[0.0; 3]; 3];
    for t in stress_terms(terms) {
        let s = t.virial(positions, cell)?.map(|row| row.map(|x| x / v));
        for a in 0..3 {
            for b in 0..3 {
                total[a][b] += s[a][b];
            }
        }
        each(t, s);
    }
    Ok(total)
}

/// The total stress of the terms at these positions, allocating nothing (what a step under
/// stress control needs): [`stress`]'s total to the bit.
pub fn total(
    terms: &[Box<dyn Force>],
    positions: &[Vec3],
    cell: &Cell,
) -> Result<Mat3, ForceError> {
    term_stresses(terms, positions, cell, |_, _| {})
}

/// The stress of the terms at these positions.
pub fn stress(
    terms: &[Box<dyn Force>],
    positions: &[Vec3],
    cell: &Cell,
) -> Result<Stress, ForceError> {
    let mut parts = Vec::new();
    let total = term_stresses(terms, positions, cell, |t, s| {
        parts.push((t.name().to_string(), s))
    })?;
    Ok(Stress { parts, total })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::forces::pairs::Exclusions;
    use crate::forces::{
        Bonds, CosineAngle, Fene, GaussianWell, Harmonic, LennardJones, PairPotential, PairTable,
        Pairs, SoftRepulsion, TangentBending, Triples, Wca, Yukawa,
    };
    use crate::geom::add;
    use crate::noise::{Purpose, Streams};

    /// The literal estimator of eqs. 8.2-8.5, kept as the oracle: for planes of normal z
    /// at every height zeta in [0, L_z), the force exerted on the members of each tuple
    /// below the plane by those above, integrated over zeta and divided by A L_z = V. Members
    /// are sorted by height; the clipped coordinates x* of eq. 8.4 turn the integral of the
    /// product of Heaviside functions into x*_{k+1} - x*_k (eq. 8.3); periodic images of the
    /// tuple shifted by whole periods along z (the lattice vector (L1,0,0), (0,L2,0) or
    /// (s L3,0,L3)) bring in the planes the tuple crosses outside the reference cell.
    fn plane_cut_stress(term: &dyn Force, positions: &[Vec3], cell: &Cell) -> Mat3 {
        let mut sigma = [[0.0; 3]; 3];
        let l = cell.lengths;
        term.for_each_tuple(positions, cell, &mut |_, x, f| {
            for z in 0..3 {
                let mut order: Vec<usize> = (0..x.len()).collect();
                order.sort_by(|&a, &b| x[a][z].partial_cmp(&x[b][z]).unwrap());
                let lo = x[order[0]][z];
                let hi = x[order[x.len() - 1]][z];
                let m_min = (-(hi / l[z]).ceil() as i64) - 1;
                let m_max = (-(lo / l[z]).floor() as i64) + 1;
                for m in m_min..=m_max {
                    let clip = |j: usize| (x[j][z] + m as f64 * l[z]).clamp(0.0, l[z]);
                    // eq. 8.5: sum over k of (forces on the k lowest) (x*_{k+1} - x*_k)
                    let mut below = [0.0; 3];
                    for k in 0..x.len() - 1 {
                        let jk = order[k];
                        for c in 0..3 {
                            below[c] += f[jk][c];
                        }
                        let gap = clip(order[k + 1]) - clip(jk);
                        for c in 0..3 {
                            sigma[c][z] += below[c] * gap;
                        }
                    }
                }
            }
        })
        .unwrap();
        let v = cell.volume();
        sigma.map(|row| row.map(|s| s / v))
    }

    /// Random pairs and triples, every third one placed across a face of the sheared cell.
    fn configuration(cell: &Cell, seed: u64, n: usize) -> Vec<Vec3> {
        let st = Streams::new(seed);
        let mut pos = Vec::new();
        for t in 0..n {
            let mut r = st.rng(Purpose::Validation, 0, t as u64);
            let base = if t % 3 == 0 {
                [
                    r.uniform() * cell.lengths[0],
                    r.uniform() * cell.lengths[1],
                    cell.lengths[2] - 0.5,
                ]
            } else {
                cell.to_physical([
                    r.uniform() * cell.lengths[0],
                    r.uniform() * cell.lengths[1],
                    r.uniform() * cell.lengths[2],
                ])
            };
            for _ in 0..3 {
                let d = [2.0 * r.normal(), 2.0 * r.normal(), 2.0 * r.normal()];
                pos.push(cell.wrap(add(base, d)));
            }
        }
        pos
    }

    /// A non-bonded term over the 36 particles of the configuration, one species.
    fn pair_term<P: PairPotential + 'static>(p: P) -> Box<dyn Force> {
        let mut table = PairTable::new(1);
        table.set(0, 0, p);
        Box::new(Pairs::new(
            "pairs",
            table,
            vec![0; 36],
            Exclusions::default(),
            0.3,
        ))
    }

    #[test]
    fn virial_equals_the_literal_plane_cut_estimator_for_pairs_and_triples() {
        let n = 12;
        let pairs: Vec<[usize; 2]> = (0..n)
            .flat_map(|t| [[3 * t, 3 * t + 1], [3 * t + 1, 3 * t + 2]])
            .collect();
        let triples: Vec<[usize; 3]> = (0..n).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect();
        let terms: Vec<Box<dyn Force>> = vec![
            Box::new(Bonds::new(
                pairs.clone(),
                Harmonic {
                    stiffness: 3.0,
                    rest_length: 1.5,
                },
            )),
            Box::new(Bonds::new(
                pairs.clone(),
                Fene {
                    stiffness: 2.0,
                    max_extension: 30.0,
                },
            )),
            Box::new(Bonds::new(
                pairs,
                GaussianWell {
                    stiffness: 4.0,
                    rest_length: 2.5,
                    width: 1.0,
                    break_at: 3.0,
                },
            )),
            Box::new(Triples::new(
                triples.clone(),
                TangentBending { stiffness: 5.0 },
            )),
            Box::new(Triples::new(
                triples,
                CosineAngle {
                    stiffness: 2.0,
                    angle: 1.2,
                },
            )),
            pair_term(Wca {
                epsilon: 1.0,
                sigma: 2.5,
            }),
            pair_term(LennardJones {
                epsilon: 1.0,
                sigma: 1.2,
                cutoff: 3.0,
            }),
            pair_term(SoftRepulsion {
                stiffness: 2.0,
                diameter: 3.5,
            }),
            pair_term(Yukawa {
                strength: 3.0,
                debye_length: 1.5,
                cutoff: 5.0,
            }),
        ];
        for (k, s) in [-0.49, 0.0, 0.3, 0.49].iter().enumerate() {
            let cell = Cell::new([14.0, 11.0, 12.0], *s);
            let pos = configuration(&cell, 40 + k as u64, n);
            for t in &terms {
                let w = t.virial(&pos, &cell).unwrap();
                let oracle = plane_cut_stress(t.as_ref(), &pos, &cell);
                let v = cell.volume();
                let scale = oracle.iter().flatten().fold(0.0f64, |a, b| a.max(b.abs()));
                assert!(scale > 0.0);
                for a in 0..3 {
                    for b in 0..3 {
                        let prod = w[a][b] / v;
                        assert!(
                            (prod - oracle[a][b]).abs() < 1e-10 * scale,
                            "{} s = {s} [{a}][{b}]: virial {prod} vs plane cuts {}",
                            t.name(),
                            oracle[a][b]
                        );
                    }
                }
                // rotation invariant potentials: symmetric stress
                for a in 0..3 {
                    for b in 0..3 {
                        assert!((w[a][b] - w[b][a]).abs() < 1e-10 * scale * v);
                    }
                }
            }
        }
    }

    #[test]
    fn a_stretched_bond_carries_tension_and_parts_add_up() {
        let cell = Cell::new([10.0; 3], 0.2);
        // a bond along x3 across the sheared face, stretched past its rest length
        let x0 = [3.0, 3.0, 9.0];
        let pos = vec![x0, cell.wrap(add(x0, [0.0, 0.0, 2.0]))];
        let terms: Vec<Box<dyn Force>> = vec![
            Box::new(Bonds::new(
                vec![[0, 1]],
                Harmonic {
                    stiffness: 5.0,
                    rest_length: 1.0,
                },
            )),
            Box::new(
                Bonds::new(
                    vec![[0, 1]],
                    Harmonic {
                        stiffness: 1.0,
                        rest_length: 1.0,
                    },
                )
                .named("soft"),
            ),
        ];
        let s = stress(&terms, &pos, &cell).unwrap();
        // sigma_33 = f r / V = K (r - l) r / V
        assert!((s.parts[0].1[2][2] - 5.0 * 1.0 * 2.0 / 1000.0).abs() < 1e-15);
        assert_eq!(s.parts[1].0, "soft");
        assert!((s.total[2][2] - 12.0 / 1000.0).abs() < 1e-15);
        assert!(s.total[0][0].abs() < 1e-15 && s.total[0][2].abs() < 1e-15);
        let v = voigt(&s.total);
        assert_eq!(v[2], s.total[2][2]);
    }
}
