//! Non-bonded pair interactions: a potential phi(r) per pair of species, cut off at r_c,
//! summed over the pairs closer than r_c by the nearest image in the sheared cell
//! (Lees-Edwards images at any frame strain), found by a cell list in the deforming frame
//! with a Verlet skin ([`neighbours`]). Bonded neighbours are excluded as the description
//! says. A pair term is a sum of internal pair forces, so its virial (eq. 8.6) and its
//! column in the stress outputs come by themselves. Each potential is one file behind
//! [`PairPotential`] and [`PairParams`], with its pair type's table, registered in one line
//! of `pair_types!` below: [`Wca`], [`LennardJones`] (cut and shifted), [`SoftRepulsion`]
//! (harmonic overlap), [`Yukawa`] (screened Coulomb, cut and shifted). The case's
//! `[pairs.NAME]` tables (the machinery of spec.rs) are read into [`PairType`].

pub mod neighbours;
mod spec;

pub use neighbours::{Exclusions, NeighbourList};
pub(crate) use spec::bonded_pairs;
pub use spec::{arithmetic, Exclude, Mixing, PairParams, PairSpec, Parts, SpeciesMap};

/// The registry of pair types: one line per potential (`Variant = "case name" in file =>
/// Table(Potential)`), its file holding the potential, its [`PairParams`] and its table
/// (`pair_table!`). Makes the modules, the re-exports ([`potentials`], [`tables`]) and
/// [`PairType`], the choice a case's `[pairs.NAME] type = ...` makes.
macro_rules! pair_types {
    ($($(#[$doc:meta])* $variant:ident = $name:literal in $file:ident => $table:ident($pot:ident)),+ $(,)?) => {
        $(mod $file;)+

        /// The pair potentials, one per pair type.
        pub mod potentials {
            $(pub use super::$file::$pot;)+
        }

        /// The tables of the pair types (`[pairs.NAME]`), one per potential.
        pub mod tables {
            $(pub use super::$file::$table;)+
        }

        pub use potentials::*;
        pub use tables::*;

        crate::tagged::tagged! {
            /// A non-bonded pair type (`[pairs.NAME]`, `type = ...`).
            pub enum PairType: PairSpec, tag "type", what "pair type" {
                $($(#[$doc])* $variant = $name => $table,)+
            }
        }

        /// Hands every registered potential to `visit`, in the registry's order.
        #[cfg(test)]
        pub(crate) fn visit_potentials(visit: &mut impl VisitPotential) {
            $(visit.visit::<$pot>($name);)+
        }
    };
}

pair_types! {
    /// Weeks-Chandler-Andersen (purely repulsive LJ).
    Wca = "wca" in wca => WcaPairs(Wca),
    /// Lennard-Jones, cut and shifted.
    LennardJones = "lennard_jones" in lennard_jones => LennardJonesPairs(LennardJones),
    /// A harmonic overlap penalty.
    Soft = "soft" in soft => SoftPairs(SoftRepulsion),
    /// Screened Coulomb (Debye-Hueckel), cut and shifted.
    Yukawa = "yukawa" in yukawa => YukawaPairs(Yukawa),
}

/// What the tests run on every registered potential.
#[cfg(test)]
pub(crate) trait VisitPotential {
    fn visit<P: PairParams>(&mut self, name: &'static str);
}

use super::{Force, ForceError, TupleVisitor};
use crate::geom::{dot, Cell, Vec3};
use neighbours::near_separation;
use rayon::prelude::*;
use std::sync::Mutex;

/// A pair potential phi(r), zero from its cutoff on.
pub trait PairPotential: Send + Sync + Clone {
    /// r_c [nm]: phi = 0 for r >= r_c.
    fn cutoff(&self) -> f64;
    /// phi and dphi/dr / r at r < r_c (r2 = r^2 > 0).
    fn eval(&self, r2: f64) -> (f64, f64);
}

/// The potential of each pair of species (`None`: they do not interact), symmetric.
#[derive(Clone, Debug)]
pub struct PairTable<P> {
    species: usize,
    entries: Vec<Option<P>>,
}

impl<P: PairPotential> PairTable<P> {
    /// A table of `species` species, no pair interacting yet.
    pub fn new(species: usize) -> Self {
        PairTable {
            species,
            entries: vec![None; species * species],
        }
    }

    pub fn set(&mut self, a: usize, b: usize, p: P) {
        self.entries[a * self.species + b] = Some(p.clone());
        self.entries[b * self.species + a] = Some(p);
    }

    #[inline]
    pub fn get(&self, a: usize, b: usize) -> Option<&P> {
        self.entries[a * self.species + b].as_ref()
    }

    /// The largest cutoff in the table (0 if nothing interacts).
    pub fn max_cutoff(&self) -> f64 {
        self.entries
            .iter()
            .flatten()
            .map(|p| p.cutoff())
            .fold(0.0, f64::max)
    }
}

/// What the list and the per-particle sums work in.
struct Work {
    list: NeighbourList,
    /// Per particle: its force and half its pair energies.
    each: Vec<(Vec3, f64)>,
}

/// A non-bonded pair term over all particles.
pub struct Pairs<P: PairPotential> {
    name: String,
    table: PairTable<P>,
    /// Species index of each particle.
    species: Vec<u16>,
    excluded: Exclusions,
    work: Mutex<Work>,
}

impl<P: PairPotential> Pairs<P> {
    /// The term named `name` over particles of the given species, with the bonded pairs in
    /// `excluded` left out, on a Verlet list of skin `skin` [nm].
    pub fn new(
        name: &str,
        table: PairTable<P>,
        species: Vec<u16>,
        excluded: Exclusions,
        skin: f64,
    ) -> Self {
        let list = NeighbourList::new(table.max_cutoff(), skin);
        Pairs {
            name: name.to_string(),
            table,
            species,
            excluded,
            work: Mutex::new(Work {
                list,
                each: Vec::new(),
            }),
        }
    }

    /// How many times the neighbour list was built.
    pub fn rebuilds(&self) -> u64 {
        self.work.lock().map(|w| w.list.rebuilds()).unwrap_or(0)
    }

    fn work(&self) -> std::sync::MutexGuard<'_, Work> {
        // a panic while holding it leaves a list that is rebuilt from scratch
        self.work.lock().unwrap_or_else(|p| {
            let mut w = p.into_inner();
            w.list.invalidate();
            w
        })
    }

    /// The pair (i, j) at separation r = x_j - x_i: (phi, dphi/dr / r) if within r_c.
    #[inline]
    fn pair(&self, i: usize, j: usize, r: Vec3) -> Option<(f64, f64)> {
        let p = self
            .table
            .get(self.species[i] as usize, self.species[j] as usize)?;
        let r2 = dot(r, r);
        let rc = p.cutoff();
        if r2 >= rc * rc || r2 == 0.0 {
            return None;
        }
        Some(p.eval(r2))
    }
}

impl<P: PairPotential> Force for Pairs<P> {
    fn name(&self) -> &str {
        &self.name
    }

    fn accumulate(
        &self,
        positions: &[Vec3],
        cell: &Cell,
        forces: &mut [Vec3],
    ) -> Result<f64, ForceError> {
        let mut w = self.work();
        let Work { list, each } = &mut *w;
        list.update(positions, cell, &self.excluded);
        each.resize(positions.len(), ([0.0; 3], 0.0));
        let list = &*list;
        each.par_iter_mut().enumerate().for_each(|(i, out)| {
            let mut f = [0.0; 3];
            let mut e = 0.0;
            for &j in list.of(i) {
                let j = j as usize;
                let r = near_separation(cell, positions[i], positions[j]);
                if let Some((phi, d)) = self.pair(i, j, r) {
                    // the force on i is -dphi/dr along (x_i - x_j) / r = +d r
                    for k in 0..3 {
                        f[k] += d * r[k];
                    }
                    e += 0.5 * phi;
                }
            }
            *out = (f, e);
        });
        let mut energy = 0.0;
        for (fi, (f, e)) in forces.iter_mut().zip(each.iter()) {
            for k in 0..3 {
                fi[k] += f[k];
            }
            energy += e;
        }
        Ok(energy)
    }

    fn for_each_tuple(
        &self,
        positions: &[Vec3],
        cell: &Cell,
        visit: TupleVisitor<'_>,
    ) -> Result<(), ForceError> {
        let mut w = self.work();
        w.list.update(positions, cell, &self.excluded);
        for i in 0..positions.len() {
            for &j in w.list.of(i) {
                let j = j as usize;
                if j < i {
                    continue;
                }
                let r = near_separation(cell, positions[i], positions[j]);
                if let Some((_, d)) = self.pair(i, j, r) {
                    let fi = [d * r[0], d * r[1], d * r[2]];
                    let fj = [-fi[0], -fi[1], -fi[2]];
                    let xj = [
                        positions[i][0] + r[0],
                        positions[i][1] + r[1],
                        positions[i][2] + r[2],
                    ];
                    visit(&[i, j], &[positions[i], xj], &[fi, fj]);
                }
            }
        }
        Ok(())
    }

    fn has_virial(&self) -> bool {
        true
    }

    fn active_tuples(&self) -> usize {
        0
    }

    /// Neighbours found by distance, not topology.
    fn bonded(&self) -> bool {
        false
    }
}

#[cfg(test)]
mod tests;
