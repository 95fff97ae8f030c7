//! Non-bonded pair types (`[pairs.NAME]`, `type = "wca" | "lennard_jones" | "soft" |
//! "yukawa"`): the potential's parameters for every pair of species (the table's own keys),
//! per species combined by a mixing rule (`[pairs.NAME.species.S]`, `mixing =
//! "lorentz_berthelot" | "geometric"`), or per pair (`[pairs.NAME.between."A:B"]`, which
//! wins); the bonded neighbours left out (`exclude = "none" | "bonds" | "angles"`: 1-2, or
//! 1-2 and 1-3 along the bonds of every term); the Verlet skin. A species is a group's
//! `species` key (by default its builder's name). One term per pair type, after every other
//! term, in name order. A potential's table comes from its own file (`pair_table!`); the
//! machinery it shares with every other lives here.

use super::{Exclusions, NeighbourList, PairPotential, PairTable, Pairs};
use crate::error::{err, positive, KeyError};
use crate::forces::Force;
use crate::geom::{Cell, Vec3};
use std::collections::BTreeMap;

/// How per-species parameters combine for a pair of species.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum Mixing {
    /// Lengths by the arithmetic mean, energies by the geometric mean.
    #[default]
    LorentzBerthelot,
    /// Every parameter by the geometric mean.
    Geometric,
}

/// Which bonded neighbours do not interact through a pair type.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum Exclude {
    /// Every pair interacts.
    None,
    /// Bonded pairs (1-2) do not.
    #[default]
    Bonds,
    /// Bonded pairs and pairs bonded to a common particle (1-2 and 1-3) do not.
    Angles,
}

/// The species of the particles, by name, and which particle has which.
pub struct SpeciesMap {
    pub names: Vec<String>,
    pub of: Vec<u16>,
}

impl SpeciesMap {
    fn index(&self, path: &str, name: &str) -> Result<usize, KeyError> {
        self.names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| KeyError {
                path: path.to_string(),
                message: format!(
                    "the species \"{name}\" is not in the system; the groups' species are {:?} \
                 (a group's `species` key, by default its builder's name)",
                    self.names
                ),
            })
    }
}

/// What a pair type does in a description.
pub trait PairSpec {
    /// Its parameters in range; errors name `path.key`.
    fn check(&self, path: &str) -> Result<(), KeyError>;
    /// The term named `name` over `particles` (species by `species`), bonded pairs `bonds`
    /// excluded as it says, in a cell of these `lengths`.
    fn term(
        &self,
        path: &str,
        name: &str,
        species: &SpeciesMap,
        bonds: &[[usize; 2]],
        lengths: Vec3,
    ) -> Result<Box<dyn Force>, KeyError>;
}

/// The parameters of one potential: their checks, their mixing, and an example that the
/// tests of every potential take (the gradient, continuity, the stress estimator).
pub trait PairParams: PairPotential + PartialEq + std::fmt::Debug + Sized + 'static {
    /// Parameters in range, and a distance below the cutoff [nm] down to which the
    /// potential's forces stay moderate (the closest approach the tests place).
    const EXAMPLE: (Self, f64);
    fn check(&self, path: &str) -> Result<(), KeyError>;
    /// The parameters of a pair of species from theirs.
    fn mix(a: &Self, b: &Self, rule: Mixing, path: &str) -> Result<Self, KeyError>;
}

/// The mean of two lengths by the rule.
pub fn arithmetic(a: f64, b: f64, rule: Mixing) -> f64 {
    match rule {
        Mixing::LorentzBerthelot => 0.5 * (a + b),
        Mixing::Geometric => (a * b).sqrt(),
    }
}

/// The key of an unordered species pair in `between`: "A:B".
fn split_pair<'k>(path: &str, key: &'k str) -> Result<(&'k str, &'k str), KeyError> {
    key.split_once(':').ok_or_else(|| KeyError {
        path: format!("{path}.between.\"{key}\""),
        message: "a pair of species is written \"A:B\"".into(),
    })
}

/// The table of the pair type's potentials for every pair of species.
fn table<P: PairParams>(
    path: &str,
    defaults: Option<P>,
    per_species: &BTreeMap<String, P>,
    between: &BTreeMap<String, P>,
    mixing: Mixing,
    species: &SpeciesMap,
) -> Result<PairTable<P>, KeyError> {
    let n = species.names.len();
    let mut own: Vec<Option<P>> = vec![defaults.clone(); n];
    for (s, p) in per_species {
        own[species.index(&format!("{path}.species.{s}"), s)?] = Some(p.clone());
    }
    let mut t = PairTable::new(n);
    for a in 0..n {
        for b in a..n {
            if let (Some(pa), Some(pb)) = (&own[a], &own[b]) {
                let p = if a == b {
                    pa.clone()
                } else if per_species.contains_key(&species.names[a])
                    || per_species.contains_key(&species.names[b])
                {
                    let at = format!(
                        "{path} (species {} and {})",
                        species.names[a], species.names[b]
                    );
                    P::mix(pa, pb, mixing, &at)?
                } else {
                    // neither has its own parameters: the table's
                    pa.clone()
                };
                t.set(a, b, p);
            }
        }
    }
    for (key, p) in between {
        let (x, y) = split_pair(path, key)?;
        let at = format!("{path}.between.\"{key}\"");
        t.set(species.index(&at, x)?, species.index(&at, y)?, p.clone());
    }
    Ok(t)
}

/// The pairs to leave out: bonded pairs, and with `Angles` the pairs with a common bonded
/// neighbour.
fn exclusions(n: usize, bonds: &[[usize; 2]], exclude: Exclude) -> Exclusions {
    match exclude {
        Exclude::None => Exclusions::default(),
        Exclude::Bonds => Exclusions::new(n, bonds),
        Exclude::Angles => {
            let mut near: Vec<Vec<usize>> = vec![Vec::new(); n];
            for &[a, b] in bonds {
                near[a].push(b);
                near[b].push(a);
            }
            let mut all = bonds.to_vec();
            for ns in &near {
                for (k, &a) in ns.iter().enumerate() {
                    for &b in &ns[k + 1..] {
                        all.push([a, b]);
                    }
                }
            }
            Exclusions::new(n, &all)
        }
    }
}

/// Makes the term: table, exclusions, skin (default a quarter of the largest cutoff), and
/// checks that the reach fits the cell.
#[allow(clippy::too_many_arguments)]
fn make<P: PairParams>(
    path: &str,
    name: &str,
    table: PairTable<P>,
    species: &SpeciesMap,
    bonds: &[[usize; 2]],
    exclude: Exclude,
    skin: Option<f64>,
    lengths: Vec3,
) -> Result<Box<dyn Force>, KeyError> {
    let rc = table.max_cutoff();
    if rc == 0.0 {
        return err(
            path,
            "no pair of species has parameters: give them for every pair (the table's own \
             keys), per species, or in between.\"A:B\"",
        );
    }
    let skin = match skin {
        Some(s) => {
            positive(
                &format!("{path}.skin"),
                s,
                "give the Verlet skin [nm] (about r_c / 4)",
            )?;
            s
        }
        None => 0.25 * rc,
    };
    let max = NeighbourList::max_reach(lengths);
    if rc + skin > max {
        return err(
            path,
            format!(
                "the cutoff {rc} nm plus the skin {skin} nm is {} nm, more than the {max:.6} nm \
                 the cell {lengths:?} takes (half its width across the sheared faces, at \
                 strains up to 1/2): use a larger mesh, a shorter cutoff or a smaller skin",
                rc + skin
            ),
        );
    }
    Ok(Box::new(Pairs::new(
        name,
        table,
        species.of.clone(),
        exclusions(species.of.len(), bonds, exclude),
        skin,
    )))
}

/// A pair type's table, read: its own parameters (if given), those per species and per
/// pair, and how they are used; what every pair type checks and builds its term from.
pub struct Parts<'a, P> {
    pub defaults: Option<P>,
    pub species: &'a BTreeMap<String, P>,
    pub between: &'a BTreeMap<String, P>,
    pub mixing: Mixing,
    pub exclude: Exclude,
    pub skin: Option<f64>,
}

impl<P: PairParams> Parts<'_, P> {
    /// Every parameter set in range; errors name `path.key`.
    pub fn check(&self, path: &str) -> Result<(), KeyError> {
        if let Some(p) = &self.defaults {
            p.check(path)?;
        }
        for (s, p) in self.species {
            p.check(&format!("{path}.species.{s}"))?;
        }
        for (k, p) in self.between {
            split_pair(path, k)?;
            p.check(&format!("{path}.between.\"{k}\""))?;
        }
        Ok(())
    }

    /// The term (see [`PairSpec::term`]).
    pub fn term(
        self,
        path: &str,
        name: &str,
        species: &SpeciesMap,
        bonds: &[[usize; 2]],
        lengths: Vec3,
    ) -> Result<Box<dyn Force>, KeyError> {
        let t = table(
            path,
            self.defaults,
            self.species,
            self.between,
            self.mixing,
            species,
        )?;
        make(
            path,
            name,
            t,
            species,
            bonds,
            self.exclude,
            self.skin,
            lengths,
        )
    }
}

/// `pair_table! { /// doc  NamePairs => Potential { field, ... } }`, in the potential's
/// file: the table of its pair type (`[pairs.NAME]`): the potential's fields as the
/// table's own parameters (all or none), `species`, `between`, `mixing`, `exclude`, `skin`.
macro_rules! pair_table {
    ($(#[$doc:meta])* $table:ident => $pot:ident { $($field:ident),+ $(,)? }) => {
        $(#[$doc])*
        #[derive(Clone, Debug, PartialEq)]
        #[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
        #[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
        pub struct $table {
            $(
                /// For every pair of species without parameters of its own.
                #[cfg_attr(feature = "serde", serde(default))]
                pub $field: Option<f64>,
            )+
            /// Per species, combined by `mixing`.
            #[cfg_attr(feature = "serde", serde(default))]
            pub species: std::collections::BTreeMap<String, $pot>,
            /// Per pair of species ("A:B").
            #[cfg_attr(feature = "serde", serde(default))]
            pub between: std::collections::BTreeMap<String, $pot>,
            #[cfg_attr(feature = "serde", serde(default))]
            pub mixing: $crate::forces::pairs::Mixing,
            #[cfg_attr(feature = "serde", serde(default))]
            pub exclude: $crate::forces::pairs::Exclude,
            /// The Verlet skin [nm] (default a quarter of the largest cutoff).
            #[cfg_attr(feature = "serde", serde(default))]
            pub skin: Option<f64>,
        }

        impl $table {
            /// The table read: its own parameters if it gives them (all or none).
            fn parts(
                &self,
                path: &str,
            ) -> Result<$crate::forces::pairs::Parts<'_, $pot>, $crate::error::KeyError> {
                let given = [$(self.$field.is_some()),+];
                let names = [$(stringify!($field)),+];
                let defaults = if given.iter().all(|g| !g) {
                    None
                } else if let Some(k) = given.iter().position(|g| !g) {
                    return Err($crate::error::KeyError::new(
                        format!("{path}.{}", names[k]),
                        format!(
                            "missing: the table's own parameters ({}) go together; give it too",
                            names.join(", ")
                        ),
                    ));
                } else {
                    Some($pot { $($field: self.$field.unwrap_or_default()),+ })
                };
                Ok($crate::forces::pairs::Parts {
                    defaults,
                    species: &self.species,
                    between: &self.between,
                    mixing: self.mixing,
                    exclude: self.exclude,
                    skin: self.skin,
                })
            }
        }

        impl $crate::forces::pairs::PairSpec for $table {
            fn check(&self, path: &str) -> Result<(), $crate::error::KeyError> {
                self.parts(path)?.check(path)
            }
            fn term(
                &self,
                path: &str,
                name: &str,
                species: &$crate::forces::pairs::SpeciesMap,
                bonds: &[[usize; 2]],
                lengths: $crate::geom::Vec3,
            ) -> Result<Box<dyn $crate::forces::Force>, $crate::error::KeyError> {
                self.parts(path)?.term(path, name, species, bonds, lengths)
            }
        }
    };
}

pub(crate) use pair_table;

/// The bonded pairs of every term (its tuples of two members) at the start.
pub(crate) fn bonded_pairs(
    terms: &[Box<dyn Force>],
    positions: &[Vec3],
    cell: &Cell,
) -> Result<Vec<[usize; 2]>, KeyError> {
    let mut out = Vec::new();
    for t in terms.iter().filter(|t| t.bonded()) {
        t.for_each_tuple(positions, cell, &mut |m, _, _| {
            if m.len() == 2 {
                out.push([m[0], m[1]]);
            }
        })
        .map_err(|e| KeyError {
            path: "particles".into(),
            message: e.to_string(),
        })?;
    }
    Ok(out)
}
