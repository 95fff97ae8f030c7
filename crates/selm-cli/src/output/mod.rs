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
//! Adding a writer: a type implementing [`Writer`] in one of these files (or a new one), and
//! one line in [`writers`].
//!
//! Also here: the output directory check, atomic writes, summary.json's pieces.

pub mod csv;
#[cfg(feature = "h5md")]
pub mod h5md;
pub mod vtk;
pub mod xyz;

use crate::case::Intervals;
use anyhow::{Context, Result};
use selm_core::stress::Stress;
use selm_core::{Observables, ShearProtocol, Simulation, TopologyEvent};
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

impl Resume {
    /// Where the writers of a run continue from its checkpoint.
    pub fn from_checkpoint(c: &crate::checkpoint::Checkpoint) -> Resume {
        Resume {
            offsets: c.offsets.clone(),
            listed: c.snapshots.is_some(),
            snapshots: c.snapshots.clone().unwrap_or_default(),
            step: c.state.step,
        }
    }
}

/// The writers of a run with these intervals (the registry: one line per writer). `sim` is
/// the bound simulation (stress columns come from its terms).
pub fn writers(
    dir: &Path,
    every: &Intervals,
    sim: &Simulation,
    resume: Option<&Resume>,
) -> Result<Vec<Box<dyn Writer>>> {
    let at = |name: &str| resume.map(|r| r.offsets.get(name).copied().unwrap_or(0));
    let mut w: Vec<Box<dyn Writer>> = vec![
        Box::new(csv::EventLog::create(dir, at(csv::EVENTS))?),
        Box::new(csv::Thermo::create(dir, every.thermo, at(csv::THERMO))?),
        Box::new(xyz::Trajectory::create(
            dir,
            every.trajectory,
            at(xyz::TRAJECTORY),
        )?),
    ];
    if every.stress > 0 {
        w.push(Box::new(csv::StressLog::create(
            dir,
            every.stress,
            sim,
            at(csv::STRESS),
        )?));
    }
    if every.spectrum > 0 {
        w.push(Box::new(csv::SpectrumLog::create(
            dir,
            every.spectrum,
            at(csv::SPECTRUM),
        )?));
    }
    if every.velocity > 0 {
        w.push(Box::new(vtk::Snapshots::velocity(
            dir,
            every.velocity,
            resume,
        )?));
    }
    if every.snapshot > 0 {
        w.push(Box::new(vtk::Snapshots::particles(
            dir,
            every.snapshot,
            resume,
        )?));
    }
    #[cfg(feature = "h5md")]
    if every.h5md > 0 {
        w.push(Box::new(h5md::H5md::create(
            dir,
            every.h5md,
            sim,
            at(h5md::H5MD),
        )?));
    }
    // case::build refuses output.h5md_every > 0 in a build without the feature
    #[cfg(not(feature = "h5md"))]
    debug_assert_eq!(every.h5md, 0);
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
    let probe = dir.join(".selm-write-test");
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

/// A temporary name beside `path`, unique to this process and call: two processes (the
/// shards of a sweep collecting at once) never write the same temporary file.
pub fn temporary_beside(path: &Path, extension: &str) -> PathBuf {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let name = path
        .file_name()
        .map_or("file".into(), |f| f.to_string_lossy());
    path.with_file_name(format!(".{name}.{}-{n}.{extension}", std::process::id()))
}

/// Writes a file atomically: a temporary file, synced, then renamed over the target.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes).map_err(Into::into))
}

/// Writes a file atomically through a buffered writer.
pub fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&mut BufWriter<File>) -> Result<()>,
) -> Result<()> {
    let tmp = temporary_beside(path, "tmp");
    {
        let f = File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
        let mut w = BufWriter::new(f);
        fill(&mut w).with_context(|| format!("cannot write {}", tmp.display()))?;
        let f = w
            .into_inner()
            .map_err(|e| anyhow::anyhow!("cannot write {}: {}", tmp.display(), e.error()))?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))?;
    // the rename itself is durable once the directory is synced
    if let Some(dir) = path.parent() {
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}

/// Writes `summary.json` atomically.
pub fn write_summary(dir: &Path, value: &serde_json::Value) -> Result<()> {
    write_summary_as(dir, "summary.json", value)
}

/// Writes pretty JSON to `dir/name` atomically.
pub fn write_summary_as(dir: &Path, name: &str, value: &serde_json::Value) -> Result<()> {
    let mut bytes = serde_json::to_vec_pretty(value)?;
    bytes.push(b'\n');
    write_atomic(&dir.join(name), &bytes)
}

pub fn observables_json(o: &Observables) -> serde_json::Value {
    serde_json::json!({
        "step": o.step,
        "time": o.time,
        "strain": o.strain,
        "shear_rate": o.shear_rate,
        "frame_strain": o.frame_strain,
        "remaps": o.remaps,
        "potential_energy": o.potential_energy,
        "energy_per_particle_kT": o.energy_per_particle_kt,
        "bonds": o.bonds.count,
        "mean_bond_length_sq": o.bonds.mean_length_sq,
        "max_bond_ratio": o.bonds.max_ratio,
        "msd": o.msd,
        "extension_moments": o.extension,
        "broken_tuples": o.broken,
        "fluid_kinetic_energy": o.fluid_kinetic_energy,
    })
}

/// The shear protocol and the frame's state at the current step (kept even when a run
/// stops, so a stopped run still says how far it was sheared).
pub fn shear_json(sim: &Simulation) -> serde_json::Value {
    let o = sim.observables();
    let protocol = match sim.params().shear {
        ShearProtocol::None => serde_json::json!({"protocol": "none"}),
        ShearProtocol::Steady { rate, start } => {
            serde_json::json!({"protocol": "steady", "rate": rate, "start": start})
        }
        ShearProtocol::Oscillatory {
            amplitude,
            omega,
            start,
        } => serde_json::json!({
            "protocol": "oscillatory", "amplitude": amplitude, "omega": omega, "start": start
        }),
    };
    let mut v = protocol;
    v["time"] = serde_json::json!(o.time);
    v["strain"] = serde_json::json!(o.strain);
    v["frame_strain"] = serde_json::json!(o.frame_strain);
    v["shear_rate"] = serde_json::json!(o.shear_rate);
    v["remaps"] = serde_json::json!(o.remaps);
    v
}
