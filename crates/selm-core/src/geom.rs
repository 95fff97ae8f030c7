//! Small-vector helpers and the periodic cell in the deforming (sheared) frame
//! (PHYSICS-NOTES secs. 2 and 6): the frame map x = phi(q) = (q1 + s q3, q2, q3), wrapping of
//! positions with the Lees-Edwards shift, and bond vectors by the minimum image in q mapped to x.

/// A 3-vector of physical components.
pub type Vec3 = [f64; 3];

#[inline]
pub fn add(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
#[inline]
pub fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
#[inline]
pub fn scale(a: Vec3, c: f64) -> Vec3 {
    [a[0] * c, a[1] * c, a[2] * c]
}
#[inline]
pub fn dot(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
#[inline]
pub fn norm2(a: Vec3) -> f64 {
    dot(a, a)
}
#[inline]
pub fn is_finite(a: Vec3) -> bool {
    a.iter().all(|v| v.is_finite())
}

/// How far from the cell a position may lie, in lengths of the cell's longest side.
/// Wrapping x into the cell keeps only the digits of x above its last bit, |x| 2^-52: at
/// 10^6 cell lengths about 10 of the 16 significant digits of the wrapped position are left;
/// farther (a position of 1e300 keeps none) a position is refused, not wrapped.
pub const MAX_CELLS_AWAY: f64 = 1e6;

/// The first position that is not finite or lies more than [`MAX_CELLS_AWAY`] cell lengths
/// (of the longest side of `lengths`) from the origin on some axis: its index, the position
/// and what is wrong, the check every front end's positions get before they are wrapped.
pub fn far_position(positions: &[Vec3], lengths: Vec3) -> Option<(usize, Vec3, String)> {
    let reach = MAX_CELLS_AWAY * lengths.iter().fold(0.0f64, |a, &l| a.max(l));
    positions.iter().enumerate().find_map(|(i, &x)| {
        if !is_finite(x) {
            Some((i, x, "a coordinate is not finite".to_string()))
        } else if x.iter().any(|c| c.abs() > reach) {
            Some((
                i,
                x,
                format!(
                    "it lies more than {MAX_CELLS_AWAY:e} cell lengths ({reach:e} nm) from the \
                     cell, and wrapping it would keep fewer than 10 significant digits; give \
                     positions near the cell (in a data file: check the image flags)"
                ),
            ))
        } else {
            None
        }
    })
}

/// The periodic cell: lengths L_i = N_i dx in the sheared frame and the current strain s.
/// Shear is along x1 with gradient along x3; s = 0 is the ordinary periodic box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cell {
    /// Cell lengths in the q frame [nm].
    pub lengths: Vec3,
    /// Current strain s (dimensionless): top face displaced by s L3 along x1.
    pub strain: f64,
}

impl Cell {
    pub fn new(lengths: Vec3, strain: f64) -> Self {
        Cell { lengths, strain }
    }

    /// Volume of the cell (shear preserves it) [nm^3].
    pub fn volume(&self) -> f64 {
        self.lengths[0] * self.lengths[1] * self.lengths[2]
    }

    /// q = phi^-1(x).
    #[inline]
    pub fn to_frame(&self, x: Vec3) -> Vec3 {
        [x[0] - self.strain * x[2], x[1], x[2]]
    }

    /// x = phi(q).
    #[inline]
    pub fn to_physical(&self, q: Vec3) -> Vec3 {
        [q[0] + self.strain * q[2], q[1], q[2]]
    }

    /// The physical position of the image of `x` whose q coordinates lie in [0, L_i).
    /// Crossing x3 = L3 shifts x1 by -s L3 (Lees-Edwards), which this does implicitly by
    /// wrapping in q.
    #[inline]
    pub fn wrap(&self, x: Vec3) -> Vec3 {
        let mut q = self.to_frame(x);
        for (qi, li) in q.iter_mut().zip(self.lengths) {
            *qi -= li * (*qi / li).floor();
            if *qi >= li {
                // floor rounding can leave q == L for tiny negative inputs
                *qi -= li;
            }
        }
        self.to_physical(q)
    }

    /// Physical separation x_b - x_a of the nearest images. The minimum image in q, mapped
    /// to x, is the nearest image in x only for separations well below half the box: the
    /// sheared lattice is skewed, so a separation near L/2 along x1 can have its nearest
    /// image one cell over in q1 (or q3), and which one flips when the frame strain jumps
    /// from +c/2 to -c/2 at a remap. So the q-rounded image and its neighbours q1 +- L1,
    /// q3 +- L3 (and both) are compared by physical length; the rounded one wins ties.
    /// Any separation shorter than half the shortest lattice vector gets its unique
    /// nearest image, whatever the frame strain.
    #[inline]
    pub fn separation(&self, xa: Vec3, xb: Vec3) -> Vec3 {
        let qa = self.to_frame(xa);
        let qb = self.to_frame(xb);
        let mut dq = sub(qb, qa);
        for (d, l) in dq.iter_mut().zip(self.lengths) {
            *d -= l * (*d / l).round();
        }
        let best = self.to_physical(dq);
        let mut best_len = dot(best, best);
        let mut out = best;
        for m in [-1.0, 0.0, 1.0] {
            for k in [-1.0, 0.0, 1.0] {
                if m == 0.0 && k == 0.0 {
                    continue;
                }
                let c = self.to_physical([
                    dq[0] + k * self.lengths[0],
                    dq[1],
                    dq[2] + m * self.lengths[2],
                ]);
                let len = dot(c, c);
                if len < best_len {
                    best_len = len;
                    out = c;
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Within 10^6 cell lengths (of the longest side) a position is taken, and its wrapped
    /// image keeps 10 digits; beyond, or not finite, it is refused with its index.
    #[test]
    fn far_positions_are_refused_and_near_ones_kept() {
        let l = [10.0, 20.0, 40.0];
        let near = [[0.0, 0.0, 0.0], [-3.9e7, 3.9e7, 1.0]];
        assert_eq!(far_position(&near, l), None);
        let c = Cell::new(l, 0.0);
        let w = c.wrap([3.9e7 + 1.234_567_891, 0.0, 0.0]);
        assert!((w[0] - 1.234_567_891).abs() < 1e-8, "{w:?}");
        let far = [[0.0; 3], [0.0; 3], [0.0, -4.1e7, 0.0]];
        let (i, x, why) = far_position(&far, l).unwrap();
        assert_eq!((i, x), (2, [0.0, -4.1e7, 0.0]));
        assert!(why.contains("1e6 cell lengths (4e7 nm)"), "{why}");
        let (i, _, why) = far_position(&[[0.0, f64::NAN, 0.0]], l).unwrap();
        assert_eq!(i, 0);
        assert!(why.contains("not finite"), "{why}");
        assert!(far_position(&[[1e300, 0.0, 0.0]], l).is_some());
    }

    /// A separation of 190 along x1 and 30 along x3 in a 405-wide box, at frame strains
    /// +1/2 and -1/2 (the two sides of a remap): the rounded q image at -1/2 would be
    /// (-215, 0, 30); the nearest image is (190, 0, 30) at both. Against a brute-force
    /// search over 5^3 images at many strains and separations.
    #[test]
    fn separation_is_the_nearest_image_across_a_remap() {
        let l = 405.0;
        for s in [0.5, -0.5] {
            let cell = Cell::new([l; 3], s);
            let r = cell.separation([10.0, 20.0, 30.0], [200.0, 20.0, 60.0]);
            assert!(
                (r[0] - 190.0).abs() < 1e-9 && r[1].abs() < 1e-9 && (r[2] - 30.0).abs() < 1e-9,
                "{s}: {r:?}"
            );
        }
        let mut state = 12345u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..2000 {
            let s = next() - 0.5;
            let cell = Cell::new([10.0, 8.0, 12.0], s);
            let a = [next() * 30.0 - 10.0, next() * 20.0, next() * 30.0 - 10.0];
            let b = [next() * 30.0 - 10.0, next() * 20.0, next() * 30.0 - 10.0];
            let r = cell.separation(a, b);
            let d = sub(b, a);
            let mut best = f64::INFINITY;
            for i in -4..=4 {
                for j in -4..=4 {
                    for k in -4..=4 {
                        let (i, j, k) = (i as f64, j as f64, k as f64);
                        // lattice vector i a1 + j a2 + k a3 with a3 = (s L3, 0, L3)
                        let c = [
                            d[0] + i * 10.0 + k * s * 12.0,
                            d[1] + j * 8.0,
                            d[2] + k * 12.0,
                        ];
                        best = best.min(dot(c, c));
                    }
                }
            }
            assert!(
                (dot(r, r) - best).abs() < 1e-9 * best.max(1.0),
                "{s} {a:?} {b:?}"
            );
        }
    }

    #[test]
    fn wrap_lands_in_cell_and_separation_is_translation_invariant() {
        for &s in &[-0.49, 0.0, 0.3, 0.49] {
            let cell = Cell::new([10.0, 8.0, 12.0], s);
            let a = [1.0, 2.0, 0.5];
            let b = [2.0, 1.5, 11.8]; // across the sheared face
            let r = cell.separation(a, b);
            // translate both by a lattice vector of the sheared lattice: (s L3, 0, L3)
            let shift = [s * 12.0 + 10.0, -8.0, 12.0];
            let r2 = cell.separation(add(a, shift), add(b, shift));
            for k in 0..3 {
                assert!((r[k] - r2[k]).abs() < 1e-12);
            }
            let w = cell.wrap([-3.0, 17.0, 25.0]);
            let q = cell.to_frame(w);
            for k in 0..3 {
                assert!(q[k] >= 0.0 && q[k] < cell.lengths[k]);
            }
        }
    }
}
