//! `builder = "random_dimers"`: dimers at equilibrium bond lengths, uniform positions and
//! orientations ([`crate::builders::random_dimers`]).

use super::{count, BuildContext, GroupBuilder};
use crate::model::ModelError;
use crate::system::Species;

#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct RandomDimers {
    /// Number of dimers.
    pub count: i64,
    /// The `[bonds.NAME]` of their bonds.
    pub bond: String,
    /// The species of its particles, for pair types (default: the builder's name).
    #[cfg_attr(feature = "serde", serde(default))]
    pub species: Option<String>,
}

impl GroupBuilder for RandomDimers {
    fn species(&self) -> Option<&str> {
        self.species.as_deref()
    }
    fn planned(&self, _path: &str) -> Result<u64, ModelError> {
        Ok(2 * self.count.max(0) as u64)
    }

    fn build(
        &self,
        ctx: &mut BuildContext<'_>,
        _group: usize,
        path: &str,
    ) -> Result<(), ModelError> {
        let c = count(path, "count", self.count, 1, "dimers")?;
        let bond = ctx.bond(&format!("{path}.bond"), &self.bond)?;
        let start = ctx.particles.len();
        let (pos, pairs) = bond
            .spec()
            .random_dimers(c, ctx.kt, &ctx.cell, &ctx.streams, start);
        ctx.add_particles(&pos, Species::Dimer);
        ctx.add_pairs(&self.bond, pairs);
        Ok(())
    }

    fn type_names(&self) -> Vec<&str> {
        vec![&self.bond]
    }
}
