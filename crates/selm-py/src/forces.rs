//! Forces written in Python: a callable `f(positions)` as a term of the core's force list
//! (the `Force` trait: it accumulates into the buffer and returns its energy; declared
//! with a virial, it enters the stress of eq. 8.6), and `sim.forces`, the list of a
//! simulation's terms that such a force is appended to.

use crate::simulation::Simulation;
use crate::{array, vec3s};
use numpy::{PyArray2, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use selm_core::forces::{Force, ForceError, Mat3};
use selm_core::{Cell, Vec3};
use std::sync::{Arc, Mutex};

/// Where a Python force keeps the exception it raised, for `run` to raise again.
pub(crate) type Raised = Arc<Mutex<Option<PyErr>>>;

/// A force written in Python: `f(positions)` returns forces, `(forces, energy)` or, for a
/// term declared with a virial, `(forces, energy, virial)`; called with the wrapped (N, 3)
/// positions each time the scheme evaluates forces (once a step for Euler-Maruyama, twice
/// for the midpoint scheme) and, with a virial, when the stress is computed.
pub(crate) struct PythonForce {
    pub name: String,
    pub callable: Py<PyAny>,
    pub virial: bool,
    pub raised: Raised,
}

/// What one call returned.
struct Returned {
    energy: f64,
    virial: Option<Mat3>,
}

impl PythonForce {
    fn call(&self, py: Python<'_>, positions: &[Vec3], forces: &mut [Vec3]) -> PyResult<Returned> {
        let name = &self.name;
        let r = self.callable.bind(py).call1((array(py, positions),))?;
        let want = if self.virial {
            "(forces, energy, virial)"
        } else {
            "forces, or (forces, energy)"
        };
        let (f, energy, virial) = match r.cast::<PyTuple>() {
            Ok(t) if t.len() == 2 && !self.virial => {
                (t.get_item(0)?, t.get_item(1)?.extract::<f64>()?, None)
            }
            Ok(t) if t.len() == 3 && self.virial => (
                t.get_item(0)?,
                t.get_item(1)?.extract::<f64>()?,
                Some(t.get_item(2)?),
            ),
            Ok(t) => {
                return Err(PyValueError::new_err(format!(
                    "force \"{name}\": returned a tuple of {}; return {want}",
                    t.len()
                )))
            }
            Err(_) if !self.virial => (r, 0.0, None),
            Err(_) => {
                return Err(PyValueError::new_err(format!(
                    "force \"{name}\": declared with virial=True but returned no tuple; \
                     return {want}"
                )))
            }
        };
        let f: PyReadonlyArray2<'_, f64> = f.extract().map_err(|_| {
            PyValueError::new_err(format!(
                "force \"{name}\": returned {} as forces; return an (N, 3) float64 array",
                f.repr().map_or("?".into(), |r| r.to_string())
            ))
        })?;
        let f = vec3s(&format!("force \"{name}\""), &f)?;
        if f.len() != forces.len() {
            return Err(PyValueError::new_err(format!(
                "force \"{name}\": {} rows for {} particles",
                f.len(),
                forces.len()
            )));
        }
        for (a, b) in forces.iter_mut().zip(&f) {
            for k in 0..3 {
                a[k] += b[k];
            }
        }
        if !energy.is_finite() {
            return Err(PyValueError::new_err(format!(
                "force \"{name}\": energy {energy} is not finite"
            )));
        }
        let virial = match virial {
            None => None,
            Some(w) => {
                let w: PyReadonlyArray2<'_, f64> = w.extract().map_err(|_| {
                    PyValueError::new_err(format!(
                        "force \"{name}\": the virial must be a 3x3 float64 array"
                    ))
                })?;
                if w.shape() != [3, 3] {
                    return Err(PyValueError::new_err(format!(
                        "force \"{name}\": the virial has shape {:?}; give 3x3",
                        w.shape()
                    )));
                }
                let v = w.as_array();
                let m: Mat3 = std::array::from_fn(|a| std::array::from_fn(|b| v[[a, b]]));
                if !m.iter().flatten().all(|x| x.is_finite()) {
                    return Err(PyValueError::new_err(format!(
                        "force \"{name}\": the virial is not finite"
                    )));
                }
                Some(m)
            }
        };
        Ok(Returned { energy, virial })
    }

    /// The call, its exception kept for `run` and reported to the core as the term's error.
    fn evaluate(&self, positions: &[Vec3], forces: &mut [Vec3]) -> Result<Returned, ForceError> {
        Python::attach(|py| self.call(py, positions, forces)).map_err(|e| {
            let message = e.to_string();
            if let Ok(mut slot) = self.raised.lock() {
                *slot = Some(e);
            }
            ForceError::External {
                term: self.name.clone(),
                message,
            }
        })
    }
}

impl Force for PythonForce {
    fn name(&self) -> &str {
        &self.name
    }

    fn accumulate(
        &self,
        positions: &[Vec3],
        _cell: &Cell,
        forces: &mut [Vec3],
    ) -> Result<f64, ForceError> {
        self.evaluate(positions, forces).map(|r| r.energy)
    }

    fn has_virial(&self) -> bool {
        self.virial
    }

    fn virial(&self, positions: &[Vec3], _cell: &Cell) -> Result<Mat3, ForceError> {
        let mut scratch = vec![[0.0; 3]; positions.len()];
        let r = self.evaluate(positions, &mut scratch)?;
        Ok(r.virial.unwrap_or([[0.0; 3]; 3]))
    }
}

/// `sim.forces`: the simulation's force terms, by name, in the order they are evaluated;
/// `append(f, name, virial=False)` adds a force written in Python; `total` (and
/// `numpy.asarray(sim.forces)`) is the (N, 3) sum of all of them at the current positions.
#[pyclass(module = "selm", name = "Forces", frozen)]
pub(crate) struct Forces {
    pub sim: Py<Simulation>,
}

#[pymethods]
impl Forces {
    /// Adds f(positions) -> forces, (forces, energy), or with virial=True (forces, energy,
    /// virial): W = -sum_j f_j (x) x_j over the term's tuples [amu nm^2 ns^-2] (the stress
    /// is W / V); with a virial the term enters stress() and stress.csv.
    #[pyo3(signature = (f, name = "python", virial = false))]
    fn append(&self, py: Python<'_>, f: Py<PyAny>, name: &str, virial: bool) -> PyResult<()> {
        if !f.bind(py).is_callable() {
            return Err(PyValueError::new_err(format!(
                "forces.append: {} is not callable; give f(positions) -> forces",
                f.bind(py).repr().map_or("?".into(), |r| r.to_string())
            )));
        }
        let sim = self.sim.get();
        if sim.term_names(py)?.iter().any(|n| n == name) {
            return Err(PyValueError::new_err(format!(
                "forces.append: a term named \"{name}\" exists; give name=\"...\" of its own \
                 (stress columns and events are named by it)"
            )));
        }
        sim.add_python_force(py, f, name, virial)
    }

    /// The terms' names.
    #[getter]
    fn names(&self, py: Python<'_>) -> PyResult<Vec<String>> {
        self.sim.get().term_names(py)
    }

    /// The total force at the current positions [amu nm ns^-2], (N, 3) (a copy).
    #[getter]
    fn total<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.sim.get().total_forces(py)
    }

    #[pyo3(signature = (dtype = None, copy = None))]
    fn __array__<'py>(
        &self,
        py: Python<'py>,
        dtype: Option<Bound<'py, PyAny>>,
        copy: Option<bool>,
    ) -> PyResult<Bound<'py, PyAny>> {
        if copy == Some(false) {
            return Err(PyValueError::new_err(
                "sim.forces is computed into a new array; it cannot be viewed without a copy",
            ));
        }
        let a = self.total(py)?.into_any();
        match dtype {
            Some(d) => a.call_method1("astype", (d,)),
            None => Ok(a),
        }
    }

    fn __len__(&self, py: Python<'_>) -> PyResult<usize> {
        Ok(self.names(py)?.len())
    }

    fn __contains__(&self, py: Python<'_>, name: &str) -> PyResult<bool> {
        Ok(self.names(py)?.iter().any(|n| n == name))
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        Ok(format!("selm.Forces({:?})", self.names(py)?))
    }
}
