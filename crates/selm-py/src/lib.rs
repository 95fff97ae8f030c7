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
//! arrays), `writers` (the outputs a run is given).

mod analysis;
mod forces;
mod mobility;
mod model;
mod simulation;
mod value;
mod writers;

use numpy::{PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use selm_core::{KernelKind, Vec3};

pyo3::create_exception!(
    selm,
    CaseError,
    PyValueError,
    "A case (file, overrides or parameters) that cannot be run: the message names the key \
     path, the value and the fix, in the words of the selm command."
);
pyo3::create_exception!(
    selm,
    RunStopped,
    PyRuntimeError,
    "A run that stopped on an error of its physics (a FENE bond past r0, a step that ran \
     away, a non-finite value): the message is the diagnosis and what to change."
);

/// (N, 3) float64 array -> positions, naming the argument in the error.
pub(crate) fn vec3s(name: &str, a: &PyReadonlyArray2<'_, f64>) -> PyResult<Vec<Vec3>> {
    let shape = a.shape();
    if shape.len() != 2 || shape[1] != 3 {
        return Err(PyValueError::new_err(format!(
            "{name}: an array of shape (N, 3) is needed, not {shape:?}"
        )));
    }
    let view = a.as_array();
    let mut out = Vec::with_capacity(shape[0]);
    for (i, row) in view.outer_iter().enumerate() {
        let p = [row[0], row[1], row[2]];
        if !p.iter().all(|x| x.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "{name}[{i}]: {p:?} is not finite"
            )));
        }
        out.push(p);
    }
    Ok(out)
}

pub(crate) fn array<'py>(py: Python<'py>, v: &[Vec3]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = v.iter().flatten().copied().collect();
    numpy::PyArray1::from_vec(py, flat)
        .reshape([v.len(), 3])
        .expect("3 columns")
}

pub(crate) fn matrix<'py>(py: Python<'py>, m: &[[f64; 3]; 3]) -> Bound<'py, PyArray2<f64>> {
    array(py, m)
}

pub(crate) fn kernel_named(name: &str) -> PyResult<KernelKind> {
    KernelKind::from_name(name).ok_or_else(|| {
        let names: Vec<&str> = KernelKind::ALL.iter().map(|k| k.name()).collect();
        PyValueError::new_err(format!(
            "kernel: \"{name}\" is not known; use one of {names:?}"
        ))
    })
}

/// The threads a simulation or an operator works on (all cores by default); the numbers
/// do not depend on their count.
pub(crate) fn thread_pool(threads: Option<usize>) -> PyResult<rayon::ThreadPool> {
    if threads == Some(0) {
        return Err(PyValueError::new_err(
            "threads: 0; give at least 1 (or None for all cores)",
        ));
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| PyRuntimeError::new_err(format!("threads: the thread pool cannot start: {e}")))
}

#[pymodule]
fn _selm(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<mobility::Mobility>()?;
    m.add_class::<simulation::Simulation>()?;
    m.add_class::<forces::Forces>()?;
    m.add_function(wrap_pyfunction!(analysis::blocking, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::steady_shear, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::oscillatory_moduli, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::replica_mean, m)?)?;
    // the names of the core's registries, by the key that picks a variant (the tests check
    // that python/selm/model.py has a class for each)
    let registries = pyo3::types::PyDict::new(m.py());
    registries.set_item("builder", selm_core::model::Group::NAMES)?;
    registries.set_item("bond type", selm_core::model::BondType::NAMES)?;
    registries.set_item("angle type", selm_core::model::AngleType::NAMES)?;
    registries.set_item("shear protocol", selm_core::model::ShearSpec::NAMES)?;
    registries.set_item("pair type", selm_core::model::PairType::NAMES)?;
    m.add("_REGISTRIES", registries)?;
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
