//! The gel network of paper sec. 8.4 (fig. 8.8, Table 8.6): straight chains of `points`
//! control points `bond_length` apart, with binding sites (the 2nd and 4th points of a
//! 5-point chain), joined by inter-chain links into one connected network.
//!
//! Construction (the paper does not say; documented in `docs/structures.md`): a random
//! spanning tree grown one chain at a time. The first chain sits at a random point with a
//! random direction. Each further chain binds one of its sites to a free site s of the
//! network chosen at random: the link leaves s at the preferred angle theta0 to the arm
//! from s to its inner neighbour (the neighbour toward the chain's middle), with a random
//! azimuth, and has the rest length `link_length`; the new chain's site p sits at the link's
//! end and its own arm to its inner neighbour makes theta0 with the link too, again with a
//! random azimuth. A placement is kept only if every new point is at least `min_distance`
//! from every point already placed (minimum image in the cell); otherwise another site and
//! other angles are tried. So every bond starts at its rest length, every bending term
//! straight, every link angle at theta0, each site is bound at most once, and the network is
//! connected (a tree: chains - 1 links).

use super::{random_orthogonal, random_unit};
use crate::geom::{add, norm2, scale, Cell, Vec3};
use crate::noise::{Purpose, Streams};

/// What the gel is made of.
#[derive(Clone, Debug, PartialEq)]
pub struct GelParams {
    pub chains: usize,
    /// Control points per chain.
    pub points: usize,
    /// Indices (within a chain) of the binding sites.
    pub sites: Vec<usize>,
    /// Rest length of the chain bonds [nm].
    pub bond_length: f64,
    /// Rest length of the inter-chain links [nm].
    pub link_length: f64,
    /// Preferred angle at a binding site between the chain arm and the link [rad].
    pub link_angle: f64,
    /// Smallest distance allowed between points at the start [nm].
    pub min_distance: f64,
}

impl GelParams {
    /// The paper's gel: 110 chains of 5 points 30 nm apart, sites at the 2nd and 4th
    /// points, links of 30 nm at 70 degrees; points at least half a bond apart.
    pub fn paper() -> Self {
        GelParams {
            chains: 110,
            points: 5,
            sites: vec![1, 3],
            bond_length: 30.0,
            link_length: 30.0,
            link_angle: 70f64.to_radians(),
            min_distance: 15.0,
        }
    }
}

/// The network: positions and the index sets of its four interaction terms.
#[derive(Clone, Debug, PartialEq)]
pub struct Gel {
    pub positions: Vec<Vec3>,
    /// Q1: bonds along each chain.
    pub chain_bonds: Vec<[usize; 2]>,
    /// Q2: bending triples along each chain (i, j, k consecutive).
    pub chain_bending: Vec<[usize; 3]>,
    /// Q3: inter-chain links between binding sites.
    pub links: Vec<[usize; 2]>,
    /// Q4: (inner neighbour, site, partner site) at each end of each link.
    pub link_angles: Vec<[usize; 3]>,
    /// The link each angle belongs to (it goes when the link breaks).
    pub angle_link: Vec<usize>,
}

/// Why a gel could not be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GelError {
    #[error("{0}")]
    Params(String),
    #[error(
        "chain {chain} could not be placed without coming closer than {min_distance} nm to \
         another point after {attempts} attempts; use a larger cell, fewer chains or a \
         smaller minimum distance"
    )]
    Crowded {
        chain: usize,
        min_distance: f64,
        attempts: usize,
    },
}

const ATTEMPTS: usize = 2000;
/// Distance checks allowed in all (a crowded cell fails in seconds, not hours).
const WORK: u64 = 4_000_000_000;

/// Builds the network in `cell` with random choices from `streams`.
pub fn gel_network(p: &GelParams, cell: &Cell, streams: &Streams) -> Result<Gel, GelError> {
    if p.chains < 1 || p.points < 2 {
        return Err(GelError::Params(format!(
            "a gel needs at least one chain of two points (got {} chains of {})",
            p.chains, p.points
        )));
    }
    if p.sites.is_empty() || p.sites.iter().any(|&s| s >= p.points) {
        return Err(GelError::Params(format!(
            "binding sites {:?} must be indices within a chain of {} points",
            p.sites, p.points
        )));
    }
    let middle = (p.points - 1) as f64 / 2.0;
    // the inner neighbour of a site: one step toward the chain's middle
    let inner = |s: usize| {
        if (s as f64) < middle {
            s + 1
        } else if s == 0 {
            1
        } else {
            s - 1
        }
    };
    let mut pos: Vec<Vec3> = Vec::with_capacity(p.chains * p.points);
    let mut free: Vec<usize> = Vec::new(); // global indices of unbound sites
    let mut gel = Gel {
        positions: Vec::new(),
        chain_bonds: Vec::new(),
        chain_bending: Vec::new(),
        links: Vec::new(),
        link_angles: Vec::new(),
        angle_link: Vec::new(),
    };
    let chain_points = |origin: Vec3, dir: Vec3, anchor: usize| -> Vec<Vec3> {
        (0..p.points)
            .map(|m| {
                add(
                    origin,
                    scale(dir, (m as f64 - anchor as f64) * p.bond_length),
                )
            })
            .collect()
    };
    let far_enough = |new: &[Vec3], old: &[Vec3], skip: Option<(usize, usize)>| {
        let d2 = p.min_distance * p.min_distance;
        new.iter().enumerate().all(|(a, x)| {
            old.iter()
                .enumerate()
                .all(|(b, y)| Some((a, b)) == skip || norm2(cell.separation(*x, *y)) >= d2)
        })
    };
    let mut work = 0u64;
    for c in 0..p.chains {
        let base = c * p.points;
        let mut placed = None;
        for attempt in 0..ATTEMPTS {
            work += (p.points * pos.len()) as u64;
            if work > WORK {
                return Err(GelError::Crowded {
                    chain: c,
                    min_distance: p.min_distance,
                    attempts: attempt,
                });
            }
            let mut r = streams.rng(Purpose::Builder, 1_000_000 + c as u64, attempt as u64);
            if c == 0 {
                let origin = cell.to_physical([
                    r.uniform() * cell.lengths[0],
                    r.uniform() * cell.lengths[1],
                    r.uniform() * cell.lengths[2],
                ]);
                let dir = random_unit(r.uniform(), r.uniform());
                placed = Some((chain_points(origin, dir, 0), None));
                break;
            }
            if free.is_empty() {
                break;
            }
            let s = free[((r.uniform() * free.len() as f64) as usize).min(free.len() - 1)];
            let s_local = s % p.points;
            let xs = pos[s];
            let arm = unit(cell.separation(xs, pos[s - s_local + inner(s_local)]));
            let (ct, st) = (p.link_angle.cos(), p.link_angle.sin());
            let link = add(
                scale(arm, ct),
                scale(random_orthogonal(arm, r.uniform()), st),
            );
            let xp = add(xs, scale(link, p.link_length));
            let p_local =
                p.sites[((r.uniform() * p.sites.len() as f64) as usize).min(p.sites.len() - 1)];
            // the new chain's arm from p to its inner neighbour makes theta0 with -link
            let back = scale(link, -1.0);
            let arm_p = add(
                scale(back, ct),
                scale(random_orthogonal(back, r.uniform()), st),
            );
            let step = inner(p_local) as f64 - p_local as f64; // +1 or -1 along the chain
            let dir = scale(arm_p, step);
            let pts = chain_points(xp, dir, p_local);
            // the new site p may be link_length from s (>= min_distance is checked anyway)
            if far_enough(&pts, &pos, None) {
                placed = Some((pts, Some((s, base + p_local))));
                break;
            }
        }
        let Some((pts, link)) = placed else {
            return Err(GelError::Crowded {
                chain: c,
                min_distance: p.min_distance,
                attempts: ATTEMPTS,
            });
        };
        pos.extend(pts);
        for m in 0..p.points - 1 {
            gel.chain_bonds.push([base + m, base + m + 1]);
        }
        for m in 0..p.points.saturating_sub(2) {
            gel.chain_bending
                .push([base + m, base + m + 1, base + m + 2]);
        }
        free.extend(p.sites.iter().map(|&s| base + s));
        if let Some((s, q)) = link {
            free.retain(|&f| f != s && f != q);
            let l = gel.links.len();
            gel.links.push([s.min(q), s.max(q)]);
            for (a, b) in [(s, q), (q, s)] {
                let a_local = a % p.points;
                gel.link_angles.push([a - a_local + inner(a_local), a, b]);
                gel.angle_link.push(l);
            }
        }
    }
    gel.positions = pos.iter().map(|x| cell.wrap(*x)).collect();
    Ok(gel)
}

fn unit(v: Vec3) -> Vec3 {
    scale(v, 1.0 / norm2(v).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::dot;

    #[test]
    fn the_paper_gel_is_connected_at_rest_without_overlaps() {
        let cell = Cell::new([810.0; 3], 0.0);
        let p = GelParams::paper();
        let g = gel_network(&p, &cell, &Streams::new(8)).unwrap();
        let x = &g.positions;
        assert_eq!(x.len(), 550);
        assert_eq!(g.chain_bonds.len(), 110 * 4);
        assert_eq!(g.chain_bending.len(), 110 * 3);
        assert_eq!(g.links.len(), 109);
        assert_eq!(g.link_angles.len(), 218);
        let len = |i: usize, j: usize| norm2(cell.separation(x[i], x[j])).sqrt();
        for &[i, j] in g.chain_bonds.iter().chain(&g.links) {
            assert!((len(i, j) - 30.0).abs() < 1e-9);
        }
        // straight chains: zero bending
        for &[i, j, k] in &g.chain_bending {
            let a = cell.separation(x[j], x[i]);
            let c = cell.separation(x[j], x[k]);
            assert!((dot(a, c) / 900.0 + 1.0).abs() < 1e-12);
        }
        // link angles at theta0, vertex at a site, the first member its inner neighbour
        for (t, &[i, j, k]) in g.link_angles.iter().enumerate() {
            let a = cell.separation(x[j], x[i]);
            let c = cell.separation(x[j], x[k]);
            let theta = (dot(a, c) / (len(i, j) * len(j, k))).acos();
            assert!((theta - p.link_angle).abs() < 1e-9, "{theta}");
            assert!([1, 3].contains(&(j % 5)) && [1, 3].contains(&(k % 5)));
            assert_eq!(i % 5, 2);
            let l = g.links[g.angle_link[t]];
            assert!(l.contains(&j) && l.contains(&k));
        }
        // each site bound at most once
        let mut bound = vec![0; x.len()];
        for &[i, j] in &g.links {
            bound[i] += 1;
            bound[j] += 1;
        }
        assert!(bound.iter().all(|&b| b <= 1));
        // no two points closer than the minimum distance
        for i in 0..x.len() {
            for j in i + 1..x.len() {
                assert!(len(i, j) >= p.min_distance - 1e-9, "{i} {j}: {}", len(i, j));
            }
        }
        // connected: union-find over chain bonds and links
        let mut parent: Vec<usize> = (0..x.len()).collect();
        fn find(p: &mut [usize], i: usize) -> usize {
            let mut r = i;
            while p[r] != r {
                r = p[r];
            }
            p[i] = r;
            r
        }
        for &[i, j] in g.chain_bonds.iter().chain(&g.links) {
            let (a, b) = (find(&mut parent, i), find(&mut parent, j));
            parent[a] = b;
        }
        let root = find(&mut parent, 0);
        assert!((0..x.len()).all(|i| find(&mut parent, i) == root));
    }

    #[test]
    fn a_crowded_cell_is_a_clear_error() {
        let cell = Cell::new([60.0; 3], 0.0);
        let err = gel_network(&GelParams::paper(), &cell, &Streams::new(1)).unwrap_err();
        assert!(err.to_string().contains("could not be placed"), "{err}");
    }
}
