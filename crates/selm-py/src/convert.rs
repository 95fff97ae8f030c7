//! Conversions at the boundary: numpy arrays to and from positions and matrices (checked:
//! shape and finiteness, naming the argument), kernel names, and the thread pool a
//! simulation or an operator works on.

use numpy::{PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyMemoryError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use selm_core::{KernelKind, Vec3};

/// An (N, 3) array of real numbers -> positions or forces, naming the argument in the
/// error: a float64 array as it is, an array of another integer or float dtype or a nested
/// sequence of numbers converted (`numpy.asarray(a, dtype=float64)`); booleans, complex
/// numbers, strings and other objects refused with what was given.
pub(crate) fn vec3s(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vec<Vec3>> {
    if let Ok(a) = obj.extract::<PyReadonlyArray2<'_, f64>>() {
        return rows(name, &a);
    }
    let given = || -> String {
        let dtype = obj
            .getattr("dtype")
            .and_then(|d| d.str().map(|s| s.to_string()))
            .ok();
        let kind = obj.get_type().name().map_or("?".into(), |n| n.to_string());
        match dtype {
            Some(d) => format!("a {kind} of dtype {d}"),
            None => format!("a {kind}"),
        }
    };
    let fix = "give a float64 numpy array of shape (N, 3)";
    if let Ok(kind) = obj
        .getattr("dtype")
        .and_then(|d| d.getattr("kind"))
        .and_then(|k| k.extract::<String>())
    {
        if !matches!(kind.as_str(), "i" | "u" | "f") {
            return Err(PyTypeError::new_err(format!(
                "{name}: {} holds no real coordinates; {fix}",
                given()
            )));
        }
    }
    let np = obj.py().import("numpy")?;
    let converted = np.call_method1("asarray", (obj, "float64")).map_err(|e| {
        PyTypeError::new_err(format!(
            "{name}: {} is not an array of numbers ({e}); {fix}",
            given()
        ))
    })?;
    let shape: Vec<usize> = converted.getattr("shape")?.extract()?;
    if shape.is_empty() {
        // a scalar (None reads as NaN): no array at all
        return Err(PyTypeError::new_err(format!(
            "{name}: {} is not an array of numbers; {fix}",
            given()
        )));
    }
    if shape.len() != 2 || shape[1] != 3 {
        return Err(PyValueError::new_err(format!(
            "{name}: an array of shape (N, 3) is needed, not {shape:?}"
        )));
    }
    let a = converted.extract::<PyReadonlyArray2<'_, f64>>()?;
    rows(name, &a)
}

/// The rows of an (N, 3) float64 array, each finite.
fn rows(name: &str, a: &PyReadonlyArray2<'_, f64>) -> PyResult<Vec<Vec3>> {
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

/// A whole number >= 0 from Python (a size, a step count, a seed, a thread count). Refused
/// with a TypeError, which pyo3 prefixes with the argument's name: "argument 'steps': -5 is
/// negative; give a whole number >= 0" (a plain u64 argument would say only "can't convert
/// negative int to unsigned").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Whole(pub u64);

impl<'a, 'py> FromPyObject<'a, 'py> for Whole {
    type Error = PyErr;

    fn extract(obj: pyo3::Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let v: i128 = obj.extract().map_err(|_| {
            PyTypeError::new_err(format!(
                "{} is not a whole number; give an int >= 0",
                obj.repr().map_or("?".into(), |r| r.to_string())
            ))
        })?;
        if v < 0 {
            return Err(PyTypeError::new_err(format!(
                "{v} is negative; give a whole number >= 0"
            )));
        }
        u64::try_from(v)
            .map(Whole)
            .map_err(|_| PyTypeError::new_err(format!("{v} is too large; give at most 2^64 - 1")))
    }
}

/// Positions (as [`vec3s`] reads them) that are finite and near the cell of `lengths`
/// ([`selm_core::geom::far_position`]): the check a simulation's positions get.
pub(crate) fn positions_in(
    name: &str,
    obj: &Bound<'_, PyAny>,
    lengths: [f64; 3],
) -> PyResult<Vec<Vec3>> {
    let x = vec3s(name, obj)?;
    if let Some((i, p, why)) = selm_core::geom::far_position(&x, lengths) {
        return Err(PyValueError::new_err(format!(
            "{name}[{i}]: {p:?} is not allowed: {why}"
        )));
    }
    Ok(x)
}

/// Refuses, before allocating, `bytes` more than this process may use (the CLI's memory
/// budget: the cgroup's limit, the available memory, the address-space limit, for
/// `threads` threads): a MemoryError naming what needs it, how much, and the fix.
pub(crate) fn within_budget(what: &str, bytes: u64, threads: usize, fix: &str) -> PyResult<()> {
    if let Some(b) = selm_io::host::memory_budget(threads) {
        if bytes > b.bytes {
            return Err(PyMemoryError::new_err(format!(
                "{what} needs about {}, more than the {} this process may use ({}); {fix}",
                selm_core::error::bytes(bytes),
                selm_core::error::bytes(b.bytes),
                b.source
            )));
        }
    }
    Ok(())
}

pub(crate) fn kernel_named(name: &str) -> PyResult<KernelKind> {
    name.parse()
        .map_err(|e| PyValueError::new_err(format!("kernel: {e}")))
}

/// The threads a simulation or an operator works on: all cores by default; 0 refused; more
/// than the machine runs at once capped to its cores with a warning, as `selm run
/// --threads` does (the numbers do not depend on the count).
pub(crate) fn thread_count(py: Python<'_>, threads: Option<Whole>) -> PyResult<usize> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    match threads.map(|t| usize::try_from(t.0).unwrap_or(usize::MAX)) {
        None => Ok(cores),
        Some(0) => Err(PyValueError::new_err(
            "threads: 0; give at least 1 (or None for all cores)",
        )),
        Some(t) if t > cores => {
            let category = py.get_type::<pyo3::exceptions::PyRuntimeWarning>();
            let text = std::ffi::CString::new(format!(
                "threads: {t}: this machine runs {cores} thread(s) at once; using {cores}"
            ))
            .unwrap_or_else(|_| c"threads: capped to the cores".into());
            PyErr::warn(py, &category, &text, 2)?;
            Ok(cores)
        }
        Some(t) => Ok(t),
    }
}

/// A pool of [`thread_count`] workers.
pub(crate) fn thread_pool(py: Python<'_>, threads: Option<Whole>) -> PyResult<rayon::ThreadPool> {
    let n = thread_count(py, threads)?;
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .map_err(|e| PyRuntimeError::new_err(format!("threads: the thread pool cannot start: {e}")))
}
