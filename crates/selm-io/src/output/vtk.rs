//! VTK XML snapshots for ParaView: the mesh velocity as ImageData (`velocity-STEP.vti`) and
//! the particles as PolyData (`particles-STEP.vtp`), each with a `.pvd` collection of the
//! snapshots this run wrote (files an earlier run left in the directory are not listed; a
//! resumed run keeps its own from the checkpoint). Data are raw little-endian binary in an
//! appended block (header_type UInt64), streamed through a buffered writer; each file is
//! written atomically.

use super::{Needs, Record, Resume, Writer};
use crate::atomic::write_atomic_with;
use anyhow::Result;
use selm_core::Simulation;
use std::io::Write;
use std::path::{Path, PathBuf};

/// One data array of the appended block: its XML attributes, element type, components and
/// values.
enum Values<'a> {
    F64(Box<dyn Iterator<Item = f64> + 'a>, usize),
    I32(Box<dyn Iterator<Item = i32> + 'a>, usize),
    I64(Box<dyn Iterator<Item = i64> + 'a>, usize),
}

struct Array<'a> {
    name: &'static str,
    components: usize,
    values: Values<'a>,
}

impl Array<'_> {
    fn bytes(&self) -> u64 {
        match &self.values {
            Values::F64(_, n) | Values::I64(_, n) => 8 * *n as u64,
            Values::I32(_, n) => 4 * *n as u64,
        }
    }
    fn vtk_type(&self) -> &'static str {
        match self.values {
            Values::F64(..) => "Float64",
            Values::I32(..) => "Int32",
            Values::I64(..) => "Int64",
        }
    }
    /// The `<DataArray .../>` element pointing into the appended block.
    fn element(&self, offset: u64) -> String {
        let name = if self.name.is_empty() {
            String::new()
        } else {
            format!(" Name=\"{}\"", self.name)
        };
        format!(
            "<DataArray type=\"{}\"{name} NumberOfComponents=\"{}\" format=\"appended\" offset=\"{offset}\"/>\n",
            self.vtk_type(),
            self.components
        )
    }
    fn write_data(self, w: &mut impl Write) -> std::io::Result<()> {
        w.write_all(&self.bytes().to_le_bytes())?;
        match self.values {
            Values::F64(mut it, _) => it.try_for_each(|v| w.write_all(&v.to_le_bytes())),
            Values::I32(mut it, _) => it.try_for_each(|v| w.write_all(&v.to_le_bytes())),
            Values::I64(mut it, _) => it.try_for_each(|v| w.write_all(&v.to_le_bytes())),
        }
    }
}

/// Lays out the arrays' offsets in the appended block: `(element, offset)` per array.
fn offsets(arrays: &[Array<'_>]) -> Vec<u64> {
    let mut at = 0;
    arrays
        .iter()
        .map(|a| {
            let o = at;
            at += 8 + a.bytes();
            o
        })
        .collect()
}

/// The appended block: `_` then each array's byte count and values.
fn appended(w: &mut impl Write, arrays: Vec<Array<'_>>) -> std::io::Result<()> {
    write!(w, "<AppendedData encoding=\"raw\">\n_")?;
    for a in arrays {
        a.write_data(w)?;
    }
    write!(w, "\n</AppendedData>\n</VTKFile>\n")
}

/// What a snapshot series shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Velocity,
    Particles,
}

impl Kind {
    fn stem(self) -> &'static str {
        match self {
            Kind::Velocity => "velocity",
            Kind::Particles => "particles",
        }
    }
    fn ext(self) -> &'static str {
        match self {
            Kind::Velocity => "vti",
            Kind::Particles => "vtp",
        }
    }
}

/// A snapshot series and its `.pvd` index.
pub struct Snapshots {
    kind: Kind,
    dir: PathBuf,
    every: u64,
    /// Steps of the snapshots of this run, in order.
    steps: Vec<u64>,
}

impl Snapshots {
    /// The mesh velocity (`velocity-STEP.vti`, `velocity.pvd`).
    pub fn velocity(dir: &Path, every: u64, resume: Option<&Resume>) -> Result<Self> {
        Self::new(Kind::Velocity, dir, every, resume)
    }
    /// Particles, bonds and vesicle faces (`particles-STEP.vtp`, `particles.pvd`).
    pub fn particles(dir: &Path, every: u64, resume: Option<&Resume>) -> Result<Self> {
        Self::new(Kind::Particles, dir, every, resume)
    }

    fn new(kind: Kind, dir: &Path, every: u64, resume: Option<&Resume>) -> Result<Self> {
        let steps = match resume {
            None => Vec::new(),
            Some(r) if r.listed => r.snapshots.get(kind.stem()).cloned().unwrap_or_default(),
            // a checkpoint of a build that kept no list: the snapshots up to its step
            Some(r) => scan(dir, kind)?
                .into_iter()
                .filter(|&s| s <= r.step)
                .collect(),
        };
        Ok(Snapshots {
            kind,
            dir: dir.to_path_buf(),
            every,
            steps,
        })
    }

    fn file(&self, step: u64) -> String {
        format!("{}-{step:010}.{}", self.kind.stem(), self.kind.ext())
    }

    /// `NAME.pvd`: this run's snapshots in step order, with their times.
    fn write_pvd(&self, dt: f64) -> Result<()> {
        let path = self.dir.join(format!("{}.pvd", self.kind.stem()));
        write_atomic_with(&path, |w| {
            write!(
                w,
                "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\">\n<Collection>\n"
            )?;
            for &st in &self.steps {
                writeln!(
                    w,
                    "<DataSet timestep=\"{}\" file=\"{}\"/>",
                    st as f64 * dt,
                    self.file(st)
                )?;
            }
            write!(w, "</Collection>\n</VTKFile>\n")?;
            Ok(())
        })
    }
}

/// Steps of the `STEM-STEP.EXT` files in `dir`, sorted.
fn scan(dir: &Path, kind: Kind) -> Result<Vec<u64>> {
    let prefix = format!("{}-", kind.stem());
    let suffix = format!(".{}", kind.ext());
    let mut steps: Vec<u64> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let n = e.file_name().to_string_lossy().to_string();
            n.strip_prefix(&prefix)?.strip_suffix(&suffix)?.parse().ok()
        })
        .collect();
    steps.sort_unstable();
    Ok(steps)
}

impl Writer for Snapshots {
    fn files(&self) -> Vec<String> {
        vec![
            format!("{}-*.{}", self.kind.stem(), self.kind.ext()),
            format!("{}.pvd", self.kind.stem()),
        ]
    }
    fn every(&self) -> u64 {
        self.every
    }
    fn needs(&self) -> Needs {
        Needs::default()
    }
    fn write(&mut self, rec: &mut Record<'_>) -> Result<()> {
        let step = rec.sim.step_count();
        let path = self.dir.join(self.file(step));
        match self.kind {
            Kind::Velocity => write_velocity(&path, rec.sim)?,
            Kind::Particles => write_particles(&path, rec.sim)?,
        }
        if self.steps.last() != Some(&step) {
            self.steps.push(step);
        }
        self.write_pvd(rec.sim.params().dt)
    }
    fn snapshots(&self) -> Option<(String, Vec<u64>)> {
        Some((self.kind.stem().to_string(), self.steps.clone()))
    }
}

/// The mesh velocity as VTK ImageData. Node m sits at x = phi(q), q = m dx: the frame's
/// shear is the ImageData's Direction matrix, columns (1,0,0), (0,1,0), (s_f,0,1) (VTK 9),
/// so the sheared mesh shows as it is.
fn write_velocity(path: &Path, sim: &mut Simulation) -> Result<()> {
    let g = sim.params().grid;
    let (s, time) = (sim.cell().strain, sim.time());
    let v = sim.velocity_field();
    if let Some(bad) = v.iter().flatten().find(|x| !x.is_finite()) {
        return Err(sim
            .non_finite_output(
                "the mesh velocity",
                *bad,
                "fluid.density, fluid.temperature and the forces",
            )
            .into());
    }
    let n = g.len();
    let arrays = vec![Array {
        name: "velocity",
        components: 3,
        values: Values::F64(
            Box::new((0..n).flat_map(|i| [v[0][i], v[1][i], v[2][i]])),
            3 * n,
        ),
    }];
    let off = offsets(&arrays);
    let extent = format!("0 {} 0 {} 0 {}", g.n[0] - 1, g.n[1] - 1, g.n[2] - 1);
    write_atomic_with(path, |w| {
        write!(
            w,
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\" version=\"1.0\" \
             byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
        )?;
        writeln!(
            w,
            "<ImageData WholeExtent=\"{extent}\" Origin=\"0 0 0\" Spacing=\"{dx} {dx} {dx}\" \
             Direction=\"1 0 {s} 0 1 0 0 0 1\">",
            dx = g.dx
        )?;
        writeln!(
            w,
            "<FieldData><DataArray type=\"Float64\" Name=\"TIME\" NumberOfTuples=\"1\" \
             format=\"ascii\">{time}</DataArray></FieldData>"
        )?;
        write!(
            w,
            "<Piece Extent=\"{extent}\">\n<PointData Vectors=\"velocity\">\n{}</PointData>\n\
             </Piece>\n</ImageData>\n",
            arrays[0].element(off[0])
        )?;
        appended(w, arrays)?;
        Ok(())
    })
}

/// A VTK PolyData snapshot of the particles as points (unwrapped, so bonds and triangles
/// stay whole across the periodic faces; trajectory.xyz has the wrapped positions), the
/// active pair bonds as lines, the vesicle faces as polygons, with point data `species`
/// (the integer type of trajectory.xyz: 1 dimer, 2 explicit, 3 vesicle, 4 gel) and `force`.
fn write_particles(path: &Path, sim: &Simulation) -> Result<()> {
    let x: Vec<[f64; 3]> = sim.unwrapped_positions().collect();
    let mut lines: Vec<[usize; 2]> = Vec::new();
    for t in sim.terms().iter().filter(|t| t.bonded()) {
        let _ = t.for_each_tuple(sim.positions(), sim.cell(), &mut |m, _, _| {
            if m.len() == 2 {
                lines.push([m[0], m[1]]);
            }
        });
    }
    if let Some(bad) = sim.forces().iter().flatten().find(|x| !x.is_finite()) {
        return Err(sim
            .non_finite_output(
                "a particle's force",
                *bad,
                "the stiffnesses of [bonds] and [angles] and the external forces",
            )
            .into());
    }
    let p = sim.particles();
    let tri = &p.triangles;
    let m = x.len();
    let cells = |conn: Vec<i64>, per: usize| {
        let k = conn.len() / per;
        [
            Array {
                name: "connectivity",
                components: 1,
                values: Values::I64(Box::new(conn.into_iter()), k * per),
            },
            Array {
                name: "offsets",
                components: 1,
                values: Values::I64(Box::new((1..=k).map(move |i| (i * per) as i64)), k),
            },
        ]
    };
    let [lc, lo] = cells(lines.iter().flatten().map(|&i| i as i64).collect(), 2);
    let [pc, po] = cells(tri.iter().flatten().map(|&i| i as i64).collect(), 3);
    let f = sim.forces();
    let arrays = vec![
        Array {
            name: "species",
            components: 1,
            values: Values::I32(Box::new(p.species.iter().map(|s| s.type_id() as i32)), m),
        },
        Array {
            name: "force",
            components: 3,
            values: Values::F64(Box::new(f.iter().flatten().copied()), 3 * m),
        },
        Array {
            name: "",
            components: 3,
            values: Values::F64(Box::new(x.iter().flatten().copied()), 3 * m),
        },
        lc,
        lo,
        pc,
        po,
    ];
    let off = offsets(&arrays);
    let el: Vec<String> = arrays
        .iter()
        .zip(&off)
        .map(|(a, o)| a.element(*o))
        .collect();
    write_atomic_with(path, |w| {
        write!(
            w,
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" \
             byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<PolyData>\n"
        )?;
        writeln!(
            w,
            "<Piece NumberOfPoints=\"{m}\" NumberOfVerts=\"0\" NumberOfLines=\"{}\" \
             NumberOfStrips=\"0\" NumberOfPolys=\"{}\">",
            lines.len(),
            tri.len()
        )?;
        write!(
            w,
            "<PointData Scalars=\"species\" Vectors=\"force\">\n{}{}</PointData>\n",
            el[0], el[1]
        )?;
        write!(w, "<Points>\n{}</Points>\n", el[2])?;
        write!(w, "<Lines>\n{}{}</Lines>\n", el[3], el[4])?;
        write!(w, "<Polys>\n{}{}</Polys>\n", el[5], el[6])?;
        write!(w, "</Piece>\n</PolyData>\n")?;
        appended(w, arrays)?;
        Ok(())
    })
}
