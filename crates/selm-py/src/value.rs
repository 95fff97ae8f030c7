//! Python values as serde data: the overrides of `from_case` (put into the case's tree as
//! `selm run --set` does) and the tables of a `selm.Model` (read by the core's
//! `Model::read`). numpy arrays and scalars count as the lists and numbers they hold.

use crate::errors::CaseError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use serde_json::Value;

/// `v` (at the key path `key`, for the error) as a data tree.
pub(crate) fn data(key: &str, v: &Bound<'_, PyAny>) -> PyResult<Value> {
    let bad = || {
        CaseError::new_err(format!(
            "{key}: {} is not a value a case holds; give a bool, int, float, str, or a list \
             or dict of those",
            v.repr().map_or("?".into(), |r| r.to_string())
        ))
    };
    if v.is_none() {
        return Ok(Value::Null);
    }
    if v.is_instance_of::<PyBool>() {
        return Ok(Value::Bool(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        if let Ok(i) = v.extract::<i64>() {
            return Ok(Value::from(i));
        }
        return v.extract::<u64>().map(Value::from).map_err(|_| bad());
    }
    if v.is_instance_of::<PyFloat>() {
        let x: f64 = v.extract()?;
        // JSON numbers are finite: a NaN or infinity is refused here, naming the key
        return serde_json::Number::from_f64(x)
            .map(Value::Number)
            .ok_or_else(|| CaseError::new_err(format!("{key}: {x} is not a finite number")));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(Value::String(v.extract()?));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let items: PyResult<Vec<Value>> = v
            .try_iter()?
            .enumerate()
            .map(|(i, x)| data(&format!("{key}[{i}]"), &x?))
            .collect();
        return Ok(Value::Array(items?));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut t = serde_json::Map::new();
        for (k, x) in d.iter() {
            let k: String = k.extract().map_err(|_| bad())?;
            let path = if key.is_empty() {
                k.clone()
            } else {
                format!("{key}.{k}")
            };
            t.insert(k, data(&path, &x)?);
        }
        return Ok(Value::Object(t));
    }
    // numpy arrays and scalars
    if v.hasattr("tolist")? {
        let plain = v.call_method0("tolist")?;
        if !plain.is(v) {
            return data(key, &plain);
        }
    }
    Err(bad())
}

/// A data tree as the TOML value a case file would hold (no nulls in TOML).
pub(crate) fn toml_value(key: &str, v: Value) -> PyResult<toml::Value> {
    toml::Value::try_from(v).map_err(|e| {
        CaseError::new_err(format!(
            "{key}: {e}; give a bool, int, float, str, or a list or dict of those (no None)"
        ))
    })
}
