//! Conversions at the boundary: numpy arrays to and from positions and matrices (checked:
//! shape and finiteness, naming the argument), kernel names, and the thread pool a
//! simulation or an operator works on.

use numpy::{PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use selm_core::{KernelKind, Vec3};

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
    name.parse()
        .map_err(|e| PyValueError::new_err(format!("kernel: {e}")))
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
