//! A `selm.Model` (python/selm/model.py: dataclasses whose fields are the case file's keys)
//! read into the core's system description by `Model::read` and built by `Model::build`,
//! the validation every front end shares: no TOML and none of the CLI's case code. Its
//! identity (what a checkpoint is checked against) is the hash of its tables.

use crate::errors::CaseError;
use crate::value::data;
use pyo3::prelude::*;
use selm_core::model::{Built, Model};

/// A model read and built.
pub(crate) struct FromModel {
    pub built: Built,
    pub seed: u64,
    /// fnv1a of the tables as JSON with sorted keys, as the case hash is made.
    pub hash: String,
}

/// Reads and builds a model for `threads` threads, refused before anything large is
/// allocated when it needs more memory than this process may use (the CLI's budget).
pub(crate) fn build(model: &Bound<'_, PyAny>, threads: usize) -> PyResult<FromModel> {
    let tree = model.call_method0("_tree").map_err(|e| {
        if e.is_instance_of::<pyo3::exceptions::PyAttributeError>(model.py()) {
            CaseError::new_err(format!(
                "{}: not a selm.Model; give selm.Model(seed=..., mesh=..., integrator=..., \
                 particles=[...]) or use Simulation.from_case for a TOML case",
                model.repr().map_or("?".into(), |r| r.to_string())
            ))
        } else {
            e
        }
    })?;
    let tables = data("", &tree)?;
    let hash = format!(
        "{:016x}",
        selm_io::hash::fnv1a(tables.to_string().as_bytes())
    );
    let m = Model::read(tables).map_err(|e| CaseError::new_err(e.to_string()))?;
    let budget = selm_io::host::memory_budget(threads);
    let built = m
        .build_within(budget.as_ref(), threads, 0)
        .map_err(|e| CaseError::new_err(e.to_string()))?;
    Ok(FromModel {
        built,
        seed: m.seed,
        hash,
    })
}
