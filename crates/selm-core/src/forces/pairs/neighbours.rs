//! The neighbour list of the non-bonded pairs: a cell list in the frame's coordinates q
//! (x = phi(q), PHYSICS-NOTES sec. 2), where Lees-Edwards boundaries are plain periodicity,
//! with a Verlet skin.
//!
//! Binning: a pair closer than the reach R = r_c + skin in x has |dq_2|, |dq_3| < R and
//! |dq_1| = |dx_1 - s dx_3| < R sqrt(1 + s^2) <= 1.1181 R for frame strains |s| <= 1/2, so
//! bins at least R wide along q_2, q_3 and 1.1181 R along q_1 hold every such pair in the
//! same or adjacent bins, at any frame strain and on both sides of a remap. The list holds,
//! for each particle, every other within R (the nearest image), not excluded, in index
//! order: each particle's force is its own sum in a fixed order, so the forces do not
//! depend on the thread count, nor on when the list was built.
//!
//! Rebuilds: with the particles displaced by at most delta in q since the build (the
//! displacement relative to the background flow) and the frame strain changed by ds, a pair
//! not listed is still farther than r_c as long as 2 |phi_s| delta + |ds| (r_c + 2 delta) <
//! skin (|phi_s| = (|s| + sqrt(s^2 + 4))/2 the norm of the frame map at the larger of the
//! two strains, [`frame_norm`]; the strain moves a pair's x_1 separation by ds dq_3, with
//! |dq_3| < r_c + 2 delta for any pair that can reach r_c). A remap changes the strain by
//! one and rebuilds.

use crate::geom::{dot, Cell, Vec3};
use rayon::prelude::*;

/// The bins' width along q_1 over the reach: sqrt(1 + 1/4), rounded up.
pub const SHEAR_WIDENING: f64 = 1.1181;

/// Pairs that never interact (bonded neighbours): for each particle, the others, sorted.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Exclusions {
    start: Vec<usize>,
    others: Vec<u32>,
}

impl Exclusions {
    /// From a list of pairs (any order, repeats allowed) among `n` particles.
    pub fn new(n: usize, pairs: &[[usize; 2]]) -> Self {
        let mut per: Vec<Vec<u32>> = vec![Vec::new(); n];
        for &[a, b] in pairs {
            if a != b {
                per[a].push(b as u32);
                per[b].push(a as u32);
            }
        }
        let mut start = Vec::with_capacity(n + 1);
        let mut others = Vec::new();
        start.push(0);
        for mut p in per {
            p.sort_unstable();
            p.dedup();
            others.extend(p);
            start.push(others.len());
        }
        Exclusions { start, others }
    }

    pub fn excludes(&self, i: usize, j: usize) -> bool {
        if i + 1 >= self.start.len() {
            return false;
        }
        self.others[self.start[i]..self.start[i + 1]]
            .binary_search(&(j as u32))
            .is_ok()
    }

    /// Number of excluded pairs.
    pub fn pairs(&self) -> usize {
        self.others.len() / 2
    }
}

/// The operator norm of x = phi_s(q) (the largest stretch of a q-vector in x):
/// (|s| + sqrt(s^2 + 4)) / 2, 1 at s = 0 and 1.2808 at |s| = 1/2.
#[inline]
pub fn frame_norm(s: f64) -> f64 {
    0.5 * (s.abs() + (s * s + 4.0).sqrt())
}

/// x_b - x_a by the image nearest in q: the nearest image in x for every separation
/// shorter than the reach (see the module comment), which is all the forces need.
#[inline]
pub fn near_separation(cell: &Cell, xa: Vec3, xb: Vec3) -> Vec3 {
    let l = cell.lengths;
    let s = cell.strain;
    let mut d3 = xb[2] - xa[2];
    let k3 = (d3 / l[2]).round();
    d3 -= k3 * l[2];
    // q_1 separation of the images at dq_3 = d3
    let mut d1 = (xb[0] - xa[0]) - s * (xb[2] - xa[2]);
    d1 -= l[0] * (d1 / l[0]).round();
    let mut d2 = xb[1] - xa[1];
    d2 -= l[1] * (d2 / l[1]).round();
    [d1 + s * d3, d2, d3]
}

/// The frame and cell of the last build (its q coordinates are `NeighbourList::q`).
#[derive(Clone, Copy)]
struct Built {
    strain: f64,
    lengths: Vec3,
    particles: usize,
}

/// Particles per block of the build: each block collects its particles' neighbours into a
/// buffer of its own, kept between builds, so that a rebuild allocates nothing once the
/// buffers have grown to the list's size (the step loop allocates nothing), and the list
/// is the same whatever the thread count. Small enough that 10^4 particles make some 80
/// blocks to share among the threads.
const BLOCK: usize = 128;

/// A Verlet list built by a cell list in the deforming frame.
pub struct NeighbourList {
    cutoff: f64,
    skin: f64,
    built: Option<Built>,
    /// The frame coordinates q of the particles at the last build.
    q: Vec<Vec3>,
    /// CSR: the neighbours of particle i are `list[start[i]..start[i + 1]]`.
    start: Vec<usize>,
    list: Vec<u32>,
    rebuilds: u64,
    // scratch of the cell list
    bin_of: Vec<u32>,
    bin_start: Vec<usize>,
    bin_fill: Vec<usize>,
    bin_members: Vec<u32>,
    /// Each block's neighbours in index order.
    blocks: Vec<Vec<u32>>,
}

impl NeighbourList {
    pub fn new(cutoff: f64, skin: f64) -> Self {
        NeighbourList {
            cutoff,
            skin,
            built: None,
            q: Vec::new(),
            start: Vec::new(),
            list: Vec::new(),
            rebuilds: 0,
            bin_of: Vec::new(),
            bin_start: Vec::new(),
            bin_fill: Vec::new(),
            bin_members: Vec::new(),
            blocks: Vec::new(),
        }
    }

    pub fn reach(&self) -> f64 {
        self.cutoff + self.skin
    }

    /// The largest reach a cell of these lengths takes (the nearest image of a pair within
    /// it is unique at every frame strain).
    pub fn max_reach(lengths: Vec3) -> f64 {
        (lengths[0] / (2.0 * SHEAR_WIDENING))
            .min(lengths[1] / 2.0)
            .min(lengths[2] / 2.0)
    }

    /// Where and how large the list's buffers are (a rebuild of as many particles and
    /// neighbours must not move them).
    #[cfg(test)]
    pub(crate) fn buffers(&self) -> Vec<(usize, usize)> {
        let mut out = vec![
            (self.q.as_ptr() as usize, self.q.capacity()),
            (self.start.as_ptr() as usize, self.start.capacity()),
            (self.list.as_ptr() as usize, self.list.capacity()),
            (self.bin_fill.as_ptr() as usize, self.bin_fill.capacity()),
        ];
        out.extend(
            self.blocks
                .iter()
                .map(|b| (b.as_ptr() as usize, b.capacity())),
        );
        out
    }

    /// How many times the list was built.
    pub fn rebuilds(&self) -> u64 {
        self.rebuilds
    }

    /// Forgets the list (the next `update` builds it).
    pub fn invalidate(&mut self) {
        self.built = None;
    }

    /// The neighbours of `i` (within the reach when built; index order).
    #[inline]
    pub fn of(&self, i: usize) -> &[u32] {
        &self.list[self.start[i]..self.start[i + 1]]
    }

    /// Makes the list valid for these positions and this cell, building it if the skin no
    /// longer covers the motion since the last build; true if it was built.
    pub fn update(&mut self, positions: &[Vec3], cell: &Cell, excluded: &Exclusions) -> bool {
        if let Some(b) = self.built {
            if b.lengths == cell.lengths && b.particles == positions.len() {
                let ds = (cell.strain - b.strain).abs();
                let mut delta2: f64 = 0.0;
                for (x, q0) in positions.iter().zip(&self.q) {
                    let q = cell.to_frame(*x);
                    let mut d = [q[0] - q0[0], q[1] - q0[1], q[2] - q0[2]];
                    for (dk, l) in d.iter_mut().zip(cell.lengths) {
                        *dk -= l * (*dk / l).round();
                    }
                    delta2 = delta2.max(dot(d, d));
                }
                let delta = delta2.sqrt();
                let stretch = frame_norm(cell.strain.abs().max(b.strain.abs()));
                if 2.0 * stretch * delta + ds * (self.cutoff + 2.0 * delta) < self.skin {
                    return false;
                }
            }
        }
        self.build(positions, cell, excluded);
        true
    }

    fn build(&mut self, positions: &[Vec3], cell: &Cell, excluded: &Exclusions) {
        let n = positions.len();
        let l = cell.lengths;
        let reach = self.reach();
        let widths = [reach * SHEAR_WIDENING, reach, reach];
        let bins: [usize; 3] =
            std::array::from_fn(|a| ((l[a] / widths[a]).floor() as usize).max(1));
        self.q.clear();
        self.q.extend(positions.iter().map(|x| cell.to_frame(*x)));
        let bin_index = |p: &Vec3| -> [usize; 3] {
            std::array::from_fn(|a| {
                let f = p[a] / l[a];
                let f = f - f.floor();
                ((f * bins[a] as f64) as usize).min(bins[a] - 1)
            })
        };
        let flat = |b: [usize; 3]| (b[2] * bins[1] + b[1]) * bins[0] + b[0];
        let total = bins[0] * bins[1] * bins[2];
        // counting sort of the particles by bin
        self.bin_of.clear();
        self.bin_of
            .extend(self.q.iter().map(|p| flat(bin_index(p)) as u32));
        self.bin_start.clear();
        self.bin_start.resize(total + 1, 0);
        for &b in &self.bin_of {
            self.bin_start[b as usize + 1] += 1;
        }
        for b in 0..total {
            self.bin_start[b + 1] += self.bin_start[b];
        }
        self.bin_fill.clear();
        self.bin_fill.extend_from_slice(&self.bin_start);
        self.bin_members.clear();
        self.bin_members.resize(n, 0);
        for (i, &b) in self.bin_of.iter().enumerate() {
            self.bin_members[self.bin_fill[b as usize]] = i as u32;
            self.bin_fill[b as usize] += 1;
        }
        // the bins next to a bin along each axis, each once (all of them when fewer than 3)
        let around = |c: usize, m: usize| -> ([usize; 3], usize) {
            if m < 3 {
                ([0, 1, 2], m)
            } else {
                ([(c + m - 1) % m, c, (c + 1) % m], 3)
            }
        };
        let reach2 = reach * reach;
        let (q, bin_start, bin_members) = (&self.q, &self.bin_start, &self.bin_members);
        // each particle's neighbour count at start[i + 1], summed into offsets below
        self.start.clear();
        self.start.resize(n + 1, 0);
        let blocks = n.div_ceil(BLOCK);
        if self.blocks.len() < blocks {
            self.blocks.resize_with(blocks, Vec::new);
        }
        self.blocks[..blocks]
            .par_iter_mut()
            .zip(self.start[1..].par_chunks_mut(BLOCK))
            .enumerate()
            .for_each(|(k, (mine, counts))| {
                mine.clear();
                for (c, i) in counts.iter_mut().zip(k * BLOCK..) {
                    let from = mine.len();
                    let b = bin_index(&q[i]);
                    let (a2, n2) = around(b[2], bins[2]);
                    let (a1, n1) = around(b[1], bins[1]);
                    let (a0, n0) = around(b[0], bins[0]);
                    for &c2 in &a2[..n2] {
                        for &c1 in &a1[..n1] {
                            for &c0 in &a0[..n0] {
                                let f = flat([c0, c1, c2]);
                                for &j in &bin_members[bin_start[f]..bin_start[f + 1]] {
                                    let j = j as usize;
                                    if j == i || excluded.excludes(i, j) {
                                        continue;
                                    }
                                    let r = near_separation(cell, positions[i], positions[j]);
                                    if dot(r, r) < reach2 {
                                        mine.push(j as u32);
                                    }
                                }
                            }
                        }
                    }
                    mine[from..].sort_unstable();
                    *c = mine.len() - from;
                }
            });
        for i in 0..n {
            self.start[i + 1] += self.start[i];
        }
        self.list.clear();
        for block in &self.blocks[..blocks] {
            self.list.extend_from_slice(block);
        }
        self.built = Some(Built {
            strain: cell.strain,
            lengths: l,
            particles: n,
        });
        self.rebuilds += 1;
    }
}

/// Every pair (i < j), not excluded, whose nearest image in x (over the images of 5^3
/// lattice vectors) is closer than `reach`: the reference the cell list is tested against.
pub fn brute_force_pairs(
    positions: &[Vec3],
    cell: &Cell,
    reach: f64,
    excluded: &Exclusions,
) -> Vec<[usize; 2]> {
    let l = cell.lengths;
    let mut out = Vec::new();
    for i in 0..positions.len() {
        for j in i + 1..positions.len() {
            if excluded.excludes(i, j) {
                continue;
            }
            let d = [
                positions[j][0] - positions[i][0],
                positions[j][1] - positions[i][1],
                positions[j][2] - positions[i][2],
            ];
            let mut best = f64::INFINITY;
            for a in -2..=2 {
                for b in -2..=2 {
                    for c in -2..=2 {
                        // the lattice vectors of the sheared cell: (L1,0,0), (0,L2,0), (s L3,0,L3)
                        let (a, b, c) = (a as f64, b as f64, c as f64);
                        let r = [
                            d[0] + a * l[0] + c * cell.strain * l[2],
                            d[1] + b * l[1],
                            d[2] + c * l[2],
                        ];
                        best = best.min(dot(r, r));
                    }
                }
            }
            if best < reach * reach {
                out.push([i, j]);
            }
        }
    }
    out
}
