//! The writers a Python run is given (`selm.writers.Thermo(every)`, ...): each object's
//! `_key` looked up in selm-io's writer registry (`output::WRITERS`), so that the files are
//! made by the writers `selm run` uses (thermo.csv, trajectory.xyz, stress.csv, VTK series,
//! trajectory.h5); `Checkpoint(every)` sets the steps between checkpoints.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use selm_io::output::{kind, Intervals, WRITERS};

/// What a run writes: the writers' intervals (0: off) and the steps between checkpoints
/// (0: only at the end of each run and on Ctrl-C).
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Outputs {
    pub every: Intervals,
    pub checkpoint_every: u64,
}

impl Outputs {
    /// What a model's run writes without `writers=`: the case file's defaults.
    pub(crate) fn model_default() -> Outputs {
        Outputs {
            every: Intervals::defaults(),
            checkpoint_every: 0,
        }
    }
}

/// The key of `selm.writers.Checkpoint`, which is no output but the checkpoints' interval.
const CHECKPOINT: &str = "checkpoint";

/// "selm.writers.Thermo, Trajectory, ..., Checkpoint": what a writers list may hold.
fn names() -> String {
    let classes: Vec<String> = WRITERS.iter().map(|k| k.class()).collect();
    format!("selm.writers.{}, Checkpoint", classes.join(", "))
}

/// Reads a list of `selm.writers` objects; a kind given twice, or anything else, is refused.
pub(crate) fn outputs(list: &Bound<'_, PyAny>) -> PyResult<Outputs> {
    let mut o = Outputs {
        every: Intervals::off(),
        checkpoint_every: 0,
    };
    let mut seen: Vec<String> = Vec::new();
    for (i, w) in list.try_iter()?.enumerate() {
        let w = w?;
        let what = || w.repr().map_or("?".into(), |r| r.to_string());
        let not_a_writer = || {
            PyValueError::new_err(format!(
                "writers[{i}]: {} is not a writer; give {}",
                what(),
                names()
            ))
        };
        let key: String = w
            .getattr("_key")
            .and_then(|k| k.extract())
            .map_err(|_| not_a_writer())?;
        let every: u64 = w.getattr("every")?.extract().map_err(|_| {
            PyValueError::new_err(format!(
                "writers[{i}]: {}: every must be an int >= 1",
                what()
            ))
        })?;
        if every == 0 {
            return Err(PyValueError::new_err(format!(
                "writers[{i}]: {}: every must be >= 1 (leave a writer out to turn it off)",
                what()
            )));
        }
        if seen.contains(&key) {
            return Err(PyValueError::new_err(format!(
                "writers[{i}]: a second {key} writer; give each kind once"
            )));
        }
        if key == CHECKPOINT {
            o.checkpoint_every = every;
        } else {
            let k = kind(&key).ok_or_else(not_a_writer)?;
            if let Some(why) = k.unavailable(true) {
                return Err(PyValueError::new_err(format!(
                    "writers[{i}]: {}: {why}",
                    what()
                )));
            }
            o.every.set(k.name, every).map_err(PyValueError::new_err)?;
        }
        seen.push(key);
    }
    Ok(o)
}
