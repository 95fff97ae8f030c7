//! The identity of a case: the hash checkpoints and sweep directories are keyed by. It is
//! the hash of the case as version 1 first defined it (every table with all its keys,
//! absent ones null, defaults filled in, as JSON with sorted keys), without
//! `integrator.steps` (a finished run can be extended) and `[sweep]` (which says how runs
//! are grouped, not what a run is). The flat version-1 tables are kept here, read from the
//! same parsed tree as the typed case, so that a case keeps its identity across releases:
//! a run checkpointed by an older selm resumes, a sweep directory it wrote is recognised.
//! Keys added since (`integrator.regime`, `integrator.scheme`, `integrator.drift`,
//! `[pairs]`, a group's `species`, the structure files' keys and bytes, a writer added to
//! the registry since, any key a table gains) enter only when given: every table keeps the
//! keys version 1 did not define in a flattened map, so none is left out of the hash, and
//! `[output]` is built from the writer registry.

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
    /// `[output]`: built from the writer registry (see [`output_identity`]).
    #[serde(default)]
    output: BTreeMap<String, toml::Value>,
    /// `[sweep]` says how runs are grouped, not what a run is: never in the hash.
    #[serde(default, skip_serializing, rename = "sweep")]
    _sweep: Option<toml::Value>,
    #[serde(default)]
    analysis: Option<V1Analysis>,
    #[serde(default)]
    checkpoint: Option<V1Checkpoint>,
    #[serde(default)]
    guards: Option<V1Guards>,
    /// Every key version 1 did not define (added since, or a builder's own): in the hash
    /// as given, so that no key of the typed schema can be left out of the identity.
    #[serde(flatten, skip_serializing_if = "BTreeMap::is_empty")]
    extra: BTreeMap<String, toml::Value>,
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
    /// Every key version 1 did not define (added since, or a builder's own): in the hash
    /// as given, so that no key of the typed schema can be left out of the identity.
    #[serde(flatten, skip_serializing_if = "BTreeMap::is_empty")]
    extra: BTreeMap<String, toml::Value>,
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
    /// Every key version 1 did not define (added since, or a builder's own): in the hash
    /// as given, so that no key of the typed schema can be left out of the identity.
    #[serde(flatten, skip_serializing_if = "BTreeMap::is_empty")]
    extra: BTreeMap<String, toml::Value>,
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
            extra: BTreeMap::new(),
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
    /// Every key version 1 did not define (added since, or a builder's own): in the hash
    /// as given, so that no key of the typed schema can be left out of the identity.
    #[serde(flatten, skip_serializing_if = "BTreeMap::is_empty")]
    extra: BTreeMap<String, toml::Value>,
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
    /// Every key version 1 did not define (added since, or a builder's own): in the hash
    /// as given, so that no key of the typed schema can be left out of the identity.
    #[serde(flatten, skip_serializing_if = "BTreeMap::is_empty")]
    extra: BTreeMap<String, toml::Value>,
}

#[derive(Serialize, Deserialize)]
struct V1Angle {
    #[serde(rename = "type")]
    kind: String,
    stiffness: f64,
    angle: Option<f64>,
    /// Every key version 1 did not define (added since, or a builder's own): in the hash
    /// as given, so that no key of the typed schema can be left out of the identity.
    #[serde(flatten, skip_serializing_if = "BTreeMap::is_empty")]
    extra: BTreeMap<String, toml::Value>,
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
    /// Every key version 1 did not define (added since, or a builder's own): in the hash
    /// as given, so that no key of the typed schema can be left out of the identity.
    #[serde(flatten, skip_serializing_if = "BTreeMap::is_empty")]
    extra: BTreeMap<String, toml::Value>,
}

#[derive(Serialize, Deserialize)]
struct V1External {
    groups: Option<Vec<i64>>,
    particles: Option<Vec<i64>>,
    force: [f64; 3],
    /// Every key version 1 did not define (added since, or a builder's own): in the hash
    /// as given, so that no key of the typed schema can be left out of the identity.
    #[serde(flatten, skip_serializing_if = "BTreeMap::is_empty")]
    extra: BTreeMap<String, toml::Value>,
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
    /// Every key version 1 did not define (added since, or a builder's own): in the hash
    /// as given, so that no key of the typed schema can be left out of the identity.
    #[serde(flatten, skip_serializing_if = "BTreeMap::is_empty")]
    extra: BTreeMap<String, toml::Value>,
}
fn x1() -> String {
    "x1".into()
}
fn x3() -> String {
    "x3".into()
}

#[derive(Serialize, Deserialize)]
struct V1Analysis {
    #[serde(default)]
    transient: f64,
    /// Every key version 1 did not define (added since, or a builder's own): in the hash
    /// as given, so that no key of the typed schema can be left out of the identity.
    #[serde(flatten, skip_serializing_if = "BTreeMap::is_empty")]
    extra: BTreeMap<String, toml::Value>,
}

#[derive(Serialize, Deserialize)]
struct V1Checkpoint {
    every: i64,
    /// Every key version 1 did not define (added since, or a builder's own): in the hash
    /// as given, so that no key of the typed schema can be left out of the identity.
    #[serde(flatten, skip_serializing_if = "BTreeMap::is_empty")]
    extra: BTreeMap<String, toml::Value>,
}

#[derive(Serialize, Deserialize)]
struct V1Guards {
    step_warn: Option<f64>,
    step_stop: Option<f64>,
    fene_warn: Option<f64>,
    energy_jump_warn: Option<f64>,
    /// Every key version 1 did not define (added since, or a builder's own): in the hash
    /// as given, so that no key of the typed schema can be left out of the identity.
    #[serde(flatten, skip_serializing_if = "BTreeMap::is_empty")]
    extra: BTreeMap<String, toml::Value>,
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
    v1.output = output_identity(&v1.output);
    let mut v = serde_json::to_value(&v1).expect("plain data");
    if let Some(i) = v.get_mut("integrator").and_then(|i| i.as_object_mut()) {
        i.remove("steps");
    }
    Ok(format!(
        "{:016x}",
        crate::hash::fnv1a(serde_json::to_string(&v).expect("plain data").as_bytes())
    ))
}

/// `[output]` as version 1 hashed it: every version-1 writer's interval, given or default,
/// and a later writer's only when given (keys the registry does not know are kept as
/// given; the typed case refuses them).
fn output_identity(given: &BTreeMap<String, toml::Value>) -> BTreeMap<String, toml::Value> {
    let mut out = given.clone();
    for k in crate::output::WRITERS.iter().filter(|k| k.version_one) {
        out.entry(k.key())
            .or_insert(toml::Value::Integer(k.default_every as i64));
    }
    out
}

#[cfg(test)]
mod tests {
    //! Every key of the typed schema moves the identity. Two ways: every key each variant of
    //! each registry takes (read from its serde type: `keys_of`, `table_keys`, `fields_of`),
    //! given alone in a minimal case; and every value of the example cases and [`CORPUS`]
    //! (the typed case as serialized: every field, `null` where not given) changed in turn.
    use super::*;
    use serde_json::Value as Json;
    use std::path::Path;
    use toml::Value as Toml;

    /// The variants the examples do not use, one case each (read, not built).
    const CORPUS: &[&str] = &[r#"
version = 1
name = "every-key"
seed = 7
[mesh]
cells = [16, 16, 16]
spacing = 5.0
kernel = "bkp6"
[fluid]
viscosity = 6.0e5
density = 600.0
temperature = 310.0
fluctuations = false
net_force = "backflow"
[integrator]
regime = "quasi_steady"
scheme = "midpoint"
drift = "rfd"
dt = 1.0
steps = 10
[bonds.spring]
type = "harmonic"
stiffness = 2.0
rest_length = 1.5
[bonds.link]
type = "gaussian_well"
stiffness = 2.0
rest_length = 1.5
width = 0.5
break_at = 3.5
[angles.straight]
type = "cosine"
stiffness = 1.0
angle = 3.0
[pairs.wall]
type = "lennard_jones"
epsilon = 1.0
sigma = 2.0
cutoff = 5.0
mixing = "geometric"
exclude = "bonds"
skin = 1.0
species.A = { epsilon = 1.0, sigma = 2.0, cutoff = 5.0 }
between."A:B" = { epsilon = 1.0, sigma = 2.0, cutoff = 5.0 }
[pairs.core]
type = "wca"
epsilon = 1.0
sigma = 1.5
between."B:B" = { epsilon = 2.0, sigma = 1.5 }
[pairs.push]
type = "soft"
stiffness = 3.0
diameter = 2.0
[pairs.charge]
type = "yukawa"
strength = 3.0
debye_length = 2.0
cutoff = 6.0
[[particles]]
builder = "explicit"
positions = [[1.0, 2.0, 3.0], [2.0, 2.0, 3.0], [3.0, 2.0, 3.0]]
bonds = [[0, 1], [1, 2]]
bond = "spring"
triples = [[0, 1, 2]]
angle = "straight"
species = "A"
[[particles]]
builder = "structure"
positions = [[10.0, 2.0, 3.0], [11.0, 2.0, 3.0], [12.0, 2.0, 3.0]]
species = ["B", "B", "A"]
bonds = { spring = [[0, 1]] }
angles = { straight = [[0, 1, 2]] }
cell = [80.0, 80.0, 80.0]
xz_tilt = 0.0
source = "a file"
[[external_force]]
groups = [0]
particles = [1]
force = [1.0, 0.0, 0.0]
[shear]
protocol = "none"
start = 1.0
[output]
thermo_every = 5
stress_every = 5
[analysis]
transient = 2.0
[checkpoint]
every = 5
[guards]
step_warn = 0.25
step_stop = 3.0
fene_warn = 0.9
energy_jump_warn = 5.0
"#];

    fn hash_of(tree: &Toml) -> Result<String, CaseError> {
        let seed = tree
            .get("seed")
            .and_then(|s| s.as_integer())
            .map_or(1, |s| s as u64);
        case_hash(tree, seed)
    }

    #[derive(Clone, Debug)]
    enum Seg {
        Key(String),
        Index(usize),
    }

    fn show(path: &[Seg]) -> String {
        let mut s = String::new();
        for p in path {
            match p {
                Seg::Key(k) if s.is_empty() => s.push_str(k),
                Seg::Key(k) => s.push_str(&format!(".{k}")),
                Seg::Index(i) => s.push_str(&format!("[{i}]")),
            }
        }
        s
    }

    /// The leaves of the serialized typed case: scalars, arrays of scalars, and `null`.
    fn leaves(v: &Json, path: &mut Vec<Seg>, out: &mut Vec<(Vec<Seg>, Json)>) {
        let scalar_array = |a: &[Json]| a.iter().all(|x| !x.is_object()) && !a.is_empty();
        match v {
            Json::Object(m) => {
                for (k, x) in m {
                    path.push(Seg::Key(k.clone()));
                    leaves(x, path, out);
                    path.pop();
                }
            }
            Json::Array(a) if !scalar_array(a) => {
                for (i, x) in a.iter().enumerate() {
                    path.push(Seg::Index(i));
                    leaves(x, path, out);
                    path.pop();
                }
            }
            _ => out.push((path.clone(), v.clone())),
        }
    }

    fn to_toml(v: &Json) -> Toml {
        match v {
            Json::Bool(b) => Toml::Boolean(*b),
            Json::Number(n) if n.is_i64() || n.is_u64() => Toml::Integer(n.as_i64().unwrap()),
            Json::Number(n) => Toml::Float(n.as_f64().unwrap()),
            Json::String(s) => Toml::String(s.clone()),
            Json::Array(a) => Toml::Array(a.iter().map(to_toml).collect()),
            Json::Object(m) => {
                Toml::Table(m.iter().map(|(k, x)| (k.clone(), to_toml(x))).collect())
            }
            Json::Null => unreachable!("nulls are replaced by candidates"),
        }
    }

    /// Another value of the same kind.
    fn changed(v: &Toml) -> Toml {
        match v {
            Toml::Integer(i) => Toml::Integer(i + 1),
            Toml::Float(x) => Toml::Float(x * 1.5 + 0.25),
            Toml::String(s) => Toml::String(format!("{s}x")),
            Toml::Boolean(b) => Toml::Boolean(!b),
            Toml::Array(a) if !a.is_empty() => {
                let mut a = a.clone();
                a[0] = changed(&a[0]);
                Toml::Array(a)
            }
            other => other.clone(),
        }
    }

    fn put(tree: &mut Toml, path: &[Seg], v: Toml) {
        let mut at = tree;
        for (n, seg) in path.iter().enumerate() {
            let last = n + 1 == path.len();
            at = match seg {
                Seg::Key(k) => {
                    let t = at.as_table_mut().expect("a table on the path");
                    if last {
                        t.insert(k.clone(), v);
                        return;
                    }
                    t.entry(k.clone())
                        .or_insert_with(|| Toml::Table(Default::default()))
                }
                Seg::Index(i) => &mut at.as_array_mut().expect("an array on the path")[*i],
            };
        }
    }

    fn get<'a>(tree: &'a Toml, path: &[Seg]) -> Option<&'a Toml> {
        let mut at = tree;
        for seg in path {
            at = match seg {
                Seg::Key(k) => at.get(k.as_str())?,
                Seg::Index(i) => at.get(*i)?,
            };
        }
        Some(at)
    }

    /// Values for a key the case leaves out, most specific first.
    fn candidates() -> Vec<Toml> {
        let f = Toml::Float;
        let i = Toml::Integer;
        vec![
            f(1.25),
            i(3),
            Toml::String("x".into()),
            Toml::Boolean(true),
            Toml::Boolean(false),
            Toml::Array(vec![f(1.0), f(2.0), f(3.0)]),
            Toml::Array(vec![i(0), i(1)]),
            Toml::Array(vec![Toml::Array(vec![f(1.0), f(2.0), f(3.0)])]),
            Toml::Array(vec![Toml::Array(vec![i(0), i(1), i(2)])]),
        ]
    }

    fn cases() -> Vec<(String, Toml)> {
        let examples = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
        let mut out = Vec::new();
        for e in std::fs::read_dir(&examples).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_none_or(|x| x != "toml") {
                continue;
            }
            let text = std::fs::read_to_string(&p).unwrap();
            let tree = super::super::parse_tree(&text, &[]).unwrap();
            // cases only (examples/mobility.toml is a `selm mobility` input); the file
            // builders' keys are a group as written, covered by the structure builder
            if tree.get("integrator").is_none() || text.contains("file =") {
                continue;
            }
            out.push((p.display().to_string(), tree));
        }
        for (k, text) in CORPUS.iter().enumerate() {
            out.push((
                format!("CORPUS[{k}]"),
                super::super::parse_tree(text, &[]).unwrap(),
            ));
        }
        out
    }

    #[test]
    fn changing_any_key_of_any_table_changes_the_identity() {
        let mut checked = 0;
        let mut problems = Vec::new();
        for (name, tree) in cases() {
            let case =
                super::super::from_tree(tree.clone()).unwrap_or_else(|e| panic!("{name}: {e}"));
            let base = hash_of(&tree).unwrap();
            let typed = serde_json::to_value(&case).unwrap();
            let mut all = Vec::new();
            leaves(&typed, &mut Vec::new(), &mut all);
            for (path, value) in all {
                let key = show(&path);
                // a top-level table left out: its keys are checked where a case gives it
                let absent_table = path.len() == 1 && value.is_null();
                if key == "integrator.steps" || key.starts_with("sweep") || absent_table {
                    continue;
                }
                let tries: Vec<Toml> = match &value {
                    Json::Null => candidates(),
                    v => {
                        let v = to_toml(v);
                        // a key left out takes its typed default: give another value
                        vec![changed(get(&tree, &path).unwrap_or(&v))]
                    }
                };
                let mut moved = None;
                for t in &tries {
                    let mut other = tree.clone();
                    put(&mut other, &path, t.clone());
                    // a value of the key's type: the typed case reads it
                    if value.is_null() && super::super::from_tree(other.clone()).is_err() {
                        continue;
                    }
                    moved = Some(hash_of(&other).map(|h| h != base));
                    break;
                }
                checked += 1;
                match moved {
                    Some(Ok(true)) => {}
                    Some(Ok(false)) => {
                        problems.push(format!("{name}: {key} does not move the hash"))
                    }
                    Some(Err(e)) => problems.push(format!("{name}: {key}: {e}")),
                    None => problems.push(format!("{name}: {key}: no value of its type found")),
                }
            }
        }
        assert!(checked > 200, "only {checked} keys checked");
        assert!(problems.is_empty(), "{}", problems.join("\n"));
    }

    /// A minimal case, and where a registry's variant goes in it.
    const MINIMAL: &str = "version = 1\n[mesh]\ncells = [8, 8, 8]\nspacing = 1.0\n\
                           [integrator]\ndt = 1.0\nsteps = 1\n";

    /// Where a table goes in a case, its tag key and name, its keys.
    type Placed<'a> = (Vec<Seg>, Option<(&'a str, &'a str)>, &'a [&'a str]);

    /// Every key that each variant of each registry, each plain table and each of the
    /// case's own tables takes (from their serde types) moves the hash when given alone.
    #[test]
    fn every_key_of_every_variant_enters_the_identity() {
        use selm_core::model::{self as m, fields_of, table_keys};
        let base_tree = super::super::parse_tree(MINIMAL, &[]).unwrap();
        // (where the table goes, its tag key and name, its keys)
        let mut tables: Vec<Placed> = Vec::new();
        let key = |k: &str| Seg::Key(k.to_string());
        for n in m::Group::NAMES {
            let at = vec![key("particles"), Seg::Index(0)];
            tables.push((at, Some(("builder", n)), m::Group::keys_of(n).unwrap()));
        }
        for n in m::BondType::NAMES {
            let at = vec![key("bonds"), key("b")];
            tables.push((at, Some(("type", n)), m::BondType::keys_of(n).unwrap()));
        }
        for n in m::AngleType::NAMES {
            let at = vec![key("angles"), key("a")];
            tables.push((at, Some(("type", n)), m::AngleType::keys_of(n).unwrap()));
        }
        for n in m::PairType::NAMES {
            let at = vec![key("pairs"), key("p")];
            tables.push((at, Some(("type", n)), m::PairType::keys_of(n).unwrap()));
        }
        for n in m::ShearSpec::NAMES {
            tables.push((
                vec![key("shear")],
                Some(("protocol", n)),
                m::ShearSpec::keys_of(n).unwrap(),
            ));
        }
        for t in ["mesh", "fluid", "guards"] {
            tables.push((vec![key(t)], None, table_keys(t).unwrap()));
        }
        tables.push((
            vec![key("external_force"), Seg::Index(0)],
            None,
            table_keys("external_force").unwrap(),
        ));
        tables.push((
            vec![key("integrator")],
            None,
            fields_of::<super::super::IntegratorConfig>(),
        ));
        tables.push((
            vec![key("analysis")],
            None,
            fields_of::<super::super::AnalysisConfig>(),
        ));
        tables.push((
            vec![key("checkpoint")],
            None,
            fields_of::<super::super::CheckpointConfig>(),
        ));
        let output_keys: Vec<&str> = super::super::output_keys().to_vec();
        tables.push((vec![key("output")], None, &output_keys));
        // the case's own keys that are no table of the list (version, name, seed, ...)
        let root: Vec<&str> = fields_of::<super::super::Case>()
            .iter()
            .copied()
            .filter(|k| *k != "sweep" && !tables.iter().any(|(at, _, _)| show(&at[..1]) == *k))
            .collect();
        assert!(root.contains(&"seed"), "{root:?}");
        tables.push((Vec::new(), None, &root));
        let mut problems = Vec::new();
        let mut checked = 0;
        for (at, tag, keys) in &tables {
            // the table with its tag alone (arrays of tables as one element)
            let mut tree = base_tree.clone();
            let mut table = toml::Table::new();
            if let Some((k, n)) = tag {
                table.insert(k.to_string(), Toml::String(n.to_string()));
            }
            // the keys version 1 requires of these tables
            let required: &[(&str, Toml)] = match show(at).as_str() {
                "bonds.b" | "angles.a" => &[("stiffness", Toml::Float(1.0))],
                "external_force[0]" => &[(
                    "force",
                    Toml::Array(vec![Toml::Float(0.0), Toml::Float(0.0), Toml::Float(1.0)]),
                )],
                "checkpoint" => &[("every", Toml::Integer(1))],
                _ => &[],
            };
            for (k, v) in required {
                table.insert(k.to_string(), v.clone());
            }
            if at.is_empty() {
                // the root: the minimal case itself
            } else if let Some(Seg::Index(_)) = at.last() {
                put(
                    &mut tree,
                    &at[..at.len() - 1],
                    Toml::Array(vec![Toml::Table(table)]),
                );
            } else {
                let keep = get(&tree, at).and_then(|t| t.as_table()).cloned();
                let mut merged = keep.unwrap_or_default();
                merged.extend(table);
                put(&mut tree, at, Toml::Table(merged));
            }
            let base = hash_of(&tree).ok();
            for k in keys.iter() {
                let path: Vec<Seg> = at.iter().cloned().chain([key(k)]).collect();
                if show(&path) == "integrator.steps" {
                    continue;
                }
                let tries = match get(&tree, &path) {
                    Some(v) => vec![changed(v)],
                    None => candidates(),
                };
                // the hashes of the values that are read (a default given is no change)
                let hashes: Vec<String> = tries
                    .iter()
                    .filter_map(|t| {
                        let mut other = tree.clone();
                        put(&mut other, &path, t.clone());
                        hash_of(&other).ok()
                    })
                    .collect();
                checked += 1;
                let name = tag.map_or(String::new(), |(_, n)| format!(" ({n})"));
                let moved = match &base {
                    Some(b) => hashes.iter().any(|h| h != b),
                    // a table version 1 cannot read with its tag alone: read at all
                    None => !hashes.is_empty(),
                };
                if hashes.is_empty() {
                    problems.push(format!("{}{name}: no value is read", show(&path)));
                } else if !moved {
                    problems.push(format!("{}{name} does not move the hash", show(&path)));
                }
            }
        }
        assert!(checked > 100, "only {checked} keys checked");
        assert!(problems.is_empty(), "{}", problems.join("\n"));
    }

    /// Every writer of the registry has its `[output]` key in the identity: a version-1
    /// writer's interval always (given or default, so that old hashes stay), a later one's
    /// only when given.
    #[test]
    fn every_writer_enters_the_identity_as_its_version_says() {
        let tree = super::super::parse_tree(MINIMAL, &[]).unwrap();
        let base = hash_of(&tree).unwrap();
        for k in crate::output::WRITERS {
            let mut other = tree.clone();
            put(
                &mut other,
                &[Seg::Key("output".into()), Seg::Key(k.key())],
                Toml::Integer(k.default_every as i64),
            );
            let same = hash_of(&other).unwrap() == base;
            assert_eq!(same, k.version_one, "{}: its default given", k.name);
            put(
                &mut other,
                &[Seg::Key("output".into()), Seg::Key(k.key())],
                Toml::Integer(k.default_every as i64 + 7),
            );
            assert_ne!(hash_of(&other).unwrap(), base, "{}", k.name);
        }
    }
}
