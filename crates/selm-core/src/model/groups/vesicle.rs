//! `builder = "vesicle"`: the triangulated vesicle of paper sec. 8.3 (icosahedron refinement,
//! [`crate::builders::vesicle`]): harmonic edges with the reference sphere's rest lengths
//! and tangent bending over opposite neighbours.

use super::{must_be, BuildContext, GroupBuilder};
use crate::forces::{Bonds, Harmonic, Triples};
use crate::geom::Vec3;
use crate::model::types::{AngleType, BondType};
use crate::model::{err, positive, ModelError};
use crate::system::Species;

#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Vesicle {
    /// Refinements of the icosahedron, 0 to 5 (default 2: 162 vertices).
    pub level: Option<i64>,
    /// Diameter [nm].
    pub diameter: f64,
    /// Centre [nm] (default the cell's centre).
    pub center: Option<Vec3>,
    /// A harmonic `[bonds.NAME]`: its stiffness is the edges' (rest lengths come from the
    /// sphere).
    pub bond: String,
    /// A bending `[angles.NAME]`.
    pub angle: String,
    /// The species of its particles, for pair types (default: the builder's name).
    #[cfg_attr(feature = "serde", serde(default))]
    pub species: Option<String>,
}

const DEFAULT_LEVEL: i64 = 2;

impl GroupBuilder for Vesicle {
    fn species(&self) -> Option<&str> {
        self.species.as_deref()
    }
    fn planned(&self, _path: &str) -> Result<u64, ModelError> {
        let level = self.level.unwrap_or(DEFAULT_LEVEL).clamp(0, 5) as u32;
        Ok(10 * 4u64.pow(level) + 2)
    }

    fn build(
        &self,
        ctx: &mut BuildContext<'_>,
        group: usize,
        path: &str,
    ) -> Result<(), ModelError> {
        let level = self.level.unwrap_or(DEFAULT_LEVEL);
        if !(0..=5).contains(&level) {
            return err(
                format!("{path}.level"),
                format!("{level} is not allowed: give 0 to 5 refinements (2 gives 162 vertices)"),
            );
        }
        let d = self.diameter;
        positive(&format!("{path}.diameter"), d, "give the diameter [nm]")?;
        let l = ctx.grid.lengths();
        if d >= 0.5 * l.iter().cloned().fold(f64::INFINITY, f64::min) {
            return err(
                format!("{path}.diameter"),
                format!(
                    "{d} nm is not below half the shortest cell length; the vesicle would meet \
                     its periodic image: use a larger cell"
                ),
            );
        }
        let center = self.center.unwrap_or([0.5 * l[0], 0.5 * l[1], 0.5 * l[2]]);
        if !center.iter().all(|v| v.is_finite()) {
            return err(
                format!("{path}.center"),
                format!("{center:?} is not finite"),
            );
        }
        let key = format!("{path}.bond");
        let BondType::Harmonic(h) = ctx.bond(&key, &self.bond)? else {
            return Err(must_be(&key, "bonds", &self.bond, "harmonic", "a vesicle"));
        };
        let key = format!("{path}.angle");
        let AngleType::Bending(bend) = ctx.angle(&key, &self.angle)? else {
            return Err(must_be(&key, "angles", &self.angle, "bending", "a vesicle"));
        };
        let v = crate::builders::vesicle(level as usize, d, center);
        let start = ctx.particles.len();
        let edges: Vec<[usize; 2]> = v
            .edges
            .iter()
            .map(|e| [start + e[0], start + e[1]])
            .collect();
        let springs = v
            .rest_lengths
            .iter()
            .map(|&r| Harmonic {
                stiffness: h.stiffness,
                rest_length: r,
            })
            .collect();
        ctx.add_term(Box::new(
            Bonds::each(edges, springs).named(&ctx.term_name(&self.bond, group)),
        ));
        let triples: Vec<[usize; 3]> = v
            .bending
            .iter()
            .map(|t| [start + t[0], start + t[1], start + t[2]])
            .collect();
        ctx.add_term(Box::new(
            Triples::new(triples, *bend).named(&ctx.term_name(&self.angle, group)),
        ));
        let wrapped: Vec<Vec3> = v.positions.iter().map(|x| ctx.cell.wrap(*x)).collect();
        ctx.add_particles(&wrapped, Species::Vesicle);
        ctx.particles.triangles.extend(
            v.faces
                .iter()
                .map(|f| [start + f[0], start + f[1], start + f[2]]),
        );
        Ok(())
    }

    fn type_names(&self) -> Vec<&str> {
        vec![&self.bond, &self.angle]
    }
}
