//! trajectory.xyz in extended XYZ (the format of ASE, OVITO and MDAnalysis): per frame the
//! particle count, a line with the sheared cell and the run's state, then one line per
//! particle: an element symbol standing for its species (C dimer beads, N explicit
//! particles, O vesicle vertices, S gel points: readers that insist on elements take it),
//! the wrapped position and the integer type (1 to 4, in that order).

use super::{Needs, Record, RecordFile, Writer};
use anyhow::Result;
use std::io::Write;
use std::path::Path;

pub const TRAJECTORY: &str = "trajectory.xyz";

/// trajectory.xyz: the Lattice holds the sheared cell vectors a1 = (L1, 0, 0),
/// a2 = (0, L2, 0), a3 = (s_f L3, 0, L3) with s_f the frame strain (the positions are
/// wrapped in that frame); `Strain` is the total strain of the protocol.
pub struct Trajectory {
    f: RecordFile,
    every: u64,
}

impl Trajectory {
    pub fn create(dir: &Path, every: u64, resume_at: Option<u64>) -> Result<Self> {
        Ok(Trajectory {
            f: RecordFile::open(dir, TRAJECTORY, None, resume_at)?,
            every,
        })
    }
}

impl Writer for Trajectory {
    fn files(&self) -> Vec<String> {
        vec![TRAJECTORY.into()]
    }
    fn every(&self) -> u64 {
        self.every
    }
    fn needs(&self) -> Needs {
        Needs::default()
    }
    fn write(&mut self, rec: &mut Record<'_>) -> Result<()> {
        let sim = &*rec.sim;
        let c = sim.cell();
        let [l1, l2, l3] = c.lengths;
        let x = sim.positions();
        let strain = sim.strain();
        let remaps = sim.frame().map_or(0, |f| f.remaps());
        let w = self.f.out();
        writeln!(w, "{}", x.len())?;
        writeln!(
            w,
            "Lattice=\"{l1} 0 0 0 {l2} 0 {} 0 {l3}\" Properties=species:S:1:pos:R:3:type:I:1 \
             Time={} Step={} Strain={} FrameStrain={} Remaps={} pbc=\"T T T\" units=\"nm ns\"",
            c.strain * l3,
            sim.time(),
            sim.step_count(),
            strain,
            c.strain,
            remaps
        )?;
        for (p, s) in x.iter().zip(&sim.particles().species) {
            writeln!(
                w,
                "{} {:.8} {:.8} {:.8} {}",
                s.element(),
                p[0],
                p[1],
                p[2],
                s.type_id()
            )?;
        }
        self.f.end_record()
    }
    fn offset(&mut self) -> Result<Option<(String, u64)>> {
        self.f.offset()
    }
}
