//! Case files (TOML, `version = 1`, documented in `docs/case-file.md`): parsing with unknown
//! keys rejected, `--set key.path=value` overrides, validation with errors that name the key
//! path, the bad value and the fix, and the build of a `selm_core::Simulation`.

use selm_core::forces::{Bonds, ConstantForce, Fene, Force, Harmonic};
use selm_core::noise::Streams;
use selm_core::sim::MAX_FACE_CELLS_PER_STEP;
use selm_core::units;
use selm_core::{Cell, FluidParams, Grid, ShearProtocol, SimulationParams, Vec3};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The case-file format version this build reads.
pub const CASE_VERSION: i64 = 1;

/// An error in a case, with the key path it concerns.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{path}: {message}")]
pub struct CaseError {
    pub path: String,
    pub message: String,
}

fn err<T>(path: impl Into<String>, message: impl Into<String>) -> Result<T, CaseError> {
    Err(CaseError {
        path: path.into(),
        message: message.into(),
    })
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Format version; must be 1.
    pub version: i64,
    #[serde(default = "default_name")]
    pub name: String,
    #[serde(default = "default_seed")]
    pub seed: u64,
    pub mesh: MeshConfig,
    #[serde(default)]
    pub fluid: FluidConfig,
    pub integrator: IntegratorConfig,
    #[serde(default)]
    pub bonds: BTreeMap<String, BondConfig>,
    #[serde(default)]
    pub particles: Vec<ParticleGroup>,
    #[serde(default)]
    pub external_force: Vec<ExternalForceConfig>,
    #[serde(default)]
    pub shear: Option<ShearConfig>,
    #[serde(default)]
    pub output: OutputConfig,
}

/// The `[shear]` table: Lees-Edwards protocol of the frame.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShearConfig {
    /// "none", "steady" or "oscillatory".
    pub protocol: String,
    /// steady: shear rate gamma_dot [1/ns].
    pub rate: Option<f64>,
    /// oscillatory: strain amplitude gamma0.
    pub amplitude: Option<f64>,
    /// oscillatory: angular frequency w [rad/ns].
    pub omega: Option<f64>,
    /// Time at which the shear starts [ns] (default 0).
    #[serde(default)]
    pub start: f64,
    /// Flow direction; only "x1" is supported.
    #[serde(default = "x1")]
    pub flow: String,
    /// Gradient direction; only "x3" is supported.
    #[serde(default = "x3")]
    pub gradient: String,
}
fn x1() -> String {
    "x1".into()
}
fn x3() -> String {
    "x3".into()
}

fn default_name() -> String {
    "selm-case".into()
}
fn default_seed() -> u64 {
    1
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshConfig {
    pub cells: [i64; 3],
    pub spacing: f64,
    #[serde(default = "default_kernel")]
    pub kernel: String,
}
fn default_kernel() -> String {
    "peskin4".into()
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FluidConfig {
    #[serde(default = "water_mu")]
    pub viscosity: f64,
    #[serde(default = "water_rho")]
    pub density: f64,
    #[serde(default = "room_t")]
    pub temperature: f64,
    #[serde(default = "yes")]
    pub fluctuations: bool,
    /// What a non-zero total external force means: "error" (default) or "backflow".
    #[serde(default = "net_error")]
    pub net_force: String,
}
fn water_mu() -> f64 {
    units::WATER_VISCOSITY
}
fn water_rho() -> f64 {
    units::WATER_DENSITY
}
fn room_t() -> f64 {
    300.0
}
fn yes() -> bool {
    true
}
fn net_error() -> String {
    "error".into()
}
impl Default for FluidConfig {
    fn default() -> Self {
        FluidConfig {
            viscosity: water_mu(),
            density: water_rho(),
            temperature: room_t(),
            fluctuations: true,
            net_force: net_error(),
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegratorConfig {
    #[serde(rename = "type", default = "em")]
    pub kind: String,
    pub dt: f64,
    pub steps: i64,
}
fn em() -> String {
    "euler_maruyama".into()
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BondConfig {
    /// "fene" or "harmonic".
    #[serde(rename = "type")]
    pub kind: String,
    pub stiffness: f64,
    /// FENE only: maximum extension r0.
    pub max_extension: Option<f64>,
    /// Harmonic only: rest length (default 0).
    pub rest_length: Option<f64>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleGroup {
    /// "random_dimers" or "explicit".
    pub builder: String,
    /// random_dimers: number of dimers.
    pub count: Option<i64>,
    /// Name of a `[bonds.NAME]` entry used by this group's bonds.
    pub bond: Option<String>,
    /// explicit: positions [nm].
    pub positions: Option<Vec<[f64; 3]>>,
    /// explicit: bonded pairs, indices within this group.
    pub bonds: Option<Vec<[i64; 2]>>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExternalForceConfig {
    /// Group indices (into `particles`); all particles when neither this nor `particles`.
    pub groups: Option<Vec<i64>>,
    /// Particle indices (global, in the order the groups are listed).
    pub particles: Option<Vec<i64>>,
    /// Force on each particle [amu nm ns^-2].
    pub force: [f64; 3],
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputConfig {
    #[serde(default = "hundred")]
    pub thermo_every: i64,
    #[serde(default = "thousand")]
    pub trajectory_every: i64,
}
fn hundred() -> i64 {
    100
}
fn thousand() -> i64 {
    1000
}
impl Default for OutputConfig {
    fn default() -> Self {
        OutputConfig {
            thermo_every: 100,
            trajectory_every: 1000,
        }
    }
}

/// Parses TOML text, applies `key.path=value` overrides, and deserialises the case.
pub fn parse(text: &str, overrides: &[String]) -> Result<Case, CaseError> {
    let table: toml::Table = text.parse().map_err(|e: toml::de::Error| CaseError {
        path: "(case file)".into(),
        message: format!("not valid TOML: {}", e.to_string().trim()),
    })?;
    let mut de = toml::Value::Table(table);
    for o in overrides {
        apply_override(&mut de, o)?;
    }
    let case: Case = serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner().to_string();
        let inner = inner.trim();
        let message = if inner.starts_with("unknown field") {
            format!("{inner}; remove or rename the key (see docs/case-file.md)")
        } else if inner.starts_with("missing field") {
            format!("{inner}; add it (see docs/case-file.md)")
        } else {
            format!("{inner} (see docs/case-file.md)")
        };
        CaseError {
            path: if path == "." {
                "(top level)".into()
            } else {
                path
            },
            message,
        }
    })?;
    Ok(case)
}

/// `a.b[2].c=value` or `a.b.2.c=value`; the value is read as TOML, else as a string.
fn apply_override(root: &mut toml::Value, spec: &str) -> Result<(), CaseError> {
    let Some((key, raw)) = spec.split_once('=') else {
        return err(
            "--set",
            format!("'{spec}' is not key.path=value; write e.g. --set integrator.steps=500"),
        );
    };
    let value: toml::Value = format!("v = {raw}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(raw.to_string()));
    let parts: Vec<String> = key
        .replace('[', ".")
        .replace(']', "")
        .split('.')
        .filter(|s| !s.is_empty())
        .map(str::to_string)
        .collect();
    if parts.is_empty() {
        return err("--set", format!("'{spec}' names no key"));
    }
    let mut cur = root;
    for (i, p) in parts.iter().enumerate() {
        let last = i + 1 == parts.len();
        cur = match cur {
            toml::Value::Table(t) => {
                if last {
                    t.insert(p.clone(), value);
                    return Ok(());
                }
                t.entry(p.clone())
                    .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            }
            toml::Value::Array(a) => {
                let idx: usize = p.parse().map_err(|_| CaseError {
                    path: key.into(),
                    message: format!("'{p}' is not an array index"),
                })?;
                let len = a.len();
                let Some(slot) = a.get_mut(idx) else {
                    return err(key, format!("index {idx} is out of range (length {len})"));
                };
                if last {
                    *slot = value;
                    return Ok(());
                }
                slot
            }
            _ => return err(key, format!("'{p}' is inside a value that is not a table")),
        };
    }
    Ok(())
}

/// A validated case, ready to bind.
pub struct Built {
    pub params: SimulationParams,
    pub positions: Vec<Vec3>,
    pub terms: Vec<Box<dyn Force>>,
    pub steps: u64,
    pub thermo_every: u64,
    pub trajectory_every: u64,
    /// Species label per particle (for the trajectory).
    pub species: Vec<String>,
    /// Non-fatal remarks for the user.
    pub warnings: Vec<String>,
}

fn positive(path: &str, v: f64, fix: &str) -> Result<(), CaseError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        err(
            path,
            format!("{v} is not allowed: must be a finite number > 0; {fix}"),
        )
    }
}

enum BondKind {
    Fene(Fene),
    Harmonic(Harmonic),
}

fn bond_kind(name: &str, b: &BondConfig) -> Result<BondKind, CaseError> {
    let p = format!("bonds.{name}");
    positive(
        &format!("{p}.stiffness"),
        b.stiffness,
        "give the spring constant K [amu/ns^2]",
    )?;
    match b.kind.as_str() {
        "fene" => {
            if b.rest_length.is_some() {
                return err(
                    format!("{p}.rest_length"),
                    "a FENE bond has no rest length; remove the key (FENE takes max_extension)",
                );
            }
            let Some(r0) = b.max_extension else {
                return err(
                    format!("{p}.max_extension"),
                    "missing: a FENE bond needs its maximum extension r0 [nm]",
                );
            };
            positive(&format!("{p}.max_extension"), r0, "give r0 [nm]")?;
            Ok(BondKind::Fene(Fene {
                stiffness: b.stiffness,
                max_extension: r0,
            }))
        }
        "harmonic" => {
            if b.max_extension.is_some() {
                return err(
                    format!("{p}.max_extension"),
                    "a harmonic bond has no maximum extension; remove the key or use type = \"fene\"",
                );
            }
            let l = b.rest_length.unwrap_or(0.0);
            if !(l.is_finite() && l >= 0.0) {
                return err(
                    format!("{p}.rest_length"),
                    format!("{l} is not allowed: must be >= 0"),
                );
            }
            Ok(BondKind::Harmonic(Harmonic {
                stiffness: b.stiffness,
                rest_length: l,
            }))
        }
        other => err(
            format!("{p}.type"),
            format!("unknown bond type \"{other}\"; supported: \"fene\", \"harmonic\""),
        ),
    }
}

/// The shear protocol of the `[shear]` table, checked key by key.
fn shear_protocol(c: Option<&ShearConfig>, grid: Grid) -> Result<ShearProtocol, CaseError> {
    let Some(c) = c else {
        return Ok(ShearProtocol::None);
    };
    if c.flow != "x1" || c.gradient != "x3" {
        let (key, v) = if c.flow != "x1" {
            ("shear.flow", &c.flow)
        } else {
            ("shear.gradient", &c.gradient)
        };
        return err(
            key,
            format!(
                "\"{v}\" is not supported: flow is along x1 and the gradient along x3 \
                 (flow = \"x1\", gradient = \"x3\"); rotate the case's coordinates to match"
            ),
        );
    }
    let unused = |key: &str, present: bool, protocol: &str| -> Result<(), CaseError> {
        if present {
            err(
                format!("shear.{key}"),
                format!("is not used by protocol = \"{protocol}\"; remove it"),
            )
        } else {
            Ok(())
        }
    };
    let need = |key: &str, v: Option<f64>, protocol: &str| -> Result<f64, CaseError> {
        v.map_or_else(
            || {
                err(
                    format!("shear.{key}"),
                    format!("missing: protocol = \"{protocol}\" needs it"),
                )
            },
            Ok,
        )
    };
    let p = match c.protocol.as_str() {
        "none" => {
            unused("rate", c.rate.is_some(), "none")?;
            unused("amplitude", c.amplitude.is_some(), "none")?;
            unused("omega", c.omega.is_some(), "none")?;
            return Ok(ShearProtocol::None);
        }
        "steady" => {
            unused("amplitude", c.amplitude.is_some(), "steady")?;
            unused("omega", c.omega.is_some(), "steady")?;
            ShearProtocol::Steady {
                rate: need("rate", c.rate, "steady")?,
                start: c.start,
            }
        }
        "oscillatory" => {
            unused("rate", c.rate.is_some(), "oscillatory")?;
            ShearProtocol::Oscillatory {
                amplitude: need("amplitude", c.amplitude, "oscillatory")?,
                omega: need("omega", c.omega, "oscillatory")?,
                start: c.start,
            }
        }
        other => {
            return err(
                "shear.protocol",
                format!(
                    "\"{other}\" is not known; use \"none\", \"steady\" (rate) or \
                     \"oscillatory\" (amplitude, omega)"
                ),
            )
        }
    };
    if let Err((field, v, reason)) = p.validate() {
        let fix = match field {
            "shear.rate" => {
                "give gamma_dot [1/ns] > 0: the flow is +x1 at x3 > 0 (to shear the other \
                 way, mirror the case along x1); for no shear use protocol = \"none\""
            }
            "shear.amplitude" => "give the strain amplitude gamma0 > 0",
            "shear.omega" => "give the angular frequency w [rad/ns] > 0",
            _ => "the shear starts at that time (0: with the first step)",
        };
        return err(field, format!("{v} is not allowed: {reason}; {fix}"));
    }
    let [n1, _, n3] = grid.n;
    if n1 % n3 != 0 {
        return err(
            "mesh.cells",
            format!(
                "{:?}: under shear N1 must be a multiple of N3 (row m3 of a field moves by \
                 m3 N1/N3 cells at a remap, which must be whole); use mesh.cells[0] = {} or {}",
                grid.n,
                (n1 / n3).max(1) * n3,
                (n1 / n3 + 1) * n3
            ),
        );
    }
    Ok(p)
}

/// Validates the case and builds parameters, particles and force terms.
pub fn build(case: &Case) -> Result<Built, CaseError> {
    if case.version != CASE_VERSION {
        return err(
            "version",
            format!(
                "{} is not supported: this selm reads case version {CASE_VERSION}; set version = {CASE_VERSION}",
                case.version
            ),
        );
    }
    let mut warnings = Vec::new();
    // mesh
    let mut n = [0usize; 3];
    for (a, &c) in case.mesh.cells.iter().enumerate() {
        if c < 4 {
            return err(
                format!("mesh.cells[{a}]"),
                format!("{c} is too small: the 4-point kernel spans 4 nodes, so the mesh needs at least 4 per axis (use 8 or more)"),
            );
        }
        if c > 2048 {
            return err(
                format!("mesh.cells[{a}]"),
                format!("{c} is larger than the supported 2048 per axis"),
            );
        }
        n[a] = c as usize;
    }
    if n.iter().product::<usize>() > 512 * 512 * 512 {
        return err(
            "mesh.cells",
            format!("{n:?} has more than 512^3 nodes (about 10 GiB of fields); use a coarser mesh"),
        );
    }
    positive(
        "mesh.spacing",
        case.mesh.spacing,
        "give the mesh spacing dx [nm]",
    )?;
    if case.mesh.kernel != "peskin4" {
        return err(
            "mesh.kernel",
            format!(
                "unknown kernel \"{}\"; supported: \"peskin4\"",
                case.mesh.kernel
            ),
        );
    }
    let grid = Grid::new(n, case.mesh.spacing);
    // fluid
    let f = &case.fluid;
    positive(
        "fluid.viscosity",
        f.viscosity,
        "water is 6.0221e5 amu/(nm ns)",
    )?;
    positive("fluid.density", f.density, "water is 602.21 amu/nm^3")?;
    positive(
        "fluid.temperature",
        f.temperature,
        "give T [K]; to switch thermal noise off set fluid.fluctuations = false",
    )?;
    let backflow = match f.net_force.as_str() {
        "error" => false,
        "backflow" => true,
        other => {
            return err(
                "fluid.net_force",
                format!("\"{other}\" is not known; use \"error\" or \"backflow\""),
            )
        }
    };
    // integrator
    if case.integrator.kind != "euler_maruyama" {
        return err(
            "integrator.type",
            format!(
                "\"{}\" is not available; supported: \"euler_maruyama\" (quasi-steady Stokes, Regime II)",
                case.integrator.kind
            ),
        );
    }
    positive(
        "integrator.dt",
        case.integrator.dt,
        "give the time step [ns]",
    )?;
    if case.integrator.steps < 0 {
        return err(
            "integrator.steps",
            format!(
                "{} is negative; give the number of steps (>= 0)",
                case.integrator.steps
            ),
        );
    }
    for (key, v) in [
        ("output.thermo_every", case.output.thermo_every),
        ("output.trajectory_every", case.output.trajectory_every),
    ] {
        if v < 0 {
            return err(
                key,
                format!("{v} is negative; use 0 to switch the output off"),
            );
        }
    }
    let shear = shear_protocol(case.shear.as_ref(), grid)?;
    let params = SimulationParams {
        grid,
        fluid: FluidParams {
            viscosity: f.viscosity,
            density: f.density,
            temperature: f.temperature,
            fluctuations: f.fluctuations,
        },
        dt: case.integrator.dt,
        seed: case.seed,
        shear,
    };
    let cells = params.face_cells_per_step();
    if cells > MAX_FACE_CELLS_PER_STEP {
        return err(
            "integrator.dt",
            format!(
                "{}: at the largest shear rate the sheared face moves {cells:.3} mesh cells per step \
                 (rate x L3 x dt / dx), past the limit of {MAX_FACE_CELLS_PER_STEP} (the kernel's \
                 width); use dt <= {:.4e} or a smaller rate",
                case.integrator.dt,
                MAX_FACE_CELLS_PER_STEP * case.integrator.dt / cells
            ),
        );
    } else if cells > 1.0 {
        warnings.push(format!(
            "at the largest shear rate the sheared face moves {cells:.3} mesh cells per step \
             (rate x L3 x dt / dx > 1): particles on either side of it pass each other by more \
             than a cell per step; dt <= {:.4e} keeps it under one cell",
            case.integrator.dt / cells
        ));
    }
    let cell = Cell::new(grid.lengths(), 0.0);
    let kt = params.fluid.kt();
    // bond types
    let mut kinds = BTreeMap::new();
    for (name, b) in &case.bonds {
        let k = bond_kind(name, b)?;
        if let BondKind::Fene(fe) = &k {
            let half = grid.lengths().iter().cloned().fold(f64::INFINITY, f64::min) / 2.0;
            if fe.max_extension > half {
                warnings.push(format!(
                    "bonds.{name}.max_extension = {} exceeds half the shortest cell length ({half}); \
                     a bond stretched past {half} nm would be cut by the minimum image",
                    fe.max_extension
                ));
            }
        }
        kinds.insert(name.clone(), k);
    }
    // particles
    if case.particles.is_empty() {
        return err(
            "particles",
            "no particle groups; add a [[particles]] table (see docs/case-file.md)",
        );
    }
    let streams = Streams::new(case.seed);
    let mut positions: Vec<Vec3> = Vec::new();
    let mut species = Vec::new();
    let mut group_ranges = Vec::new();
    let mut pairs_by_bond: BTreeMap<String, Vec<[usize; 2]>> = BTreeMap::new();
    for (g, grp) in case.particles.iter().enumerate() {
        let p = format!("particles[{g}]");
        let start = positions.len();
        let bond_name = |grp: &ParticleGroup| -> Result<Option<String>, CaseError> {
            match &grp.bond {
                None => Ok(None),
                Some(b) if kinds.contains_key(b) => Ok(Some(b.clone())),
                Some(b) => err(
                    format!("{p}.bond"),
                    format!(
                        "\"{b}\" is not defined; add a [bonds.{b}] table or use one of {:?}",
                        kinds.keys().collect::<Vec<_>>()
                    ),
                ),
            }
        };
        match grp.builder.as_str() {
            "random_dimers" => {
                for (key, present) in [
                    ("positions", grp.positions.is_some()),
                    ("bonds", grp.bonds.is_some()),
                ] {
                    if present {
                        return err(
                            format!("{p}.{key}"),
                            "random_dimers builds its own positions and bonds; remove the key or use builder = \"explicit\"",
                        );
                    }
                }
                let count = grp.count.unwrap_or(0);
                if count < 1 {
                    return err(
                        format!("{p}.count"),
                        format!("{count} dimers: give count >= 1"),
                    );
                }
                let Some(bname) = bond_name(grp)? else {
                    return err(
                        format!("{p}.bond"),
                        "missing: random_dimers needs a bond type (a [bonds.NAME] entry)",
                    );
                };
                let (pos, pairs) = match &kinds[&bname] {
                    BondKind::Fene(fe) => selm_core::builders::random_dimers(
                        count as usize,
                        fe,
                        kt,
                        &cell,
                        &streams,
                        start,
                    ),
                    BondKind::Harmonic(h) => selm_core::builders::random_dimers(
                        count as usize,
                        h,
                        kt,
                        &cell,
                        &streams,
                        start,
                    ),
                };
                positions.extend(pos);
                pairs_by_bond.entry(bname).or_default().extend(pairs);
                species.extend(std::iter::repeat_n("D".to_string(), 2 * count as usize));
            }
            "explicit" => {
                if grp.count.is_some() {
                    return err(
                        format!("{p}.count"),
                        "explicit groups list positions; remove count",
                    );
                }
                let Some(pos) = &grp.positions else {
                    return err(
                        format!("{p}.positions"),
                        "missing: list the positions [[x, y, z], ...] in nm",
                    );
                };
                if pos.is_empty() {
                    return err(
                        format!("{p}.positions"),
                        "is empty; list at least one position",
                    );
                }
                for (i, x) in pos.iter().enumerate() {
                    if !x.iter().all(|v| v.is_finite()) {
                        return err(
                            format!("{p}.positions[{i}]"),
                            format!("{x:?} is not finite"),
                        );
                    }
                }
                let bname = bond_name(grp)?;
                if let Some(bl) = &grp.bonds {
                    let Some(bname) = bname.clone() else {
                        return err(
                            format!("{p}.bond"),
                            "missing: bonds are listed, so name their type (a [bonds.NAME] entry)",
                        );
                    };
                    for (k, &[i, j]) in bl.iter().enumerate() {
                        for v in [i, j] {
                            if v < 0 || v as usize >= pos.len() {
                                return err(
                                    format!("{p}.bonds[{k}]"),
                                    format!("index {v} is out of range: the group has {} positions (indices 0..{})", pos.len(), pos.len() - 1),
                                );
                            }
                        }
                        if i == j {
                            return err(
                                format!("{p}.bonds[{k}]"),
                                format!("[{i}, {j}] bonds a particle to itself"),
                            );
                        }
                        let (a, b) = (start + i as usize, start + j as usize);
                        if let BondKind::Fene(fe) = &kinds[&bname] {
                            let r = cell.separation(pos[i as usize], pos[j as usize]);
                            let len = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
                            if len >= fe.max_extension {
                                return err(
                                    format!("{p}.bonds[{k}]"),
                                    format!(
                                        "FENE bond [{i}, {j}] starts at length {len} >= max_extension {} (bonds.{bname}); \
                                         move the particles closer or raise max_extension",
                                        fe.max_extension
                                    ),
                                );
                            }
                        }
                        pairs_by_bond.entry(bname.clone()).or_default().push([a, b]);
                    }
                } else if bname.is_some() {
                    return err(format!("{p}.bonds"), "a bond type is named but no bonds are listed; add bonds = [[i, j], ...] or remove bond");
                }
                positions.extend(pos.iter().copied());
                species.extend(std::iter::repeat_n("P".to_string(), pos.len()));
            }
            other => {
                return err(
                    format!("{p}.builder"),
                    format!(
                        "unknown builder \"{other}\"; supported: \"random_dimers\", \"explicit\""
                    ),
                )
            }
        }
        group_ranges.push(start..positions.len());
    }
    let mut terms: Vec<Box<dyn Force>> = Vec::new();
    for (name, pairs) in pairs_by_bond {
        match &kinds[&name] {
            BondKind::Fene(fe) => terms.push(Box::new(Bonds::new(pairs, *fe))),
            BondKind::Harmonic(h) => terms.push(Box::new(Bonds::new(pairs, *h))),
        }
    }
    let mut net = [0.0; 3];
    for (e, ext) in case.external_force.iter().enumerate() {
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
            (None, None) => idx.extend(0..positions.len()),
            (None, Some(ps)) => {
                for (k, &i) in ps.iter().enumerate() {
                    if i < 0 || i as usize >= positions.len() {
                        return err(
                            format!("{p}.particles[{k}]"),
                            format!(
                                "particle {i} does not exist: there are {} particles (0..{})",
                                positions.len(),
                                positions.len().saturating_sub(1)
                            ),
                        );
                    }
                    idx.push(i as usize);
                }
            }
            (Some(gs), None) => {
                for (k, &g) in gs.iter().enumerate() {
                    if g < 0 || g as usize >= group_ranges.len() {
                        return err(
                            format!("{p}.groups[{k}]"),
                            format!(
                                "group {g} does not exist: there are {} particle groups (0..{})",
                                group_ranges.len(),
                                group_ranges.len() - 1
                            ),
                        );
                    }
                    idx.extend(group_ranges[g as usize].clone());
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
    let scale: f64 = case
        .external_force
        .iter()
        .map(|e| e.force.iter().map(|v| v.abs()).sum::<f64>())
        .sum::<f64>()
        * positions.len() as f64;
    if !backflow
        && net
            .iter()
            .any(|v| v.abs() > 1e-12 * scale.max(f64::MIN_POSITIVE))
    {
        return err(
            "external_force",
            format!(
                "the external forces add up to {net:?}, not zero: a periodic cell carries no net force. \
                 Balance them, or set fluid.net_force = \"backflow\" to accept the uniform back-flow \
                 of the periodic solution (Hasimoto)"
            ),
        );
    }
    // the core checks its own invariants too; map its message to the case
    params.validate().map_err(|e| CaseError {
        path: "(case)".into(),
        message: e.to_string(),
    })?;
    Ok(Built {
        params,
        positions,
        terms,
        steps: case.integrator.steps as u64,
        thermo_every: case.output.thermo_every as u64,
        trajectory_every: case.output.trajectory_every as u64,
        species,
        warnings,
    })
}
