//! Case files (TOML, `version = 1`, documented in `docs/case-file.md`): parsing with unknown
//! keys rejected and every error naming its key path, `--set key.path=value` overrides
//! ([`overrides`]), the case's identity ([`identity`]), and the build: the system tables are
//! the core's typed description ([`selm_core::model::Model`], validated there), the run's
//! schedule, outputs and analysis are this crate's.

pub mod files;
pub mod identity;
pub mod overrides;

use selm_core::analysis::{AnalysisPlan, GreenKuboPlan};
use selm_core::model::{
    AngleType, BondType, ExternalForce, FluidSpec, Group, GuardsSpec, IntegratorSpec, MeshSpec,
    Model, PairType, RegimeName, ShearSpec,
};
use selm_core::{Drift, SchemeKind, System};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

use crate::output::{Intervals, WRITERS};

pub use overrides::{apply_override, apply_value};
pub use selm_core::model::MAX_PARTICLES;

/// The case-file versions this build reads (`selm_core::model::VERSIONS`): each keeps
/// its meaning forever; `selm upgrade` writes a version-1 file as version 2 with the same
/// numbers.
pub use selm_core::model::{LATEST_VERSION as CASE_VERSION, VERSIONS as CASE_VERSIONS};

/// An error in a case, with the key path it concerns: the core's one key-path error.
pub type CaseError = selm_core::error::KeyError;

pub use selm_core::error::bounded;

/// Line, column and a short excerpt around byte `at` of `text`, control characters shown
/// escaped: what a syntax error quotes of an input of any size.
pub fn excerpt(text: &str, at: usize) -> String {
    let at = at.min(text.len());
    let at = (0..=at)
        .rev()
        .find(|&i| text.is_char_boundary(i))
        .unwrap_or(0);
    let line = text[..at].matches('\n').count() + 1;
    let line_start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    let column = text[line_start..at].chars().count() + 1;
    let before: String = {
        let head: Vec<char> = text[line_start..at].chars().collect();
        head[head.len().saturating_sub(30)..].iter().collect()
    };
    let after: String = text[at..]
        .chars()
        .take_while(|c| *c != '\n')
        .take(30)
        .collect();
    let show = |t: &str| t.escape_debug().to_string();
    format!(
        "line {line}, column {column}: ...{}<HERE>{}...",
        show(&before),
        show(&after)
    )
}

/// The text of a case file, or one message saying why not (the file named as given: a case
/// may be read from anywhere the user can read): missing, a directory, unreadable, or not
/// UTF-8 text (the line of the first bad byte), each with the fix.
pub fn read_text(path: &Path) -> Result<String, CaseError> {
    let at = |message: String| CaseError {
        path: path.display().to_string(),
        message,
    };
    if path.is_dir() {
        return Err(at(
            "is a directory; give a case file (TOML, e.g. examples/dimers.toml)".into(),
        ));
    }
    let bytes = std::fs::read(path).map_err(|e| {
        at(if e.kind() == std::io::ErrorKind::NotFound {
            "no such file; give the path of a case file (TOML; `selm run --print-default` \
             prints one)"
                .into()
        } else {
            format!("cannot be read: {e}")
        })
    })?;
    String::from_utf8(bytes).map_err(|e| {
        let good = e.utf8_error().valid_up_to();
        let bytes = e.as_bytes();
        let line = bytes[..good].iter().filter(|&&b| b == b'\n').count() + 1;
        at(format!(
            "line {line}: byte 0x{:02x} is not UTF-8 text; a case file is TOML (UTF-8): is \
             this the right file?",
            bytes[good]
        ))
    })
}

fn err<T>(path: impl Into<String>, message: impl Into<String>) -> Result<T, CaseError> {
    Err(CaseError {
        path: path.into(),
        message: message.into(),
    })
}

/// A case as read: the system's tables (the core's types) and the run's.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Format version: 1 or 2 ([`CASE_VERSIONS`]).
    pub version: i64,
    #[serde(default = "default_name")]
    pub name: String,
    #[serde(default = "default_seed")]
    pub seed: u64,
    pub mesh: MeshSpec,
    #[serde(default)]
    pub fluid: FluidSpec,
    pub integrator: IntegratorConfig,
    #[serde(default)]
    pub bonds: BTreeMap<String, BondType>,
    /// Three-body types: tangent bending or cosine bond angle.
    #[serde(default)]
    pub angles: BTreeMap<String, AngleType>,
    /// Non-bonded pair types (WCA, Lennard-Jones, soft, Yukawa).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub pairs: BTreeMap<String, PairType>,
    #[serde(default)]
    pub particles: Vec<Group>,
    #[serde(default)]
    pub external_force: Vec<ExternalForce>,
    #[serde(default)]
    pub shear: Option<ShearSpec>,
    #[serde(default)]
    pub output: OutputConfig,
    #[serde(default)]
    pub analysis: Option<AnalysisConfig>,
    #[serde(default)]
    pub checkpoint: Option<CheckpointConfig>,
    #[serde(default)]
    pub guards: Option<GuardsSpec>,
    #[serde(default)]
    pub sweep: Option<SweepConfig>,
    /// The parsed tree the case was read from (overrides applied): its identity.
    #[serde(skip)]
    tree: Option<toml::Value>,
}

fn default_name() -> String {
    "selm-case".into()
}
fn default_seed() -> u64 {
    1
}

/// The version-1 name of the integrator, which named the regime: "euler_maruyama" is
/// Regime II with Euler-Maruyama, "time_dependent" Regime I.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IntegratorType {
    EulerMaruyama,
    TimeDependent,
}

/// `[integrator]`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegratorConfig {
    /// Version 1's single choice (see [`IntegratorType`]); `regime` and `scheme` say the
    /// same apart.
    #[serde(rename = "type", default, skip_serializing_if = "Option::is_none")]
    pub kind: Option<IntegratorType>,
    /// How the fluid is treated: "quasi_steady" (default) or "time_dependent".
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub regime: Option<RegimeName>,
    /// How particles are advanced: "euler_maruyama" (default) or "midpoint".
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scheme: Option<SchemeKind>,
    /// The thermal drift: "none" (Euler-Maruyama's default) or "rfd" (the midpoint's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drift: Option<Drift>,
    pub dt: f64,
    pub steps: i64,
}

impl IntegratorConfig {
    /// Regime, scheme and drift, from `regime`/`scheme` or the version-1 `type`, with the
    /// drift made explicit where a case of `version` implies it
    /// ([`IntegratorSpec::of_version`]).
    pub fn spec(&self, version: i64) -> Result<IntegratorSpec, CaseError> {
        let from_type = self.kind.map(|k| match k {
            IntegratorType::EulerMaruyama => RegimeName::QuasiSteady,
            IntegratorType::TimeDependent => RegimeName::TimeDependent,
        });
        let regime = match (from_type, self.regime) {
            (Some(t), Some(r)) if t != r => {
                return err(
                    "integrator.regime",
                    format!(
                        "{r:?} contradicts integrator.type (which names the regime {t:?} in \
                         version 1); remove one of the two"
                    ),
                )
            }
            (t, r) => r.or(t).unwrap_or_default(),
        };
        Ok(IntegratorSpec {
            regime,
            scheme: self.scheme.unwrap_or_default(),
            drift: self.drift,
            dt: self.dt,
        }
        .of_version(version))
    }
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
    /// Green-Kubo G(t): the total stress every this many steps into the multiple-tau
    /// correlator (absent or 0: off).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub green_kubo_every: Option<i64>,
    /// The time G(t) is integrated to for eta0 and Psi1,0 [ns] (default: G's first zero).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub green_kubo_t_cut: Option<f64>,
}

/// `[output]`: `NAME_every`, the steps between records of each writer of the registry
/// ([`crate::output::WRITERS`]; 0: off), as given (the others take their defaults).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OutputConfig(BTreeMap<String, i64>);

/// The keys `[output]` takes, one per writer.
pub(crate) fn output_keys() -> &'static [&'static str] {
    static KEYS: std::sync::OnceLock<Vec<&'static str>> = std::sync::OnceLock::new();
    KEYS.get_or_init(|| {
        WRITERS
            .iter()
            .map(|k| &*Box::leak(k.key().into_boxed_str()))
            .collect()
    })
}

impl OutputConfig {
    /// The interval of writer `name` as given, or its default.
    pub fn every(&self, name: &str) -> i64 {
        let k = crate::output::kind(name).expect("a writer of the registry");
        self.0
            .get(&k.key())
            .copied()
            .unwrap_or(k.default_every as i64)
    }
}

impl<'de> Deserialize<'de> for OutputConfig {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let given = BTreeMap::<String, i64>::deserialize(d)?;
        for key in given.keys() {
            if !output_keys().contains(&key.as_str()) {
                return Err(serde::de::Error::unknown_field(key, output_keys()));
            }
        }
        Ok(OutputConfig(given))
    }
}

impl Serialize for OutputConfig {
    /// Every writer's interval, given or default (summary.json's echo of the case).
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(Some(WRITERS.len()))?;
        for k in WRITERS {
            m.serialize_entry(&k.key(), &self.every(k.name))?;
        }
        m.end()
    }
}

/// A built case: the system the core binds, and what the run loop needs besides.
pub struct Built {
    pub system: System,
    /// Steps the run is to reach.
    pub steps: u64,
    /// Steps between checkpoints (0: only at the end).
    pub checkpoint_every: u64,
    pub output: Intervals,
    /// `[analysis]`, if asked for: the transient left out of the rheology, Green-Kubo.
    pub analysis: Option<AnalysisPlan>,
    /// Non-fatal remarks for the user.
    pub warnings: Vec<String>,
}

/// The `path` and `message` of a serde error, with the fix a reader needs (the core's
/// wording, shared with the other front ends).
fn schema_error(path: String, inner: String) -> CaseError {
    selm_core::model::schema_error(&path, &inner)
}

/// The directory a case's structure files are relative to: the case file's (the working
/// directory for a case without a file, such as the embedded default).
pub fn case_dir(path: Option<&Path>) -> &Path {
    path.and_then(|p| p.parent())
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// Parses TOML text, applies `key.path=value` overrides, and reads the case (a case
/// without structure files; see [`parse_at`]).
pub fn parse(text: &str, overrides: &[String]) -> Result<Case, CaseError> {
    from_tree(parse_tree(text, overrides)?)
}

/// [`parse`] for a case file in the directory `base`, which its structure files
/// (`lammps_data`, `xyz`) are relative to.
pub fn parse_at(text: &str, overrides: &[String], base: &Path) -> Result<Case, CaseError> {
    from_tree_at(parse_tree(text, overrides)?, Some(base))
}

/// [`from_tree`] with the structure files read relative to `base` ([`files`]); the case's
/// identity covers the groups as written and the bytes of their files.
pub fn from_tree_at(mut tree: toml::Value, base: Option<&Path>) -> Result<Case, CaseError> {
    let identity = files::read_structures(&mut tree, base)?;
    let mut case = read_tree(tree)?;
    if let Some(id) = identity {
        case.tree = Some(id);
    }
    Ok(case)
}

/// The parsed TOML tree of a case with `key.path=value` overrides applied (what a sweep
/// puts its typed values into before reading each point's case).
pub fn parse_tree(text: &str, overrides: &[String]) -> Result<toml::Value, CaseError> {
    let table: toml::Table = text.parse().map_err(|e: toml::de::Error| CaseError {
        path: "(case file)".into(),
        message: format!(
            "not valid TOML: {} at {}",
            bounded(e.message().trim(), 200),
            excerpt(text, e.span().map_or(0, |s| s.start))
        ),
    })?;
    let mut tree = toml::Value::Table(table);
    for o in overrides {
        apply_override(&mut tree, o)?;
    }
    Ok(tree)
}

/// Reads a case from a parsed tree (overrides already applied); the version is checked
/// first, so a file of another version is refused as such.
pub fn from_tree(tree: toml::Value) -> Result<Case, CaseError> {
    from_tree_at(tree, None)
}

fn read_tree(tree: toml::Value) -> Result<Case, CaseError> {
    if let Some(v) = tree.get("version") {
        if !v.as_integer().is_some_and(|v| CASE_VERSIONS.contains(&v)) {
            return Err(selm_core::model::version_error(v));
        }
    }
    let mut case: Case = serde_path_to_error::deserialize(tree.clone())
        .map_err(|e| schema_error(e.path().to_string(), e.into_inner().to_string()))?;
    case.tree = Some(tree);
    Ok(case)
}

impl Case {
    /// The case's identity (see [`identity`]): stable across releases for a version-1 case.
    pub fn hash(&self) -> Result<String, CaseError> {
        let tree = match &self.tree {
            Some(t) => t.clone(),
            None => toml::Value::try_from(self).map_err(|e| CaseError {
                path: "(case)".into(),
                message: e.to_string(),
            })?,
        };
        identity::case_hash(&tree, self.seed)
    }

    /// The system's part of the case as the core's description.
    pub fn model(&self) -> Result<Model, CaseError> {
        Ok(Model {
            seed: self.seed,
            mesh: self.mesh.clone(),
            fluid: self.fluid.clone(),
            integrator: self.integrator.spec(self.version)?,
            bonds: self.bonds.clone(),
            angles: self.angles.clone(),
            pairs: self.pairs.clone(),
            particles: self.particles.clone(),
            external_force: self.external_force.clone(),
            shear: self.shear.clone(),
            guards: self.guards.clone().unwrap_or_default(),
        })
    }
}

/// What the outputs hold in memory on the steps they write: a velocity snapshot's field
/// (24 bytes per node, Regime I's transform temporaries 16 more), and the checkpoint's
/// payload (the bits of every float as JSON numbers in a value tree: about 160 bytes per
/// node of Regime I's state, 470 per particle).
pub fn outputs_memory(model: &Model, every: &Intervals) -> Result<u64, CaseError> {
    let est = model.memory_estimate(1)?;
    let nodes = est.mesh / 48;
    let particles = model.planned_particles()?;
    let unsteady = model.integrator.regime == RegimeName::TimeDependent;
    let snapshot = if every.get("velocity") > 0 {
        if unsteady {
            40 * nodes
        } else {
            24 * nodes
        }
    } else {
        0
    };
    let checkpoint = 470 * particles + if unsteady { 160 * nodes } else { 0 };
    Ok(snapshot.max(checkpoint))
}

/// Validates the case and builds the system (in the core) and the run's schedule, refused
/// before anything large is allocated if it needs more memory than this process may use
/// (see [`crate::host`]) with the current thread pool.
pub fn build(case: &Case) -> Result<Built, CaseError> {
    let threads = rayon::current_num_threads();
    build_within(case, crate::host::memory_budget(threads).as_ref(), threads)
}

/// [`build`] against a given memory budget (`None`: none).
pub fn build_within(
    case: &Case,
    budget: Option<&selm_core::model::Budget>,
    threads: usize,
) -> Result<Built, CaseError> {
    let mut output = Intervals::off();
    let spec = case.integrator.spec(case.version)?;
    for k in WRITERS {
        let key = format!("output.{}", k.key());
        let v = case.output.every(k.name);
        if v < 0 {
            return err(
                key,
                format!("{v} is negative; use 0 to switch the output off"),
            );
        }
        if v > 0 {
            if let Some(why) = k.unavailable(false) {
                return err(key, format!("{v}: {why}"));
            }
            match k.regime_one_only {
                Some(what) if spec.regime != RegimeName::TimeDependent => {
                    return err(
                        key,
                        format!(
                            "{what} is a state of Regime I: set integrator.regime = \
                             \"time_dependent\" or remove the key"
                        ),
                    )
                }
                _ => {}
            }
        }
        output
            .set(k.name, v as u64)
            .expect("a writer of the registry");
    }
    if case.integrator.steps < 0 {
        return err(
            "integrator.steps",
            format!(
                "{} is negative; give the number of steps (>= 0)",
                case.integrator.steps
            ),
        );
    }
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
    let analysis = match &case.analysis {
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
            if output.get("stress") == 0 {
                return err(
                    "analysis",
                    "the rheology is computed from the stress series: set output.stress_every > 0 \
                     (e.g. 10)",
                );
            }
            let green_kubo = match a.green_kubo_every {
                None | Some(0) => {
                    if let Some(t) = a.green_kubo_t_cut {
                        return err(
                            "analysis.green_kubo_t_cut",
                            format!(
                                "{t} is given but Green-Kubo is off: set analysis.green_kubo_every \
                                 > 0 (e.g. 1), or leave the cut out"
                            ),
                        );
                    }
                    None
                }
                Some(e) if e < 0 => {
                    return err(
                        "analysis.green_kubo_every",
                        format!(
                            "{e} is negative; give the steps between stress samples of G(t) \
                             (1: every step; 0: off)"
                        ),
                    )
                }
                Some(e) => {
                    if let Some(t) = a.green_kubo_t_cut {
                        if !(t.is_finite() && t > 0.0) {
                            return err(
                                "analysis.green_kubo_t_cut",
                                format!(
                                    "{t} is not allowed: give the time to integrate G(t) to \
                                     [ns], > 0 (a few relaxation times), or leave it out for \
                                     G's first zero"
                                ),
                            );
                        }
                    }
                    Some(GreenKuboPlan {
                        every: e as u64,
                        t_cut: a.green_kubo_t_cut,
                    })
                }
            };
            Some(AnalysisPlan {
                transient: a.transient,
                green_kubo,
            })
        }
    };
    let model = case.model()?;
    let outputs = outputs_memory(&model, &output)?;
    let built = model.build_within(budget, threads, outputs)?;
    if analysis.is_some_and(|a| a.green_kubo.is_some()) && built.system.params.shear.is_sheared() {
        return err(
            "analysis.green_kubo_every",
            "G(t) by Green-Kubo is the equilibrium (linear) response, and this run is sheared: \
             run it without [shear] (or protocol = \"none\"), or set green_kubo_every = 0 (a \
             sheared run's rheology is its [analysis] of the protocol)",
        );
    }
    Ok(Built {
        system: built.system,
        steps: case.integrator.steps as u64,
        checkpoint_every,
        output,
        analysis,
        warnings: built.warnings,
    })
}
