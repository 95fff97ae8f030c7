//! The writers a Python run is given (`selm.writers.Thermo(every)`, ...): their intervals
//! as selm-cli's `case::Intervals`, so that the files are made by the writers `selm run`
//! uses (thermo.csv, trajectory.xyz, stress.csv, VTK series, checkpoints).

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use selm_cli::case::Intervals;

/// What a run writes: the writers' intervals (0: off) and the steps between checkpoints
/// (0: only at the end of each run and on Ctrl-C).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Outputs {
    pub every: Intervals,
    pub checkpoint_every: u64,
}

/// The intervals a model's run writes without `writers=`: the case file's defaults.
pub(crate) const MODEL_DEFAULT: Outputs = Outputs {
    every: Intervals {
        thermo: 100,
        trajectory: 1000,
        stress: 0,
        velocity: 0,
        spectrum: 0,
        snapshot: 0,
        h5md: 0,
    },
    checkpoint_every: 0,
};

const NAMES: &str =
    "selm.writers.Thermo, Trajectory, Stress, Velocity, Spectrum, Snapshot, H5md, Checkpoint";

/// Reads a list of `selm.writers` objects; a kind given twice, or anything else, is refused.
pub(crate) fn outputs(list: &Bound<'_, PyAny>) -> PyResult<Outputs> {
    let mut o = Outputs {
        every: Intervals {
            thermo: 0,
            trajectory: 0,
            stress: 0,
            velocity: 0,
            spectrum: 0,
            snapshot: 0,
            h5md: 0,
        },
        checkpoint_every: 0,
    };
    let mut seen: Vec<String> = Vec::new();
    for (i, w) in list.try_iter()?.enumerate() {
        let w = w?;
        let what = || w.repr().map_or("?".into(), |r| r.to_string());
        let key: String = w.getattr("_key").and_then(|k| k.extract()).map_err(|_| {
            PyValueError::new_err(format!(
                "writers[{i}]: {} is not a writer; give {NAMES}",
                what()
            ))
        })?;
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
        let slot = match key.as_str() {
            "thermo" => &mut o.every.thermo,
            "trajectory" => &mut o.every.trajectory,
            "stress" => &mut o.every.stress,
            "velocity" => &mut o.every.velocity,
            "spectrum" => &mut o.every.spectrum,
            "snapshot" => &mut o.every.snapshot,
            "h5md" if !cfg!(feature = "h5md") => {
                return Err(PyValueError::new_err(format!(
                    "writers[{i}]: {}: this selm package was built without H5MD output; \
                     reinstall it with the cargo feature h5md (MATURIN_PEP517_ARGS=\"--features \
                     h5md\" pip install ., which needs the HDF5 library: apt-get install \
                     libhdf5-dev), or write trajectory.xyz with selm.writers.Trajectory",
                    what()
                )))
            }
            "h5md" => &mut o.every.h5md,
            "checkpoint" => &mut o.checkpoint_every,
            _ => {
                return Err(PyValueError::new_err(format!(
                    "writers[{i}]: {} is not a writer; give {NAMES}",
                    what()
                )))
            }
        };
        *slot = every;
        seen.push(key);
    }
    Ok(o)
}
