//! `selm-io`: what selm reads and writes, for every front end (the `selm` command, the
//! Python package), as lumol-input is to lumol. The core knows no file formats; this crate
//! holds them:
//!
//! - [`case`]: case files (TOML, version 1): the schema with key-path errors, `--set`
//!   overrides, structure files, the identity, and the build into a core `System` plus the
//!   run's schedule;
//! - [`output`]: the writers (the registry [`output::WRITERS`]; CSV, extended XYZ, VTK, H5MD);
//! - [`record`]: the record loop of a run (`Recorder`): writers, analysis, checkpoints;
//! - [`checkpoint`]: checkpoint.selm; [`summary`]: summary.json;
//! - [`host`]: the machine (memory budget, name); [`atomic`], [`hash`]: atomic writes and
//!   the one hash, at the bottom.
//!
//! Layers, bottom up: hash, atomic < output < case, checkpoint < record, summary < host-free
//! front ends.

pub mod atomic;
pub mod case;
pub mod checkpoint;
pub mod hash;
pub mod host;
pub mod laos;
pub mod output;
pub mod record;
pub mod summary;
