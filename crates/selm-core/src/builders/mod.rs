//! Structure builders (documented in `docs/structures.md`): random dimers at equilibrium,
//! the triangulated vesicle of recursive icosahedron refinement (paper fig. 8.4, sec. 8.3)
//! and the gel network of chains with binding sites (sec. 8.4). Builders return positions
//! and index sets; the caller chooses the potentials.

mod dimers;
mod gel;
mod vesicle;

pub use dimers::random_dimers;
pub use gel::{gel_network, Gel, GelError, GelParams};
pub use vesicle::{vesicle, Vesicle};

use crate::geom::{dot, norm2, scale, Vec3};

/// A uniformly random unit vector from two uniforms.
pub(crate) fn random_unit(u1: f64, u2: f64) -> Vec3 {
    let z = 2.0 * u1 - 1.0;
    let ph = std::f64::consts::TAU * u2;
    let s = (1.0 - z * z).max(0.0).sqrt();
    [s * ph.cos(), s * ph.sin(), z]
}

/// A uniformly random unit vector orthogonal to the unit vector `d`.
pub(crate) fn random_orthogonal(d: Vec3, u: f64) -> Vec3 {
    // a basis of the plane orthogonal to d
    let helper = if d[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let e1 = {
        let p = [
            helper[0] - dot(helper, d) * d[0],
            helper[1] - dot(helper, d) * d[1],
            helper[2] - dot(helper, d) * d[2],
        ];
        scale(p, 1.0 / norm2(p).sqrt())
    };
    let e2 = [
        d[1] * e1[2] - d[2] * e1[1],
        d[2] * e1[0] - d[0] * e1[2],
        d[0] * e1[1] - d[1] * e1[0],
    ];
    let ph = std::f64::consts::TAU * u;
    [
        ph.cos() * e1[0] + ph.sin() * e2[0],
        ph.cos() * e1[1] + ph.sin() * e2[1],
        ph.cos() * e1[2] + ph.sin() * e2[2],
    ]
}
