//! The Python module `selm._selm` (re-exported by the package `selm`, python/selm): the
//! mobility operators of the method (`Mobility`, libMobility-shaped) and simulations
//! (`Simulation`) of a TOML case (read by the same code as `selm run`: the same case and
//! seed give the same numbers) or of a `selm.Model` built in code (read and validated by
//! the core's `Model`), with numpy arrays in and out. Errors raise `selm.CaseError` (the
//! key path, value and fix) and `selm.RunStopped` (the diagnosis of a stopped run). Long
//! calls release the GIL.
//!
//! Modules: `mobility` (the operators), `simulation` (the class, its runs and outputs),
//! `model` (the description a script builds: the core's model types read from the
//! package's dataclasses), `forces` (forces written in Python), `analysis` (rheology of
//! arrays), `writers` (the outputs a run is given); at the bottom `convert` (numpy arrays,
//! kernel names, thread pools) and `errors` (the exceptions).

mod analysis;
mod convert;
mod errors;
mod forces;
mod mobility;
mod model;
mod simulation;
mod strain;
mod value;
mod writers;

use errors::{CaseError, RunStopped};
use pyo3::prelude::*;
use selm_core::KernelKind;

#[pymodule]
fn _selm(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<mobility::Mobility>()?;
    m.add_class::<simulation::Simulation>()?;
    m.add_class::<simulation::Forces>()?;
    m.add_function(wrap_pyfunction!(analysis::blocking, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::steady_shear, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::oscillatory_moduli, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::replica_mean, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::dynamic_moduli, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::maxwell_modes, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::laos, m)?)?;
    // the names of the core's registries, by the key that picks a variant (the tests check
    // that python/selm/model.py has a class for each)
    let registries = pyo3::types::PyDict::new(m.py());
    registries.set_item("builder", selm_core::model::Group::NAMES)?;
    registries.set_item("bond type", selm_core::model::BondType::NAMES)?;
    registries.set_item("angle type", selm_core::model::AngleType::NAMES)?;
    registries.set_item("shear protocol", selm_core::model::ShearSpec::NAMES)?;
    registries.set_item("pair type", selm_core::model::PairType::NAMES)?;
    registries.set_item("shear segment", selm_core::model::SegmentType::NAMES)?;
    m.add("_REGISTRIES", registries)?;
    // the keys each variant of each registry takes, and the plain tables' keys: the schema
    // the dataclasses of python/selm/model.py are checked against
    let schema = pyo3::types::PyDict::new(m.py());
    let variants = |names: &[&str], keys: fn(&str) -> Option<&'static [&'static str]>| {
        let d = pyo3::types::PyDict::new(m.py());
        for n in names {
            d.set_item(n, keys(n).unwrap_or_default().to_vec())?;
        }
        PyResult::Ok(d)
    };
    use selm_core::model as sm;
    schema.set_item("builder", variants(sm::Group::NAMES, sm::Group::keys_of)?)?;
    schema.set_item(
        "bond type",
        variants(sm::BondType::NAMES, sm::BondType::keys_of)?,
    )?;
    schema.set_item(
        "angle type",
        variants(sm::AngleType::NAMES, sm::AngleType::keys_of)?,
    )?;
    schema.set_item(
        "shear protocol",
        variants(sm::ShearSpec::NAMES, sm::ShearSpec::keys_of)?,
    )?;
    schema.set_item(
        "pair type",
        variants(sm::PairType::NAMES, sm::PairType::keys_of)?,
    )?;
    schema.set_item(
        "shear segment",
        variants(sm::SegmentType::NAMES, sm::SegmentType::keys_of)?,
    )?;
    let tables = pyo3::types::PyDict::new(m.py());
    for t in ["mesh", "fluid", "integrator", "guards", "external_force"] {
        tables.set_item(t, sm::table_keys(t).unwrap_or_default().to_vec())?;
    }
    schema.set_item("tables", tables)?;
    m.add("_SCHEMA", schema)?;
    // the writer registry: (name, class, default interval) of each writer
    m.add(
        "_WRITERS",
        selm_io::output::WRITERS
            .iter()
            .map(|k| (k.name, k.class(), k.default_every))
            .collect::<Vec<_>>(),
    )?;
    m.add("BOLTZMANN", selm_core::units::BOLTZMANN)?;
    m.add("WATER_VISCOSITY", selm_core::units::WATER_VISCOSITY)?;
    m.add("WATER_DENSITY", selm_core::units::WATER_DENSITY)?;
    m.add("CaseError", m.py().get_type::<CaseError>())?;
    m.add("RunStopped", m.py().get_type::<RunStopped>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    // the optional cargo features this build has (selm.writers.H5md needs "h5md")
    let mut features: Vec<&str> = Vec::new();
    if cfg!(feature = "h5md") {
        features.push("h5md");
    }
    m.add("FEATURES", features)?;
    m.add(
        "KERNELS",
        KernelKind::ALL.iter().map(|k| k.name()).collect::<Vec<_>>(),
    )?;
    Ok(())
}
