//! The CSV outputs: thermo.csv (the observables), stress.csv (the stress of every term and
//! the total), events.csv (broken tuples), spectrum.csv (Regime I's shell spectrum).

use super::{Needs, Record, RecordFile, Writer};
use anyhow::Result;
use selm_core::stress::{stress_terms, voigt, VOIGT};
use selm_core::Simulation;
use std::io::Write;
use std::path::Path;

pub const THERMO: &str = "thermo.csv";
pub const STRESS: &str = "stress.csv";
pub const EVENTS: &str = "events.csv";
pub const SPECTRUM: &str = "spectrum.csv";

pub const THERMO_HEADER: &str = "step,time,strain,shear_rate,frame_strain,remaps,\
potential_energy,energy_per_particle_kT,bonds,mean_bond_length_sq,max_bond_ratio,msd,\
fluid_kinetic_energy";

/// thermo.csv
pub struct Thermo {
    f: RecordFile,
    every: u64,
}

impl Thermo {
    pub fn create(dir: &Path, every: u64, resume_at: Option<u64>) -> Result<Self> {
        Ok(Thermo {
            f: RecordFile::open(dir, THERMO, Some(THERMO_HEADER), resume_at)?,
            every,
        })
    }
}

impl Writer for Thermo {
    fn files(&self) -> Vec<String> {
        vec![THERMO.into()]
    }
    fn every(&self) -> u64 {
        self.every
    }
    fn needs(&self) -> Needs {
        Needs {
            observables: true,
            ..Needs::default()
        }
    }
    fn write(&mut self, rec: &mut Record<'_>) -> Result<()> {
        let o = rec.observables();
        writeln!(
            self.f.out(),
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
        self.f.end_record()
    }
    fn offset(&mut self) -> Result<Option<(String, u64)>> {
        self.f.offset()
    }
}

/// stress.csv: the microstructure stress of every internal term and the total, six
/// components each (xx, yy, zz, xy, xz, yz), on the steps its interval selects. The columns
/// are the terms [`stress_terms`] names, the ones [`selm_core::stress::stress`] returns.
pub struct StressLog {
    f: RecordFile,
    every: u64,
}

impl StressLog {
    pub fn create(
        dir: &Path,
        every: u64,
        sim: &Simulation,
        resume_at: Option<u64>,
    ) -> Result<Self> {
        let mut head = vec![
            "step".to_string(),
            "time".into(),
            "strain".into(),
            "shear_rate".into(),
        ];
        for n in stress_terms(sim.terms()).map(|t| t.name()).chain(["total"]) {
            for c in VOIGT {
                head.push(format!("{n}_{c}"));
            }
        }
        Ok(StressLog {
            f: RecordFile::open(dir, STRESS, Some(&head.join(",")), resume_at)?,
            every,
        })
    }
}

impl Writer for StressLog {
    fn files(&self) -> Vec<String> {
        vec![STRESS.into()]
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
        let (o, s) = (rec.observables(), rec.stress());
        let w = self.f.out();
        write!(
            w,
            "{},{:.10e},{:.15e},{:.10e}",
            o.step, o.time, o.strain, o.shear_rate
        )?;
        for m in s.parts.iter().map(|p| &p.1).chain([&s.total]) {
            for v in voigt(m) {
                write!(w, ",{v:.10e}")?;
            }
        }
        writeln!(w)?;
        self.f.end_record()
    }
    fn offset(&mut self) -> Result<Option<(String, u64)>> {
        self.f.offset()
    }
}

/// events.csv: one line per broken tuple, written on the step it broke.
pub struct EventLog {
    f: RecordFile,
}

impl EventLog {
    pub fn create(dir: &Path, resume_at: Option<u64>) -> Result<Self> {
        let header = "step,time,event,term,tuple,particles,length";
        Ok(EventLog {
            f: RecordFile::open(dir, EVENTS, Some(header), resume_at)?,
        })
    }
}

impl Writer for EventLog {
    fn files(&self) -> Vec<String> {
        vec![EVENTS.into()]
    }
    fn every(&self) -> u64 {
        1
    }
    /// At every step that has events (and after a step that failed).
    fn due(&self, _step: u64, _steps: u64) -> bool {
        true
    }
    fn needs(&self) -> Needs {
        Needs {
            events: true,
            ..Needs::default()
        }
    }
    fn write(&mut self, rec: &mut Record<'_>) -> Result<()> {
        if rec.events.is_empty() {
            return Ok(());
        }
        let w = self.f.out();
        for e in rec.events {
            let parts: Vec<String> = e.broken.particles.iter().map(|p| p.to_string()).collect();
            writeln!(
                w,
                "{},{:.10e},break,{},{},{},{:.10e}",
                e.step,
                e.time,
                e.broken.term,
                e.broken.tuple,
                parts.join(" "),
                e.broken.length
            )?;
        }
        self.f.end_record()
    }
    fn offset(&mut self) -> Result<Option<(String, u64)>> {
        self.f.offset()
    }
}

/// spectrum.csv (Regime I): the velocity's shell spectrum, one line per shell and record:
/// `step,time,shell,modes,ratio` with ratio = mean |w_k|^2 over its equilibrium value.
pub struct SpectrumLog {
    f: RecordFile,
    every: u64,
}

impl SpectrumLog {
    pub fn create(dir: &Path, every: u64, resume_at: Option<u64>) -> Result<Self> {
        Ok(SpectrumLog {
            f: RecordFile::open(
                dir,
                SPECTRUM,
                Some("step,time,shell,modes,ratio"),
                resume_at,
            )?,
            every,
        })
    }
}

impl Writer for SpectrumLog {
    fn files(&self) -> Vec<String> {
        vec![SPECTRUM.into()]
    }
    fn every(&self) -> u64 {
        self.every
    }
    fn needs(&self) -> Needs {
        Needs::default()
    }
    fn write(&mut self, rec: &mut Record<'_>) -> Result<()> {
        let sim = &*rec.sim;
        if let Some(td) = sim.unsteady_fluid() {
            let w = self.f.out();
            for (shell, modes, ratio) in
                td.shell_spectrum(sim.cell().strain, sim.params().fluid.kt())
            {
                writeln!(
                    w,
                    "{},{:.10e},{shell},{modes},{ratio:.10e}",
                    sim.step_count(),
                    sim.time()
                )?;
            }
            self.f.end_record()?;
        }
        Ok(())
    }
    fn offset(&mut self) -> Result<Option<(String, u64)>> {
        self.f.offset()
    }
}
