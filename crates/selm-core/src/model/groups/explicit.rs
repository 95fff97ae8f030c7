//! `builder = "explicit"`: positions listed by hand, with bonds and triples of named types
//! by index within the group.

use super::{BuildContext, GroupBuilder};
use crate::geom::Vec3;
use crate::model::{err, ModelError};
use crate::system::Species;

#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Explicit {
    /// Positions [nm].
    pub positions: Vec<Vec3>,
    /// Bonded pairs, indices within this group.
    pub bonds: Option<Vec<[i64; 2]>>,
    /// The `[bonds.NAME]` of the pairs.
    pub bond: Option<String>,
    /// Triples (i, j, k) with vertex j, indices within this group.
    pub triples: Option<Vec<[i64; 3]>>,
    /// The `[angles.NAME]` of the triples.
    pub angle: Option<String>,
    /// The species of its particles, for pair types (default: the builder's name).
    #[cfg_attr(feature = "serde", serde(default))]
    pub species: Option<String>,
}

impl GroupBuilder for Explicit {
    fn species(&self) -> Option<&str> {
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
        checked_positions(path, pos, "")?;
        let start = ctx.particles.len();
        let pairs = match (&self.bonds, &self.bond) {
            (Some(list), Some(name)) => checked_pairs(
                ctx,
                &format!("{path}.bonds"),
                &format!("{path}.bond"),
                name,
                pos,
                start,
                list,
            )?,
            (Some(_), None) => {
                return err(
                    format!("{path}.bond"),
                    "missing: bonds are listed, so name their type (a [bonds.NAME] entry)",
                )
            }
            (None, Some(name)) => {
                ctx.bond(&format!("{path}.bond"), name)?;
                return err(
                    format!("{path}.bonds"),
                    "a bond type is named but no bonds are listed; add bonds = [[i, j], ...] or \
                     remove bond",
                );
            }
            (None, None) => Vec::new(),
        };
        let triples = match (&self.triples, &self.angle) {
            (Some(list), Some(name)) => checked_triples(
                ctx,
                &format!("{path}.triples"),
                &format!("{path}.angle"),
                name,
                pos.len(),
                start,
                list,
            )?,
            (Some(_), None) => {
                return err(
                    format!("{path}.angle"),
                    "missing: triples are listed, so name their type (an [angles.NAME] entry)",
                )
            }
            (None, Some(name)) => {
                ctx.angle(&format!("{path}.angle"), name)?;
                return err(
                    format!("{path}.triples"),
                    "an angle type is named but no triples are listed; add triples = [[i, j, k], \
                     ...] or remove angle",
                );
            }
            (None, None) => Vec::new(),
        };
        if let Some(b) = &self.bond {
            ctx.add_pairs(b, pairs);
        }
        if let Some(a) = &self.angle {
            ctx.add_triples(a, triples);
        }
        ctx.add_particles(pos, Species::Explicit);
        Ok(())
    }

    fn type_names(&self) -> Vec<&str> {
        self.bond
            .iter()
            .chain(&self.angle)
            .map(String::as_str)
            .collect()
    }
}

/// An index within a group of `n` as a global one, or the error at `key`.
fn index(key: &str, v: i64, n: usize, start: usize) -> Result<usize, ModelError> {
    if v < 0 || v as usize >= n {
        return err(
            key,
            format!(
                "index {v} is out of range: the group has {n} positions (indices 0..{})",
                n.saturating_sub(1)
            ),
        );
    }
    Ok(start + v as usize)
}

/// Pairs of the bond type `name` (named at `type_key`) listed at `key`: indices in range,
/// no particle bonded to itself, a FENE-like bond shorter than its limit at the start.
pub(super) fn checked_pairs(
    ctx: &BuildContext<'_>,
    key: &str,
    type_key: &str,
    name: &str,
    pos: &[Vec3],
    start: usize,
    list: &[[i64; 2]],
) -> Result<Vec<[usize; 2]>, ModelError> {
    let ty = ctx.bond(type_key, name)?;
    let mut pairs = Vec::with_capacity(list.len());
    for (k, &[i, j]) in list.iter().enumerate() {
        let key = format!("{key}[{k}]");
        let (a, b) = (
            index(&key, i, pos.len(), start)?,
            index(&key, j, pos.len(), start)?,
        );
        if i == j {
            return err(key, format!("[{i}, {j}] bonds a particle to itself"));
        }
        if let Some(r0) = ty.spec().max_extension() {
            let r = ctx.cell.separation(pos[i as usize], pos[j as usize]);
            let len = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
            if len >= r0 {
                return err(
                    key,
                    format!(
                        "{} bond [{i}, {j}] starts at length {len} >= max_extension {r0} \
                         (bonds.{name}); move the particles closer or raise max_extension",
                        ty.name().to_uppercase()
                    ),
                );
            }
        }
        pairs.push([a, b]);
    }
    Ok(pairs)
}

/// Triples of the angle type `name` (named at `type_key`) listed at `key`: indices in
/// range, three different particles.
pub(super) fn checked_triples(
    ctx: &BuildContext<'_>,
    key: &str,
    type_key: &str,
    name: &str,
    n: usize,
    start: usize,
    list: &[[i64; 3]],
) -> Result<Vec<[usize; 3]>, ModelError> {
    ctx.angle(type_key, name)?;
    let mut triples = Vec::with_capacity(list.len());
    for (k, t) in list.iter().enumerate() {
        let key = format!("{key}[{k}]");
        let idx = [
            index(&key, t[0], n, start)?,
            index(&key, t[1], n, start)?,
            index(&key, t[2], n, start)?,
        ];
        if idx[0] == idx[1] || idx[1] == idx[2] || idx[0] == idx[2] {
            return err(key, format!("{t:?} repeats a particle"));
        }
        triples.push(idx);
    }
    Ok(triples)
}

/// The positions at `path.positions`: at least one, all finite (`whence`: where they were
/// read from, for the message).
pub(super) fn checked_positions(path: &str, pos: &[Vec3], whence: &str) -> Result<(), ModelError> {
    if pos.is_empty() {
        return err(
            format!("{path}.positions"),
            format!("is empty; list at least one position{whence}"),
        );
    }
    for (i, x) in pos.iter().enumerate() {
        if !x.iter().all(|v| v.is_finite()) {
            return err(
                format!("{path}.positions[{i}]"),
                format!("{x:?} is not finite{whence}"),
            );
        }
    }
    Ok(())
}
