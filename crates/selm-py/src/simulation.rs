//! `selm.Simulation`: a validated system (a TOML case read by selm-cli's case code, or a
//! `selm.Model` read and built by the core) bound into the core's `Simulation` and stepped
//! from Python with the GIL released; its state as numpy arrays; outputs through
//! selm-io's writers and checkpoints (`record::Recorder`), so that a run from Python writes
//! the bytes `selm run` writes and resumes bit for bit.

use crate::convert::{array, matrix, thread_count, thread_pool, vec3s, Whole};
use crate::errors::{CaseError, RunStopped};
use crate::forces::{PythonForce, Raised};
use crate::value::{data, toml_value};
use crate::writers::{outputs, Outputs};
use numpy::{PyArray2, PyArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use selm_core::forces::ForceError;
use selm_core::{SimError, Simulation as CoreSimulation, System};
use selm_io::case;
use selm_io::checkpoint::Checkpoint;
use selm_io::output::WRITERS;
use selm_io::record::{Recorder, Recording};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// An output that cannot be written (a full disk, a directory that cannot be made).
fn output_error(e: anyhow::Error) -> PyErr {
    pyo3::exceptions::PyOSError::new_err(format!("{e:#}"))
}

fn poisoned() -> PyErr {
    PyRuntimeError::new_err("the simulation is unusable after a panic")
}

/// Why a chunk of steps ended early.
enum Halt {
    Sim(SimError),
    Output(anyhow::Error),
}

fn stopped(e: SimError) -> PyErr {
    RunStopped::new_err(e.to_string())
}

/// The build's remarks (slow mesh sizes, fast faces) as Python warnings.
fn warn(py: Python<'_>, source: &str, warnings: &[String]) -> PyResult<()> {
    let category = py.get_type::<pyo3::exceptions::PyUserWarning>();
    for w in warnings {
        let text = std::ffi::CString::new(format!("{source}: {w}"))
            .unwrap_or_else(|_| c"a build warning".into());
        PyErr::warn(py, &category, &text, 2)?;
    }
    Ok(())
}

/// Marks a simulation busy (stepping or evaluating forces, where its Python forces run)
/// until dropped, also on an early return.
struct Stepping<'a>(&'a AtomicBool);

impl<'a> Stepping<'a> {
    fn mark(flag: &'a AtomicBool) -> Self {
        flag.store(true, Ordering::SeqCst);
        Stepping(flag)
    }
}

impl Drop for Stepping<'_> {
    fn drop(&mut self) {
        self.0.store(false, Ordering::SeqCst);
    }
}

/// The outputs of a simulation once a run was given a directory.
struct Open {
    recorder: Recorder,
    outputs: Outputs,
}

/// A simulation: the validated system of a case or a model, stepped from Python. Make one
/// with `Simulation(model)` or `Simulation.from_case(path, ...)`.
#[pyclass(module = "selm", name = "Simulation", frozen)]
pub(crate) struct Simulation {
    sim: Mutex<CoreSimulation>,
    /// integrator.steps of a case (what `selm run` runs; records are due at it); None for
    /// a model.
    case_steps: Option<u64>,
    source: String,
    seed: u64,
    hash: String,
    /// The exception a Python force raised last, per Python force.
    raised: Mutex<Vec<Raised>>,
    /// Set while the simulation steps or evaluates forces.
    stepping: AtomicBool,
    /// The threads it steps on: the step runs on a worker of this pool, as `selm run`'s
    /// does (parallel regions entered from outside a pool each pay a hand-over).
    pool: rayon::ThreadPool,
    /// What a run writes when it is given no writers: the case's [output] and
    /// checkpoint.every, or a model's defaults.
    outputs: Outputs,
    /// The outputs, once `run` was given a directory (or the simulation was restored).
    open: Mutex<Option<Open>>,
}

impl Simulation {
    #[allow(clippy::too_many_arguments)]
    fn bind(
        py: Python<'_>,
        system: System,
        case_steps: Option<u64>,
        source: String,
        seed: u64,
        hash: String,
        outputs: Outputs,
        threads: Option<Whole>,
    ) -> PyResult<Self> {
        let pool = thread_pool(py, threads)?;
        let sim = CoreSimulation::new(system)
            .map_err(|e| CaseError::new_err(format!("{source}: {e}")))?;
        Ok(Simulation {
            sim: Mutex::new(sim),
            case_steps,
            source,
            seed,
            hash,
            raised: Mutex::new(Vec::new()),
            stepping: AtomicBool::new(false),
            pool,
            outputs,
            open: Mutex::new(None),
        })
    }

    /// Reads, overrides, validates and builds a case (from_case, resume).
    fn from_case_file(
        py: Python<'_>,
        path: PathBuf,
        overrides: Option<&Bound<'_, PyDict>>,
        seed: Option<Whole>,
        threads: Option<Whole>,
    ) -> PyResult<Self> {
        let source = path.display().to_string();
        let text =
            case::read_text(&path).map_err(|e| CaseError::new_err(format!("case file {e}")))?;
        let fail = |e: case::CaseError| CaseError::new_err(format!("{source}: {e}"));
        let mut tree = case::parse_tree(&text, &[]).map_err(fail)?;
        if let Some(o) = overrides {
            for (k, v) in o.iter() {
                let k: String = k
                    .extract()
                    .map_err(|_| CaseError::new_err("overrides: the keys are key paths (str)"))?;
                let key = format!("overrides[\"{k}\"]");
                let value = toml_value(&key, data(&key, &v)?)?;
                case::apply_value(&mut tree, &k, value).map_err(fail)?;
            }
        }
        let has_seed = tree.get("seed").is_some();
        let dir = case::case_dir(Some(&path));
        let mut c = case::from_tree_at(tree, Some(dir)).map_err(fail)?;
        match seed {
            Some(s) => c.seed = s.0,
            None if has_seed => {}
            None => {
                return Err(CaseError::new_err(format!(
                    "{source}: seed: the case gives none; pass seed=N (selm has no hidden seed)"
                )))
            }
        }
        let n = thread_count(py, threads)?;
        let threads = Some(Whole(n as u64));
        let built =
            case::build_within(&c, selm_io::host::memory_budget(n).as_ref(), n).map_err(fail)?;
        warn(py, &source, &built.warnings)?;
        let hash = c.hash().map_err(fail)?;
        let outputs = Outputs {
            every: built.output,
            checkpoint_every: built.checkpoint_every,
        };
        Self::bind(
            py,
            built.system,
            Some(built.steps),
            source,
            c.seed,
            hash,
            outputs,
            threads,
        )
    }

    /// A SimError as the exception to raise: a Python force's own exception where one
    /// raised it, RunStopped otherwise.
    fn error(&self, e: SimError) -> PyErr {
        if let SimError::Force {
            source: ForceError::External { .. },
            ..
        } = &e
        {
            if let Ok(slots) = self.raised.lock() {
                for slot in slots.iter() {
                    if let Some(err) = slot.lock().ok().and_then(|mut s| s.take()) {
                        return err;
                    }
                }
            }
        }
        stopped(e)
    }

    /// The writers a run or restore is given, or the simulation's own.
    fn outputs_of(&self, writers: Option<&Bound<'_, PyAny>>) -> PyResult<Outputs> {
        match writers {
            Some(w) => outputs(w),
            None => Ok(self.outputs.clone()),
        }
    }

    /// Opens the outputs in `dir` (new files with the records of the current step, or,
    /// from a checkpoint, the files cut back to it), once; a later run may name the same
    /// directory and writers again, not others.
    fn open_outputs(
        &self,
        py: Python<'_>,
        dir: &Path,
        o: Outputs,
        resume: Option<&Checkpoint>,
    ) -> PyResult<()> {
        let mut sim = self.held(py)?;
        let mut open = self.open.lock().map_err(|_| poisoned())?;
        if let Some(r) = open.as_ref() {
            if r.recorder.out() != dir {
                return Err(PyValueError::new_err(format!(
                    "out: {} while this simulation writes to {}; one simulation writes one \
                     directory",
                    dir.display(),
                    r.recorder.out().display()
                )));
            }
            if r.outputs != o {
                return Err(PyValueError::new_err(
                    "writers: other writers than the outputs were opened with; a simulation \
                     keeps its writers (give the same list, or none)",
                ));
            }
            return Ok(());
        }
        for k in WRITERS {
            if let (Some(what), true) = (k.regime_one_only, o.every.get(k.name) > 0) {
                if sim.unsteady_fluid().is_none() {
                    return Err(PyValueError::new_err(format!(
                        "writers: {} is {what} of Regime I; use integrator \
                         regime=\"time_dependent\", or leave it out",
                        k.class()
                    )));
                }
            }
        }
        let _busy = Stepping::mark(&self.stepping);
        let recording = Recording {
            steps: self.case_steps.unwrap_or(u64::MAX),
            checkpoint_every: o.checkpoint_every,
            every: o.every.clone(),
            analysis: None,
            keep_stress: false,
        };
        let mut recorder = Recorder::open(dir, self.hash.clone(), &recording, &sim, resume)
            .map_err(output_error)?;
        recorder.first_record(&mut sim).map_err(output_error)?;
        *open = Some(Open {
            recorder,
            outputs: o,
        });
        Ok(())
    }

    /// Up to `left` steps, for at most about 50 ms (then the caller looks at Python's
    /// signals): the steps taken, or the error that stopped them. Without the GIL.
    fn steps(&self, left: u64) -> PyResult<Result<u64, Halt>> {
        let mut sim = self.sim()?;
        let mut open = self.open.lock().map_err(|_| poisoned())?;
        let _stepping = Stepping::mark(&self.stepping);
        let t0 = Instant::now();
        let mut n = 0;
        while n < left {
            if let Err(e) = sim.step() {
                return Ok(Err(Halt::Sim(e)));
            }
            if let Some(r) = open.as_mut() {
                if let Err(e) = r.recorder.record(&mut sim) {
                    return Ok(Err(Halt::Output(e)));
                }
            }
            n += 1;
            if t0.elapsed() > Duration::from_millis(50) {
                break;
            }
        }
        Ok(Ok(n))
    }

    /// The simulation, waited for without the GIL (only where the GIL is released).
    fn sim(&self) -> PyResult<MutexGuard<'_, CoreSimulation>> {
        self.sim.lock().map_err(|_| poisoned())
    }

    /// The simulation, from code that holds the GIL: while another thread steps it, waits
    /// with the GIL released (so that the stepping thread's Python forces can run); from
    /// inside a force of its own, an error instead of a deadlock.
    fn held(&self, py: Python<'_>) -> PyResult<MutexGuard<'_, CoreSimulation>> {
        loop {
            match self.sim.try_lock() {
                Ok(g) => return Ok(g),
                Err(std::sync::TryLockError::Poisoned(_)) => return Err(poisoned()),
                Err(std::sync::TryLockError::WouldBlock) => {
                    if self.stepping.load(Ordering::SeqCst) {
                        return Err(PyRuntimeError::new_err(
                            "the simulation is stepping (in sim.run, or this is one of its \
                             own forces: a force written in Python gets the positions as its \
                             argument and cannot use the simulation it belongs to)",
                        ));
                    }
                    py.detach(|| std::thread::sleep(Duration::from_micros(200)));
                }
            }
        }
    }

    /// The names of the force terms, in evaluation order.
    pub(crate) fn term_names(&self, py: Python<'_>) -> PyResult<Vec<String>> {
        Ok(self
            .held(py)?
            .terms()
            .iter()
            .map(|t| t.name().to_string())
            .collect())
    }

    /// The total force at the current positions, (N, 3).
    pub(crate) fn total_forces<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        Ok(array(py, self.held(py)?.forces()))
    }

    /// Appends a Python force term (`sim.forces.append`).
    pub(crate) fn add_python_force(
        &self,
        py: Python<'_>,
        f: Py<PyAny>,
        name: &str,
        virial: bool,
    ) -> PyResult<()> {
        if self.open.lock().map_err(|_| poisoned())?.is_some() && virial {
            return Err(PyValueError::new_err(
                "forces.append: the outputs are open (their stress columns are fixed); append \
                 a force with a virial before the first run(..., out=)",
            ));
        }
        let raised: Raised = Arc::new(Mutex::new(None));
        let term = PythonForce {
            name: name.to_string(),
            callable: f,
            virial,
            raised: raised.clone(),
        };
        self.raised.lock().map_err(|_| poisoned())?.push(raised);
        let mut sim = self.held(py)?;
        let _stepping = Stepping::mark(&self.stepping);
        sim.add_term(Box::new(term)).map_err(|e| self.error(e))
    }
}

#[pymethods]
impl Simulation {
    /// Simulation(model, *, threads=None): the system a `selm.Model` describes, validated
    /// and built by the core (the checks and key paths of a case file). `threads`: the
    /// simulation's own pool (all cores by default); the numbers do not depend on it.
    #[new]
    #[pyo3(signature = (model, *, threads = None))]
    fn new(py: Python<'_>, model: &Bound<'_, PyAny>, threads: Option<Whole>) -> PyResult<Self> {
        let n = thread_count(py, threads)?;
        let threads = Some(Whole(n as u64));
        let m = crate::model::build(model, n)?;
        let source = "selm.Model".to_string();
        warn(py, &source, &m.built.warnings)?;
        let function = crate::strain::of_model(model)?;
        let s = Self::bind(
            py,
            m.built.system,
            None,
            source,
            m.seed,
            m.hash,
            Outputs::model_default(),
            threads,
        )?;
        if let Some(f) = function {
            let result = s.held(py)?.set_strain_function(Box::new(f));
            result.map_err(|e| s.error(e))?;
        }
        Ok(s)
    }

    /// Simulation.from_case(path, overrides=None, *, seed): reads a TOML case, puts the
    /// overrides ({"key.path": value}, as `selm run --set`) into it, validates and builds
    /// it. `seed` is required: an int, or None for the seed the case file gives (a case
    /// without one is refused: no hidden seed).
    #[staticmethod]
    #[pyo3(signature = (path, overrides = None, *, seed, threads = None))]
    fn from_case(
        py: Python<'_>,
        path: PathBuf,
        overrides: Option<&Bound<'_, PyDict>>,
        seed: Option<Whole>,
        threads: Option<Whole>,
    ) -> PyResult<Self> {
        Self::from_case_file(py, path, overrides, seed, threads)
    }

    /// Simulation.resume(path, out, overrides=None, *, seed, threads=None): from_case and
    /// restore(out): the simulation that wrote `out` (with run(..., out=out)) or `selm run
    /// --out out`, continued from its checkpoint.
    #[staticmethod]
    #[pyo3(signature = (path, out, overrides = None, *, seed, threads = None))]
    fn resume(
        py: Python<'_>,
        path: PathBuf,
        out: PathBuf,
        overrides: Option<&Bound<'_, PyDict>>,
        seed: Option<Whole>,
        threads: Option<Whole>,
    ) -> PyResult<Self> {
        let s = Self::from_case_file(py, path, overrides, seed, threads)?;
        s.restore(py, out, None)?;
        Ok(s)
    }

    /// restore(out, writers=None): continues from the checkpoint in `out` (written by this
    /// case or model with the same overrides and seed: its hash is checked) before any
    /// step or output; the outputs (the same writers as then) are cut back to the
    /// checkpoint and appended to by run. The continuation is bit-identical to the
    /// uninterrupted run.
    #[pyo3(signature = (out, writers = None))]
    fn restore(
        &self,
        py: Python<'_>,
        out: PathBuf,
        writers: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let o = self.outputs_of(writers)?;
        if self.open.lock().map_err(|_| poisoned())?.is_some() {
            return Err(PyValueError::new_err(
                "restore: this simulation has outputs open; restore a new one",
            ));
        }
        let ck = Checkpoint::read(&out).map_err(|e| CaseError::new_err(format!("{e:#}")))?;
        if ck.case_hash != self.hash {
            return Err(CaseError::new_err(format!(
                "{}: the checkpoint was written for another system (hash {} here, {} in the \
                 checkpoint): restore with the same case or model, overrides and seed",
                out.join("checkpoint.selm").display(),
                self.hash,
                ck.case_hash
            )));
        }
        {
            let mut sim = self.held(py)?;
            let _busy = Stepping::mark(&self.stepping);
            sim.restore(ck.state.clone())
                .map_err(|e| CaseError::new_err(format!("{}: {e}", out.display())))?;
        }
        self.open_outputs(py, &out, o, Some(&ck))
    }

    /// Writes the checkpoint of the outputs now (run does at its end and on Ctrl-C).
    fn checkpoint(&self, py: Python<'_>) -> PyResult<()> {
        let sim = self.held(py)?;
        let mut open = self.open.lock().map_err(|_| poisoned())?;
        match open.as_mut() {
            Some(r) => r.recorder.checkpoint(&sim).map_err(output_error),
            None => Err(PyValueError::new_err(
                "checkpoint: no outputs yet; run(steps, out=DIR) first",
            )),
        }
    }

    /// The force terms (`sim.forces.append(f)` adds one written in Python;
    /// `sim.forces.total` is the total force).
    #[getter]
    fn forces(slf: Bound<'_, Self>) -> Forces {
        Forces { sim: slf.unbind() }
    }

    /// run(steps, out=None, writers=None): advances `steps` steps with the GIL released
    /// (other Python threads run meanwhile). With `out`, writes the outputs there: the
    /// `writers` (selm.writers objects) or the case's [output]. Ctrl-C (KeyboardInterrupt)
    /// stops it at a step boundary, with a checkpoint; a run that goes unstable raises
    /// RunStopped with the diagnosis, at the last valid step.
    #[pyo3(signature = (steps, out = None, writers = None))]
    fn run(
        &self,
        py: Python<'_>,
        steps: Whole,
        out: Option<PathBuf>,
        writers: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let steps = steps.0;
        let o = self.outputs_of(writers)?;
        match out {
            Some(dir) => self.open_outputs(py, &dir, o, None)?,
            None if writers.is_some() => {
                return Err(PyValueError::new_err(
                    "writers: given without out=DIR; say where the files go",
                ))
            }
            None => {}
        }
        let mut done = 0u64;
        let result = (|| -> PyResult<()> {
            while done < steps {
                // chunks of about 50 ms between looks at Python's signals
                let chunk = py.detach(|| -> PyResult<Result<u64, Halt>> {
                    self.pool.install(|| self.steps(steps - done))
                })?;
                done += chunk.map_err(|h| match h {
                    Halt::Sim(e) => self.error(e),
                    Halt::Output(e) => output_error(e),
                })?;
                py.check_signals()?;
            }
            Ok(())
        })();
        // the end of a run, or Ctrl-C, is a checkpoint (a state that failed is not)
        let resumable = match &result {
            Ok(()) => true,
            Err(e) => e.is_instance_of::<pyo3::exceptions::PyKeyboardInterrupt>(py),
        };
        if resumable {
            let sim = self.held(py)?;
            if let Some(r) = self.open.lock().map_err(|_| poisoned())?.as_mut() {
                let saved = r.recorder.checkpoint(&sim).map_err(output_error);
                if result.is_ok() {
                    saved?;
                }
            }
        }
        result
    }

    /// The directory `run` writes to (None before a run was given one).
    #[getter]
    fn out(&self) -> PyResult<Option<PathBuf>> {
        let open = self.open.lock().map_err(|_| poisoned())?;
        Ok(open.as_ref().map(|r| r.recorder.out().to_path_buf()))
    }

    /// Positions wrapped into the current frame's cell [nm], (N, 3) (a copy). Setting them
    /// (between steps) places the particles there, starts their unwrapped trajectories
    /// anew and evaluates the forces.
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        Ok(array(py, self.held(py)?.positions()))
    }

    #[setter]
    fn set_positions(&self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let x = vec3s("positions", value)?;
        let mut sim = self.held(py)?;
        let _stepping = Stepping::mark(&self.stepping);
        sim.set_positions(&x).map_err(|e| match e {
            SimError::Param(_) => PyValueError::new_err(e.to_string()),
            e => self.error(e),
        })
    }

    /// Unwrapped positions [nm], (N, 3) (a copy).
    #[getter]
    fn unwrapped_positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let u: Vec<_> = self.held(py)?.unwrapped_positions().collect();
        Ok(array(py, &u))
    }

    /// The fluid velocity on the mesh [nm/ns] as an (N1, N2, N3, 3) array (a copy), node
    /// (m1, m2, m3) at q = m dx in the frame's coordinates: Regime I's state, or in
    /// Regime II the last step's mesh displacement over dt (zero before the first step).
    fn velocity_field<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let mut sim = self.held(py)?;
        let n = sim.params().grid.n;
        let v = sim.velocity_field();
        let mut flat = vec![0.0; 3 * n[0] * n[1] * n[2]];
        for m3 in 0..n[2] {
            for m2 in 0..n[1] {
                for m1 in 0..n[0] {
                    let node = m1 + n[0] * (m2 + n[1] * m3);
                    let at = 3 * ((m1 * n[1] + m2) * n[2] + m3);
                    for a in 0..3 {
                        flat[at + a] = v[a][node];
                    }
                }
            }
        }
        let a = numpy::PyArray1::from_vec(py, flat);
        Ok(a.reshape([n[0], n[1], n[2], 3])?.into_any())
    }

    /// Steps taken.
    #[getter]
    fn step(&self, py: Python<'_>) -> PyResult<u64> {
        Ok(self.held(py)?.step_count())
    }

    /// Simulated time [ns].
    #[getter]
    fn time(&self, py: Python<'_>) -> PyResult<f64> {
        Ok(self.held(py)?.time())
    }

    /// The time step [ns].
    #[getter]
    fn dt(&self, py: Python<'_>) -> PyResult<f64> {
        Ok(self.held(py)?.params().dt)
    }

    /// integrator.steps of a case (what `selm run` runs); None for a model.
    #[getter]
    fn case_steps(&self) -> Option<u64> {
        self.case_steps
    }

    /// The seed the simulation draws with.
    #[getter]
    fn seed(&self) -> u64 {
        self.seed
    }

    /// The system's identity (a case's summary.json case_hash; a model's hash of its
    /// tables): what a checkpoint is checked against.
    #[getter]
    fn case_hash(&self) -> String {
        self.hash.clone()
    }

    /// The case file read ("selm.Model" for a model).
    #[getter]
    fn source(&self) -> String {
        self.source.clone()
    }

    /// The observables now: step, time, strain, frame_strain, shear_rate, remaps,
    /// potential_energy, energy_per_particle_kT, bonds, mean_bond_length_sq,
    /// max_bond_ratio, msd, broken_tuples, fluid_kinetic_energy (floats and ints) and
    /// extension_moments (3x3).
    fn observables<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let o = self.held(py)?.observables();
        let d = PyDict::new(py);
        d.set_item("step", o.step)?;
        d.set_item("time", o.time)?;
        d.set_item("strain", o.strain)?;
        d.set_item("frame_strain", o.frame_strain)?;
        d.set_item("shear_rate", o.shear_rate)?;
        d.set_item("remaps", o.remaps)?;
        d.set_item("potential_energy", o.potential_energy)?;
        d.set_item("energy_per_particle_kT", o.energy_per_particle_kt)?;
        d.set_item("bonds", o.bonds.count)?;
        d.set_item("mean_bond_length_sq", o.bonds.mean_length_sq)?;
        d.set_item("max_bond_ratio", o.bonds.max_ratio)?;
        d.set_item("msd", o.msd)?;
        d.set_item("broken_tuples", o.broken)?;
        d.set_item("fluid_kinetic_energy", o.fluid_kinetic_energy)?;
        d.set_item("extension_moments", matrix(py, &o.extension))?;
        Ok(d)
    }

    /// The microstructure stress now [amu nm^-1 ns^-2] (paper eq. 8.6, the virial with
    /// Lees-Edwards images): {term name: 3x3, ..., "total": 3x3}.
    fn stress<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = {
            let sim = self.held(py)?;
            let _busy = Stepping::mark(&self.stepping);
            sim.stress().map_err(|e| self.error(e))?
        };
        let d = PyDict::new(py);
        for (name, m) in &s.parts {
            d.set_item(name, matrix(py, m))?;
        }
        d.set_item("total", matrix(py, &s.total))?;
        Ok(d)
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let sim = self.held(py)?;
        let g = sim.params().grid;
        Ok(format!(
            "selm.Simulation({}: {} particles, mesh {}x{}x{}, step {}, seed {})",
            self.source,
            sim.positions().len(),
            g.n[0],
            g.n[1],
            g.n[2],
            sim.step_count(),
            self.seed
        ))
    }
}

/// `sim.forces`: the simulation's force terms, by name, in the order they are evaluated;
/// `append(f, name, virial=False)` adds a force written in Python; `total` (and
/// `numpy.asarray(sim.forces)`) is the (N, 3) sum of all of them at the current positions.
#[pyclass(module = "selm", name = "Forces", frozen)]
pub(crate) struct Forces {
    pub sim: Py<Simulation>,
}

#[pymethods]
impl Forces {
    /// Adds f(positions) -> forces, (forces, energy), or with virial=True (forces, energy,
    /// virial): W = -sum_j f_j (x) x_j over the term's tuples [amu nm^2 ns^-2] (the stress
    /// is W / V); with a virial the term enters stress() and stress.csv.
    #[pyo3(signature = (f, name = "python", virial = false))]
    fn append(&self, py: Python<'_>, f: Py<PyAny>, name: &str, virial: bool) -> PyResult<()> {
        if !f.bind(py).is_callable() {
            return Err(PyValueError::new_err(format!(
                "forces.append: {} is not callable; give f(positions) -> forces",
                f.bind(py).repr().map_or("?".into(), |r| r.to_string())
            )));
        }
        let sim = self.sim.get();
        if sim.term_names(py)?.iter().any(|n| n == name) {
            return Err(PyValueError::new_err(format!(
                "forces.append: a term named \"{name}\" exists; give name=\"...\" of its own \
                 (stress columns and events are named by it)"
            )));
        }
        sim.add_python_force(py, f, name, virial)
    }

    /// The terms' names.
    #[getter]
    fn names(&self, py: Python<'_>) -> PyResult<Vec<String>> {
        self.sim.get().term_names(py)
    }

    /// The total force at the current positions [amu nm ns^-2], (N, 3) (a copy).
    #[getter]
    fn total<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.sim.get().total_forces(py)
    }

    #[pyo3(signature = (dtype = None, copy = None))]
    fn __array__<'py>(
        &self,
        py: Python<'py>,
        dtype: Option<Bound<'py, PyAny>>,
        copy: Option<bool>,
    ) -> PyResult<Bound<'py, PyAny>> {
        if copy == Some(false) {
            return Err(PyValueError::new_err(
                "sim.forces is computed into a new array; it cannot be viewed without a copy",
            ));
        }
        let a = self.total(py)?.into_any();
        match dtype {
            Some(d) => a.call_method1("astype", (d,)),
            None => Ok(a),
        }
    }

    fn __len__(&self, py: Python<'_>) -> PyResult<usize> {
        Ok(self.names(py)?.len())
    }

    fn __contains__(&self, py: Python<'_>, name: &str) -> PyResult<bool> {
        Ok(self.names(py)?.iter().any(|n| n == name))
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        Ok(format!("selm.Forces({:?})", self.names(py)?))
    }
}
