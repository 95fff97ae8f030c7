//! trajectory.h5: the run in the H5MD 1.1 layout (de Buyl et al., Comput. Phys. Commun.
//! 185, 1546 (2014); nongnu.org/h5md), read by h5py, MDAnalysis's H5MD reader, OVITO and
//! VMD's plugin. Built with the cargo feature `h5md`: the HDF5 C library through
//! hdf5-metno, because H5MD's time series are chunked datasets with an unlimited first axis
//! of rank 3 ((time, N, 3)) appended frame by frame, which the pure-Rust HDF5 writers do
//! not append (docs/case-file.md, "Outputs").
//!
//! ```text
//! h5md/                       version [1, 1]; author/name, creator/name + version
//! particles/all/
//!   box/                      dimension 3, boundary [periodic x 3]
//!     edges/{step,time,value} value (T, 3, 3) [nm]: rows a1 = (L1,0,0), a2 = (0,L2,0),
//!                             a3 = (s_f L3, 0, L3), the Lees-Edwards cell at frame strain s_f
//!   position/{step,time,value}  (T, N, 3) [nm], wrapped in that cell (= trajectory.xyz)
//!   unwrapped_position/...    (T, N, 3) [nm], continuous (not an H5MD element: under
//!                             Lees-Edwards an image count does not unwrap a position)
//!   species (N,) int32        the case's species index (attribute `names`)
//!   id (N,) int32             the particle index, 0-based (what connectivity refers to)
//! connectivity/TERM           (M, k) int32, k = 2 bonds, 3 triples, for terms that cannot
//!                             break; for terms that can, {step,time,value} with value
//!                             (T, M0, k): the active tuples first, -1 after (H5MD's fill)
//! connectivity/triangles      (F, 3) int32 of a vesicle; every connectivity element has
//!                             the attribute particles_group (a reference to particles/all)
//! observables/NAME/{step,time,value}  at the same frames: potential_energy, strain,
//!                             frame_strain, shear_rate, remaps, stress_TERM and
//!                             stress_total (T, 3, 3) [amu nm^-1 ns^-2]
//! ```
//!
//! Every frame is flushed (H5Fflush), so a killed run leaves a file that opens with all
//! frames up to its last, and the file is not locked (see [`unlocked`]);
//! the checkpoint keeps the frame count, and a resumed run cuts
//! every time series back to it before appending, as the text files are cut back to their
//! byte length.

use super::{Needs, Record, Writer};
use anyhow::{Context, Result};
use hdf5::types::VarLenUnicode;
use hdf5::{Dataset, File, Group, H5Type, ObjectReference1};
use selm_core::{Observables, Simulation};
use std::path::{Path, PathBuf};

pub const H5MD: &str = "trajectory.h5";

const LENGTH: &str = "nm";
const TIME: &str = "ns";
const ENERGY: &str = "amu nm+2 ns-2";
const STRESS: &str = "amu nm-1 ns-2";

/// One time-dependent element: step and time datasets beside a value whose first axis is
/// the frame.
struct Series {
    step: Dataset,
    time: Dataset,
    value: Dataset,
    /// The value's shape after the frame axis.
    tail: Vec<usize>,
}

impl Series {
    fn create<T: H5Type>(
        g: &Group,
        name: &str,
        tail: &[usize],
        unit: Option<&str>,
    ) -> Result<Self> {
        let g = g.create_group(name)?;
        // chunks of about 64 KiB along time (at least one frame)
        let per_frame: usize = tail.iter().product::<usize>().max(1) * std::mem::size_of::<T>();
        let frames = (65536 / per_frame).clamp(1, 1024);
        let mut shape = vec![hdf5::Extent::resizable(0)];
        shape.extend(tail.iter().map(|&n| hdf5::Extent::fixed(n)));
        let mut chunk = vec![frames];
        chunk.extend(tail.iter().map(|&n| n.max(1)));
        let value = g
            .new_dataset::<T>()
            .chunk(chunk)
            .shape(shape)
            .create("value")?;
        if let Some(u) = unit {
            text_attr(&value, "unit", u)?;
        }
        let step = g
            .new_dataset::<i64>()
            .chunk(1024)
            .shape(0..)
            .create("step")?;
        let time = g
            .new_dataset::<f64>()
            .chunk(1024)
            .shape(0..)
            .create("time")?;
        text_attr(&time, "unit", TIME)?;
        Ok(Series {
            step,
            time,
            value,
            tail: tail.to_vec(),
        })
    }

    fn open(g: &Group, name: &str) -> Result<Self> {
        let g = g.group(name)?;
        let value = g.dataset("value")?;
        let tail = value.shape()[1..].to_vec();
        Ok(Series {
            step: g.dataset("step")?,
            time: g.dataset("time")?,
            value,
            tail,
        })
    }

    fn frames(&self) -> usize {
        self.step.shape()[0]
    }

    /// Cuts the series back to `frames`.
    fn truncate(&self, frames: usize) -> Result<()> {
        self.step.resize(frames)?;
        self.time.resize(frames)?;
        let mut shape = vec![frames];
        shape.extend(&self.tail);
        self.value.resize(shape)?;
        Ok(())
    }

    fn append<T: H5Type>(&self, frame: usize, step: u64, time: f64, value: &[T]) -> Result<()> {
        let n = frame + 1;
        self.step.resize(n)?;
        self.step.write_slice(&[step as i64][..], frame..n)?;
        self.time.resize(n)?;
        self.time.write_slice(&[time][..], frame..n)?;
        let mut shape = vec![n];
        shape.extend(&self.tail);
        self.value.resize(shape.clone())?;
        shape[0] = 1;
        let view = ndarray::ArrayView::from_shape(shape, value)?;
        let mut region = vec![hdf5::SliceOrIndex::from(frame..n)];
        region.extend(self.tail.iter().map(|&m| hdf5::SliceOrIndex::from(0..m)));
        self.value
            .write_slice(view, hdf5::Selection::from(hdf5::Hyperslab::from(region)))?;
        Ok(())
    }
}

fn text(s: &str) -> Result<VarLenUnicode> {
    s.parse()
        .map_err(|e| anyhow::anyhow!("{s:?} is not an HDF5 string: {e}"))
}

fn text_attr(at: &hdf5::Location, name: &str, value: &str) -> Result<()> {
    at.new_attr::<VarLenUnicode>()
        .shape(())
        .create(name)?
        .write_scalar(&text(value)?)?;
    Ok(())
}

/// A term's tuples, as they are in the file.
struct Connectivity {
    /// Index of the term in the simulation's terms.
    term: usize,
    /// (T, M0, k) series of a term that can break.
    series: Option<Series>,
}

/// trajectory.h5 (see the module comment).
pub struct H5md {
    path: PathBuf,
    file: File,
    every: u64,
    frames: usize,
    edges: Series,
    position: Series,
    unwrapped: Series,
    /// One per [`SCALARS`] entry, in its order.
    scalars: Vec<Series>,
    remaps: Series,
    /// stress_TERM (in the order of the stress parts) and stress_total.
    stress: Vec<Series>,
    connectivity: Vec<Connectivity>,
    /// Buffers of one frame (no allocation per record).
    flat: Vec<f64>,
    tuples: Vec<i32>,
}

/// The scalar observables written beside the positions (name, unit, value); `remaps`, an
/// integer, besides.
const SCALARS: [Scalar; 4] = [
    ("potential_energy", Some(ENERGY), |o| o.potential_energy),
    ("strain", None, |o| o.strain),
    ("frame_strain", None, |o| o.frame_strain),
    ("shear_rate", Some("ns-1"), |o| o.shear_rate),
];
const REMAPS: &str = "remaps";

/// (name, unit, its value in the observables).
type Scalar = (&'static str, Option<&'static str>, fn(&Observables) -> f64);

/// The bonded terms whose tuples are listed: pairs and triples of a fixed topology.
fn listed_terms(sim: &Simulation) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for (i, t) in sim.terms().iter().enumerate() {
        if !t.bonded() || t.active_tuples() == 0 {
            continue;
        }
        let mut k = 0;
        let _ = t.for_each_tuple(sim.positions(), sim.cell(), &mut |m, _, _| {
            k = k.max(m.len());
        });
        if k == 2 || k == 3 {
            out.push((i, k));
        }
    }
    out
}

fn stress_names(sim: &Simulation) -> Vec<String> {
    selm_core::stress::stress_terms(sim.terms())
        .map(|t| format!("stress_{}", t.name()))
        .chain(["stress_total".to_string()])
        .collect()
}

impl H5md {
    /// A new trajectory.h5 (`resume_frames` `None`), or the file of a checkpointed run cut
    /// back to the checkpoint's frame count.
    pub fn create(
        dir: &Path,
        every: u64,
        sim: &Simulation,
        resume_frames: Option<u64>,
    ) -> Result<Self> {
        let path = dir.join(H5MD);
        match resume_frames {
            None => Self::new_file(path, every, sim)
                .with_context(|| format!("cannot create {}", dir.join(H5MD).display())),
            Some(frames) => Self::reopen(path.clone(), every, sim, frames as usize)
                .with_context(|| format!("cannot resume {}", path.display())),
        }
    }

    fn new_file(path: PathBuf, every: u64, sim: &Simulation) -> Result<Self> {
        let file = unlocked().create(&path)?;
        let h5md = file.create_group("h5md")?;
        h5md.new_attr_builder()
            .with_data(&[1i32, 1][..])
            .create("version")?;
        let author = h5md.create_group("author")?;
        let who = std::env::var("USER").unwrap_or_else(|_| "unknown".into());
        text_attr(&author, "name", &who)?;
        let creator = h5md.create_group("creator")?;
        text_attr(&creator, "name", "selm")?;
        text_attr(&creator, "version", env!("CARGO_PKG_VERSION"))?;

        let n = sim.positions().len();
        let all = file.create_group("particles/all")?;
        let bx = all.create_group("box")?;
        bx.new_attr::<i32>()
            .shape(())
            .create("dimension")?
            .write_scalar(&3)?;
        let periodic = [text("periodic")?, text("periodic")?, text("periodic")?];
        bx.new_attr::<VarLenUnicode>()
            .shape(3)
            .create("boundary")?
            .write(&periodic[..])?;
        let edges = Series::create::<f64>(&bx, "edges", &[3, 3], Some(LENGTH))?;
        let position = Series::create::<f64>(&all, "position", &[n, 3], Some(LENGTH))?;
        let unwrapped = Series::create::<f64>(&all, "unwrapped_position", &[n, 3], Some(LENGTH))?;
        let p = sim.particles();
        let species: Vec<i32> = p.kind.iter().map(|&k| k as i32).collect();
        let ds = all
            .new_dataset_builder()
            .with_data(&species[..])
            .create("species")?;
        let names: Vec<VarLenUnicode> = p.kinds.iter().map(|k| text(k)).collect::<Result<_>>()?;
        ds.new_attr::<VarLenUnicode>()
            .shape(names.len())
            .create("names")?
            .write(&names[..])?;
        let ids: Vec<i32> = (0..n as i32).collect();
        all.new_dataset_builder().with_data(&ids[..]).create("id")?;

        let obs = file.create_group("observables")?;
        let scalars = SCALARS
            .iter()
            .map(|(name, unit, _)| Series::create::<f64>(&obs, name, &[], *unit))
            .collect::<Result<_>>()?;
        let remaps = Series::create::<i64>(&obs, REMAPS, &[], None)?;
        let stress = stress_names(sim)
            .iter()
            .map(|name| Series::create::<f64>(&obs, name, &[3, 3], Some(STRESS)))
            .collect::<Result<_>>()?;

        let conn = file.create_group("connectivity")?;
        let reference: ObjectReference1 = file.reference("particles/all")?;
        let mut connectivity = Vec::new();
        for (i, k) in listed_terms(sim) {
            let t = &sim.terms()[i];
            let (name, m) = (t.name(), t.active_tuples());
            if t.may_break() {
                let s = Series::create::<i32>(&conn, name, &[m, k], None)?;
                let g = conn.group(name)?;
                ref_attr(&g, &reference)?;
                connectivity.push(Connectivity {
                    term: i,
                    series: Some(s),
                });
            } else {
                let mut flat = Vec::with_capacity(m * k);
                t.for_each_tuple(sim.positions(), sim.cell(), &mut |mem, _, _| {
                    flat.extend(mem.iter().map(|&j| j as i32));
                })?;
                let arr = ndarray::Array2::from_shape_vec((flat.len() / k, k), flat)?;
                let ds = conn.new_dataset_builder().with_data(&arr).create(name)?;
                ref_attr(&ds, &reference)?;
                connectivity.push(Connectivity {
                    term: i,
                    series: None,
                });
            }
        }
        if !p.triangles.is_empty() {
            let flat: Vec<i32> = p.triangles.iter().flatten().map(|&j| j as i32).collect();
            let arr = ndarray::Array2::from_shape_vec((p.triangles.len(), 3), flat)?;
            let ds = conn
                .new_dataset_builder()
                .with_data(&arr)
                .create("triangles")?;
            ref_attr(&ds, &reference)?;
        }
        file.flush()?;
        Ok(H5md {
            path,
            file,
            every,
            frames: 0,
            edges,
            position,
            unwrapped,
            scalars,
            remaps,
            stress,
            connectivity,
            flat: Vec::with_capacity(3 * n),
            tuples: Vec::new(),
        })
    }

    fn reopen(path: PathBuf, every: u64, sim: &Simulation, frames: usize) -> Result<Self> {
        let file = unlocked().open_rw(&path).with_context(|| {
            "the file of the checkpointed run does not open (was it removed, or written \
             after the checkpoint by a run that was killed while writing?); restore it or \
             start the run again"
        })?;
        let all = file.group("particles/all")?;
        let edges = Series::open(&all.group("box")?, "edges")?;
        let position = Series::open(&all, "position")?;
        let unwrapped = Series::open(&all, "unwrapped_position")?;
        let obs = file.group("observables")?;
        let scalars = SCALARS
            .iter()
            .map(|(name, _, _)| Series::open(&obs, name))
            .collect::<Result<Vec<_>>>()?;
        let remaps = Series::open(&obs, REMAPS)?;
        let stress = stress_names(sim)
            .iter()
            .map(|name| Series::open(&obs, name))
            .collect::<Result<Vec<_>>>()?;
        let conn = file.group("connectivity")?;
        let mut connectivity = Vec::new();
        for (i, _) in listed_terms(sim) {
            let t = &sim.terms()[i];
            let series = if t.may_break() {
                Some(Series::open(&conn, t.name())?)
            } else {
                None
            };
            connectivity.push(Connectivity { term: i, series });
        }
        let w = H5md {
            path,
            file,
            every,
            frames,
            edges,
            position,
            unwrapped,
            scalars,
            remaps,
            stress,
            connectivity,
            flat: Vec::with_capacity(3 * sim.positions().len()),
            tuples: Vec::new(),
        };
        for s in w.all_series() {
            if s.frames() < frames {
                anyhow::bail!(
                    "it has {} frames but the checkpoint saw {frames}: the outputs were \
                     changed after the checkpoint; restore them or start the run again",
                    s.frames()
                );
            }
            s.truncate(frames)?;
        }
        w.file.flush()?;
        Ok(w)
    }

    fn all_series(&self) -> impl Iterator<Item = &Series> {
        [&self.edges, &self.position, &self.unwrapped]
            .into_iter()
            .chain(&self.scalars)
            .chain([&self.remaps])
            .chain(&self.stress)
            .chain(self.connectivity.iter().filter_map(|c| c.series.as_ref()))
    }

    fn record(&mut self, rec: &mut Record<'_>) -> Result<()> {
        let (o, s) = (rec.observables(), rec.stress());
        let sim = &*rec.sim;
        let (frame, step, time) = (self.frames, o.step, o.time);
        let c = sim.cell();
        let [l1, l2, l3] = c.lengths;
        let box_edges = [l1, 0.0, 0.0, 0.0, l2, 0.0, c.strain * l3, 0.0, l3];
        self.edges.append(frame, step, time, &box_edges[..])?;

        self.flat.clear();
        self.flat.extend(sim.positions().iter().flatten());
        if let Some(bad) = self.flat.iter().find(|x| !x.is_finite()) {
            return Err(sim
                .non_finite_output(
                    "a particle's position",
                    *bad,
                    "the time step and the forces",
                )
                .into());
        }
        self.position.append(frame, step, time, &self.flat[..])?;
        self.flat.clear();
        self.flat.extend(sim.unwrapped_positions().flatten());
        self.unwrapped.append(frame, step, time, &self.flat[..])?;

        for (series, (_, _, value)) in self.scalars.iter().zip(SCALARS) {
            series.append(frame, step, time, &[value(o)][..])?;
        }
        self.remaps
            .append(frame, step, time, &[o.remaps as i64][..])?;
        for (series, m) in self
            .stress
            .iter()
            .zip(s.parts.iter().map(|p| &p.1).chain([&s.total]))
        {
            let flat: [f64; 9] = std::array::from_fn(|k| m[k / 3][k % 3]);
            series.append(frame, step, time, &flat[..])?;
        }
        for c in &self.connectivity {
            let Some(series) = &c.series else { continue };
            let [m0, k] = [series.tail[0], series.tail[1]];
            self.tuples.clear();
            let tuples = &mut self.tuples;
            sim.terms()[c.term].for_each_tuple(sim.positions(), sim.cell(), &mut |mem, _, _| {
                tuples.extend(mem.iter().map(|&j| j as i32));
            })?;
            self.tuples.resize(m0 * k, -1);
            series.append(frame, step, time, &self.tuples[..])?;
        }
        self.frames += 1;
        self.file
            .flush()
            .with_context(|| format!("cannot write {}", self.path.display()))?;
        Ok(())
    }
}

/// Files opened without HDF5's file lock: the writer keeps its file open between records
/// (a Python session between its runs too), and its lock would keep h5py and MDAnalysis
/// from opening the file until the process ends, as a reader's lock would stop the next
/// run. Every record is flushed, so between records the file holds whole frames; a reader
/// that opens it while a record is being written may see a passing error (there is no
/// SWMR: a file opened for SWMR writing does not open normally after a kill).
/// (H5Pset_file_locking: HDF5 1.10.7 or newer, not 1.12.0.)
fn unlocked() -> hdf5::FileBuilder {
    let mut b = File::with_options();
    b.fapl().file_locking(false);
    b
}

fn ref_attr(at: &hdf5::Location, reference: &ObjectReference1) -> Result<()> {
    at.new_attr::<ObjectReference1>()
        .shape(())
        .create("particles_group")?
        .write_scalar(reference)?;
    Ok(())
}

impl Writer for H5md {
    fn files(&self) -> Vec<String> {
        vec![H5MD.into()]
    }
    fn every(&self) -> u64 {
        self.every
    }
    fn needs(&self) -> Needs {
        Needs {
            observables: true,
            stress: true,
            ..Needs::default()
        }
    }
    fn write(&mut self, rec: &mut Record<'_>) -> Result<()> {
        self.record(rec)
            .with_context(|| format!("cannot write {}", self.path.display()))
    }
    /// The frame count (not bytes: an HDF5 file is not cut back by length).
    fn offset(&mut self) -> Result<Option<(String, u64)>> {
        self.file
            .flush()
            .with_context(|| format!("cannot write {}", self.path.display()))?;
        Ok(Some((H5MD.to_string(), self.frames as u64)))
    }
}
