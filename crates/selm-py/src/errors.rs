//! The package's exceptions: `selm.CaseError` (a case or model that cannot be run: key
//! path, value, fix) and `selm.RunStopped` (the diagnosis of a stopped run).

use pyo3::exceptions::{PyRuntimeError, PyValueError};

pyo3::create_exception!(
    selm,
    CaseError,
    PyValueError,
    "A case (file, overrides or parameters) that cannot be run: the message names the key \
     path, the value and the fix, in the words of the selm command."
);
pyo3::create_exception!(
    selm,
    RunStopped,
    PyRuntimeError,
    "A run that stopped on an error of its physics (a FENE bond past r0, a step that ran \
     away, a non-finite value): the message is the diagnosis and what to change."
);
