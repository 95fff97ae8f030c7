//! Three-body terms over triples (i, j, k) with vertex j (paper eqs. 8.12, 8.15, 8.18, 8.20):
//! - [`TangentBending`]: phi = (K/2) |tau_ij - tau_jk|^2 with tau_ij = (X_i - X_j)/r_ij and
//!   tau_jk = (X_j - X_k)/r_jk, zero for a straight i-j-k; equal to K (1 + a.c/(|a||c|))
//!   with a = X_i - X_j, c = X_k - X_j.
//! - [`CosineAngle`]: phi = -K cos(theta - theta0), theta the angle at j between a and c.
//!
//! A triple can depend on a bond of another term (the gel's angle at a binding site depends
//! on the inter-chain bond): when that bond breaks, the triple is dropped with it.

use super::{Active, BrokenTuple, Force, ForceError, TupleVisitor};
use crate::geom::{add, dot, norm2, scale, sub, Cell, Vec3};

/// A potential of the two arms a = X_i - X_j, c = X_k - X_j of a triple.
pub trait TriplePotential: Send + Sync {
    /// Energy and the forces on i and on k (the force on j is minus their sum).
    fn eval(&self, a: Vec3, c: Vec3) -> (f64, Vec3, Vec3);
}

/// Unit vectors of both arms, their lengths and the cosine between them; `None` for an arm
/// of zero length (no direction: no force).
#[inline]
fn arms(a: Vec3, c: Vec3) -> Option<(Vec3, Vec3, f64, f64, f64)> {
    let (la, lc) = (norm2(a).sqrt(), norm2(c).sqrt());
    if la == 0.0 || lc == 0.0 {
        return None;
    }
    let (ua, uc) = (scale(a, 1.0 / la), scale(c, 1.0 / lc));
    Some((ua, uc, la, lc, dot(ua, uc).clamp(-1.0, 1.0)))
}

/// phi = (K/2) |tau_ij - tau_jk|^2.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct TangentBending {
    /// K [amu nm^2 ns^-2] (an energy: the tangents are unit vectors).
    pub stiffness: f64,
}

impl TriplePotential for TangentBending {
    #[inline]
    fn eval(&self, a: Vec3, c: Vec3) -> (f64, Vec3, Vec3) {
        let Some((ua, uc, la, lc, cos)) = arms(a, c) else {
            return (self.stiffness, [0.0; 3], [0.0; 3]);
        };
        let k = self.stiffness;
        // dphi/da = K (uc - cos ua)/|a|, dphi/dc = K (ua - cos uc)/|c|
        let fi = scale(sub(uc, scale(ua, cos)), -k / la);
        let fk = scale(sub(ua, scale(uc, cos)), -k / lc);
        (k * (1.0 + cos), fi, fk)
    }
}

/// phi = -K cos(theta - theta0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CosineAngle {
    /// K [amu nm^2 ns^-2].
    pub stiffness: f64,
    /// theta0 [rad].
    pub angle: f64,
}

impl TriplePotential for CosineAngle {
    #[inline]
    fn eval(&self, a: Vec3, c: Vec3) -> (f64, Vec3, Vec3) {
        let Some((ua, uc, la, lc, cos)) = arms(a, c) else {
            return (-self.stiffness * (-self.angle).cos(), [0.0; 3], [0.0; 3]);
        };
        let theta = cos.acos();
        let e = -self.stiffness * (theta - self.angle).cos();
        let dphi = self.stiffness * (theta - self.angle).sin();
        // dtheta/da = -u/(|u| |a|) with u = uc - cos ua, |u| = sin theta; at theta = 0 or pi
        // the direction is undefined (a cone point of the energy): no force
        let dir = |u: Vec3, l: f64| {
            let n = norm2(u).sqrt();
            if n < 1e-12 {
                [0.0; 3]
            } else {
                scale(u, dphi / (n * l))
            }
        };
        (
            e,
            dir(sub(uc, scale(ua, cos)), la),
            dir(sub(ua, scale(uc, cos)), lc),
        )
    }
}

/// A set of triples with one potential.
#[derive(Clone, Debug)]
pub struct Triples<P: TriplePotential> {
    name: String,
    triples: Vec<[usize; 3]>,
    potential: P,
    active: Active,
    /// Triple t is dropped when bond `depends.1[t]` of the term named `depends.0` breaks.
    depends: Option<(String, Vec<usize>)>,
}

impl<P: TriplePotential> Triples<P> {
    pub fn new(triples: Vec<[usize; 3]>, potential: P) -> Self {
        let n = triples.len();
        Triples {
            name: "triples".to_string(),
            triples,
            potential,
            active: Active::all(n),
            depends: None,
        }
    }
    pub fn named(mut self, name: &str) -> Self {
        self.name = name.to_string();
        self
    }
    /// Ties triple t to bond `bonds[t]` of the term `term`.
    pub fn depending_on(mut self, term: &str, bonds: Vec<usize>) -> Self {
        assert_eq!(bonds.len(), self.triples.len(), "one bond per triple");
        self.depends = Some((term.to_string(), bonds));
        self
    }
    pub fn triples(&self) -> &[[usize; 3]] {
        &self.triples
    }
    pub fn is_active(&self, t: usize) -> bool {
        self.active.is(t)
    }

    /// The arms of triple [i, j, k] (minimum images from the vertex) and the unwrapped
    /// member positions.
    #[inline]
    fn geometry(&self, [i, j, k]: [usize; 3], positions: &[Vec3], cell: &Cell) -> [Vec3; 5] {
        let xj = positions[j];
        let a = cell.separation(xj, positions[i]);
        let c = cell.separation(xj, positions[k]);
        [a, c, add(xj, a), xj, add(xj, c)]
    }
}

impl<P: TriplePotential> Force for Triples<P> {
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
        for (t, &tr) in self.triples.iter().enumerate() {
            if !self.active.is(t) {
                continue;
            }
            let [a, c, ..] = self.geometry(tr, positions, cell);
            let (e, fi, fk) = self.potential.eval(a, c);
            energy += e;
            let [i, j, k] = tr;
            for d in 0..3 {
                forces[i][d] += fi[d];
                forces[k][d] += fk[d];
                forces[j][d] -= fi[d] + fk[d];
            }
        }
        Ok(energy)
    }

    fn for_each_tuple(
        &self,
        positions: &[Vec3],
        cell: &Cell,
        visit: TupleVisitor<'_>,
    ) -> Result<(), ForceError> {
        for (t, &tr) in self.triples.iter().enumerate() {
            if !self.active.is(t) {
                continue;
            }
            let [a, c, xi, xj, xk] = self.geometry(tr, positions, cell);
            let (_, fi, fk) = self.potential.eval(a, c);
            let fj = scale(add(fi, fk), -1.0);
            visit(&tr, &[xi, xj, xk], &[fi, fj, fk]);
        }
        Ok(())
    }

    fn has_virial(&self) -> bool {
        true
    }

    fn on_broken(&mut self, broken: &BrokenTuple) {
        if let Some((term, bonds)) = &self.depends {
            if *term == broken.term {
                for (t, &b) in bonds.iter().enumerate() {
                    if b == broken.tuple {
                        self.active.remove(t);
                    }
                }
            }
        }
    }

    fn active_tuples(&self) -> usize {
        self.active.count()
    }

    fn may_break(&self) -> bool {
        self.depends.is_some()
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

    /// A chain of four points with two triples, the middle one across the sheared face.
    fn chain(cell: &Cell) -> Vec<Vec3> {
        let x = [
            [3.0, 5.0, 38.0],
            [4.0, 5.5, 39.6],
            [4.5, 6.8, 41.1],
            [6.2, 6.1, 42.0],
        ];
        x.iter().map(|p| cell.wrap(*p)).collect()
    }

    #[test]
    fn bending_and_angle_forces_are_minus_gradients_across_the_sheared_face() {
        for s in [-0.49, 0.0, 0.3, 0.49] {
            let cell = Cell::new([40.0; 3], s);
            let pos = chain(&cell);
            let tr = vec![[0, 1, 2], [1, 2, 3]];
            let bend = Triples::new(tr.clone(), TangentBending { stiffness: 2.5 });
            check_gradient(&bend, &pos, &cell, 1e-6, 1e-7);
            for theta0 in [70f64.to_radians(), 2.0, 3.0] {
                let ang = Triples::new(
                    tr.clone(),
                    CosineAngle {
                        stiffness: 1.5,
                        angle: theta0,
                    },
                );
                check_gradient(&ang, &pos, &cell, 1e-6, 1e-7);
            }
        }
    }

    #[test]
    fn bending_is_zero_when_straight_and_angle_is_minimal_at_theta0() {
        let b = TangentBending { stiffness: 2.0 };
        // straight: i - j - k on a line, a = -c
        let (e, fi, fk) = b.eval([-1.0, 0.0, 0.0], [2.0, 0.0, 0.0]);
        assert!(e.abs() < 1e-15 && norm2(fi) < 1e-30 && norm2(fk) < 1e-30);
        // folded back onto itself: |tau_ij - tau_jk|^2 = 4, phi = 2 K
        let (e, ..) = b.eval([1.0, 0.0, 0.0], [2.0, 0.0, 0.0]);
        assert!((e - 4.0).abs() < 1e-14);
        let ang = CosineAngle {
            stiffness: 3.0,
            angle: 70f64.to_radians(),
        };
        let t = 70f64.to_radians();
        let (e, fi, fk) = ang.eval([1.0, 0.0, 0.0], [t.cos(), t.sin(), 0.0]);
        assert!((e + 3.0).abs() < 1e-14 && norm2(fi) < 1e-28 && norm2(fk) < 1e-28);
    }

    #[test]
    fn triples_depending_on_a_bond_drop_with_it() {
        let mut ang = Triples::new(
            vec![[0, 1, 2], [3, 2, 1]],
            CosineAngle {
                stiffness: 1.0,
                angle: 1.0,
            },
        )
        .depending_on("link", vec![4, 7]);
        let broken = |term: &str, tuple| BrokenTuple {
            term: term.into(),
            tuple,
            particles: vec![1, 2],
            length: 0.0,
        };
        ang.on_broken(&broken("other", 4));
        assert_eq!(ang.active_tuples(), 2);
        ang.on_broken(&broken("link", 7));
        assert!(ang.is_active(0) && !ang.is_active(1));
    }
}
