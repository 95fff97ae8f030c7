//! Particle groups (`[[particles]]`): each made by a builder, a small type with the keys it
//! takes and its [`GroupBuilder`] impl. A builder adds its particles, their species, its
//! pairs and triples of named types (shared with other groups: one term per type) and terms
//! of its own (the vesicle's springs with their rest lengths, the gel's links) through the
//! [`BuildContext`].

use super::types::{AngleType, BondType};
use super::{err, Model, ModelError};
use crate::forces::Force;
use crate::geom::Cell;
use crate::mesh::Grid;
use crate::noise::Streams;
use crate::system::{Particles, Species};
use crate::tagged::tagged;
use std::collections::BTreeMap;

/// What a particle group does in a description.
pub trait GroupBuilder {
    /// How many particles it will make (checked against the limits before any group is
    /// built); errors name `path.key`.
    fn planned(&self, path: &str) -> Result<u64, ModelError>;
    /// Adds the group's particles and interactions; `group` is its index, `path` its key
    /// path (`particles[g]`).
    fn build(&self, ctx: &mut BuildContext<'_>, group: usize, path: &str)
        -> Result<(), ModelError>;
    /// The bond and angle type names it refers to (repeats count).
    fn type_names(&self) -> Vec<&str>;
    /// The species its particles are, for pair types (`species`; None: the builder's name).
    fn species(&self) -> Option<&str> {
        None
    }
    /// The species of each of its particles, where they differ (a structure read from a
    /// file); None: all are `species()`.
    fn particle_species(&self) -> Option<&[String]> {
        None
    }
}

/// The registry of builders: one line per builder (`Variant = "case name" in file => Type`),
/// its file holding the type and its [`GroupBuilder`]. Makes the modules, the re-exports
/// and [`Group`], the choice a group's `builder = ...` makes.
macro_rules! groups {
    ($($(#[$doc:meta])* $variant:ident = $name:literal in $file:ident => $ty:ident),+ $(,)?) => {
        $(mod $file;)+
        $(pub use $file::$ty;)+

        tagged! {
            /// A particle group (`[[particles]]`, `builder = ...`).
            pub enum Group: GroupBuilder, tag "builder", what "builder" {
                $($(#[$doc])* $variant = $name => $ty,)+
            }
        }
    };
}

groups! {
    /// Dimers at equilibrium lengths with random positions and orientations.
    RandomDimers = "random_dimers" in dimers => RandomDimers,
    /// Positions, bonds and triples listed by hand.
    Explicit = "explicit" in explicit => Explicit,
    /// A triangulated vesicle (paper sec. 8.3).
    Vesicle = "vesicle" in vesicle => Vesicle,
    /// Chains joined by breakable links (paper sec. 8.4).
    Gel = "gel" in gel => Gel,
    /// Positions with a species each, bonds and triples of several types, and a box (a
    /// structure read from a file by a front end).
    Structure = "structure" in structure => Structure,
}

/// What the builders add to, in group order.
pub struct BuildContext<'a> {
    pub model: &'a Model,
    pub grid: Grid,
    /// The unsheared cell the structures are placed in.
    pub cell: Cell,
    pub kt: f64,
    pub streams: Streams,
    pub particles: Particles,
    /// Pairs and triples of named types, by name (one term each, in name order).
    pairs: BTreeMap<String, Vec<[usize; 2]>>,
    triples: BTreeMap<String, Vec<[usize; 3]>>,
    /// Terms a builder makes itself (after the named ones, in group order).
    own_terms: Vec<Box<dyn Force>>,
    /// How many groups name each type: a builder's own term of a type several groups use
    /// gets the group's index in its name, so that every term has a name of its own
    /// (stress columns, the events log, the gel's bond-angle dependency).
    uses: BTreeMap<String, usize>,
}

impl<'a> BuildContext<'a> {
    pub(crate) fn new(model: &'a Model, grid: Grid, kt: f64) -> Self {
        let mut uses: BTreeMap<String, usize> = BTreeMap::new();
        for g in &model.particles {
            for n in g.spec().type_names() {
                *uses.entry(n.to_string()).or_default() += 1;
            }
        }
        BuildContext {
            model,
            grid,
            cell: Model::rest_cell(grid),
            kt,
            streams: model.streams(),
            particles: Particles::default(),
            pairs: BTreeMap::new(),
            triples: BTreeMap::new(),
            own_terms: Vec::new(),
            uses,
        }
    }

    /// The bond type `name`, named by key `path`.
    pub fn bond(&self, path: &str, name: &str) -> Result<&'a BondType, ModelError> {
        self.model.bonds.get(name).map_or_else(
            || {
                err(
                    path,
                    format!(
                        "\"{name}\" is not defined; add a [bonds.{name}] table or use one of {:?}",
                        self.model.bonds.keys().collect::<Vec<_>>()
                    ),
                )
            },
            Ok,
        )
    }

    /// The angle type `name`, named by key `path`.
    pub fn angle(&self, path: &str, name: &str) -> Result<&'a AngleType, ModelError> {
        self.model.angles.get(name).map_or_else(
            || {
                err(
                    path,
                    format!(
                        "\"{name}\" is not defined; add an [angles.{name}] table or use one of {:?}",
                        self.model.angles.keys().collect::<Vec<_>>()
                    ),
                )
            },
            Ok,
        )
    }

    /// Adds particles of one species; returns the index of the first.
    pub fn add_particles(&mut self, positions: &[crate::geom::Vec3], species: Species) -> usize {
        let start = self.particles.len();
        self.particles.positions.extend_from_slice(positions);
        self.particles
            .species
            .extend(std::iter::repeat_n(species, positions.len()));
        start
    }

    /// Pairs of the named bond type (global indices).
    pub fn add_pairs(&mut self, bond: &str, pairs: impl IntoIterator<Item = [usize; 2]>) {
        self.pairs
            .entry(bond.to_string())
            .or_default()
            .extend(pairs);
    }

    /// Triples of the named angle type (global indices).
    pub fn add_triples(&mut self, angle: &str, triples: impl IntoIterator<Item = [usize; 3]>) {
        self.triples
            .entry(angle.to_string())
            .or_default()
            .extend(triples);
    }

    /// A term the builder made itself.
    pub fn add_term(&mut self, term: Box<dyn Force>) {
        self.own_terms.push(term);
    }

    /// The name of a builder's own term of type `ty` in group `group`.
    pub fn term_name(&self, ty: &str, group: usize) -> String {
        if self.uses.get(ty).copied().unwrap_or(0) > 1 {
            format!("{ty}_g{group}")
        } else {
            ty.to_string()
        }
    }

    /// The particles and the terms: one per named pair type, one per named triple type (in
    /// name order), then the builders' own.
    pub(crate) fn finish(self) -> (Particles, Vec<Box<dyn Force>>) {
        let model = self.model;
        let mut terms: Vec<Box<dyn Force>> = Vec::new();
        for (name, pairs) in self.pairs {
            terms.push(model.bonds[&name].spec().bonds(pairs, &name));
        }
        for (name, triples) in self.triples {
            terms.push(model.angles[&name].spec().triples(triples, &name));
        }
        terms.extend(self.own_terms);
        (self.particles, terms)
    }
}

/// The error of a type of the wrong kind: `bonds.NAME must be of type "KIND" for PURPOSE`.
pub(crate) fn must_be(
    path: &str,
    table: &str,
    name: &str,
    kind: &str,
    purpose: &str,
) -> ModelError {
    ModelError {
        path: path.to_string(),
        message: format!("{table}.{name} must be of type \"{kind}\" for {purpose}"),
    }
}

/// The count at `path.key` if it is at least `min`, or an error naming it ("0 dimers: give
/// count >= 1").
pub(crate) fn count(
    path: &str,
    key: &str,
    v: i64,
    min: i64,
    what: &str,
) -> Result<usize, ModelError> {
    if v < min {
        return err(
            format!("{path}.{key}"),
            format!("{v} {what}: give {key} >= {min}"),
        );
    }
    Ok(v as usize)
}
