//! The polymerized vesicle of paper sec. 8.3 (fig. 8.4): a regular icosahedron inscribed in
//! a sphere, each face split into four by bisecting its edges, the new vertices projected
//! radially onto the sphere, repeated `level` times (level 2: 162 vertices, 480 edges, 320
//! faces). The bond set Q1 is the edges with their reference-sphere lengths as rest
//! lengths; the bending set Q2 pairs, at every vertex j, each neighbour i with its most
//! nearly opposite neighbour k on the reference sphere (the smallest cos of the angle
//! between X_i - X_j and X_k - X_j; ties within 1e-9 go to the lower index), stored as
//! (min(i,k), j, max(i,k)) without repeats.

use crate::geom::{add, dot, norm2, scale, sub, Vec3};
use std::collections::{BTreeMap, BTreeSet};

/// A triangulated sphere and its interaction index sets.
#[derive(Clone, Debug, PartialEq)]
pub struct Vesicle {
    pub positions: Vec<Vec3>,
    /// Outward-oriented faces (counter-clockwise seen from outside).
    pub faces: Vec<[usize; 3]>,
    /// Q1: the edges, i < j.
    pub edges: Vec<[usize; 2]>,
    /// Rest length of each edge on the reference sphere [nm].
    pub rest_lengths: Vec<f64>,
    /// Q2: bending triples (i, j, k), j the vertex, i < k.
    pub bending: Vec<[usize; 3]>,
}

/// The vesicle of `level` refinements, of diameter `diameter`, centred at `center`.
pub fn vesicle(level: usize, diameter: f64, center: Vec3) -> Vesicle {
    let radius = 0.5 * diameter;
    let unit = |v: Vec3| scale(v, 1.0 / norm2(v).sqrt());
    let g = 0.5 * (1.0 + 5f64.sqrt());
    let mut verts: Vec<Vec3> = Vec::new();
    for &a in &[-1.0, 1.0] {
        for &b in &[-g, g] {
            verts.push(unit([0.0, a, b]));
            verts.push(unit([a, b, 0.0]));
            verts.push(unit([b, 0.0, a]));
        }
    }
    // faces of the icosahedron: triples of mutually nearest vertices
    let edge2 = (0..12)
        .flat_map(|i| (0..12).filter(move |&j| j != i).map(move |j| (i, j)))
        .map(|(i, j)| norm2(sub(verts[i], verts[j])))
        .fold(f64::INFINITY, f64::min);
    let adjacent = |a: Vec3, b: Vec3| (norm2(sub(a, b)) - edge2).abs() < 1e-9;
    let mut faces = Vec::new();
    for i in 0..12 {
        for j in i + 1..12 {
            for k in j + 1..12 {
                if adjacent(verts[i], verts[j])
                    && adjacent(verts[j], verts[k])
                    && adjacent(verts[i], verts[k])
                {
                    faces.push(orient([i, j, k], &verts));
                }
            }
        }
    }
    for _ in 0..level {
        let mut mid: BTreeMap<(usize, usize), usize> = BTreeMap::new();
        let mut midpoint = |a: usize, b: usize, verts: &mut Vec<Vec3>| {
            let key = (a.min(b), a.max(b));
            *mid.entry(key).or_insert_with(|| {
                verts.push(unit(add(verts[a], verts[b])));
                verts.len() - 1
            })
        };
        let mut next = Vec::with_capacity(4 * faces.len());
        for &[a, b, c] in &faces {
            let ab = midpoint(a, b, &mut verts);
            let bc = midpoint(b, c, &mut verts);
            let ca = midpoint(c, a, &mut verts);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        faces = next;
    }
    let positions: Vec<Vec3> = verts
        .iter()
        .map(|v| add(center, scale(*v, radius)))
        .collect();
    let edge_set: BTreeSet<[usize; 2]> = faces
        .iter()
        .flat_map(|&[a, b, c]| [[a, b], [b, c], [c, a]])
        .map(|[a, b]| [a.min(b), a.max(b)])
        .collect();
    let edges: Vec<[usize; 2]> = edge_set.into_iter().collect();
    let rest_lengths = edges
        .iter()
        .map(|&[i, j]| norm2(sub(positions[i], positions[j])).sqrt())
        .collect();
    let mut neighbours = vec![Vec::new(); positions.len()];
    for &[i, j] in &edges {
        neighbours[i].push(j);
        neighbours[j].push(i);
    }
    let mut bending = BTreeSet::new();
    for (j, nb) in neighbours.iter().enumerate() {
        for &i in nb {
            let ai = unit(sub(positions[i], positions[j]));
            let mut best: Option<(f64, usize)> = None;
            for &k in nb.iter().filter(|&&k| k != i) {
                let c = dot(ai, unit(sub(positions[k], positions[j])));
                let better = match best {
                    None => true,
                    Some((bc, bk)) => c < bc - 1e-9 || ((c - bc).abs() <= 1e-9 && k < bk),
                };
                if better {
                    best = Some((c, k));
                }
            }
            if let Some((_, k)) = best {
                bending.insert([i.min(k), j, i.max(k)]);
            }
        }
    }
    Vesicle {
        positions,
        faces,
        edges,
        rest_lengths,
        bending: bending.into_iter().collect(),
    }
}

/// Orders a face counter-clockwise seen from outside (normal along the centroid).
fn orient([a, b, c]: [usize; 3], v: &[Vec3]) -> [usize; 3] {
    let (u, w) = (sub(v[b], v[a]), sub(v[c], v[a]));
    let n = [
        u[1] * w[2] - u[2] * w[1],
        u[2] * w[0] - u[0] * w[2],
        u[0] * w[1] - u[1] * w[0],
    ];
    let centroid = add(add(v[a], v[b]), v[c]);
    if dot(n, centroid) > 0.0 {
        [a, b, c]
    } else {
        [a, c, b]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refinement_counts_radius_rest_lengths_and_bending_sets() {
        for (level, v, e, f) in [(0, 12, 30, 20), (1, 42, 120, 80), (2, 162, 480, 320)] {
            let ves = vesicle(level, 50.0, [10.0, 20.0, 30.0]);
            assert_eq!(ves.positions.len(), v);
            assert_eq!(ves.edges.len(), e);
            assert_eq!(ves.faces.len(), f);
            // Euler characteristic of the sphere
            assert_eq!(v + f - e, 2);
            for p in &ves.positions {
                let r = norm2(sub(*p, [10.0, 20.0, 30.0])).sqrt();
                assert!((r - 25.0).abs() < 1e-12);
            }
            for (k, &[i, j]) in ves.edges.iter().enumerate() {
                assert!(i < j);
                let d = norm2(sub(ves.positions[i], ves.positions[j])).sqrt();
                assert_eq!(d, ves.rest_lengths[k]);
            }
            // faces point outward and use edges of the set
            for &[a, b, c] in &ves.faces {
                assert_eq!(
                    orient(
                        [a, b, c],
                        &ves.positions
                            .iter()
                            .map(|p| sub(*p, [10.0, 20.0, 30.0]))
                            .collect::<Vec<_>>()
                    ),
                    [a, b, c]
                );
                for [x, y] in [[a, b], [b, c], [c, a]] {
                    assert!(ves.edges.binary_search(&[x.min(y), x.max(y)]).is_ok());
                }
            }
            // 12 vertices of degree 5, the rest of degree 6
            let mut deg = vec![0; v];
            for &[i, j] in &ves.edges {
                deg[i] += 1;
                deg[j] += 1;
            }
            assert_eq!(deg.iter().filter(|&&d| d == 5).count(), 12);
            assert!(deg.iter().all(|&d| d == 5 || d == 6));
            // bending triples: vertex adjacent to both ends, ends ordered, nearly opposite
            for &[i, j, k] in &ves.bending {
                assert!(i < k);
                assert!(ves.edges.binary_search(&[i.min(j), i.max(j)]).is_ok());
                assert!(ves.edges.binary_search(&[j.min(k), j.max(k)]).is_ok());
                let a = sub(ves.positions[i], ves.positions[j]);
                let c = sub(ves.positions[k], ves.positions[j]);
                let cos = dot(a, c) / (norm2(a) * norm2(c)).sqrt();
                // the icosahedron itself: -cos(72 deg) = -0.309 between non-adjacent arms
                assert!(cos < -0.3, "{cos}");
            }
            // every degree-6 vertex pairs its neighbours into its 3 opposite pairs
            let per_vertex = |j: usize| ves.bending.iter().filter(|t| t[1] == j).count();
            for j in 0..v {
                if deg[j] == 6 {
                    assert_eq!(per_vertex(j), 3);
                } else {
                    assert!((3..=5).contains(&per_vertex(j)));
                }
            }
        }
        let level2 = vesicle(2, 50.0, [0.0; 3]);
        // 150 degree-6 vertices x 3 opposite pairs + 12 degree-5 vertices x 3: there each
        // neighbour has two equally opposite ones, and the lower-index rule makes the five
        // picks collapse to three distinct pairs
        assert_eq!(level2.bending.len(), 150 * 3 + 12 * 3);
    }
}
