//! `builder = "gel"`: chains with binding sites joined by breakable links (paper sec. 8.4,
//! [`crate::builders::gel_network`]): harmonic chain bonds and tangent bending of named
//! types, Gaussian-well links and the cosine angles at their ends as terms of the group's
//! own (an angle leaves with its link).

use super::{count, must_be, BuildContext, GroupBuilder};
use crate::builders::GelParams;
use crate::forces::{Bonds, Triples};
use crate::model::types::{AngleType, BondType};
use crate::model::{err, positive, ModelError};
use crate::system::Species;

#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

/// Most chains of one gel group (the builder checks every new point against all others).
pub const MAX_GEL_CHAINS: u64 = 20_000;

#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Gel {
    /// Number of chains.
    pub chains: i64,
    /// Points per chain (default 5).
    pub points: Option<i64>,
    /// Binding sites, indices within a chain (default [1, 3]).
    pub sites: Option<Vec<i64>>,
    /// A harmonic `[bonds.NAME]` with a rest length: the chains' bonds.
    pub bond: String,
    /// A bending `[angles.NAME]`: the chains' bending.
    pub angle: String,
    /// A gaussian_well `[bonds.NAME]`: the inter-chain links.
    pub link: String,
    /// A cosine `[angles.NAME]`: the angle at each end of a link.
    pub link_angle: String,
    /// Smallest distance between points at the start [nm] (default half the bond rest
    /// length).
    pub min_distance: Option<f64>,
    /// The species of its particles, for pair types (default: the builder's name).
    #[cfg_attr(feature = "serde", serde(default))]
    pub species: Option<String>,
}

impl GroupBuilder for Gel {
    fn species(&self) -> Option<&str> {
        self.species.as_deref()
    }
    fn planned(&self, path: &str) -> Result<u64, ModelError> {
        let c = self.chains.max(0) as u64;
        if c > MAX_GEL_CHAINS {
            return err(
                format!("{path}.chains"),
                format!(
                    "{c} is more than the {MAX_GEL_CHAINS} chains the gel builder places (it \
                     checks every new point against all others)"
                ),
            );
        }
        Ok(c * self.points.unwrap_or(5).max(0) as u64)
    }

    fn build(
        &self,
        ctx: &mut BuildContext<'_>,
        group: usize,
        path: &str,
    ) -> Result<(), ModelError> {
        if self.chains < 1 {
            return err(
                format!("{path}.chains"),
                format!("{} chains: give chains >= 1 (the paper: 110)", self.chains),
            );
        }
        let points = count(
            path,
            "points",
            self.points.unwrap_or(5),
            2,
            "points per chain",
        )?;
        let sites: Vec<i64> = self.sites.clone().unwrap_or_else(|| vec![1, 3]);
        if sites.is_empty() || sites.iter().any(|&s| s < 0 || s >= points as i64) {
            return err(
                format!("{path}.sites"),
                format!("{sites:?}: give binding-site indices within a chain of {points} points"),
            );
        }
        let key = format!("{path}.bond");
        let BondType::Harmonic(h) = ctx.bond(&key, &self.bond)? else {
            return Err(must_be(
                &key,
                "bonds",
                &self.bond,
                "harmonic",
                "the gel's chains",
            ));
        };
        if h.rest_length <= 0.0 {
            return err(
                format!("bonds.{}.rest_length", self.bond),
                "the gel's chain bonds need a rest length > 0 (the paper: 30 nm)",
            );
        }
        let key = format!("{path}.angle");
        let AngleType::Bending(_) = ctx.angle(&key, &self.angle)? else {
            return Err(must_be(
                &key,
                "angles",
                &self.angle,
                "bending",
                "the gel's chains",
            ));
        };
        let key = format!("{path}.link");
        let BondType::GaussianWell(well) = ctx.bond(&key, &self.link)? else {
            return Err(must_be(
                &key,
                "bonds",
                &self.link,
                "gaussian_well",
                "the gel's links",
            ));
        };
        let key = format!("{path}.link_angle");
        let AngleType::Cosine(cosine) = ctx.angle(&key, &self.link_angle)? else {
            return Err(must_be(
                &key,
                "angles",
                &self.link_angle,
                "cosine",
                "the gel's links",
            ));
        };
        let cosine = cosine.potential();
        let min_distance = self.min_distance.unwrap_or(0.5 * h.rest_length);
        positive(
            &format!("{path}.min_distance"),
            min_distance,
            "give the smallest distance between points at the start [nm]",
        )?;
        let gp = GelParams {
            chains: self.chains as usize,
            points,
            sites: sites.iter().map(|&s| s as usize).collect(),
            bond_length: h.rest_length,
            link_length: well.rest_length,
            link_angle: cosine.angle,
            min_distance,
        };
        let gel =
            crate::builders::gel_network(&gp, &ctx.cell, &ctx.streams).map_err(|e| ModelError {
                path: path.to_string(),
                message: e.to_string(),
            })?;
        let start = ctx.particles.len();
        let sh2 = |v: &[[usize; 2]]| {
            v.iter()
                .map(|e| [start + e[0], start + e[1]])
                .collect::<Vec<_>>()
        };
        let sh3 = |v: &[[usize; 3]]| {
            v.iter()
                .map(|e| [start + e[0], start + e[1], start + e[2]])
                .collect::<Vec<_>>()
        };
        ctx.add_pairs(&self.bond, sh2(&gel.chain_bonds));
        ctx.add_triples(&self.angle, sh3(&gel.chain_bending));
        let link_term = ctx.term_name(&self.link, group);
        ctx.add_term(Box::new(
            Bonds::new(sh2(&gel.links), *well).named(&link_term),
        ));
        ctx.add_term(Box::new(
            Triples::new(sh3(&gel.link_angles), cosine)
                .named(&ctx.term_name(&self.link_angle, group))
                .depending_on(&link_term, gel.angle_link.clone()),
        ));
        ctx.add_particles(&gel.positions, Species::Gel);
        Ok(())
    }

    fn type_names(&self) -> Vec<&str> {
        vec![&self.bond, &self.angle, &self.link, &self.link_angle]
    }
}
