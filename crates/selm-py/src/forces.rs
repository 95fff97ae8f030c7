//! Forces written in Python: a callable `f(positions)` as a term of the core's force list
//! (the `Force` trait: it accumulates into the buffer and returns its energy; declared
//! with a virial, it enters the stress of eq. 8.6). The `sim.forces` list it is appended to
//! is the simulation's (`simulation::Forces`).

use crate::convert::{array, vec3s};
use numpy::{PyReadonlyArray2, PyUntypedArrayMethods};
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
        let f = vec3s(&format!("force \"{name}\": the forces returned"), &f)?;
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
