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

/// Times and values of a relaxation modulus, checked: the same length, at least 2, times
/// ascending from >= 0.
fn modulus_series(
    t: &PyReadonlyArray1<'_, f64>,
    g: &PyReadonlyArray1<'_, f64>,
) -> PyResult<(Vec<f64>, Vec<f64>)> {
    let (t, g) = (finite_series("t", t)?, finite_series("g", g)?);
    if t.len() != g.len() || t.len() < 2 {
        return Err(PyValueError::new_err(format!(
            "t and g: {} and {} samples; give two series of the same length, at least 2",
            t.len(),
            g.len()
        )));
    }
    if t[0] < 0.0 || t.windows(2).any(|w| w[1] <= w[0]) {
        return Err(PyValueError::new_err("t: give ascending times from >= 0"));
    }
    Ok((t, g))
}

/// dynamic_moduli(t, g, omega, oversample=1) -> (G', G''): the i-Rheo transform of G(t)
/// (what summary.json's green_kubo storage/loss_modulus are; oversample > 1 through a natural
/// cubic spline).
#[pyfunction]
#[pyo3(signature = (t, g, omega, oversample = 1))]
pub(crate) fn dynamic_moduli<'py>(
    py: Python<'py>,
    t: PyReadonlyArray1<'py, f64>,
    g: PyReadonlyArray1<'py, f64>,
    omega: PyReadonlyArray1<'py, f64>,
    oversample: usize,
) -> PyResult<MeanAndError<'py>> {
    let (t, g) = modulus_series(&t, &g)?;
    let w = finite_series("omega", &omega)?;
    if w.iter().any(|x| *x <= 0.0) {
        return Err(PyValueError::new_err(
            "omega: give frequencies > 0 [rad/ns]",
        ));
    }
    let m = selm_core::rheology::dynamic_moduli(&t, &g, &w, oversample.max(1));
    Ok((
        numpy::PyArray1::from_vec(py, m.iter().map(|x| x.0).collect()),
        numpy::PyArray1::from_vec(py, m.iter().map(|x| x.1).collect()),
    ))
}

/// maxwell_modes(t, g, per_decade=8) -> (tau, g): Maxwell modes fitted to G(t) by
/// non-negative least squares (summary.json's green_kubo.maxwell).
#[pyfunction]
#[pyo3(signature = (t, g, per_decade = 8))]
pub(crate) fn maxwell_modes<'py>(
    py: Python<'py>,
    t: PyReadonlyArray1<'py, f64>,
    g: PyReadonlyArray1<'py, f64>,
    per_decade: usize,
) -> PyResult<MeanAndError<'py>> {
    let (t, g) = modulus_series(&t, &g)?;
    if per_decade == 0 {
        return Err(PyValueError::new_err("per_decade: give at least 1"));
    }
    let m = selm_core::rheology::maxwell_modes(&t, &g, per_decade);
    Ok((
        numpy::PyArray1::from_vec(py, m.tau),
        numpy::PyArray1::from_vec(py, m.g),
    ))
}

/// laos(t, stress, gamma0, omega, start=0) -> str: the LAOS analysis (summary.json's, as
/// JSON) of the stress records (t, and an (n, 6) array in Voigt order xx, yy, zz, xy, xz, yz)
/// under the strain gamma0 sin(omega (t - start)) from `start` to one record spacing past
/// the last record.
#[pyfunction]
#[pyo3(signature = (t, stress, gamma0, omega, start = 0.0))]
pub(crate) fn laos(
    t: PyReadonlyArray1<'_, f64>,
    stress: PyReadonlyArray2<'_, f64>,
    gamma0: f64,
    omega: f64,
    start: f64,
) -> PyResult<String> {
    let t = finite_series("t", &t)?;
    let s = stress.as_array();
    if s.ncols() != 6 || s.nrows() != t.len() {
        return Err(PyValueError::new_err(format!(
            "stress: shape ({}, {}); give ({}, 6), Voigt order xx, yy, zz, xy, xz, yz",
            s.nrows(),
            s.ncols(),
            t.len()
        )));
    }
    let rows: Vec<[f64; 6]> = s
        .outer_iter()
        .map(|r| std::array::from_fn(|c| r[c]))
        .collect();
    if rows.iter().flatten().any(|x| !x.is_finite()) {
        return Err(PyValueError::new_err("stress: not finite"));
    }
    for (name, v) in [("gamma0", gamma0), ("omega", omega)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(PyValueError::new_err(format!(
                "{name}: {v}; give a number > 0"
            )));
        }
    }
    // the records stand for the window [start, last + one spacing)
    let (first, end) = (
        t.first().copied().unwrap_or(start),
        t.last().copied().unwrap_or(start),
    );
    let spacing = if t.len() > 1 {
        (end - first) / (t.len() - 1) as f64
    } else {
        0.0
    };
    let seg = selm_core::shear::Segment::Oscillatory {
        amplitude: gamma0,
        omega,
        decay: 0.0,
        duration: (end + spacing - start).max(f64::MIN_POSITIVE),
    };
    let a = selm_core::segments::analyse(&[seg], start, &t, &rows);
    Ok(selm_io::summary::segment_json(&a[0]).to_string())
}
