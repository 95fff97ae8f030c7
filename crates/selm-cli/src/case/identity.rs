//! The identity of a case: the hash checkpoints and sweep directories are keyed by. It is
//! the hash of the case as version 1 first defined it (every table with all its keys,
//! absent ones null, defaults filled in, as JSON with sorted keys), without
//! `integrator.steps` (a finished run can be extended) and `[sweep]` (which says how runs
//! are grouped, not what a run is). The flat version-1 tables are kept here, read from the
//! same parsed tree as the typed case, so that a case keeps its identity across releases:
//! a run checkpointed by an older selm resumes, a sweep directory it wrote is recognised.
//! Keys added since (`integrator.regime`, `integrator.scheme`, `integrator.drift`,
//! `[pairs]`, a group's `species`, the structure files' keys and bytes,
//! `output.h5md_every`) enter only when given.

use super::CaseError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

#[derive(Serialize, Deserialize)]
struct V1Case {
    version: i64,
    #[serde(default = "default_name")]
    name: String,
    #[serde(default = "default_seed")]
    seed: u64,
    mesh: V1Mesh,
    #[serde(default)]
    fluid: V1Fluid,
    integrator: V1Integrator,
    #[serde(default)]
    bonds: BTreeMap<String, V1Bond>,
    #[serde(default)]
    angles: BTreeMap<String, V1Angle>,
    #[serde(default)]
    particles: Vec<V1Group>,
    /// `[pairs]` (added since version 1 was defined): in the hash only when given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pairs: Option<toml::Value>,
    #[serde(default)]
    external_force: Vec<V1External>,
    #[serde(default)]
    shear: Option<V1Shear>,
    #[serde(default)]
    output: V1Output,
    #[serde(default)]
    analysis: Option<V1Analysis>,
    #[serde(default)]
    checkpoint: Option<V1Checkpoint>,
    #[serde(default)]
    guards: Option<V1Guards>,
}

fn default_name() -> String {
    "selm-case".into()
}
fn default_seed() -> u64 {
    1
}

#[derive(Serialize, Deserialize)]
struct V1Mesh {
    cells: [i64; 3],
    spacing: f64,
    #[serde(default = "peskin4")]
    kernel: String,
}
fn peskin4() -> String {
    "peskin4".into()
}

#[derive(Serialize, Deserialize)]
struct V1Fluid {
    #[serde(default = "water_mu")]
    viscosity: f64,
    #[serde(default = "water_rho")]
    density: f64,
    #[serde(default = "room_t")]
    temperature: f64,
    #[serde(default = "yes")]
    fluctuations: bool,
    #[serde(default = "net_error")]
    net_force: String,
}
fn water_mu() -> f64 {
    selm_core::units::WATER_VISCOSITY
}
fn water_rho() -> f64 {
    selm_core::units::WATER_DENSITY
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
impl Default for V1Fluid {
    fn default() -> Self {
        V1Fluid {
            viscosity: water_mu(),
            density: water_rho(),
            temperature: room_t(),
            fluctuations: true,
            net_force: net_error(),
        }
    }
}

#[derive(Serialize, Deserialize)]
struct V1Integrator {
    #[serde(rename = "type", default = "em")]
    kind: String,
    dt: f64,
    steps: i64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    regime: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    scheme: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    drift: Option<String>,
}
fn em() -> String {
    "euler_maruyama".into()
}

#[derive(Serialize, Deserialize)]
struct V1Bond {
    #[serde(rename = "type")]
    kind: String,
    stiffness: f64,
    max_extension: Option<f64>,
    rest_length: Option<f64>,
    width: Option<f64>,
    break_at: Option<f64>,
}

#[derive(Serialize, Deserialize)]
struct V1Angle {
    #[serde(rename = "type")]
    kind: String,
    stiffness: f64,
    angle: Option<f64>,
}

#[derive(Serialize, Deserialize)]
struct V1Group {
    builder: String,
    count: Option<i64>,
    bond: Option<String>,
    positions: Option<Vec<[f64; 3]>>,
    /// Pairs (explicit) or pairs by type (structure): the same JSON as version 1's pairs.
    bonds: Option<toml::Value>,
    triples: Option<Vec<[i64; 3]>>,
    angle: Option<String>,
    level: Option<i64>,
    diameter: Option<f64>,
    center: Option<[f64; 3]>,
    chains: Option<i64>,
    points: Option<i64>,
    sites: Option<Vec<i64>>,
    link: Option<String>,
    link_angle: Option<String>,
    min_distance: Option<f64>,
    /// Added since version 1 was defined: in the hash only when given.
    /// One name, or one per particle (structure).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    species: Option<toml::Value>,
    /// The structure builder's keys.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    angles: Option<toml::Value>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    cell: Option<[f64; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    xz_tilt: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    source: Option<String>,
    /// The structure-file builders' keys, and the hash of the file's bytes (added by the
    /// reader): in the hash only when given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    file: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    file_fnv: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    atom_style: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    atom_types: Option<toml::Value>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    bond_types: Option<toml::Value>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    angle_types: Option<toml::Value>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    elements: Option<toml::Value>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    frame: Option<i64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    scale: Option<f64>,
}

#[derive(Serialize, Deserialize)]
struct V1External {
    groups: Option<Vec<i64>>,
    particles: Option<Vec<i64>>,
    force: [f64; 3],
}

#[derive(Serialize, Deserialize)]
struct V1Shear {
    protocol: String,
    rate: Option<f64>,
    amplitude: Option<f64>,
    omega: Option<f64>,
    #[serde(default)]
    start: f64,
    #[serde(default = "x1")]
    flow: String,
    #[serde(default = "x3")]
    gradient: String,
}
fn x1() -> String {
    "x1".into()
}
fn x3() -> String {
    "x3".into()
}

#[derive(Serialize, Deserialize)]
struct V1Output {
    #[serde(default = "hundred")]
    thermo_every: i64,
    #[serde(default = "thousand")]
    trajectory_every: i64,
    #[serde(default)]
    stress_every: i64,
    #[serde(default)]
    velocity_every: i64,
    #[serde(default)]
    spectrum_every: i64,
    #[serde(default)]
    snapshot_every: i64,
    /// Added since version 1 was defined: in the hash only when given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    h5md_every: Option<i64>,
}
fn hundred() -> i64 {
    100
}
fn thousand() -> i64 {
    1000
}
impl Default for V1Output {
    fn default() -> Self {
        V1Output {
            thermo_every: 100,
            trajectory_every: 1000,
            stress_every: 0,
            velocity_every: 0,
            spectrum_every: 0,
            snapshot_every: 0,
            h5md_every: None,
        }
    }
}

#[derive(Serialize, Deserialize)]
struct V1Analysis {
    #[serde(default)]
    transient: f64,
}

#[derive(Serialize, Deserialize)]
struct V1Checkpoint {
    every: i64,
}

#[derive(Serialize, Deserialize)]
struct V1Guards {
    step_warn: Option<f64>,
    step_stop: Option<f64>,
    fene_warn: Option<f64>,
    energy_jump_warn: Option<f64>,
}

/// The hash of the case in `tree` (the parsed file with its overrides) with seed `seed`.
pub fn case_hash(tree: &toml::Value, seed: u64) -> Result<String, CaseError> {
    let mut v1: V1Case = tree
        .clone()
        .try_into()
        .map_err(|e: toml::de::Error| CaseError {
            path: "(case)".into(),
            message: format!(
                "cannot be read as a version-1 case: {}",
                e.to_string().trim()
            ),
        })?;
    v1.seed = seed;
    let mut v = serde_json::to_value(&v1).expect("plain data");
    if let Some(i) = v.get_mut("integrator").and_then(|i| i.as_object_mut()) {
        i.remove("steps");
    }
    Ok(format!(
        "{:016x}",
        crate::checkpoint::fnv1a(serde_json::to_string(&v).expect("plain data").as_bytes())
    ))
}
