//! `builder = "structure"`: a structure as another tool made it: positions with a species
//! each, bonds and triples of several named types (indices within the group), and the box
//! it was made in, which must be the mesh's cell (a front end reads it from a file: selm's
//! `lammps_data` and `xyz` builders are structures read by the CLI).
//!
//! A box with an xz tilt (a LAMMPS triclinic box, a sheared configuration) is accepted when
//! its lengths are the cell's: the run starts in the unsheared cell and wraps the positions
//! into it (a front end gives each molecule whole, unwrapped by its image flags, so bonds
//! keep their vectors; non-bonded neighbours across the sheared face do not).

use super::explicit::{checked_pairs, checked_positions, checked_triples};
use super::{BuildContext, GroupBuilder};
use crate::geom::Vec3;
use crate::model::{err, ModelError};
use crate::system::Species;
use std::collections::BTreeMap;

#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Structure {
    /// Positions [nm].
    pub positions: Vec<Vec3>,
    /// The species of each particle (default: all "structure").
    #[cfg_attr(feature = "serde", serde(default))]
    pub species: Option<Vec<String>>,
    /// Bonded pairs by `[bonds.NAME]`, indices within this group.
    #[cfg_attr(feature = "serde", serde(default))]
    pub bonds: BTreeMap<String, Vec<[i64; 2]>>,
    /// Triples (i, j, k), vertex j, by `[angles.NAME]`, indices within this group.
    #[cfg_attr(feature = "serde", serde(default))]
    pub angles: BTreeMap<String, Vec<[i64; 3]>>,
    /// The box it was made in [nm]: must be the mesh's cell lengths.
    #[cfg_attr(feature = "serde", serde(default))]
    pub cell: Option<Vec3>,
    /// Its xz tilt [nm] (a sheared box), if any.
    #[cfg_attr(feature = "serde", serde(default))]
    pub xz_tilt: Option<f64>,
    /// Where it came from (a file), for messages.
    #[cfg_attr(feature = "serde", serde(default))]
    pub source: Option<String>,
}

impl Structure {
    fn whence(&self) -> String {
        self.source
            .as_ref()
            .map_or(String::new(), |s| format!(" (read from {s})"))
    }
}

impl GroupBuilder for Structure {
    fn particle_species(&self) -> Option<&[String]> {
        self.species.as_deref()
    }

    fn planned(&self, _path: &str) -> Result<u64, ModelError> {
        Ok(self.positions.len() as u64)
    }

    fn build(
        &self,
        ctx: &mut BuildContext<'_>,
        _group: usize,
        path: &str,
    ) -> Result<(), ModelError> {
        let pos = &self.positions;
        let whence = self.whence();
        checked_positions(path, pos, &whence)?;
        if let Some(s) = &self.species {
            if s.len() != pos.len() {
                return err(
                    format!("{path}.species"),
                    format!(
                        "{} species for {} positions{whence}; give one per particle",
                        s.len(),
                        pos.len()
                    ),
                );
            }
        }
        let lengths = ctx.cell.lengths;
        if let Some(c) = self.cell {
            let off = (0..3).any(|a| (c[a] - lengths[a]).abs() > 1e-6 * lengths[a]);
            if off {
                return err(
                    format!("{path}.cell"),
                    format!(
                        "the structure's box {c:?} nm{whence} is not the mesh's cell {lengths:?} \
                         nm (mesh.cells x mesh.spacing): make the mesh fit the box, or the box \
                         the mesh"
                    ),
                );
            }
        }
        if let Some(t) = self.xz_tilt {
            if !t.is_finite() {
                return err(
                    format!("{path}.xz_tilt"),
                    format!("{t} is not finite{whence}"),
                );
            }
        }
        let start = ctx.particles.len();
        for (name, list) in &self.bonds {
            let key = format!("{path}.bonds.{name}");
            let pairs = checked_pairs(ctx, &key, &key, name, pos, start, list)?;
            ctx.add_pairs(name, pairs);
        }
        for (name, list) in &self.angles {
            let key = format!("{path}.angles.{name}");
            let triples = checked_triples(ctx, &key, &key, name, pos.len(), start, list)?;
            ctx.add_triples(name, triples);
        }
        // as given: a front end gives each molecule whole, and the run wraps them
        ctx.add_particles(pos, Species::Explicit);
        Ok(())
    }

    fn type_names(&self) -> Vec<&str> {
        self.bonds
            .keys()
            .chain(self.angles.keys())
            .map(String::as_str)
            .collect()
    }
}
