//! Rheology of arrays a user already has (the core's `rheology`: blocking errors,
//! steady-shear eta_p and Psi_1 (eqs. 8.9, 8.10), oscillatory G' and G'' (eq. 8.24),
//! replica means).

use numpy::{PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// A 1-D float64 series, finite, naming the argument in the error.
fn finite_series(name: &str, a: &PyReadonlyArray1<'_, f64>) -> PyResult<Vec<f64>> {
    let v: Vec<f64> = a.as_array().iter().copied().collect();
    if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{name}[{i}]: {x} is not finite"
        )));
    }
    Ok(v)
}

fn estimate(e: selm_core::rheology::Estimate) -> (f64, f64) {
    (e.mean, e.se)
}

/// blocking(series) -> (mean, se): the mean of a time-correlated series and its standard
/// error by Flyvbjerg-Petersen blocking (what summary.json's analysis uses).
#[pyfunction]
pub(crate) fn blocking(series: PyReadonlyArray1<'_, f64>) -> PyResult<(f64, f64)> {
    let x = finite_series("series", &series)?;
    if x.len() < 2 {
        return Err(PyValueError::new_err("series: give at least 2 samples"));
    }
    Ok(estimate(selm_core::rheology::blocking(&x)))
}

/// steady_shear(sigma13, n1, rate) -> dict: eta_p = <sigma_13>/rate and Psi_1 =
/// <sigma_11 - sigma_33>/rate^2, each (mean, se) by blocking, and the samples used.
#[pyfunction]
pub(crate) fn steady_shear<'py>(
    py: Python<'py>,
    sigma13: PyReadonlyArray1<'py, f64>,
    n1: PyReadonlyArray1<'py, f64>,
    rate: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let (s, n) = (
        finite_series("sigma13", &sigma13)?,
        finite_series("n1", &n1)?,
    );
    if s.len() != n.len() || s.len() < 2 {
        return Err(PyValueError::new_err(format!(
            "sigma13 and n1: {} and {} samples; give two series of the same length, at least 2",
            s.len(),
            n.len()
        )));
    }
    if !(rate.is_finite() && rate != 0.0) {
        return Err(PyValueError::new_err(format!(
            "rate: {rate}; give the shear rate [1/ns], not 0"
        )));
    }
    let r = selm_core::rheology::steady_shear(&s, &n, rate);
    let d = PyDict::new(py);
    d.set_item("eta_p", estimate(r.eta_p))?;
    d.set_item("psi_1", estimate(r.psi_1))?;
    d.set_item("samples", r.samples)?;
    Ok(d)
}

/// oscillatory_moduli(t, sigma13, gamma0, omega, start=0.0, t_min=0.0) -> dict: G' and
/// G'' by least squares of sigma_13 = gamma0 [G' sin(w (t - start)) + G'' cos(w (t -
/// start))] over t >= t_min, each (mean, se), the samples and the periods covered.
#[pyfunction]
#[pyo3(signature = (t, sigma13, gamma0, omega, start = 0.0, t_min = 0.0))]
pub(crate) fn oscillatory_moduli<'py>(
    py: Python<'py>,
    t: PyReadonlyArray1<'py, f64>,
    sigma13: PyReadonlyArray1<'py, f64>,
    gamma0: f64,
    omega: f64,
    start: f64,
    t_min: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let (t, s) = (finite_series("t", &t)?, finite_series("sigma13", &sigma13)?);
    if t.len() != s.len() {
        return Err(PyValueError::new_err(format!(
            "t and sigma13: {} and {} samples; give series of the same length",
            t.len(),
            s.len()
        )));
    }
    if t.iter().filter(|x| **x >= t_min).count() < 4 {
        return Err(PyValueError::new_err(format!(
            "t_min = {t_min}: fewer than 4 samples at or after it"
        )));
    }
    let m = selm_core::rheology::oscillatory_moduli(&t, &s, gamma0, omega, start, t_min);
    let d = PyDict::new(py);
    d.set_item("storage_modulus", estimate(m.storage))?;
    d.set_item("loss_modulus", estimate(m.loss))?;
    d.set_item("samples", m.samples)?;
    d.set_item("periods", m.periods)?;
    Ok(d)
}

/// Pointwise means and their errors.
type MeanAndError<'py> = (
    Bound<'py, numpy::PyArray1<f64>>,
    Bound<'py, numpy::PyArray1<f64>>,
);

/// replica_mean(replicas) -> (mean, se): pointwise over the rows of an (R, T) array of
/// independent replicas' series (se = spread / sqrt(R)).
#[pyfunction]
pub(crate) fn replica_mean<'py>(
    py: Python<'py>,
    replicas: PyReadonlyArray2<'py, f64>,
) -> PyResult<MeanAndError<'py>> {
    let rows: Vec<Vec<f64>> = replicas
        .as_array()
        .outer_iter()
        .map(|r| r.iter().copied().collect())
        .collect();
    if rows.len() < 2 {
        return Err(PyValueError::new_err(format!(
            "replicas: {} rows; give an (R, T) array with R >= 2",
            rows.len()
        )));
    }
    let e = selm_core::rheology::replica_mean(&rows);
    Ok((
        numpy::PyArray1::from_vec(py, e.iter().map(|x| x.mean).collect()),
        numpy::PyArray1::from_vec(py, e.iter().map(|x| x.se).collect()),
    ))
}
