//! Case files (TOML, `version = 1`, documented in `docs/case-file.md`): parsing with unknown
//! keys rejected, `--set key.path=value` overrides, validation with errors that name the key
//! path, the bad value and the fix, and the build of a `selm_core::Simulation`.

use selm_core::forces::{
    Bonds, ConstantForce, CosineAngle, Fene, Force, GaussianWell, Harmonic, TangentBending, Triples,
};
use selm_core::noise::Streams;
use selm_core::units;
use selm_core::{Cell, FluidParams, Grid, ShearProtocol, SimulationParams, Vec3};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Most particles a case may have (memory: about 0.5 kB each with stencils and buffers).
pub const MAX_PARTICLES: u64 = 10_000_000;
/// Most chains of one gel group.
pub const MAX_GEL_CHAINS: u64 = 20_000;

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
    /// Three-body types: tangent bending or cosine bond angle.
    #[serde(default)]
    pub angles: BTreeMap<String, AngleConfig>,
    #[serde(default)]
    pub particles: Vec<ParticleGroup>,
    #[serde(default)]
    pub external_force: Vec<ExternalForceConfig>,
    #[serde(default)]
    pub shear: Option<ShearConfig>,
    #[serde(default)]
    pub output: OutputConfig,
    #[serde(default)]
    pub analysis: Option<AnalysisConfig>,
    #[serde(default)]
    pub checkpoint: Option<CheckpointConfig>,
    #[serde(default)]
    pub guards: Option<GuardsConfig>,
    #[serde(default)]
    pub sweep: Option<SweepConfig>,
}

/// The `[sweep]` table, read by `selm sweep` (a plain `selm run` ignores it).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepConfig {
    /// "product" (every combination) or "zip" (the i-th values together).
    #[serde(default = "product")]
    pub mode: String,
    /// Key path -> list of values, e.g. "shear.rate" = [1e-4, 2e-4].
    pub parameters: BTreeMap<String, Vec<toml::Value>>,
    /// Replicas per point (default 1; --replicas overrides).
    pub replicas: Option<i64>,
    /// Overrides applied with --quick (a smaller version that still shows the trend).
    #[serde(default)]
    pub quick: BTreeMap<String, toml::Value>,
    /// The parameter on the plots' x axis (default: the first in sorted order).
    pub x: Option<String>,
}
fn product() -> String {
    "product".into()
}

/// The `[guards]` table: per-step checks (defaults in `selm_core::Guards`).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GuardsConfig {
    /// Warn when a particle moves more than this fraction of dx in a step (0.5).
    pub step_warn: Option<f64>,
    /// Stop when it moves more than this fraction of dx (4).
    pub step_stop: Option<f64>,
    /// Warn when a FENE bond exceeds this fraction of r0 (0.95).
    pub fene_warn: Option<f64>,
    /// Warn when the energy jumps by more than this many kT per particle in a step (10).
    pub energy_jump_warn: Option<f64>,
}

/// The `[checkpoint]` table.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckpointConfig {
    /// Steps between checkpoints (0: only at the end of the run).
    pub every: i64,
}

/// The `[analysis]` table: rheology from the stress series at the end of the run.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnalysisConfig {
    /// Samples before start + transient are left out [ns].
    #[serde(default)]
    pub transient: f64,
}

/// A three-body interaction type.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AngleConfig {
    /// "bending" (phi = K/2 |tau_ij - tau_jk|^2) or "cosine" (phi = -K cos(theta - theta0)).
    #[serde(rename = "type")]
    pub kind: String,
    /// K [amu nm^2 ns^-2].
    pub stiffness: f64,
    /// cosine only: theta0 [degrees].
    pub angle: Option<f64>,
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
    /// Harmonic: rest length (default 0); gaussian_well: r0 (required).
    pub rest_length: Option<f64>,
    /// gaussian_well only: width sigma [nm].
    pub width: Option<f64>,
    /// gaussian_well only: breaks once |r - r0| > break_at x width (default 3).
    pub break_at: Option<f64>,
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
    /// explicit: triples (i, j, k) with vertex j, indices within this group.
    pub triples: Option<Vec<[i64; 3]>>,
    /// Name of an `[angles.NAME]` entry: the triples' type (explicit), the bending of the
    /// vesicle or of the gel's chains.
    pub angle: Option<String>,
    /// vesicle: refinement level (default 2: 162 vertices).
    pub level: Option<i64>,
    /// vesicle: diameter [nm].
    pub diameter: Option<f64>,
    /// vesicle: centre [nm] (default the cell's centre).
    pub center: Option<[f64; 3]>,
    /// gel: number of chains.
    pub chains: Option<i64>,
    /// gel: points per chain (default 5).
    pub points: Option<i64>,
    /// gel: binding sites, indices within a chain (default [1, 3]).
    pub sites: Option<Vec<i64>>,
    /// gel: the `[bonds.NAME]` (gaussian_well) of the inter-chain links.
    pub link: Option<String>,
    /// gel: the `[angles.NAME]` (cosine) at each end of a link.
    pub link_angle: Option<String>,
    /// gel: smallest distance between points at the start [nm] (default half the bond
    /// rest length).
    pub min_distance: Option<f64>,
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
    /// stress.csv record interval in steps (0 = off).
    #[serde(default)]
    pub stress_every: i64,
    /// Steps between VTK snapshots of the mesh velocity (0 = off).
    #[serde(default)]
    pub velocity_every: i64,
    /// Regime I: steps between records of the velocity's shell spectrum (0 = off).
    #[serde(default)]
    pub spectrum_every: i64,
    /// Steps between VTK PolyData snapshots of particles, bonds and triangles (0 = off).
    #[serde(default)]
    pub snapshot_every: i64,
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
            stress_every: 0,
            velocity_every: 0,
            spectrum_every: 0,
            snapshot_every: 0,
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
    pub stress_every: u64,
    pub velocity_every: u64,
    pub spectrum_every: u64,
    pub snapshot_every: u64,
    /// Steps between checkpoints (0: only at the end).
    pub checkpoint_every: u64,
    pub guards: selm_core::Guards,
    pub regime: selm_core::Regime,
    /// `[analysis]`: the transient left out of the rheology [ns], if asked for.
    pub analysis_transient: Option<f64>,
    /// Species label per particle (for the trajectory).
    pub species: Vec<String>,
    /// Surface triangles (the vesicles' faces), global indices, for the VTK snapshots.
    pub triangles: Vec<[usize; 3]>,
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
    Gaussian(GaussianWell),
}

enum AngleKind {
    Bending(TangentBending),
    Cosine(CosineAngle),
}

fn angle_kind(name: &str, a: &AngleConfig) -> Result<AngleKind, CaseError> {
    let p = format!("angles.{name}");
    positive(
        &format!("{p}.stiffness"),
        a.stiffness,
        "give K [amu nm^2/ns^2] (an energy)",
    )?;
    match a.kind.as_str() {
        "bending" => {
            if a.angle.is_some() {
                return err(
                    format!("{p}.angle"),
                    "tangent bending has no preferred angle (it prefers a straight i-j-k); \
                     remove the key or use type = \"cosine\"",
                );
            }
            Ok(AngleKind::Bending(TangentBending {
                stiffness: a.stiffness,
            }))
        }
        "cosine" => {
            let Some(deg) = a.angle else {
                return err(
                    format!("{p}.angle"),
                    "missing: a cosine angle needs its preferred angle theta0 [degrees]",
                );
            };
            if !(deg.is_finite() && (0.0..=180.0).contains(&deg)) {
                return err(
                    format!("{p}.angle"),
                    format!("{deg} is not allowed: give theta0 in degrees, 0 to 180"),
                );
            }
            Ok(AngleKind::Cosine(CosineAngle {
                stiffness: a.stiffness,
                angle: deg.to_radians(),
            }))
        }
        other => err(
            format!("{p}.type"),
            format!("unknown angle type \"{other}\"; supported: \"bending\", \"cosine\""),
        ),
    }
}

fn bond_kind(name: &str, b: &BondConfig) -> Result<BondKind, CaseError> {
    let p = format!("bonds.{name}");
    positive(
        &format!("{p}.stiffness"),
        b.stiffness,
        "give the spring constant K [amu/ns^2]",
    )?;
    if b.kind != "gaussian_well" {
        for (key, present) in [
            ("width", b.width.is_some()),
            ("break_at", b.break_at.is_some()),
        ] {
            if present {
                return err(
                    format!("{p}.{key}"),
                    format!(
                        "only a gaussian_well bond has a {key}; remove the key or use type = \"gaussian_well\""
                    ),
                );
            }
        }
    }
    match b.kind.as_str() {
        "gaussian_well" => {
            if b.max_extension.is_some() {
                return err(
                    format!("{p}.max_extension"),
                    "a gaussian_well bond has no maximum extension (it breaks at break_at x width); remove the key",
                );
            }
            let Some(r0) = b.rest_length else {
                return err(
                    format!("{p}.rest_length"),
                    "missing: a gaussian_well bond needs its rest length r0 [nm]",
                );
            };
            positive(&format!("{p}.rest_length"), r0, "give r0 [nm]")?;
            let Some(w) = b.width else {
                return err(
                    format!("{p}.width"),
                    "missing: a gaussian_well bond needs its width sigma [nm] (the paper's gel: 5)",
                );
            };
            positive(&format!("{p}.width"), w, "give sigma [nm]")?;
            let at = b.break_at.unwrap_or(3.0);
            positive(&format!("{p}.break_at"), at, "give the breaking extension in widths (the paper: 3)")?;
            Ok(BondKind::Gaussian(GaussianWell {
                stiffness: b.stiffness,
                rest_length: r0,
                width: w,
                break_at: at,
            }))
        }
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
            format!("unknown bond type \"{other}\"; supported: \"fene\", \"harmonic\", \"gaussian_well\""),
        ),
    }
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
    // integrator
    let time_dependent = match case.integrator.kind.as_str() {
        "euler_maruyama" => false,
        "time_dependent" => true,
        other => {
            return err(
                "integrator.type",
                format!(
                    "\"{other}\" is not available; supported: \"euler_maruyama\" (quasi-steady \
                     Stokes, Regime II) and \"time_dependent\" (fluctuating Stokes with the fluid \
                     velocity as a state, Regime I)"
                ),
            )
        }
    };
    let (backflow, keep_mean) = match f.net_force.as_str() {
        "error" => (false, false),
        "backflow" => (true, false),
        "accelerate" if time_dependent => (true, true),
        "accelerate" => {
            return err(
                "fluid.net_force",
                "\"accelerate\" needs integrator.type = \"time_dependent\" (Regime II has no \
                 fluid momentum to accelerate); use \"backflow\"",
            )
        }
        other => {
            return err(
                "fluid.net_force",
                format!(
                    "\"{other}\" is not known; use \"error\", \"backflow\" or (Regime I) \"accelerate\""
                ),
            )
        }
    };
    if case.output.spectrum_every > 0 && !time_dependent {
        return err(
            "output.spectrum_every",
            "the velocity spectrum is a state of Regime I: set integrator.type = \"time_dependent\" \
             or remove the key",
        );
    }
    let regime = if time_dependent {
        selm_core::Regime::TimeDependent { keep_mean }
    } else {
        selm_core::Regime::QuasiSteady
    };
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
        ("output.stress_every", case.output.stress_every),
        ("output.velocity_every", case.output.velocity_every),
        ("output.spectrum_every", case.output.spectrum_every),
        ("output.snapshot_every", case.output.snapshot_every),
    ] {
        if v < 0 {
            return err(
                key,
                format!("{v} is negative; use 0 to switch the output off"),
            );
        }
    }
    let shear = shear_protocol(case.shear.as_ref(), grid)?;
    let mut params = SimulationParams {
        regime,
        shear,
        ..SimulationParams::new(
            grid,
            FluidParams {
                viscosity: f.viscosity,
                density: f.density,
                temperature: f.temperature,
                fluctuations: f.fluctuations,
            },
            case.integrator.dt,
            case.seed,
        )
    };
    let cells = params.face_cells_per_step();
    let max_cells = params.max_face_cells_per_step();
    if cells > max_cells {
        return err(
            "integrator.dt",
            format!(
                "{}: at the largest shear rate the sheared face moves {cells:.3} mesh cells per step \
                 (rate x L3 x dt / dx), past the limit of {max_cells} (the kernel's \
                 width); use dt <= {:.4e} or a smaller rate",
                case.integrator.dt,
                max_cells * case.integrator.dt / cells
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
    let mut angle_kinds = BTreeMap::new();
    for (name, a) in &case.angles {
        angle_kinds.insert(name.clone(), angle_kind(name, a)?);
    }
    let mut positions: Vec<Vec3> = Vec::new();
    let mut species = Vec::new();
    let mut triangles: Vec<[usize; 3]> = Vec::new();
    let mut group_ranges = Vec::new();
    let mut pairs_by_bond: BTreeMap<String, Vec<[usize; 2]>> = BTreeMap::new();
    let mut triples_by_angle: BTreeMap<String, Vec<[usize; 3]>> = BTreeMap::new();
    // terms of structure builders (their own rest lengths, dependencies); a type that
    // several groups use gets the group's index in the builder's term name, so every term
    // has its own name (stress columns, the events log, the gel's bond-angle dependency)
    let mut structure_terms: Vec<Box<dyn Force>> = Vec::new();
    let mut uses: BTreeMap<&str, usize> = BTreeMap::new();
    for grp in &case.particles {
        for n in [&grp.bond, &grp.angle, &grp.link, &grp.link_angle]
            .into_iter()
            .flatten()
        {
            *uses.entry(n.as_str()).or_default() += 1;
        }
    }
    let term_name = |ty: &str, g: usize| {
        if uses.get(ty).copied().unwrap_or(0) > 1 {
            format!("{ty}_g{g}")
        } else {
            ty.to_string()
        }
    };
    // what the builders would make, checked before any of them runs
    let mut planned: u64 = 0;
    for (g, grp) in case.particles.iter().enumerate() {
        let n = match grp.builder.as_str() {
            "random_dimers" => 2 * grp.count.unwrap_or(0).max(0) as u64,
            "gel" => {
                let c = grp.chains.unwrap_or(0).max(0) as u64;
                if c > MAX_GEL_CHAINS {
                    return err(
                        format!("particles[{g}].chains"),
                        format!("{c} is more than the {MAX_GEL_CHAINS} chains the gel builder places (it checks every new point against all others)"),
                    );
                }
                c * grp.points.unwrap_or(5).max(0) as u64
            }
            "vesicle" => 10 * 4u64.pow(grp.level.unwrap_or(2).clamp(0, 5) as u32) + 2,
            _ => grp.positions.as_ref().map_or(0, |p| p.len() as u64),
        };
        planned = planned.saturating_add(n);
    }
    if planned > MAX_PARTICLES {
        return err(
            "particles",
            format!("{planned} particles in all: more than the {MAX_PARTICLES} a case may have"),
        );
    }
    for (g, grp) in case.particles.iter().enumerate() {
        let p = format!("particles[{g}]");
        let start = positions.len();
        let allowed: &[&str] = match grp.builder.as_str() {
            "random_dimers" => &["count", "bond"],
            "explicit" => &["positions", "bonds", "bond", "triples", "angle"],
            "vesicle" => &["level", "diameter", "center", "bond", "angle"],
            "gel" => &[
                "chains",
                "points",
                "sites",
                "bond",
                "angle",
                "link",
                "link_angle",
                "min_distance",
            ],
            other => {
                return err(
                    format!("{p}.builder"),
                    format!(
                        "unknown builder \"{other}\"; supported: \"random_dimers\", \"explicit\", \
                         \"vesicle\", \"gel\""
                    ),
                )
            }
        };
        for (key, present) in [
            ("count", grp.count.is_some()),
            ("bond", grp.bond.is_some()),
            ("positions", grp.positions.is_some()),
            ("bonds", grp.bonds.is_some()),
            ("triples", grp.triples.is_some()),
            ("angle", grp.angle.is_some()),
            ("level", grp.level.is_some()),
            ("diameter", grp.diameter.is_some()),
            ("center", grp.center.is_some()),
            ("chains", grp.chains.is_some()),
            ("points", grp.points.is_some()),
            ("sites", grp.sites.is_some()),
            ("link", grp.link.is_some()),
            ("link_angle", grp.link_angle.is_some()),
            ("min_distance", grp.min_distance.is_some()),
        ] {
            if present && !allowed.contains(&key) {
                return err(
                    format!("{p}.{key}"),
                    format!(
                        "is not used by builder = \"{}\" (it takes {allowed:?}); remove it",
                        grp.builder
                    ),
                );
            }
        }
        let bond_type = |key: &str, name: &Option<String>| -> Result<Option<String>, CaseError> {
            match name {
                None => Ok(None),
                Some(b) if kinds.contains_key(b) => Ok(Some(b.clone())),
                Some(b) => err(
                    format!("{p}.{key}"),
                    format!(
                        "\"{b}\" is not defined; add a [bonds.{b}] table or use one of {:?}",
                        kinds.keys().collect::<Vec<_>>()
                    ),
                ),
            }
        };
        let angle_type = |key: &str, name: &Option<String>| -> Result<Option<String>, CaseError> {
            match name {
                None => Ok(None),
                Some(a) if angle_kinds.contains_key(a) => Ok(Some(a.clone())),
                Some(a) => err(
                    format!("{p}.{key}"),
                    format!(
                        "\"{a}\" is not defined; add an [angles.{a}] table or use one of {:?}",
                        angle_kinds.keys().collect::<Vec<_>>()
                    ),
                ),
            }
        };
        let required = |key: &str, v: Option<String>, what: &str| -> Result<String, CaseError> {
            v.map_or_else(|| err(format!("{p}.{key}"), format!("missing: {what}")), Ok)
        };
        match grp.builder.as_str() {
            "random_dimers" => {
                let count = grp.count.unwrap_or(0);
                if count < 1 {
                    return err(
                        format!("{p}.count"),
                        format!("{count} dimers: give count >= 1"),
                    );
                }
                let bname = required(
                    "bond",
                    bond_type("bond", &grp.bond)?,
                    "random_dimers needs a bond type (a [bonds.NAME] entry)",
                )?;
                let c = count as usize;
                let (pos, pairs) = match &kinds[&bname] {
                    BondKind::Fene(b) => {
                        selm_core::builders::random_dimers(c, b, kt, &cell, &streams, start)
                    }
                    BondKind::Harmonic(b) => {
                        selm_core::builders::random_dimers(c, b, kt, &cell, &streams, start)
                    }
                    BondKind::Gaussian(b) => {
                        selm_core::builders::random_dimers(c, b, kt, &cell, &streams, start)
                    }
                };
                positions.extend(pos);
                pairs_by_bond.entry(bname).or_default().extend(pairs);
                species.extend(std::iter::repeat_n("D".to_string(), 2 * c));
            }
            "explicit" => {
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
                let index = |key: String, v: i64| -> Result<usize, CaseError> {
                    if v < 0 || v as usize >= pos.len() {
                        return err(
                            key,
                            format!(
                                "index {v} is out of range: the group has {} positions (indices 0..{})",
                                pos.len(),
                                pos.len() - 1
                            ),
                        );
                    }
                    Ok(start + v as usize)
                };
                let bname = bond_type("bond", &grp.bond)?;
                if let Some(bl) = &grp.bonds {
                    let Some(bname) = bname.clone() else {
                        return err(
                            format!("{p}.bond"),
                            "missing: bonds are listed, so name their type (a [bonds.NAME] entry)",
                        );
                    };
                    for (k, &[i, j]) in bl.iter().enumerate() {
                        let (a, b) = (
                            index(format!("{p}.bonds[{k}]"), i)?,
                            index(format!("{p}.bonds[{k}]"), j)?,
                        );
                        if i == j {
                            return err(
                                format!("{p}.bonds[{k}]"),
                                format!("[{i}, {j}] bonds a particle to itself"),
                            );
                        }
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
                let aname = angle_type("angle", &grp.angle)?;
                if let Some(tl) = &grp.triples {
                    let aname = required(
                        "angle",
                        aname,
                        "triples are listed, so name their type (an [angles.NAME] entry)",
                    )?;
                    for (k, t) in tl.iter().enumerate() {
                        let key = format!("{p}.triples[{k}]");
                        let idx = [
                            index(key.clone(), t[0])?,
                            index(key.clone(), t[1])?,
                            index(key.clone(), t[2])?,
                        ];
                        if idx[0] == idx[1] || idx[1] == idx[2] || idx[0] == idx[2] {
                            return err(key, format!("{t:?} repeats a particle"));
                        }
                        triples_by_angle.entry(aname.clone()).or_default().push(idx);
                    }
                } else if aname.is_some() {
                    return err(format!("{p}.triples"), "an angle type is named but no triples are listed; add triples = [[i, j, k], ...] or remove angle");
                }
                positions.extend(pos.iter().copied());
                species.extend(std::iter::repeat_n("P".to_string(), pos.len()));
            }
            "vesicle" => {
                let level = grp.level.unwrap_or(2);
                if !(0..=5).contains(&level) {
                    return err(
                        format!("{p}.level"),
                        format!("{level} is not allowed: give 0 to 5 refinements (2 gives 162 vertices)"),
                    );
                }
                let Some(d) = grp.diameter else {
                    return err(
                        format!("{p}.diameter"),
                        "missing: give the vesicle's diameter [nm] (the paper: 50)",
                    );
                };
                positive(&format!("{p}.diameter"), d, "give the diameter [nm]")?;
                let l = grid.lengths();
                if d >= 0.5 * l.iter().cloned().fold(f64::INFINITY, f64::min) {
                    return err(
                        format!("{p}.diameter"),
                        format!("{d} nm is not below half the shortest cell length; the vesicle would meet its periodic image: use a larger cell"),
                    );
                }
                let center = grp.center.unwrap_or([0.5 * l[0], 0.5 * l[1], 0.5 * l[2]]);
                if !center.iter().all(|v| v.is_finite()) {
                    return err(format!("{p}.center"), format!("{center:?} is not finite"));
                }
                let bname = required("bond", bond_type("bond", &grp.bond)?, "the vesicle's edges need a harmonic bond type (its stiffness is K1; rest lengths come from the sphere)")?;
                let BondKind::Harmonic(h) = &kinds[&bname] else {
                    return err(
                        format!("{p}.bond"),
                        format!("bonds.{bname} must be of type \"harmonic\" for a vesicle"),
                    );
                };
                let aname = required(
                    "angle",
                    angle_type("angle", &grp.angle)?,
                    "the vesicle needs a bending type (an [angles.NAME] of type \"bending\")",
                )?;
                let AngleKind::Bending(bend) = &angle_kinds[&aname] else {
                    return err(
                        format!("{p}.angle"),
                        format!("angles.{aname} must be of type \"bending\" for a vesicle"),
                    );
                };
                let v = selm_core::builders::vesicle(level as usize, d, center);
                let shift = |t: &[usize]| t.iter().map(|i| start + i).collect::<Vec<_>>();
                let edges: Vec<[usize; 2]> = v
                    .edges
                    .iter()
                    .map(|e| [start + e[0], start + e[1]])
                    .collect();
                let springs = v
                    .rest_lengths
                    .iter()
                    .map(|&r| Harmonic {
                        stiffness: h.stiffness,
                        rest_length: r,
                    })
                    .collect();
                structure_terms.push(Box::new(
                    Bonds::each(edges, springs).named(&term_name(&bname, g)),
                ));
                let triples: Vec<[usize; 3]> = v
                    .bending
                    .iter()
                    .map(|t| {
                        let s = shift(t);
                        [s[0], s[1], s[2]]
                    })
                    .collect();
                structure_terms.push(Box::new(
                    Triples::new(triples, *bend).named(&term_name(&aname, g)),
                ));
                positions.extend(v.positions.iter().map(|x| cell.wrap(*x)));
                triangles.extend(
                    v.faces
                        .iter()
                        .map(|f| [start + f[0], start + f[1], start + f[2]]),
                );
                species.extend(std::iter::repeat_n("V".to_string(), v.positions.len()));
            }
            "gel" => {
                let chains = grp.chains.unwrap_or(0);
                if chains < 1 {
                    return err(
                        format!("{p}.chains"),
                        format!("{chains} chains: give chains >= 1 (the paper: 110)"),
                    );
                }
                let points = grp.points.unwrap_or(5);
                if points < 2 {
                    return err(
                        format!("{p}.points"),
                        format!("{points} points per chain: give >= 2 (the paper: 5)"),
                    );
                }
                let sites: Vec<i64> = grp.sites.clone().unwrap_or_else(|| vec![1, 3]);
                if sites.is_empty() || sites.iter().any(|&s| s < 0 || s >= points) {
                    return err(format!("{p}.sites"), format!("{sites:?}: give binding-site indices within a chain of {points} points"));
                }
                let bname = required(
                    "bond",
                    bond_type("bond", &grp.bond)?,
                    "the chains need a harmonic bond type (its rest length is the bond length)",
                )?;
                let BondKind::Harmonic(h) = &kinds[&bname] else {
                    return err(
                        format!("{p}.bond"),
                        format!("bonds.{bname} must be of type \"harmonic\" for the gel's chains"),
                    );
                };
                if h.rest_length <= 0.0 {
                    return err(
                        format!("bonds.{bname}.rest_length"),
                        "the gel's chain bonds need a rest length > 0 (the paper: 30 nm)",
                    );
                }
                let aname = required(
                    "angle",
                    angle_type("angle", &grp.angle)?,
                    "the chains need a bending type (an [angles.NAME] of type \"bending\")",
                )?;
                let AngleKind::Bending(_) = &angle_kinds[&aname] else {
                    return err(
                        format!("{p}.angle"),
                        format!("angles.{aname} must be of type \"bending\" for the gel's chains"),
                    );
                };
                let lname = required(
                    "link",
                    bond_type("link", &grp.link)?,
                    "the gel needs a gaussian_well bond type for its links",
                )?;
                let BondKind::Gaussian(well) = &kinds[&lname] else {
                    return err(
                        format!("{p}.link"),
                        format!(
                            "bonds.{lname} must be of type \"gaussian_well\" for the gel's links"
                        ),
                    );
                };
                let laname = required(
                    "link_angle",
                    angle_type("link_angle", &grp.link_angle)?,
                    "the gel needs a cosine angle type at its links",
                )?;
                let AngleKind::Cosine(cosang) = &angle_kinds[&laname] else {
                    return err(
                        format!("{p}.link_angle"),
                        format!("angles.{laname} must be of type \"cosine\" for the gel's links"),
                    );
                };
                let min_distance = grp.min_distance.unwrap_or(0.5 * h.rest_length);
                positive(
                    &format!("{p}.min_distance"),
                    min_distance,
                    "give the smallest distance between points at the start [nm]",
                )?;
                let gp = selm_core::builders::GelParams {
                    chains: chains as usize,
                    points: points as usize,
                    sites: sites.iter().map(|&s| s as usize).collect(),
                    bond_length: h.rest_length,
                    link_length: well.rest_length,
                    link_angle: cosang.angle,
                    min_distance,
                };
                let gel = selm_core::builders::gel_network(&gp, &cell, &streams).map_err(|e| {
                    CaseError {
                        path: p.clone(),
                        message: e.to_string(),
                    }
                })?;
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
                pairs_by_bond
                    .entry(bname.clone())
                    .or_default()
                    .extend(sh2(&gel.chain_bonds));
                triples_by_angle
                    .entry(aname.clone())
                    .or_default()
                    .extend(sh3(&gel.chain_bending));
                let link_term = term_name(&lname, g);
                structure_terms.push(Box::new(
                    Bonds::new(sh2(&gel.links), *well).named(&link_term),
                ));
                structure_terms.push(Box::new(
                    Triples::new(sh3(&gel.link_angles), *cosang)
                        .named(&term_name(&laname, g))
                        .depending_on(&link_term, gel.angle_link.clone()),
                ));
                positions.extend(gel.positions.iter().copied());
                species.extend(std::iter::repeat_n("G".to_string(), gel.positions.len()));
            }
            _ => unreachable!("builder names checked above"),
        }
        group_ranges.push(start..positions.len());
    }
    let mut terms: Vec<Box<dyn Force>> = Vec::new();
    for (name, pairs) in pairs_by_bond {
        match &kinds[&name] {
            BondKind::Fene(fe) => terms.push(Box::new(Bonds::new(pairs, *fe).named(&name))),
            BondKind::Harmonic(h) => terms.push(Box::new(Bonds::new(pairs, *h).named(&name))),
            BondKind::Gaussian(w) => terms.push(Box::new(Bonds::new(pairs, *w).named(&name))),
        }
    }
    for (name, triples) in triples_by_angle {
        match &angle_kinds[&name] {
            AngleKind::Bending(b) => terms.push(Box::new(Triples::new(triples, *b).named(&name))),
            AngleKind::Cosine(c) => terms.push(Box::new(Triples::new(triples, *c).named(&name))),
        }
    }
    terms.extend(structure_terms);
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
    let mut guards = selm_core::Guards::default();
    if let Some(g) = &case.guards {
        guards.step_warn = g.step_warn.unwrap_or(guards.step_warn);
        guards.step_stop = g.step_stop.unwrap_or(guards.step_stop);
        guards.fene_warn = g.fene_warn.unwrap_or(guards.fene_warn);
        guards.energy_jump_warn = g.energy_jump_warn.unwrap_or(guards.energy_jump_warn);
    }
    if let Err((field, value, reason)) = guards.check() {
        return err(field, format!("{value} is not allowed: {reason}"));
    }
    params.guards = guards;
    let checkpoint_every = match &case.checkpoint {
        None => 0,
        Some(c) if c.every < 0 => {
            return err(
                "checkpoint.every",
                format!(
                    "{} is negative; give the steps between checkpoints (0: only at the end)",
                    c.every
                ),
            )
        }
        Some(c) => c.every as u64,
    };
    let analysis_transient = match &case.analysis {
        None => None,
        Some(a) => {
            if !(a.transient.is_finite() && a.transient >= 0.0) {
                return err(
                    "analysis.transient",
                    format!(
                        "{} is not allowed: give the time to leave out [ns], >= 0",
                        a.transient
                    ),
                );
            }
            if case.output.stress_every <= 0 {
                return err(
                    "analysis",
                    "the rheology is computed from the stress series: set output.stress_every > 0 \
                     (e.g. 10)",
                );
            }
            Some(a.transient)
        }
    };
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
        stress_every: case.output.stress_every as u64,
        velocity_every: case.output.velocity_every as u64,
        spectrum_every: case.output.spectrum_every as u64,
        snapshot_every: case.output.snapshot_every as u64,
        checkpoint_every,
        guards,
        regime,
        analysis_transient,
        species,
        triangles,
        warnings,
    })
}
