//! The `selm` command's library: the run with its progress bar, replicas and dry run, sweeps
//! and their studies and plots, and the validation, mobility and benchmark front ends, all
//! on selm-io (case files, outputs, checkpoints, the record loop) and selm-core. The binary
//! (`main.rs`) is only the argument parser; tests and fuzz targets use these modules
//! directly.

pub mod bench;
pub mod mobility;
pub mod plot;
pub mod run;
pub mod studies;
pub mod sweep;
pub mod upgrade;
pub mod validate;
