//! What a run writes. Every output written during a run is a [`Writer`]: it states its
//! interval and what it needs ([`Needs`]: observables, the stress, the mesh field), so the
//! run loop computes each needed quantity once on the steps some writer is due and hands
//! them over in a [`Record`]; append-only files ([`RecordFile`]) report their length for
//! the checkpoint, and every writer names its files for summary.json's list of outputs.
//!
//! - [`csv`]: thermo.csv, stress.csv, events.csv, spectrum.csv;
//! - [`xyz`]: trajectory.xyz (extended XYZ, read by ASE, OVITO and MDAnalysis);
//! - `h5md` (cargo feature `h5md`): trajectory.h5 in the H5MD 1.1 layout (h5py,
//!   MDAnalysis, OVITO), positions, the Lees-Edwards box, topology and observables;
//! - [`vtk`]: velocity-STEP.vti and particles-STEP.vtp snapshots for ParaView (binary
//!   appended data) with .pvd indices of the run's own snapshots.
//!
//! Writers by name: [`WRITERS`] is the registry (name, default interval, version, cargo
//! feature, how to open it) that a case's `[output]`, the Python `selm.writers`, the case
//! identity, checkpoints and summary.json all read. Adding a writer: a type implementing
//! [`Writer`] in one of these files (or a new one), and its entry in [`WRITERS`].
//!
//! Also here: the output directory check, atomic writes, summary.json's pieces.

pub mod csv;
#[cfg(feature = "h5md")]
pub mod h5md;
pub mod vtk;
pub mod xyz;

use anyhow::{Context, Result};
use selm_core::stress::Stress;
use selm_core::{Observables, Simulation, TopologyEvent};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// What a writer needs computed for a record.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Needs {
    pub observables: bool,
    /// The stress of every term (an O(tuples) pass of its own).
    pub stress: bool,
    /// The topology changes since the last record (also after a step that failed).
    pub events: bool,
}

/// What the run loop hands the writers due at a step: the simulation, and the quantities
/// some due writer needs (computed once).
pub struct Record<'a> {
    pub sim: &'a mut Simulation,
    pub observables: Option<&'a Observables>,
    pub stress: Option<&'a Stress>,
    /// The topology changes since the last record.
    pub events: &'a [TopologyEvent],
}

impl Record<'_> {
    pub fn observables(&self) -> &Observables {
        self.observables
            .expect("the run loop computes the observables a due writer needs")
    }
    pub fn stress(&self) -> &Stress {
        self.stress
            .expect("the run loop computes the stress a due writer needs")
    }
}

/// Something written during a run.
pub trait Writer: Send {
    /// The files it writes (summary.json's list; patterns for snapshot series).
    fn files(&self) -> Vec<String>;
    /// Steps between records (0: off).
    fn every(&self) -> u64;
    fn needs(&self) -> Needs;
    fn write(&mut self, rec: &mut Record<'_>) -> Result<()>;
    /// Its state a checkpoint keeps: (name, length in bytes) of an append-only file.
    fn offset(&mut self) -> Result<Option<(String, u64)>> {
        Ok(None)
    }
    /// The steps of the snapshots this run wrote (snapshot series), for the checkpoint.
    fn snapshots(&self) -> Option<(String, Vec<u64>)> {
        None
    }
    /// Whether it writes at step `step` of a run of `steps`: every `every` steps and at
    /// the last.
    fn due(&self, step: u64, steps: u64) -> bool {
        let e = self.every();
        e > 0 && (step.is_multiple_of(e) || step == steps)
    }
}

/// Where a resumed writer continues: the checkpoint's offsets and snapshot lists (`None` for
/// a new run).
#[derive(Clone, Debug, Default)]
pub struct Resume {
    pub offsets: BTreeMap<String, u64>,
    pub snapshots: BTreeMap<String, Vec<u64>>,
    /// The checkpoint's step (snapshots of an old checkpoint without lists are those up to
    /// it).
    pub step: u64,
    pub listed: bool,
}

/// Where a writer is opened: the run's directory, the bound simulation (stress columns come
/// from its terms), the checkpoint it continues from (`None` for a new run).
pub struct Opening<'a> {
    pub dir: &'a Path,
    pub sim: &'a Simulation,
    pub resume: Option<&'a Resume>,
}

impl Opening<'_> {
    /// Where the append-only file `file` continues: `None` for a new run, its length at the
    /// checkpoint otherwise.
    pub fn offset(&self, file: &str) -> Option<u64> {
        self.resume
            .map(|r| r.offsets.get(file).copied().unwrap_or(0))
    }
}

/// Opens a writer that records every `every` steps.
pub type Open = fn(&Opening<'_>, u64) -> Result<Box<dyn Writer>>;

/// A cargo feature a writer needs, and what to tell a user whose build lacks it.
#[derive(Clone, Copy, Debug)]
pub struct Feature {
    /// The cargo feature.
    pub name: &'static str,
    /// What it brings ("H5MD output").
    pub what: &'static str,
    /// The system library it needs, and how to install it.
    pub library: &'static str,
    /// The writer that serves instead.
    pub instead: &'static str,
}

/// One writer of the registry: `output.NAME_every` in a case, `selm.writers.Name(every)`
/// in Python (the class is the name capitalised).
#[derive(Clone, Copy, Debug)]
pub struct WriterKind {
    pub name: &'static str,
    /// Steps between records when a case does not say (0: off).
    pub default_every: u64,
    /// In version 1's `[output]`: the case identity always holds its interval, given or
    /// default; a later writer's enters only when given.
    pub version_one: bool,
    /// Its file is made even when it is off (version 1's thermo.csv and trajectory.xyz).
    pub made_when_off: bool,
    /// It writes a state of Regime I only: what that state is ("the velocity spectrum").
    pub regime_one_only: Option<&'static str>,
    /// The cargo feature it needs, if any.
    pub feature: Option<Feature>,
    /// `None` in a build without its feature.
    pub open: Option<Open>,
}

impl WriterKind {
    /// A writer of version 1's `[output]`, made only when on, in either regime, without a
    /// cargo feature (the registry's entries change what differs); `open` is `None` in a
    /// build without the writer's feature.
    pub const fn new(name: &'static str, default_every: u64, open: Option<Open>) -> Self {
        WriterKind {
            name,
            default_every,
            version_one: true,
            made_when_off: false,
            regime_one_only: None,
            feature: None,
            open,
        }
    }

    /// Its key in a case's `[output]`.
    pub fn key(&self) -> String {
        format!("{}_every", self.name)
    }
    /// Its class in `selm.writers`.
    pub fn class(&self) -> String {
        let mut c = self.name.chars();
        c.next()
            .map_or(String::new(), |f| f.to_uppercase().chain(c).collect())
    }
    /// Why this build cannot write it, and the fix (`None` if it can).
    pub fn unavailable(&self, python: bool) -> Option<String> {
        let f = self.feature.filter(|_| self.open.is_none())?;
        Some(if python {
            format!(
                "this selm package was built without {}; reinstall it with the cargo feature \
                 {} (MATURIN_PEP517_ARGS=\"--features {}\" pip install ., which needs {}), or \
                 write {} with selm.writers.{}",
                f.what,
                f.name,
                f.name,
                f.library,
                f.instead,
                kind(f.instead_writer()).map_or(String::new(), |k| k.class())
            )
        } else {
            format!(
                "this selm was built without {}; build it with the cargo feature `{}` (`cargo \
                 build --release --features {}`, which needs {}), or set 0 and read {}",
                f.what, f.name, f.name, f.library, f.instead
            )
        })
    }
}

impl Feature {
    /// The writer of the file it names instead ("trajectory.xyz" -> "trajectory").
    fn instead_writer(&self) -> &'static str {
        self.instead.split('.').next().unwrap_or(self.instead)
    }
}

#[cfg(feature = "h5md")]
const H5MD_OPEN: Option<Open> = Some(|at, every| {
    Ok(Box::new(h5md::H5md::create(
        at.dir,
        every,
        at.sim,
        at.offset(h5md::H5MD),
    )?))
});
#[cfg(not(feature = "h5md"))]
const H5MD_OPEN: Option<Open> = None;

/// The writers, in the order they are opened (the registry: one entry per writer).
pub const WRITERS: &[WriterKind] = &[
    WriterKind {
        made_when_off: true,
        ..WriterKind::new(
            "thermo",
            100,
            Some(|at, every| {
                let resume = at.offset(csv::THERMO);
                Ok(Box::new(csv::Thermo::create(at.dir, every, resume)?))
            }),
        )
    },
    WriterKind {
        made_when_off: true,
        ..WriterKind::new(
            "trajectory",
            1000,
            Some(|at, every| {
                let resume = at.offset(xyz::TRAJECTORY);
                Ok(Box::new(xyz::Trajectory::create(at.dir, every, resume)?))
            }),
        )
    },
    WriterKind::new(
        "stress",
        0,
        Some(|at, every| {
            let resume = at.offset(csv::STRESS);
            Ok(Box::new(csv::StressLog::create(
                at.dir, every, at.sim, resume,
            )?))
        }),
    ),
    WriterKind {
        regime_one_only: Some("the velocity spectrum"),
        ..WriterKind::new(
            "spectrum",
            0,
            Some(|at, every| {
                let resume = at.offset(csv::SPECTRUM);
                Ok(Box::new(csv::SpectrumLog::create(at.dir, every, resume)?))
            }),
        )
    },
    WriterKind::new(
        "velocity",
        0,
        Some(|at, every| {
            Ok(Box::new(vtk::Snapshots::velocity(
                at.dir, every, at.resume,
            )?))
        }),
    ),
    WriterKind::new(
        "snapshot",
        0,
        Some(|at, every| {
            Ok(Box::new(vtk::Snapshots::particles(
                at.dir, every, at.resume,
            )?))
        }),
    ),
    WriterKind {
        version_one: false,
        feature: Some(Feature {
            name: "h5md",
            what: "H5MD output",
            library: "the HDF5 library: apt-get install libhdf5-dev",
            instead: "trajectory.xyz",
        }),
        ..WriterKind::new("h5md", 0, H5MD_OPEN)
    },
];

/// The writer named `name`.
pub fn kind(name: &str) -> Option<&'static WriterKind> {
    WRITERS.iter().find(|k| k.name == name)
}

/// The steps between records of every writer of the registry (0: off).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Intervals(BTreeMap<&'static str, u64>);

impl Intervals {
    /// Every writer off.
    pub fn off() -> Self {
        Intervals(WRITERS.iter().map(|k| (k.name, 0)).collect())
    }
    /// Every writer at its default interval (a case without `[output]`).
    pub fn defaults() -> Self {
        Intervals(WRITERS.iter().map(|k| (k.name, k.default_every)).collect())
    }
    /// The interval of the writer `name` (0: off, or no such writer).
    pub fn get(&self, name: &str) -> u64 {
        debug_assert!(kind(name).is_some(), "no writer named {name}");
        self.0.get(name).copied().unwrap_or(0)
    }
    /// Sets the interval of the writer `name`; an unknown name is refused.
    pub fn set(&mut self, name: &str, every: u64) -> Result<(), String> {
        let k = kind(name).ok_or_else(|| {
            format!(
                "no writer named {name:?}; the writers are {}",
                WRITERS
                    .iter()
                    .map(|k| k.name)
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })?;
        self.0.insert(k.name, every);
        Ok(())
    }
}

/// The writers of a run with these intervals, in the registry's order after the event log
/// (which every run keeps). `sim` is the bound simulation.
pub fn writers(
    dir: &Path,
    every: &Intervals,
    sim: &Simulation,
    resume: Option<&Resume>,
) -> Result<Vec<Box<dyn Writer>>> {
    let at = Opening { dir, sim, resume };
    let mut w: Vec<Box<dyn Writer>> = vec![Box::new(csv::EventLog::create(
        dir,
        at.offset(csv::EVENTS),
    )?)];
    for k in WRITERS {
        let n = every.get(k.name);
        if n == 0 && !k.made_when_off {
            continue;
        }
        match k.open {
            Some(open) => w.push(open(&at, n)?),
            // the front ends refuse the interval with the fix, before anything is opened
            None => anyhow::bail!(
                "output.{}: {}",
                k.key(),
                k.unavailable(false).unwrap_or_default()
            ),
        }
    }
    Ok(w)
}

/// Creates (or checks) the output directory and proves it writable.
pub fn prepare_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| {
        format!(
            "output directory {} cannot be created; choose another with --out",
            dir.display()
        )
    })?;
    // a temporary of the atomic writer's kind: left by a kill, the next run removes it
    let probe = crate::atomic::temporary_beside(&dir.join("selm-write-test"), "tmp");
    File::create(&probe).with_context(|| {
        format!(
            "output directory {} cannot be written; choose another with --out",
            dir.display()
        )
    })?;
    let _ = std::fs::remove_file(probe);
    Ok(())
}

/// An append-only record file (CSV, XYZ): new (truncated) when `resume_at` is `None`;
/// otherwise the existing file cut back to `resume_at` bytes, the record boundary a
/// checkpoint saw (whatever a killed run wrote after it goes), and appended to. A new file
/// starts with `header`. Every record is flushed, so a run that stops keeps everything up
/// to its last record.
pub struct RecordFile {
    name: &'static str,
    path: PathBuf,
    w: BufWriter<File>,
}

impl RecordFile {
    pub fn open(
        dir: &Path,
        name: &'static str,
        header: Option<&str>,
        resume_at: Option<u64>,
    ) -> Result<Self> {
        let path = dir.join(name);
        let f = match resume_at {
            None => {
                File::create(&path).with_context(|| format!("cannot create {}", path.display()))?
            }
            Some(offset) => {
                let mut f = std::fs::OpenOptions::new()
                    .write(true)
                    .open(&path)
                    .with_context(|| format!("cannot reopen {} to resume", path.display()))?;
                let len = f.metadata()?.len();
                if len < offset {
                    anyhow::bail!(
                        "{} has {len} bytes but the checkpoint saw {offset}: the outputs were \
                         changed after the checkpoint; restore them or start the run again",
                        path.display()
                    );
                }
                f.set_len(offset)?;
                use std::io::Seek;
                f.seek(std::io::SeekFrom::End(0))?;
                f
            }
        };
        let mut w = BufWriter::new(f);
        if let (None, Some(h)) = (resume_at, header) {
            writeln!(w, "{h}")
                .and_then(|_| w.flush())
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        Ok(RecordFile { name, path, w })
    }

    pub fn name(&self) -> &'static str {
        self.name
    }

    /// The buffered writer; call [`RecordFile::end_record`] after each record.
    pub fn out(&mut self) -> &mut BufWriter<File> {
        &mut self.w
    }

    /// Flushes a finished record.
    pub fn end_record(&mut self) -> Result<()> {
        self.w
            .flush()
            .with_context(|| format!("cannot write {}", self.path.display()))
    }

    /// (name, bytes written so far): every record is flushed, so a record boundary.
    pub fn offset(&mut self) -> Result<Option<(String, u64)>> {
        self.end_record()?;
        let len = self
            .w
            .get_ref()
            .metadata()
            .with_context(|| format!("cannot read the length of {}", self.path.display()))?
            .len();
        Ok(Some((self.name.to_string(), len)))
    }
}
