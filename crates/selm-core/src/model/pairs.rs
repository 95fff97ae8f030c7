//! Non-bonded pair types (`[pairs.NAME]`, `type = "wca" | "lennard_jones" | "soft" |
//! "yukawa"`): the potential's parameters for every pair of species (the table's own keys),
//! per species combined by a mixing rule (`[pairs.NAME.species.S]`, `mixing =
//! "lorentz_berthelot" | "geometric"`), or per pair (`[pairs.NAME.between."A:B"]`, which
//! wins); the bonded neighbours left out (`exclude = "none" | "bonds" | "angles"`: 1-2, or
//! 1-2 and 1-3 along the bonds of every term); the Verlet skin. A species is a group's
//! `species` key (by default its builder's name). One term per pair type, after every other
//! term, in name order.

use super::tagged::tagged;
use super::{err, positive, ModelError};
use crate::forces::pairs::NeighbourList;
use crate::forces::pairs::{Exclusions, PairPotential, PairTable, Pairs};
use crate::forces::{Force, LennardJones, SoftRepulsion, Wca, Yukawa};
use crate::geom::{Cell, Vec3};
use crate::system::Particles;
use std::collections::BTreeMap;

#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

/// How per-species parameters combine for a pair of species.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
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
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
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
    pub fn new(particles: &Particles) -> Self {
        SpeciesMap {
            names: particles.kinds.clone(),
            of: particles.kind.clone(),
        }
    }

    fn index(&self, path: &str, name: &str) -> Result<usize, ModelError> {
        self.names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| ModelError {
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
    fn check(&self, path: &str) -> Result<(), ModelError>;
    /// The term named `name` over `particles` (species by `species`), bonded pairs `bonds`
    /// excluded as it says, in a cell of these `lengths`.
    fn term(
        &self,
        path: &str,
        name: &str,
        species: &SpeciesMap,
        bonds: &[[usize; 2]],
        lengths: Vec3,
    ) -> Result<Box<dyn Force>, ModelError>;
}

/// The parameters of one potential: their checks and their mixing.
pub trait PairParams: PairPotential + Sized + 'static {
    fn check(&self, path: &str) -> Result<(), ModelError>;
    /// The parameters of a pair of species from theirs.
    fn mix(a: &Self, b: &Self, rule: Mixing, path: &str) -> Result<Self, ModelError>;
}

fn arithmetic(a: f64, b: f64, rule: Mixing) -> f64 {
    match rule {
        Mixing::LorentzBerthelot => 0.5 * (a + b),
        Mixing::Geometric => (a * b).sqrt(),
    }
}

impl PairParams for Wca {
    fn check(&self, path: &str) -> Result<(), ModelError> {
        positive(
            &format!("{path}.epsilon"),
            self.epsilon,
            "give the energy eps [amu nm^2/ns^2]",
        )?;
        positive(
            &format!("{path}.sigma"),
            self.sigma,
            "give the diameter sigma [nm]",
        )
    }
    fn mix(a: &Self, b: &Self, rule: Mixing, _: &str) -> Result<Self, ModelError> {
        Ok(Wca {
            epsilon: (a.epsilon * b.epsilon).sqrt(),
            sigma: arithmetic(a.sigma, b.sigma, rule),
        })
    }
}

impl PairParams for LennardJones {
    fn check(&self, path: &str) -> Result<(), ModelError> {
        positive(
            &format!("{path}.epsilon"),
            self.epsilon,
            "give the energy eps [amu nm^2/ns^2]",
        )?;
        positive(&format!("{path}.sigma"), self.sigma, "give sigma [nm]")?;
        positive(
            &format!("{path}.cutoff"),
            self.cutoff,
            "give r_c [nm] (2.5 sigma is usual)",
        )
    }
    fn mix(a: &Self, b: &Self, rule: Mixing, _: &str) -> Result<Self, ModelError> {
        Ok(LennardJones {
            epsilon: (a.epsilon * b.epsilon).sqrt(),
            sigma: arithmetic(a.sigma, b.sigma, rule),
            cutoff: arithmetic(a.cutoff, b.cutoff, rule),
        })
    }
}

impl PairParams for SoftRepulsion {
    fn check(&self, path: &str) -> Result<(), ModelError> {
        positive(
            &format!("{path}.stiffness"),
            self.stiffness,
            "give K [amu/ns^2]",
        )?;
        positive(
            &format!("{path}.diameter"),
            self.diameter,
            "give the diameter d [nm]",
        )
    }
    fn mix(a: &Self, b: &Self, rule: Mixing, _: &str) -> Result<Self, ModelError> {
        Ok(SoftRepulsion {
            stiffness: (a.stiffness * b.stiffness).sqrt(),
            diameter: arithmetic(a.diameter, b.diameter, rule),
        })
    }
}

impl PairParams for Yukawa {
    fn check(&self, path: &str) -> Result<(), ModelError> {
        let a = self.strength;
        if !(a.is_finite() && a != 0.0) {
            return err(
                format!("{path}.strength"),
                format!(
                    "{a} is not allowed: give A = k_B T l_B Z_i Z_j [amu nm^3/ns^2], finite and \
                     not 0 (negative: attraction)"
                ),
            );
        }
        positive(
            &format!("{path}.debye_length"),
            self.debye_length,
            "give lambda_D [nm]",
        )?;
        positive(
            &format!("{path}.cutoff"),
            self.cutoff,
            "give r_c [nm] (a few lambda_D)",
        )
    }
    fn mix(_: &Self, _: &Self, _: Mixing, path: &str) -> Result<Self, ModelError> {
        // A_ij = k_B T l_B Z_i Z_j carries the signs of the charges, which A_ii = c Z_i^2 lost
        err(
            path,
            "yukawa strengths are not mixed (A_ii = k_B T l_B Z_i^2 has lost the sign of the \
             charge): give the unlike pair in between.\"A:B\"",
        )
    }
}

/// The key of an unordered species pair in `between`: "A:B".
fn split_pair<'k>(path: &str, key: &'k str) -> Result<(&'k str, &'k str), ModelError> {
    key.split_once(':').ok_or_else(|| ModelError {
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
) -> Result<PairTable<P>, ModelError> {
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
) -> Result<Box<dyn Force>, ModelError> {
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

macro_rules! pair_type {
    ($(#[$doc:meta])* $table:ident => $pot:ident { $($field:ident),+ }) => {
        $(#[$doc])*
        #[derive(Clone, Debug, PartialEq)]
        #[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
        #[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
        pub struct $table {
            $(
                /// For every pair of species without parameters of its own.
                #[cfg_attr(feature = "serde", serde(default))]
                pub $field: Option<f64>,
            )+
            /// Per species, combined by `mixing`.
            #[cfg_attr(feature = "serde", serde(default))]
            pub species: BTreeMap<String, $pot>,
            /// Per pair of species ("A:B").
            #[cfg_attr(feature = "serde", serde(default))]
            pub between: BTreeMap<String, $pot>,
            #[cfg_attr(feature = "serde", serde(default))]
            pub mixing: Mixing,
            #[cfg_attr(feature = "serde", serde(default))]
            pub exclude: Exclude,
            /// The Verlet skin [nm] (default a quarter of the largest cutoff).
            #[cfg_attr(feature = "serde", serde(default))]
            pub skin: Option<f64>,
        }

        impl $table {
            /// The table's own parameters, if it gives them (all or none).
            fn defaults(&self, path: &str) -> Result<Option<$pot>, ModelError> {
                let given = [$(self.$field.is_some()),+];
                if given.iter().all(|g| !g) {
                    return Ok(None);
                }
                let names = [$(stringify!($field)),+];
                if let Some(k) = given.iter().position(|g| !g) {
                    return err(
                        format!("{path}.{}", names[k]),
                        format!(
                            "missing: the table's own parameters ({}) go together; give it too",
                            names.join(", ")
                        ),
                    );
                }
                Ok(Some($pot { $($field: self.$field.unwrap_or_default()),+ }))
            }
        }

        impl PairSpec for $table {
            fn check(&self, path: &str) -> Result<(), ModelError> {
                if let Some(p) = self.defaults(path)? {
                    p.check(path)?;
                }
                for (s, p) in &self.species {
                    p.check(&format!("{path}.species.{s}"))?;
                }
                for (k, p) in &self.between {
                    split_pair(path, k)?;
                    p.check(&format!("{path}.between.\"{k}\""))?;
                }
                Ok(())
            }
            fn term(
                &self,
                path: &str,
                name: &str,
                species: &SpeciesMap,
                bonds: &[[usize; 2]],
                lengths: Vec3,
            ) -> Result<Box<dyn Force>, ModelError> {
                let t = table(
                    path,
                    self.defaults(path)?,
                    &self.species,
                    &self.between,
                    self.mixing,
                    species,
                )?;
                make(path, name, t, species, bonds, self.exclude, self.skin, lengths)
            }
        }
    };
}

pair_type! {
    /// `type = "wca"`: eps, sigma.
    WcaPairs => Wca { epsilon, sigma }
}
pair_type! {
    /// `type = "lennard_jones"`: eps, sigma, cutoff (cut and shifted).
    LennardJonesPairs => LennardJones { epsilon, sigma, cutoff }
}
pair_type! {
    /// `type = "soft"`: stiffness, diameter.
    SoftPairs => SoftRepulsion { stiffness, diameter }
}
pair_type! {
    /// `type = "yukawa"`: strength, debye_length, cutoff (cut and shifted; not mixed).
    YukawaPairs => Yukawa { strength, debye_length, cutoff }
}

tagged! {
    /// A non-bonded pair type (`[pairs.NAME]`, `type = ...`).
    pub enum PairType: PairSpec, tag "type", what "pair type" {
        /// Weeks-Chandler-Andersen (purely repulsive LJ).
        Wca = "wca" => WcaPairs,
        /// Lennard-Jones, cut and shifted.
        LennardJones = "lennard_jones" => LennardJonesPairs,
        /// A harmonic overlap penalty.
        Soft = "soft" => SoftPairs,
        /// Screened Coulomb (Debye-Hueckel), cut and shifted.
        Yukawa = "yukawa" => YukawaPairs,
    }
}

/// The bonded pairs of every term (its tuples of two members) at the start.
pub(crate) fn bonded_pairs(
    terms: &[Box<dyn Force>],
    positions: &[Vec3],
    cell: &Cell,
) -> Result<Vec<[usize; 2]>, ModelError> {
    let mut out = Vec::new();
    for t in terms.iter().filter(|t| t.bonded()) {
        t.for_each_tuple(positions, cell, &mut |m, _, _| {
            if m.len() == 2 {
                out.push([m[0], m[1]]);
            }
        })
        .map_err(|e| ModelError {
            path: "particles".into(),
            message: e.to_string(),
        })?;
    }
    Ok(out)
}
