//! The system description (OpenMM's `System` beside its `Context`): one validated value
//! holding the run's parameters (mesh and kernel, fluid, regime, scheme, dt, seed, shear,
//! guards), the particles with their species and groups, and the force terms. Front ends
//! build it (the CLI from a TOML case, a script through [`crate::model::Model`]); a
//! [`crate::Simulation`] is bound from it.

use crate::error::SimError;
use crate::forces::Force;
use crate::geom::{is_finite, Vec3};

mod guards;
mod params;

pub use guards::{GuardKind, Guards};
pub use params::SimulationParams;
use std::ops::Range;

/// What a particle is, by the builder that made it (outputs give each an element symbol
/// and a type number, so that visualisers colour them apart).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Species {
    /// A bead of a random dimer.
    Dimer,
    /// A particle listed by position.
    Explicit,
    /// A vertex of a triangulated vesicle.
    Vesicle,
    /// A point of a gel chain.
    Gel,
}

impl Species {
    pub const ALL: [Species; 4] = [
        Species::Dimer,
        Species::Explicit,
        Species::Vesicle,
        Species::Gel,
    ];
    /// The short label of the case format ("D", "P", "V", "G").
    pub fn label(self) -> &'static str {
        match self {
            Species::Dimer => "D",
            Species::Explicit => "P",
            Species::Vesicle => "V",
            Species::Gel => "G",
        }
    }
    /// 1-based type number (LAMMPS and OVITO style), in the order of [`Species::ALL`].
    pub fn type_id(self) -> u32 {
        self as u32 + 1
    }
    /// A chemical symbol standing for the species, so that readers which insist on
    /// elements (ASE) take the file: C, N, O and S, one per species.
    pub fn element(self) -> &'static str {
        match self {
            Species::Dimer => "C",
            Species::Explicit => "N",
            Species::Vesicle => "O",
            Species::Gel => "S",
        }
    }
}

/// One particle group: the builder that made it and its particles.
#[derive(Clone, Debug, PartialEq)]
pub struct Group {
    pub builder: &'static str,
    pub range: Range<usize>,
    /// The species of its particles (pair types select by it).
    pub species: String,
}

/// The particles of a system.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Particles {
    /// Initial positions [nm], as given (the unwrapped origin of the run).
    pub positions: Vec<Vec3>,
    pub species: Vec<Species>,
    pub groups: Vec<Group>,
    /// The species (by name, `kinds`) of each particle, for pair types: index into `kinds`.
    pub kind: Vec<u16>,
    /// The species' names, in the order they first appear.
    pub kinds: Vec<String>,
    /// Surface triangles (the vesicles' faces), for visualisation.
    pub triangles: Vec<[usize; 3]>,
}

impl Particles {
    /// The index of the species `name` in `kinds` (added if new).
    pub fn kind_of(&mut self, name: &str) -> u16 {
        match self.kinds.iter().position(|n| n == name) {
            Some(k) => k as u16,
            None => {
                self.kinds.push(name.to_string());
                (self.kinds.len() - 1) as u16
            }
        }
    }

    /// Particles at `positions`, all of one explicit group.
    pub fn explicit(positions: Vec<Vec3>) -> Self {
        let m = positions.len();
        Particles {
            positions,
            species: vec![Species::Explicit; m],
            groups: vec![Group {
                builder: "explicit",
                range: 0..m,
                species: "explicit".into(),
            }],
            kind: vec![0; m],
            kinds: vec!["explicit".into()],
            triangles: Vec::new(),
        }
    }
    pub fn len(&self) -> usize {
        self.positions.len()
    }
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }
}

/// A whole system: parameters, particles, force terms.
pub struct System {
    pub params: SimulationParams,
    pub particles: Particles,
    pub terms: Vec<Box<dyn Force>>,
}

impl System {
    /// A system of explicit particles.
    pub fn new(params: SimulationParams, positions: Vec<Vec3>, terms: Vec<Box<dyn Force>>) -> Self {
        System {
            params,
            particles: Particles::explicit(positions),
            terms,
        }
    }

    /// The parameters' ranges, finite positions, and particle metadata of the right sizes.
    pub fn validate(&self) -> Result<(), SimError> {
        self.params.validate()?;
        let p = &self.particles;
        for (i, x) in p.positions.iter().enumerate() {
            if !is_finite(*x) {
                return Err(SimError::NonFinite {
                    step: 0,
                    time: 0.0,
                    particle: i,
                    what: "initial position",
                    value: *x,
                });
            }
        }
        if let Some((i, x, why)) =
            crate::geom::far_position(&p.positions, self.params.grid.lengths())
        {
            return Err(SimError::param(
                &format!("particles: the initial position of particle {i}"),
                format!("{x:?}"),
                why,
            ));
        }
        if p.species.len() != p.positions.len() {
            return Err(SimError::param(
                "particles",
                p.species.len(),
                format!("one species per particle is needed ({} particles)", p.len()),
            ));
        }
        let m = p.len();
        if let Some(t) = p.triangles.iter().find(|t| t.iter().any(|&i| i >= m)) {
            return Err(SimError::param(
                "particles",
                format!("{t:?}"),
                format!("a triangle names a particle past the last ({m} particles)"),
            ));
        }
        Ok(())
    }
}
