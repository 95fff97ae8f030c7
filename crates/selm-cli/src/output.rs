//! Output files of a run: `thermo.csv` (time series), `trajectory.xyz` (extended XYZ, read by
//! OVITO and ASE) and `summary.json`. Every record is flushed when written, so a run that
//! stops early keeps everything up to its last record.

use anyhow::{Context, Result};
use selm_core::stress::{voigt, Stress};
use selm_core::{Observables, ShearProtocol, Simulation, TopologyEvent};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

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

pub const THERMO_HEADER: &str = "step,time,strain,shear_rate,frame_strain,remaps,\
potential_energy,energy_per_particle_kT,bonds,mean_bond_length_sq,max_bond_ratio,msd,\
fluid_kinetic_energy";

/// Opens an output file: new (truncated) when `resume_at` is `None`; otherwise the existing
/// file cut back to `resume_at` bytes, the record boundary a checkpoint saw (whatever a
/// killed run wrote after it goes), and appended to. A new file starts with `header`.
fn open(
    dir: &Path,
    name: &str,
    header: Option<&str>,
    resume_at: Option<u64>,
) -> Result<BufWriter<File>> {
    let path = dir.join(name);
    let f = match resume_at {
        None => File::create(&path).with_context(|| format!("cannot create {}", path.display()))?,
        Some(offset) => {
            let mut f = std::fs::OpenOptions::new()
                .write(true)
                .open(&path)
                .with_context(|| format!("cannot reopen {} to resume", path.display()))?;
            let len = f.metadata()?.len();
            if len < offset {
                anyhow::bail!(
                    "{} has {len} bytes but the checkpoint saw {offset}: the outputs were changed \
                     after the checkpoint; restore them or start the run again",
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
        writeln!(w, "{h}")?;
        w.flush()?;
    }
    Ok(w)
}

/// Bytes written so far (every record is flushed, so this is a record boundary).
fn written(w: &mut BufWriter<File>) -> Result<u64> {
    w.flush()?;
    Ok(w.get_ref().metadata()?.len())
}

/// thermo.csv
pub struct Thermo {
    w: BufWriter<File>,
}

impl Thermo {
    pub fn create(dir: &Path, resume_at: Option<u64>) -> Result<Self> {
        let w = open(dir, "thermo.csv", Some(THERMO_HEADER), resume_at)?;
        Ok(Thermo { w })
    }
    pub fn bytes_written(&mut self) -> Result<u64> {
        written(&mut self.w)
    }
    pub fn write(&mut self, o: &Observables) -> Result<()> {
        writeln!(
            self.w,
            "{},{:.10e},{:.15e},{:.10e},{:.15e},{},{:.10e},{:.10e},{},{:.10e},{:.10e},{:.10e},{:.10e}",
            o.step,
            o.time,
            o.strain,
            o.shear_rate,
            o.frame_strain,
            o.remaps,
            o.potential_energy,
            o.energy_per_particle_kt,
            o.bonds.count,
            o.bonds.mean_length_sq,
            o.bonds.max_ratio,
            o.msd,
            o.fluid_kinetic_energy
        )?;
        self.w.flush()?;
        Ok(())
    }
}

/// trajectory.xyz in extended XYZ: the Lattice holds the sheared cell vectors
/// a1 = (L1, 0, 0), a2 = (0, L2, 0), a3 = (s_f L3, 0, L3) with s_f the frame strain (the
/// positions are wrapped in that frame); `Strain` is the total strain of the protocol.
pub struct Trajectory {
    w: BufWriter<File>,
}

impl Trajectory {
    pub fn create(dir: &Path, resume_at: Option<u64>) -> Result<Self> {
        let w = open(dir, "trajectory.xyz", None, resume_at)?;
        Ok(Trajectory { w })
    }
    pub fn bytes_written(&mut self) -> Result<u64> {
        written(&mut self.w)
    }
    pub fn write(&mut self, sim: &Simulation, species: &[String]) -> Result<()> {
        let c = sim.cell();
        let [l1, l2, l3] = c.lengths;
        let x = sim.positions();
        let strain = sim.params().shear.strain(sim.time());
        let remaps = sim.frame().map_or(0, |f| f.remaps());
        writeln!(self.w, "{}", x.len())?;
        writeln!(
            self.w,
            "Lattice=\"{l1} 0 0 0 {l2} 0 {} 0 {l3}\" Properties=species:S:1:pos:R:3 \
             Time={} Step={} Strain={} FrameStrain={} Remaps={} pbc=\"T T T\" units=\"nm ns\"",
            c.strain * l3,
            sim.time(),
            sim.step_count(),
            strain,
            c.strain,
            remaps
        )?;
        for (p, s) in x.iter().zip(species) {
            writeln!(self.w, "{s} {:.8} {:.8} {:.8}", p[0], p[1], p[2])?;
        }
        self.w.flush()?;
        Ok(())
    }
}

/// Writes a file atomically: a temporary file, synced, then renamed over the target.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    {
        let mut f =
            File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
        f.write_all(bytes)?;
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

/// stress.csv: the microstructure stress of every internal term and the total, six
/// components each (xx, yy, zz, xy, xz, yz), on the steps an output interval selects.
pub struct StressLog {
    w: BufWriter<File>,
}

impl StressLog {
    pub fn bytes_written(&mut self) -> Result<u64> {
        written(&mut self.w)
    }
    pub fn create(dir: &Path, sim: &Simulation, resume_at: Option<u64>) -> Result<Self> {
        let names: Vec<String> = sim
            .terms()
            .iter()
            .filter(|t| t.has_virial())
            .map(|t| t.name().to_string())
            .collect();
        let mut head = vec![
            "step".to_string(),
            "time".into(),
            "strain".into(),
            "shear_rate".into(),
        ];
        for n in names.iter().map(|s| s.as_str()).chain(["total"]) {
            for c in ["xx", "yy", "zz", "xy", "xz", "yz"] {
                head.push(format!("{n}_{c}"));
            }
        }
        let w = open(dir, "stress.csv", Some(&head.join(",")), resume_at)?;
        Ok(StressLog { w })
    }
    pub fn write(&mut self, o: &Observables, s: &Stress) -> Result<()> {
        let mut line = format!(
            "{},{:.10e},{:.15e},{:.10e}",
            o.step, o.time, o.strain, o.shear_rate
        );
        for m in s.parts.iter().map(|p| &p.1).chain([&s.total]) {
            for v in voigt(m) {
                line.push_str(&format!(",{v:.10e}"));
            }
        }
        writeln!(self.w, "{line}")?;
        self.w.flush()?;
        Ok(())
    }
}

/// events.csv: one line per broken tuple.
pub struct EventLog {
    w: BufWriter<File>,
}

impl EventLog {
    pub fn create(dir: &Path, resume_at: Option<u64>) -> Result<Self> {
        let header = "step,time,event,term,tuple,particles,length";
        let w = open(dir, "events.csv", Some(header), resume_at)?;
        Ok(EventLog { w })
    }
    pub fn bytes_written(&mut self) -> Result<u64> {
        written(&mut self.w)
    }
    pub fn write(&mut self, events: &[TopologyEvent]) -> Result<()> {
        for e in events {
            let parts: Vec<String> = e.broken.particles.iter().map(|p| p.to_string()).collect();
            writeln!(
                self.w,
                "{},{:.10e},break,{},{},{},{:.10e}",
                e.step,
                e.time,
                e.broken.term,
                e.broken.tuple,
                parts.join(" "),
                e.broken.length
            )?;
        }
        if !events.is_empty() {
            self.w.flush()?;
        }
        Ok(())
    }
}

/// spectrum.csv (Regime I): the velocity's shell spectrum, one line per shell and record:
/// `step,time,shell,modes,ratio` with ratio = mean |w_k|^2 over its equilibrium value.
pub struct SpectrumLog {
    w: BufWriter<File>,
}

impl SpectrumLog {
    pub fn create(dir: &Path, resume_at: Option<u64>) -> Result<Self> {
        let w = open(
            dir,
            "spectrum.csv",
            Some("step,time,shell,modes,ratio"),
            resume_at,
        )?;
        Ok(SpectrumLog { w })
    }
    pub fn bytes_written(&mut self) -> Result<u64> {
        written(&mut self.w)
    }
    pub fn write(&mut self, sim: &Simulation) -> Result<()> {
        if let Some(td) = sim.unsteady_fluid() {
            for (shell, modes, ratio) in
                td.shell_spectrum(sim.cell().strain, sim.params().fluid.kt())
            {
                writeln!(
                    self.w,
                    "{},{:.10e},{shell},{modes},{ratio:.10e}",
                    sim.step_count(),
                    sim.time()
                )?;
            }
            self.w.flush()?;
        }
        Ok(())
    }
}

/// The mesh velocity as VTK ImageData (`velocity-STEP.vti`, read by ParaView), and the
/// `velocity.pvd` index of all snapshots in the directory (rewritten atomically). Node m
/// sits at x = phi(q), q = m dx: the frame's shear is the ImageData's Direction matrix,
/// columns (1,0,0), (0,1,0), (s_f,0,1) (VTK 9), so the sheared mesh shows as it is.
pub fn write_velocity_vti(dir: &Path, sim: &mut Simulation) -> Result<()> {
    let g = sim.params().grid;
    let s = sim.cell().strain;
    let v = sim.velocity_field();
    let mut text = String::with_capacity(g.len() * 60 + 1024);
    text.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\">\n");
    text.push_str(&format!(
        "<ImageData WholeExtent=\"0 {} 0 {} 0 {}\" Origin=\"0 0 0\" Spacing=\"{} {} {}\" Direction=\"1 0 {s} 0 1 0 0 0 1\">\n",
        g.n[0] - 1,
        g.n[1] - 1,
        g.n[2] - 1,
        g.dx,
        g.dx,
        g.dx
    ));
    text.push_str(&format!(
        "<FieldData><DataArray type=\"Float64\" Name=\"TIME\" NumberOfTuples=\"1\" format=\"ascii\">{}</DataArray></FieldData>\n",
        sim.time()
    ));
    text.push_str(&format!(
        "<Piece Extent=\"0 {} 0 {} 0 {}\">\n<PointData Vectors=\"velocity\">\n<DataArray type=\"Float64\" Name=\"velocity\" NumberOfComponents=\"3\" format=\"ascii\">\n",
        g.n[0] - 1,
        g.n[1] - 1,
        g.n[2] - 1
    ));
    for ((a, b), c) in v[0].iter().zip(&v[1]).zip(&v[2]) {
        text.push_str(&format!("{a:.8e} {b:.8e} {c:.8e}\n"));
    }
    text.push_str("</DataArray>\n</PointData>\n</Piece>\n</ImageData>\n</VTKFile>\n");
    let name = format!("velocity-{:010}.vti", sim.step_count());
    write_atomic(&dir.join(&name), text.as_bytes())?;
    write_pvd(dir, "velocity", "vti", sim.params().dt)
}

/// A VTK PolyData snapshot (`particles-STEP.vtp`, ParaView) of the particles as points
/// (unwrapped, so bonds and triangles stay whole across the periodic faces; trajectory.xyz
/// has the wrapped positions), the active pair bonds as lines, the vesicle faces as
/// polygons, with point data `species` (group kind as an integer: D dimer, P explicit,
/// V vesicle, G gel, in that order) and `force`; and the `particles.pvd` index of every
/// snapshot in the directory.
pub fn write_particles_vtp(
    dir: &Path,
    sim: &Simulation,
    species: &[String],
    triangles: &[[usize; 3]],
) -> Result<()> {
    let x: Vec<[f64; 3]> = sim.unwrapped_positions().collect();
    let mut lines: Vec<[usize; 2]> = Vec::new();
    for t in sim.terms() {
        let _ = t.for_each_tuple(sim.positions(), sim.cell(), &mut |m, _, _| {
            if m.len() == 2 {
                lines.push([m[0], m[1]]);
            }
        });
    }
    let code = |s: &str| match s {
        "D" => 0,
        "P" => 1,
        "V" => 2,
        "G" => 3,
        _ => 4,
    };
    let mut t = String::with_capacity(x.len() * 80 + lines.len() * 20 + 1024);
    t.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\">\n<PolyData>\n");
    t.push_str(&format!(
        "<Piece NumberOfPoints=\"{}\" NumberOfVerts=\"0\" NumberOfLines=\"{}\" NumberOfStrips=\"0\" NumberOfPolys=\"{}\">\n",
        x.len(),
        lines.len(),
        triangles.len()
    ));
    t.push_str("<PointData Scalars=\"species\" Vectors=\"force\">\n<DataArray type=\"Int32\" Name=\"species\" format=\"ascii\">\n");
    for s in species {
        t.push_str(&format!("{} ", code(s)));
    }
    t.push_str("\n</DataArray>\n<DataArray type=\"Float64\" Name=\"force\" NumberOfComponents=\"3\" format=\"ascii\">\n");
    for f in sim.forces() {
        t.push_str(&format!("{:.6e} {:.6e} {:.6e}\n", f[0], f[1], f[2]));
    }
    t.push_str("</DataArray>\n</PointData>\n<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n");
    for p in &x {
        t.push_str(&format!("{:.8e} {:.8e} {:.8e}\n", p[0], p[1], p[2]));
    }
    t.push_str("</DataArray>\n</Points>\n");
    let cells = |t: &mut String, tag: &str, conn: Vec<usize>, per: usize| {
        t.push_str(&format!(
            "<{tag}>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n"
        ));
        for c in &conn {
            t.push_str(&format!("{c} "));
        }
        t.push_str(
            "\n</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n",
        );
        for k in 1..=conn.len() / per.max(1) {
            t.push_str(&format!("{} ", k * per));
        }
        t.push_str(&format!("\n</DataArray>\n</{tag}>\n"));
    };
    cells(
        &mut t,
        "Lines",
        lines.iter().flatten().copied().collect(),
        2,
    );
    cells(
        &mut t,
        "Polys",
        triangles.iter().flatten().copied().collect(),
        3,
    );
    t.push_str("</Piece>\n</PolyData>\n</VTKFile>\n");
    write_atomic(
        &dir.join(format!("particles-{:010}.vtp", sim.step_count())),
        t.as_bytes(),
    )?;
    write_pvd(dir, "particles", "vtp", sim.params().dt)
}

/// `NAME.pvd`: every `NAME-STEP.EXT` in the directory, in step order, with its time.
fn write_pvd(dir: &Path, name: &str, ext: &str, dt: f64) -> Result<()> {
    let mut steps: Vec<u64> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let n = e.file_name().to_string_lossy().to_string();
            n.strip_prefix(&format!("{name}-"))?
                .strip_suffix(&format!(".{ext}"))?
                .parse()
                .ok()
        })
        .collect();
    steps.sort_unstable();
    let mut pvd = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\">\n<Collection>\n",
    );
    for st in steps {
        pvd.push_str(&format!(
            "<DataSet timestep=\"{}\" file=\"{name}-{st:010}.{ext}\"/>\n",
            st as f64 * dt
        ));
    }
    pvd.push_str("</Collection>\n</VTKFile>\n");
    write_atomic(&dir.join(format!("{name}.pvd")), pvd.as_bytes())
}
