//! The `selm` command's library: case files (parsing, validation, build), outputs, the run
//! loop with its analysis, and the validation and benchmark front ends. The binary
//! (`main.rs`) is only the argument parser; tests and fuzz targets use these modules
//! directly.

pub mod analysis;
pub mod bench;
pub mod case;
pub mod checkpoint;
pub mod host;
pub mod mobility;
pub mod output;
pub mod plot;
pub mod run;
pub mod studies;
pub mod sweep;
pub mod validate;
