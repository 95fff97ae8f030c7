//! A [`Model`] read from any serde data tree of the case file's system tables (`seed`,
//! `[mesh]`, `[fluid]`, `[integrator]` with `regime`, `scheme`, `drift`, `dt`, `[bonds.*]`,
//! `[angles.*]`, `[[particles]]`, `[[external_force]]`, `[shear]`, `[guards]`): what a
//! front end that is not a TOML file hands over (the Python package's `selm.Model`). The
//! errors name the key path as the case file's do ([`schema_error`], shared with the CLI).

use super::{AngleType, BondType, Group, PairType, ShearSpec};
use super::{
    ExternalForce, FluidSpec, GuardsSpec, IntegratorSpec, MeshSpec, Model, ModelError, RegimeName,
};
use crate::integrate::{Drift, SchemeKind};
use serde::Deserialize;
use std::collections::BTreeMap;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Tables {
    /// The description's version ([`super::VERSIONS`]; absent: 1, what a tree without it
    /// always meant).
    #[serde(default = "version_one")]
    version: i64,
    seed: u64,
    mesh: MeshSpec,
    #[serde(default)]
    fluid: FluidSpec,
    integrator: IntegratorTable,
    #[serde(default)]
    bonds: BTreeMap<String, BondType>,
    #[serde(default)]
    angles: BTreeMap<String, AngleType>,
    #[serde(default)]
    pairs: BTreeMap<String, PairType>,
    #[serde(default)]
    particles: Vec<Group>,
    #[serde(default)]
    external_force: Vec<ExternalForce>,
    #[serde(default)]
    shear: Option<ShearSpec>,
    #[serde(default)]
    guards: GuardsSpec,
}

fn version_one() -> i64 {
    1
}

/// The keys of a model's plain tables (`mesh`, `fluid`, `integrator`, `guards`,
/// `external_force`; `None` for another name), for front ends that mirror them.
pub fn table_keys(table: &str) -> Option<&'static [&'static str]> {
    use crate::tagged::fields_of;
    Some(match table {
        "mesh" => fields_of::<MeshSpec>(),
        "fluid" => fields_of::<FluidSpec>(),
        "integrator" => fields_of::<IntegratorTable>(),
        "guards" => fields_of::<GuardsSpec>(),
        "external_force" => fields_of::<ExternalForce>(),
        _ => return None,
    })
}

/// `[integrator]` without the run's length (a front end steps as far as it likes).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct IntegratorTable {
    #[serde(default)]
    regime: RegimeName,
    #[serde(default)]
    scheme: SchemeKind,
    #[serde(default)]
    drift: Option<Drift>,
    dt: f64,
}

impl Model {
    /// Reads the system tables from `d`; the error names the key path and the fix.
    pub fn read<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Model, ModelError> {
        let t: Tables = serde_path_to_error::deserialize(d)
            .map_err(|e| schema_error(&e.path().to_string(), &e.into_inner().to_string()))?;
        if !super::VERSIONS.contains(&t.version) {
            return Err(super::version_error(t.version));
        }
        let integrator = IntegratorSpec {
            regime: t.integrator.regime,
            scheme: t.integrator.scheme,
            drift: t.integrator.drift,
            dt: t.integrator.dt,
        }
        .of_version(t.version);
        Ok(Model {
            seed: t.seed,
            mesh: t.mesh,
            fluid: t.fluid,
            integrator,
            bonds: t.bonds,
            angles: t.angles,
            pairs: t.pairs,
            particles: t.particles,
            external_force: t.external_force,
            shear: t.shear,
            guards: t.guards,
        })
    }
}

/// A serde error at `path` as a [`ModelError`] with the fix a reader needs: a choice among
/// names lists the names, an unknown key says to remove it, a missing one to add it.
pub fn schema_error(path: &str, inner: &str) -> ModelError {
    let (path, inner) = super::split_path(path, &super::clean(inner));
    let message = if let Some(rest) = inner.strip_prefix("unknown variant `") {
        // a choice among names: say it as the other choices do
        let (name, expected) = rest.split_once('`').unwrap_or((rest, ""));
        let names: Vec<String> = expected
            .split('`')
            .skip(1)
            .step_by(2)
            .map(|n| format!("\"{n}\""))
            .collect();
        format!(
            "\"{name}\" is not known; use {} (see docs/case-file.md)",
            names.join(", ")
        )
    } else if inner.starts_with("unknown field") {
        format!("{inner}; remove or rename the key (see docs/case-file.md)")
    } else if inner.starts_with("missing field") {
        format!("{inner}; add it (see docs/case-file.md)")
    } else {
        format!("{inner} (see docs/case-file.md)")
    };
    ModelError {
        path: if path.is_empty() {
            "(top level)".into()
        } else {
            path
        },
        message,
    }
}
