//! The record loop of a run, for every front end that steps a simulation (`selm run`, the
//! Python package's `run(steps, out=DIR)`): the writers of the run's intervals, the records
//! due after each step with what they need computed once (observables, the stress), the
//! `[analysis]` samples and the in-memory stress series, and checkpoints (the state, each
//! writer's offset and snapshot list, the analysis samples).

use crate::checkpoint::Checkpoint;
use crate::output::Intervals;
use crate::output::{self, Needs, Record, Writer};
use anyhow::{Context, Result};
use selm_core::analysis::{Analysis, AnalysisPlan};
use selm_core::stress::{voigt, Stress};
use selm_core::{Observables, Simulation};
use std::path::{Path, PathBuf};

/// What a run records, besides its directory and case.
#[derive(Clone, Debug)]
pub struct Recording {
    /// The case's integrator.steps: records are due at the last step too.
    pub steps: u64,
    /// Steps between checkpoints (0: only when asked, e.g. at the end of a run).
    pub checkpoint_every: u64,
    /// The writers' intervals.
    pub every: Intervals,
    /// `[analysis]`, if asked for: the transient left out of the rheology, Green-Kubo.
    pub analysis: Option<AnalysisPlan>,
    /// Keep (time, strain, shear rate, total sigma_xz) of every stress record in memory
    /// (what the replica average reads).
    pub keep_stress: bool,
}

/// What consumes the stress besides its file: the `[analysis]` and the in-memory series.
struct StressUse {
    every: u64,
    analysis: Option<Analysis>,
    series: Option<Vec<[f64; 4]>>,
}

impl StressUse {
    fn due(&self, step: u64, steps: u64) -> bool {
        (self.analysis.is_some() || self.series.is_some())
            && self.every > 0
            && (step.is_multiple_of(self.every) || step == steps)
    }
    /// A Green-Kubo sample is due at `step` (every `green_kubo_every` steps, from 0).
    fn green_kubo_due(&self, step: u64) -> bool {
        self.analysis
            .as_ref()
            .is_some_and(|a| a.green_kubo_every() > 0 && step.is_multiple_of(a.green_kubo_every()))
    }
    fn record(&mut self, o: &Observables, s: &Stress) {
        if let Some(a) = self.analysis.as_mut() {
            a.record(o, s);
        }
        if let Some(v) = self.series.as_mut() {
            v.push([o.time, o.strain, o.shear_rate, voigt(&s.total)[4]]);
        }
    }
}

/// The outputs of one run in one directory.
pub struct Recorder {
    out: PathBuf,
    hash: String,
    steps: u64,
    checkpoint_every: u64,
    /// No periodic checkpoint at or after this step (the front end writes one there anyway).
    end: u64,
    resumed: bool,
    writers: Vec<Box<dyn Writer>>,
    uses: StressUse,
}

impl Recorder {
    /// Opens the outputs in `out` for `sim`: new files, or, from `resume` (the checkpoint
    /// `sim` was restored from), the files cut back to it and the analysis samples it kept.
    /// Nothing is recorded yet: [`Recorder::first_record`] writes the current step's.
    pub fn open(
        out: &Path,
        hash: String,
        recording: &Recording,
        sim: &Simulation,
        resume: Option<&Checkpoint>,
    ) -> Result<Recorder> {
        output::prepare_dir(out)?;
        let from = resume.map(Checkpoint::resume);
        let writers = output::writers(out, &recording.every, sim, from.as_ref())?;
        let p = sim.params();
        let mut analysis = recording.analysis.as_ref().map(|plan| {
            Analysis::planned(
                p.shear,
                plan,
                p.dt,
                p.grid.lengths().iter().product(),
                p.fluid.kt(),
            )
        });
        if let (Some(a), Some(samples)) =
            (analysis.as_mut(), resume.and_then(|c| c.analysis.clone()))
        {
            a.restore(samples);
        }
        if let (Some(a), Some(state)) = (
            analysis.as_mut(),
            resume.and_then(|c| c.green_kubo.as_ref()),
        ) {
            a.restore_green_kubo(state).map_err(|e| {
                anyhow::anyhow!("{}: {e}", out.join(crate::checkpoint::FILE).display())
            })?;
        }
        Ok(Recorder {
            out: out.to_path_buf(),
            hash,
            steps: recording.steps,
            checkpoint_every: recording.checkpoint_every,
            end: u64::MAX,
            resumed: resume.is_some(),
            writers,
            uses: StressUse {
                every: recording.every.get("stress"),
                analysis,
                series: recording.keep_stress.then(Vec::new),
            },
        })
    }

    /// No periodic checkpoint at step `last` or later: the front end writes one when it stops
    /// there.
    pub fn ending_at(mut self, last: u64) -> Self {
        self.end = last;
        self
    }

    pub fn out(&self) -> &Path {
        &self.out
    }

    /// The records of the current step of a new run (nothing for a resumed one, whose
    /// files hold them already).
    pub fn first_record(&mut self, sim: &mut Simulation) -> Result<()> {
        if self.resumed {
            return Ok(());
        }
        write_records(sim, &mut self.writers, &mut self.uses, self.steps)
    }

    /// After a step: the records due, and the checkpoint when due.
    pub fn record(&mut self, sim: &mut Simulation) -> Result<()> {
        write_records(sim, &mut self.writers, &mut self.uses, self.steps)?;
        let s = sim.step_count();
        if self.checkpoint_every > 0 && s.is_multiple_of(self.checkpoint_every) && s < self.end {
            self.checkpoint(sim)?;
        }
        Ok(())
    }

    /// The topology changes not yet recorded (a run that stopped after a step's breakings):
    /// to the writers that log them.
    pub fn record_events(&mut self, sim: &mut Simulation) -> Result<()> {
        let events = sim.take_events();
        if events.is_empty() {
            return Ok(());
        }
        let mut rec = Record {
            sim,
            observables: None,
            stress: None,
            events: &events,
        };
        for w in self.writers.iter_mut().filter(|w| w.needs().events) {
            w.write(&mut rec)?;
        }
        Ok(())
    }

    /// Writes the checkpoint now (the outputs are flushed record by record).
    pub fn checkpoint(&mut self, sim: &Simulation) -> Result<()> {
        let mut offsets = std::collections::BTreeMap::new();
        let mut snapshots = std::collections::BTreeMap::new();
        for w in self.writers.iter_mut() {
            if let Some((name, len)) = w.offset()? {
                offsets.insert(name, len);
            }
            if let Some((name, list)) = w.snapshots() {
                snapshots.insert(name, list);
            }
        }
        Checkpoint {
            case_hash: self.hash.clone(),
            state: sim.state(),
            offsets,
            snapshots: Some(snapshots),
            analysis: self.uses.analysis.as_ref().map(|a| a.samples()),
            green_kubo: self
                .uses
                .analysis
                .as_ref()
                .and_then(|a| a.green_kubo_state()),
        }
        .write(&self.out)
    }

    /// The files the writers write (summary.json's list; patterns for snapshot series).
    pub fn files(&self) -> Vec<String> {
        self.writers.iter().flat_map(|w| w.files()).collect()
    }

    /// The `[analysis]`, if the run has one.
    pub fn analysis(&self) -> Option<&Analysis> {
        self.uses.analysis.as_ref()
    }

    /// The stress series kept in memory ([`Recording::keep_stress`]).
    pub fn into_stress_series(self) -> Vec<[f64; 4]> {
        self.uses.series.unwrap_or_default()
    }
}

/// One record step: the due writers get what they need, computed once.
fn write_records(
    sim: &mut Simulation,
    writers: &mut [Box<dyn Writer>],
    uses: &mut StressUse,
    steps: u64,
) -> Result<()> {
    let s = sim.step_count();
    let mut needs = Needs::default();
    for w in writers.iter().filter(|w| w.due(s, steps)) {
        let n = w.needs();
        needs.observables |= n.observables;
        needs.stress |= n.stress;
    }
    if uses.due(s, steps) {
        needs.observables = true;
        needs.stress = true;
    }
    // a Green-Kubo sample needs the stress alone
    let green_kubo = uses.green_kubo_due(s);
    needs.stress |= green_kubo;
    let events = sim.take_events();
    // what is written must be finite: a non-finite value stops the run before its record
    let obs = if needs.observables {
        Some(sim.finite_observables()?)
    } else {
        None
    };
    // only on these steps: the stress is an O(tuples) pass of its own
    let stress = if needs.stress {
        Some(sim.finite_stress()?)
    } else {
        None
    };
    if let (true, Some(o), Some(st)) = (uses.due(s, steps), &obs, &stress) {
        uses.record(o, st);
    }
    if let (true, Some(st), Some(a)) = (green_kubo, &stress, uses.analysis.as_mut()) {
        a.record_green_kubo(sim.time(), st);
    }
    let mut rec = Record {
        sim,
        observables: obs.as_ref(),
        stress: stress.as_ref(),
        events: &events,
    };
    for w in writers.iter_mut().filter(|w| w.due(s, steps)) {
        w.write(&mut rec)
            .with_context(|| format!("step {s}: writing {}", w.files().join(", ")))?;
    }
    Ok(())
}
