//! A strain history written in Python (`selm.FunctionShear(strain=f, rate=g, max_rate=...)`):
//! the two callables of time as the core's `StrainFunction`, called at both ends and the
//! middle of every step (the strain a closed form of time, as the built-in protocols' is).

use pyo3::prelude::*;
use selm_core::shear::StrainFunction;

pub(crate) struct PythonStrain {
    pub strain: Py<PyAny>,
    pub rate: Py<PyAny>,
}

impl StrainFunction for PythonStrain {
    fn at(&mut self, t: f64) -> Result<(f64, f64), String> {
        Python::attach(|py| -> PyResult<(f64, f64)> {
            let s = self.strain.bind(py).call1((t,))?.extract::<f64>()?;
            let r = self.rate.bind(py).call1((t,))?.extract::<f64>()?;
            Ok((s, r))
        })
        .map_err(|e| format!("selm.FunctionShear at t = {t}: {e}"))
    }
}

/// The strain function of a model whose shear is a `selm.FunctionShear`, if it is one.
pub(crate) fn of_model(model: &Bound<'_, PyAny>) -> PyResult<Option<PythonStrain>> {
    let shear = model.getattr("shear")?;
    if shear.is_none() || shear.get_type().name()? != "FunctionShear" {
        return Ok(None);
    }
    let (strain, rate) = (shear.getattr("strain")?, shear.getattr("rate")?);
    for (name, f) in [("strain", &strain), ("rate", &rate)] {
        if !f.is_callable() {
            return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                "FunctionShear.{name}: {} is not callable; give a function of the time [ns]",
                f.repr()?
            )));
        }
    }
    Ok(Some(PythonStrain {
        strain: strain.unbind(),
        rate: rate.unbind(),
    }))
}
