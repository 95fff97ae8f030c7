//! The system as front ends describe it: mesh and kernel, fluid, integrator (regime, scheme,
//! dt), seed, shear protocol, guards, named bond and angle types, particle groups made by
//! builders, external forces. One [`Model`] serves every front end (the CLI reads it from
//! the tables of a TOML case with the `serde` feature, a script builds it in code); it is
//! validated once, here, by [`Model::build`], which names the key path of anything out of
//! range and makes the [`System`] a [`crate::Simulation`] is bound from.
//!
//! Choices are typed: [`Group`] (builders), [`BondType`], [`AngleType`], [`ShearSpec`] are
//! registries made by one macro, whose entries each name a variant's type; that type's keys
//! are the only ones the variant takes (the "not used by this builder" errors come from the
//! types) and its trait gives the variant's behaviour. Adding a builder, a bond or angle
//! type or a protocol is one type with its trait impl and one registry line.

mod groups;
#[cfg(feature = "serde")]
mod read;
mod types;

#[cfg(feature = "serde")]
pub use read::{schema_error, table_keys};

pub use crate::forces::pairs::tables::*;
pub use crate::forces::pairs::{Exclude, Mixing, PairSpec, PairType, SpeciesMap};
#[cfg(feature = "serde")]
pub use crate::tagged::fields_of;
pub use crate::tagged::{clean, split_path};
pub use groups::{Explicit, Gel, Group, GroupBuilder, RandomDimers, Structure, Vesicle};
pub use types::{
    AngleSpec, AngleType, BondSpec, BondType, CosineAngleSpec, NoShear, OscillatorySegment,
    OscillatoryShear, RestSegment, ScheduleShear, SegmentSpecification, SegmentType, ShearSpec,
    ShearSpecification, SteadySegment, SteadyShear, StepSegment,
};

use crate::error::KeyError;
pub(crate) use crate::error::{err, positive};
use crate::forces::{ConstantForce, Force};
use crate::geom::Cell;
use crate::hydro::{FluidParams, Regime};
use crate::integrate::{Drift, SchemeKind};
use crate::kernel::KernelKind;
use crate::mesh::Grid;
use crate::noise::Streams;
use crate::sim::MemoryEstimate;
use crate::system::{Guards, SimulationParams};
use crate::system::{Particles, System};
use crate::units;
use groups::BuildContext;
use std::collections::BTreeMap;

#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

/// Most particles a system may have (memory: about 0.5 kB each with stencils and buffers).
pub const MAX_PARTICLES: u64 = 10_000_000;
/// Most nodes per mesh axis.
pub const MAX_CELLS_PER_AXIS: i64 = 2048;
/// Most mesh nodes in all (about 10 GiB of fields).
pub const MAX_NODES: usize = 512 * 512 * 512;

/// A description that cannot be built, with the key path it concerns: the core's one
/// key-path error ([`KeyError`]).
pub type ModelError = KeyError;

/// A quantity derived from the input at `path` (its value `value`) finite and in the normal
/// range (not inf, 0 or subnormal), or an error naming the input, the quantity and the fix.
pub(crate) fn derived(path: &str, value: f64, what: &str, q: f64) -> Result<(), ModelError> {
    let Some(how) = crate::error::abnormal(q) else {
        return Ok(());
    };
    err(
        path,
        format!(
            "{} is not allowed: {what} {how} ({q:e}); give a value whose square and \
             products with the other parameters stay within double precision",
            crate::error::show(value)
        ),
    )
}

/// `[mesh]`.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct MeshSpec {
    /// Nodes per axis.
    pub cells: [i64; 3],
    /// dx [nm].
    pub spacing: f64,
    #[cfg_attr(feature = "serde", serde(default))]
    pub kernel: KernelKind,
}

/// What a non-zero total external force means (`fluid.net_force`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum NetForce {
    /// Refused: a periodic cell carries no net force.
    #[default]
    Error,
    /// Accepted with the uniform back-flow of the periodic solution (Hasimoto).
    Backflow,
    /// Regime I: the net force accelerates the mean flow.
    Accelerate,
}

/// `[fluid]`.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct FluidSpec {
    /// mu [amu nm^-1 ns^-1] (water by default).
    #[cfg_attr(feature = "serde", serde(default = "water_viscosity"))]
    pub viscosity: f64,
    /// rho [amu nm^-3] (water by default).
    #[cfg_attr(feature = "serde", serde(default = "water_density"))]
    pub density: f64,
    /// T [K] (300 by default).
    #[cfg_attr(feature = "serde", serde(default = "room_temperature"))]
    pub temperature: f64,
    /// Thermal fluctuations on (default).
    #[cfg_attr(feature = "serde", serde(default = "yes"))]
    pub fluctuations: bool,
    #[cfg_attr(feature = "serde", serde(default))]
    pub net_force: NetForce,
}

#[cfg_attr(not(feature = "serde"), allow(dead_code))]
fn water_viscosity() -> f64 {
    units::WATER_VISCOSITY
}
#[cfg_attr(not(feature = "serde"), allow(dead_code))]
fn water_density() -> f64 {
    units::WATER_DENSITY
}
#[cfg_attr(not(feature = "serde"), allow(dead_code))]
fn room_temperature() -> f64 {
    300.0
}
#[cfg_attr(not(feature = "serde"), allow(dead_code))]
fn yes() -> bool {
    true
}

impl Default for FluidSpec {
    fn default() -> Self {
        FluidSpec {
            viscosity: units::WATER_VISCOSITY,
            density: units::WATER_DENSITY,
            temperature: 300.0,
            fluctuations: true,
            net_force: NetForce::Error,
        }
    }
}

/// How the fluid is treated (`integrator.regime`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum RegimeName {
    /// Regime II, quasi-steady Stokes (paper sec. 7).
    #[default]
    QuasiSteady,
    /// Regime I, time-dependent fluctuating Stokes (paper secs. 5-6).
    TimeDependent,
}

/// The versions of the description (the case file's `version`, the Python `Model`'s): a
/// version keeps its meaning forever, a change of meaning is a new version.
/// - 1: the paper's choices; Euler-Maruyama without the thermal drift unless a case asks.
/// - 2: the thermal drift (`drift = "rfd"`) by default wherever the regime and the scheme
///   take it (every scheme of Regime II; Regime I has none).
pub const VERSIONS: &[i64] = &[1, 2];

/// The newest version: what a new case, `selm run --print-default` and the Python `Model`
/// are.
pub const LATEST_VERSION: i64 = 2;

/// The error of a `version` this build does not read (`shown` as the input gave it): the
/// one wording of every front end.
pub fn version_error(shown: impl std::fmt::Display) -> ModelError {
    KeyError::new(
        "version",
        format!(
            "{shown} is not supported: this selm reads versions 1 and {LATEST_VERSION}; set \
             version = {LATEST_VERSION} for a new case (1: the paper's defaults, as old files \
             have)"
        ),
    )
}

/// The integrator: regime, scheme and time step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IntegratorSpec {
    pub regime: RegimeName,
    pub scheme: SchemeKind,
    /// The thermal drift; `None`: the scheme's default ([`SchemeKind::default_drift`]).
    pub drift: Option<Drift>,
    /// dt [ns].
    pub dt: f64,
}

impl IntegratorSpec {
    /// The drift a description of `version` gets where it names none: in version 1 the
    /// scheme's own default ([`SchemeKind::default_drift`]: none for Euler-Maruyama, the
    /// paper's scheme); from version 2 the random finite difference wherever the regime and
    /// the scheme take it.
    pub fn default_drift(version: i64, regime: RegimeName, scheme: SchemeKind) -> Drift {
        let takes_rfd = regime == RegimeName::QuasiSteady
            && scheme.refused_drift().map(|(d, _)| d) != Some(Drift::Rfd);
        if version >= 2 && takes_rfd {
            Drift::Rfd
        } else {
            scheme.default_drift()
        }
    }

    /// This spec as a description of `version` means it: the drift made explicit,
    /// `version`'s default where it names none.
    pub fn of_version(self, version: i64) -> Self {
        IntegratorSpec {
            drift: Some(self.drift.unwrap_or(Self::default_drift(
                version,
                self.regime,
                self.scheme,
            ))),
            ..self
        }
    }
}

/// `[guards]`: thresholds of the per-step checks; a missing one takes its default
/// ([`Guards::for_kernel`]).
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct GuardsSpec {
    pub step_warn: Option<f64>,
    pub step_stop: Option<f64>,
    pub fene_warn: Option<f64>,
    pub energy_jump_warn: Option<f64>,
}

/// `[[external_force]]`: a constant force on every particle of some groups, or of a list.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct ExternalForce {
    /// Group indices (into `particles`); all particles when neither this nor `particles`.
    pub groups: Option<Vec<i64>>,
    /// Particle indices (global, in the order the groups are listed).
    pub particles: Option<Vec<i64>>,
    /// Force on each particle [amu nm ns^-2].
    pub force: [f64; 3],
}

/// The whole description.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    /// Seed of every random stream (the builders' and the noise's).
    pub seed: u64,
    pub mesh: MeshSpec,
    pub fluid: FluidSpec,
    pub integrator: IntegratorSpec,
    pub bonds: BTreeMap<String, BondType>,
    pub angles: BTreeMap<String, AngleType>,
    /// Non-bonded pair types, by name.
    pub pairs: BTreeMap<String, PairType>,
    pub particles: Vec<Group>,
    pub external_force: Vec<ExternalForce>,
    pub shear: Option<ShearSpec>,
    pub guards: GuardsSpec,
}

/// How much memory a build may plan for, and where the figure comes from (a front end
/// reads it off the machine: cgroup limit, available memory, address-space limit).
#[derive(Clone, Debug, PartialEq)]
pub struct Budget {
    pub bytes: u64,
    /// What sets it ("the cgroup's memory.max", "RLIMIT_AS", "MemAvailable").
    pub source: String,
}

/// A built description: the system, and remarks for the user (slow mesh sizes, a face that
/// moves more than a cell per step, ...).
pub struct Built {
    pub system: System,
    pub warnings: Vec<String>,
}

/// The largest prime factor of n (1 for n <= 1).
pub fn largest_prime_factor(mut n: usize) -> usize {
    let mut largest = 1;
    let mut p = 2;
    while p * p <= n {
        while n.is_multiple_of(p) {
            largest = p;
            n /= p;
        }
        p += 1;
    }
    if n > 1 {
        largest = largest.max(n);
    }
    largest
}

impl Model {
    /// Validates the description and builds the system: the mesh, the parameters (checked
    /// by [`SimulationParams::validate`], the one place of the physical ranges), the named
    /// types, each group by its builder, the force terms (pair and triple types in name
    /// order, then the builders' own terms, then the external forces) and the net force.
    pub fn build(&self) -> Result<Built, ModelError> {
        self.build_within(None, 1, 0)
    }

    /// The memory a run of this description on `threads` threads needs (see
    /// [`MemoryEstimate`]), from the mesh, the regime and the particles the builders will
    /// make.
    pub fn memory_estimate(&self, threads: usize) -> Result<MemoryEstimate, ModelError> {
        let grid = self.grid(&mut Vec::new())?;
        let regime = match self.integrator.regime {
            RegimeName::QuasiSteady => Regime::QuasiSteady,
            RegimeName::TimeDependent => Regime::TimeDependent { keep_mean: false },
        };
        let particles = self.planned_particles()?;
        let estimate = MemoryEstimate::of(grid, regime, particles, threads);
        let scheme = self.integrator.scheme;
        let drift = self.integrator.drift.unwrap_or(scheme.default_drift());
        Ok(if drift == Drift::Rfd || scheme.second_coupling() {
            estimate.with_drift(grid, particles)
        } else {
            estimate
        })
    }

    /// The particles the groups will make (checked against the limit).
    pub fn planned_particles(&self) -> Result<u64, ModelError> {
        let mut planned: u64 = 0;
        for (g, grp) in self.particles.iter().enumerate() {
            planned = planned.saturating_add(grp.spec().planned(&format!("particles[{g}]"))?);
        }
        if planned > MAX_PARTICLES {
            return err(
                "particles",
                format!(
                    "{planned} particles in all: more than the {MAX_PARTICLES} a case may have"
                ),
            );
        }
        Ok(planned)
    }

    /// [`Model::build`], refused before anything large is allocated when the run would need
    /// more memory than `budget` (for `threads` threads, and `outputs` bytes the front end's
    /// outputs hold on the steps they write).
    pub fn build_within(
        &self,
        budget: Option<&Budget>,
        threads: usize,
        outputs: u64,
    ) -> Result<Built, ModelError> {
        let mut warnings = Vec::new();
        let grid = self.grid(&mut warnings)?;
        let params = self.params(grid, &mut warnings)?;
        if let Some(b) = budget {
            let need = self.memory_estimate(threads)?.with_outputs(outputs);
            if need.total() > b.bytes {
                let path = if need.mesh + need.fluid_state >= need.particles {
                    "mesh.cells"
                } else {
                    "particles"
                };
                return err(
                    path,
                    format!(
                        "the run needs about {}, more than the {} this process may use ({}); \
                         use a coarser mesh or fewer particles, or run where more memory is \
                         available",
                        need.describe(),
                        crate::error::bytes(b.bytes),
                        b.source
                    ),
                );
            }
        }
        for (name, b) in &self.bonds {
            b.spec().check(&format!("bonds.{name}"))?;
            if let Some(r0) = b.spec().max_extension() {
                let half = grid.lengths().iter().cloned().fold(f64::INFINITY, f64::min) / 2.0;
                if r0 > half {
                    warnings.push(format!(
                        "bonds.{name}.max_extension = {r0} exceeds half the shortest cell length \
                         ({half}); a bond stretched past {half} nm would be cut by the minimum image"
                    ));
                }
            }
        }
        for (name, a) in &self.angles {
            a.spec().check(&format!("angles.{name}"))?;
        }
        for (name, p) in &self.pairs {
            let path = format!("pairs.{name}");
            if self.bonds.contains_key(name) || self.angles.contains_key(name) {
                return err(
                    path,
                    format!(
                        "\"{name}\" is also a bond or angle type; give the pair type a name of \
                         its own (stress columns and events are named by it)"
                    ),
                );
            }
            p.spec().check(&path)?;
        }
        if self.particles.is_empty() {
            return err(
                "particles",
                "no particle groups; add a [[particles]] table (see docs/case-file.md)",
            );
        }
        // what the builders would make, checked before any of them runs
        self.planned_particles()?;
        let mut ctx = BuildContext::new(self, grid, params.fluid.kt());
        for (g, grp) in self.particles.iter().enumerate() {
            let start = ctx.particles.len();
            grp.spec().build(&mut ctx, g, &format!("particles[{g}]"))?;
            let species = grp.spec().species().unwrap_or(grp.name()).to_string();
            let made = ctx.particles.len() - start;
            match grp.spec().particle_species() {
                Some(list) => {
                    for name in list {
                        let k = ctx.particles.kind_of(name);
                        ctx.particles.kind.push(k);
                    }
                }
                None => {
                    let k = ctx.particles.kind_of(&species);
                    ctx.particles.kind.extend(std::iter::repeat_n(k, made));
                }
            }
            ctx.particles.groups.push(crate::system::Group {
                builder: grp.name(),
                range: start..ctx.particles.len(),
                species,
            });
        }
        let (mut particles, mut terms) = ctx.finish();
        terms.extend(self.external_terms(&mut particles)?);
        if !self.pairs.is_empty() {
            // the non-bonded terms last (older descriptions keep their order), in name order
            let species = SpeciesMap {
                names: particles.kinds.clone(),
                of: particles.kind.clone(),
            };
            let bonds = crate::forces::pairs::bonded_pairs(
                &terms,
                &particles.positions,
                &Self::rest_cell(grid),
            )?;
            for (name, p) in &self.pairs {
                let path = format!("pairs.{name}");
                terms.push(
                    p.spec()
                        .term(&path, name, &species, &bonds, grid.lengths())?,
                );
            }
        }
        let system = System {
            params,
            particles,
            terms,
        };
        system.validate()?;
        Ok(Built { system, warnings })
    }

    fn grid(&self, warnings: &mut Vec<String>) -> Result<Grid, ModelError> {
        let width = self.mesh.kernel.width() as i64;
        let mut n = [0usize; 3];
        for (a, &c) in self.mesh.cells.iter().enumerate() {
            if c < width {
                return err(
                    format!("mesh.cells[{a}]"),
                    format!(
                        "{c} is too small: the {width}-point kernel \"{}\" spans {width} nodes, so \
                         the mesh needs at least {width} per axis (use {} or more)",
                        self.mesh.kernel.name(),
                        2 * width
                    ),
                );
            }
            if c > MAX_CELLS_PER_AXIS {
                return err(
                    format!("mesh.cells[{a}]"),
                    format!("{c} is larger than the supported {MAX_CELLS_PER_AXIS} per axis"),
                );
            }
            n[a] = c as usize;
        }
        if n.iter().product::<usize>() > MAX_NODES {
            return err(
                "mesh.cells",
                format!(
                    "{n:?} has more than 512^3 nodes (about 10 GiB of fields); use a coarser mesh"
                ),
            );
        }
        positive(
            "mesh.spacing",
            self.mesh.spacing,
            "give the mesh spacing dx [nm]",
        )?;
        for (a, &na) in n.iter().enumerate() {
            let lp = largest_prime_factor(na);
            if lp > 7 {
                let better = (na..).find(|&m| largest_prime_factor(m) <= 7).unwrap_or(na);
                let lower = (1..=na)
                    .rev()
                    .find(|&m| largest_prime_factor(m) <= 7)
                    .unwrap_or(na);
                warnings.push(format!(
                    "mesh.cells[{a}] = {na} has the prime factor {lp}: its FFTs are several times \
                     slower than for sizes made of 2, 3, 5 and 7; {lower} or {better} would be fast"
                ));
            }
        }
        Ok(Grid::new(n, self.mesh.spacing))
    }

    fn params(
        &self,
        grid: Grid,
        warnings: &mut Vec<String>,
    ) -> Result<SimulationParams, ModelError> {
        let f = &self.fluid;
        let time_dependent = self.integrator.regime == RegimeName::TimeDependent;
        let regime =
            match (f.net_force, time_dependent) {
                (NetForce::Accelerate, false) => return err(
                    "fluid.net_force",
                    "\"accelerate\" needs integrator.regime = \"time_dependent\" (Regime II has \
                     no fluid momentum to accelerate); use \"backflow\"",
                ),
                (net, true) => Regime::TimeDependent {
                    keep_mean: net == NetForce::Accelerate,
                },
                (_, false) => Regime::QuasiSteady,
            };
        let shear = match &self.shear {
            None => crate::shear::ShearProtocol::None,
            Some(s) => s.spec().protocol()?,
        };
        let mut guards = Guards::for_kernel(self.mesh.kernel);
        let g = &self.guards;
        guards.step_warn = g.step_warn.unwrap_or(guards.step_warn);
        guards.step_stop = g.step_stop.unwrap_or(guards.step_stop);
        guards.fene_warn = g.fene_warn.unwrap_or(guards.fene_warn);
        guards.energy_jump_warn = g.energy_jump_warn.unwrap_or(guards.energy_jump_warn);
        let params = SimulationParams {
            grid,
            kernel: self.mesh.kernel,
            fluid: FluidParams {
                viscosity: f.viscosity,
                density: f.density,
                temperature: f.temperature,
                fluctuations: f.fluctuations,
            },
            regime,
            scheme: self.integrator.scheme,
            drift: self
                .integrator
                .drift
                .unwrap_or(self.integrator.scheme.default_drift()),
            dt: self.integrator.dt,
            seed: self.seed,
            shear,
            guards,
        };
        params.validate()?;
        let cells = params.face_cells_per_step();
        if cells > 1.0 {
            warnings.push(format!(
                "at the largest shear rate the sheared face moves {cells:.3} mesh cells per step \
                 (rate x L3 x dt / dx > 1): particles on either side of it pass each other by more \
                 than a cell per step; dt <= {:.4e} keeps it under one cell",
                params.dt / cells
            ));
        }
        Ok(params)
    }

    /// The constant forces, and the check that they add up to zero unless a net force is
    /// accepted.
    fn external_terms(&self, particles: &mut Particles) -> Result<Vec<Box<dyn Force>>, ModelError> {
        let m = particles.len();
        let groups = &particles.groups;
        let mut terms: Vec<Box<dyn Force>> = Vec::new();
        let mut net = [0.0; 3];
        for (e, ext) in self.external_force.iter().enumerate() {
            let p = format!("external_force[{e}]");
            if !ext.force.iter().all(|v| v.is_finite()) {
                return err(
                    format!("{p}.force"),
                    format!("{:?} is not finite", ext.force),
                );
            }
            let mut idx = Vec::new();
            match (&ext.groups, &ext.particles) {
                (Some(_), Some(_)) => {
                    return err(
                        format!("{p}.particles"),
                        "give either groups or particles, not both",
                    )
                }
                (None, None) => idx.extend(0..m),
                (None, Some(ps)) => {
                    for (k, &i) in ps.iter().enumerate() {
                        if i < 0 || i as usize >= m {
                            return err(
                                format!("{p}.particles[{k}]"),
                                format!(
                                    "particle {i} does not exist: there are {m} particles (0..{})",
                                    m.saturating_sub(1)
                                ),
                            );
                        }
                        idx.push(i as usize);
                    }
                }
                (Some(gs), None) => {
                    for (k, &g) in gs.iter().enumerate() {
                        if g < 0 || g as usize >= groups.len() {
                            return err(
                                format!("{p}.groups[{k}]"),
                                format!(
                                    "group {g} does not exist: there are {} particle groups (0..{})",
                                    groups.len(),
                                    groups.len() - 1
                                ),
                            );
                        }
                        idx.extend(groups[g as usize].range.clone());
                    }
                }
            }
            let term = ConstantForce {
                particles: idx,
                force: ext.force,
            };
            let nf = term.net_force();
            for k in 0..3 {
                net[k] += nf[k];
            }
            terms.push(Box::new(term));
        }
        let scale: f64 = self
            .external_force
            .iter()
            .map(|e| e.force.iter().map(|v| v.abs()).sum::<f64>())
            .sum::<f64>()
            * m as f64;
        let accepted = self.fluid.net_force != NetForce::Error;
        if !accepted
            && net
                .iter()
                .any(|v| v.abs() > 1e-12 * scale.max(f64::MIN_POSITIVE))
        {
            return err(
                "external_force",
                format!(
                    "the external forces add up to {net:?}, not zero: a periodic cell carries no \
                     net force. Balance them, or set fluid.net_force = \"backflow\" to accept the \
                     uniform back-flow of the periodic solution (Hasimoto)"
                ),
            );
        }
        Ok(terms)
    }

    /// The random streams of the builders.
    pub(crate) fn streams(&self) -> Streams {
        Streams::new(self.seed)
    }

    /// The unsheared cell of the mesh (the builders place structures in it).
    pub(crate) fn rest_cell(grid: Grid) -> Cell {
        Cell::new(grid.lengths(), 0.0)
    }
}
