//! The Python module `selm._selm` (re-exported by the package `selm`, python/selm): the
//! mobility operators of the method ([`Mobility`], libMobility-shaped) and the simulation
//! of a case ([`Simulation`]), with numpy arrays in and out. Cases are read by the same
//! code as `selm run` (selm-cli's `case`: parse, typed overrides, validate, build), so the
//! same case and seed give the same numbers; errors raise `selm.CaseError` (the CLI's text)
//! and `selm.RunStopped` (the diagnosis of a stopped run). Long calls release the GIL.

use numpy::{PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use selm_cli::case;
use selm_cli::checkpoint::Checkpoint;
use selm_cli::run::Recorder;
use selm_core::forces::{Force, ForceError};
use selm_core::hydro::mobility::MobilityOperator;
use selm_core::{Cell, KernelKind, SimError, Simulation as CoreSimulation, Vec3};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

pyo3::create_exception!(
    selm,
    CaseError,
    PyValueError,
    "A case (file, overrides or parameters) that cannot be run: the message names the key \
     path, the value and the fix, in the words of the selm command."
);
pyo3::create_exception!(
    selm,
    RunStopped,
    PyRuntimeError,
    "A run that stopped on an error of its physics (a FENE bond past r0, a step that ran \
     away, a non-finite value): the message is the diagnosis and what to change."
);

/// (N, 3) float64 array -> positions, naming the argument in the error.
fn vec3s(name: &str, a: &PyReadonlyArray2<'_, f64>) -> PyResult<Vec<Vec3>> {
    let shape = a.shape();
    if shape.len() != 2 || shape[1] != 3 {
        return Err(PyValueError::new_err(format!(
            "{name}: an array of shape (N, 3) is needed, not {shape:?}"
        )));
    }
    let view = a.as_array();
    let mut out = Vec::with_capacity(shape[0]);
    for (i, row) in view.outer_iter().enumerate() {
        let p = [row[0], row[1], row[2]];
        if !p.iter().all(|x| x.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "{name}[{i}]: {p:?} is not finite"
            )));
        }
        out.push(p);
    }
    Ok(out)
}

fn array<'py>(py: Python<'py>, v: &[Vec3]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = v.iter().flatten().copied().collect();
    numpy::PyArray1::from_vec(py, flat)
        .reshape([v.len(), 3])
        .expect("3 columns")
}

fn matrix<'py>(py: Python<'py>, m: &[[f64; 3]; 3]) -> Bound<'py, PyArray2<f64>> {
    array(py, m)
}

fn kernel_named(name: &str) -> PyResult<KernelKind> {
    KernelKind::from_name(name).ok_or_else(|| {
        let names: Vec<&str> = KernelKind::ALL.iter().map(|k| k.name()).collect();
        PyValueError::new_err(format!(
            "kernel: \"{name}\" is not known; use one of {names:?}"
        ))
    })
}

/// The threads a simulation or an operator works on (all cores by default); the numbers
/// do not depend on their count.
fn thread_pool(threads: Option<usize>) -> PyResult<rayon::ThreadPool> {
    if threads == Some(0) {
        return Err(PyValueError::new_err(
            "threads: 0; give at least 1 (or None for all cores)",
        ));
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| PyRuntimeError::new_err(format!("threads: the thread pool cannot start: {e}")))
}

/// The mobility H of the method on a periodic mesh, as operators on particle positions.
///
/// Mobility(cells, dx, viscosity, kernel="peskin4", strain=0.0): `cells` nodes per axis
/// (N1, N2, N3) of spacing `dx` [nm], fluid viscosity [amu nm^-1 ns^-1], the
/// immersed-boundary kernel (peskin4, peskin3, bkp6, es4, es5, es6) and the Lees-Edwards
/// strain of the frame (|strain| > 1/2 is remapped as a run would). Positions and forces are
/// (N, 3) float64 arrays; results are new arrays. The same numbers as `selm mobility`.
#[pyclass(module = "selm", name = "Mobility")]
struct Mobility {
    op: Mutex<MobilityOperator>,
    pool: rayon::ThreadPool,
}

impl Mobility {
    /// Runs `f` on the operator with the GIL released, on a worker of the operator's pool.
    fn with_op<T: Send>(
        &self,
        py: Python<'_>,
        f: impl FnOnce(&mut MobilityOperator) -> T + Send,
    ) -> PyResult<T> {
        py.detach(|| self.pool.install(|| self.op().map(|mut op| f(&mut op))))
    }

    fn op(&self) -> PyResult<MutexGuard<'_, MobilityOperator>> {
        self.op
            .lock()
            .map_err(|_| PyRuntimeError::new_err("the operator is unusable after a panic"))
    }
}

#[pymethods]
impl Mobility {
    #[new]
    #[pyo3(signature = (cells, dx, viscosity, kernel = "peskin4", strain = 0.0, threads = None))]
    fn new(
        cells: (usize, usize, usize),
        dx: f64,
        viscosity: f64,
        kernel: &str,
        strain: f64,
        threads: Option<usize>,
    ) -> PyResult<Self> {
        let pool = thread_pool(threads)?;
        let op = MobilityOperator::new(
            kernel_named(kernel)?,
            [cells.0, cells.1, cells.2],
            dx,
            viscosity,
            strain,
        )
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Mobility {
            op: Mutex::new(op),
            pool,
        })
    }

    /// H F: the velocity [nm/ns] of each particle under `forces` [amu nm ns^-2].
    fn mdot<'py>(
        &self,
        py: Python<'py>,
        positions: PyReadonlyArray2<'py, f64>,
        forces: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let x = vec3s("positions", &positions)?;
        let f = vec3s("forces", &forces)?;
        if f.len() != x.len() {
            return Err(PyValueError::new_err(format!(
                "forces: {} rows for {} positions; give one force per particle",
                f.len(),
                x.len()
            )));
        }
        let mut v = vec![[0.0; 3]; x.len()];
        self.with_op(py, |op| op.mdot(&x, &f, &mut v))?;
        Ok(array(py, &v))
    }

    /// H^(1/2) W: a Gaussian sample of covariance H (the method's Fourier-space draw),
    /// keyed by `seed` and `step`: the same pair gives the same sample.
    fn sqrt_mdot_w<'py>(
        &self,
        py: Python<'py>,
        positions: PyReadonlyArray2<'py, f64>,
        seed: u64,
        step: u64,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let x = vec3s("positions", &positions)?;
        let mut v = vec![[0.0; 3]; x.len()];
        self.with_op(py, |op| op.sqrt_mdot_w(&x, seed, step, &mut v))?;
        Ok(array(py, &v))
    }

    /// div_X H (what k_B T times adds to the drift), by central differences: 6N
    /// applications of H.
    fn div_m<'py>(
        &self,
        py: Python<'py>,
        positions: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let x = vec3s("positions", &positions)?;
        let mut v = vec![[0.0; 3]; x.len()];
        self.with_op(py, |op| op.div_m(&x, &mut v))?;
        Ok(array(py, &v))
    }

    /// The dense (3N, 3N) matrix H (row 3i+a: particle i, component a): for small systems.
    fn matrix<'py>(
        &self,
        py: Python<'py>,
        positions: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let x = vec3s("positions", &positions)?;
        let h = self.with_op(py, |op| op.matrix(&x))?;
        let n = h.len();
        let flat: Vec<f64> = h.into_iter().flatten().collect();
        Ok(numpy::PyArray1::from_vec(py, flat)
            .reshape([n, n])
            .expect("square"))
    }

    /// The kernel's hydrodynamic radius [nm].
    fn hydrodynamic_radius(&self) -> PyResult<f64> {
        Ok(self.op()?.hydrodynamic_radius())
    }

    /// The strain of the frame the operator works in (remapped into [-c/2, c/2]).
    #[getter]
    fn frame_strain(&self) -> PyResult<f64> {
        Ok(self.op()?.frame_strain())
    }

    #[getter]
    fn kernel(&self) -> PyResult<&'static str> {
        Ok(self.op()?.kernel().name())
    }

    #[getter]
    fn cells(&self) -> PyResult<(usize, usize, usize)> {
        let n = self.op()?.grid().n;
        Ok((n[0], n[1], n[2]))
    }

    #[getter]
    fn dx(&self) -> PyResult<f64> {
        Ok(self.op()?.grid().dx)
    }

    #[getter]
    fn viscosity(&self) -> PyResult<f64> {
        Ok(self.op()?.viscosity())
    }
}

/// A Python value as the TOML value a case file would hold there.
fn to_toml(key: &str, v: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    let bad = || {
        CaseError::new_err(format!(
            "overrides[\"{key}\"]: {} is not a value a case holds; give a bool, int, float, \
             str, or a list or dict of those",
            v.repr().map_or("?".into(), |r| r.to_string())
        ))
    };
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        return v
            .extract::<i64>()
            .map(toml::Value::Integer)
            .map_err(|_| bad());
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let items: PyResult<Vec<toml::Value>> = v.try_iter()?.map(|x| to_toml(key, &x?)).collect();
        return Ok(toml::Value::Array(items?));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut t = toml::map::Map::new();
        for (k, x) in d.iter() {
            let k: String = k.extract().map_err(|_| bad())?;
            t.insert(k.clone(), to_toml(&format!("{key}.{k}"), &x)?);
        }
        return Ok(toml::Value::Table(t));
    }
    // numpy scalars and other numbers
    if let Ok(x) = v.extract::<i64>() {
        return Ok(toml::Value::Integer(x));
    }
    if let Ok(x) = v.extract::<f64>() {
        return Ok(toml::Value::Float(x));
    }
    Err(bad())
}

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

/// A force written in Python: `f(positions) -> forces` or `-> (forces, energy)`, called
/// with the wrapped (N, 3) positions each time the scheme evaluates forces (once a step
/// for Euler-Maruyama, twice for the midpoint scheme). The exception it raises is kept and
/// raised again by `run`.
struct PythonForce {
    name: String,
    callable: Py<PyAny>,
    raised: Arc<Mutex<Option<PyErr>>>,
}

impl PythonForce {
    fn call(&self, py: Python<'_>, positions: &[Vec3], forces: &mut [Vec3]) -> PyResult<f64> {
        let r = self.callable.bind(py).call1((array(py, positions),))?;
        let (f, energy) = match r.cast::<PyTuple>() {
            Ok(t) if t.len() == 2 => (t.get_item(0)?, t.get_item(1)?.extract::<f64>()?),
            Ok(t) => {
                return Err(PyValueError::new_err(format!(
                    "force \"{}\": returned a tuple of {}; return forces, or (forces, energy)",
                    self.name,
                    t.len()
                )))
            }
            Err(_) => (r, 0.0),
        };
        let f: PyReadonlyArray2<'_, f64> = f.extract().map_err(|_| {
            PyValueError::new_err(format!(
                "force \"{}\": returned {}; return an (N, 3) float64 array of forces",
                self.name,
                f.repr().map_or("?".into(), |r| r.to_string())
            ))
        })?;
        let f = vec3s(&format!("force \"{}\"", self.name), &f)?;
        if f.len() != forces.len() {
            return Err(PyValueError::new_err(format!(
                "force \"{}\": {} rows for {} particles",
                self.name,
                f.len(),
                forces.len()
            )));
        }
        for (a, b) in forces.iter_mut().zip(&f) {
            for k in 0..3 {
                a[k] += b[k];
            }
        }
        Ok(energy)
    }
}

impl Force for PythonForce {
    fn name(&self) -> &str {
        &self.name
    }

    fn accumulate(
        &self,
        positions: &[Vec3],
        _cell: &Cell,
        forces: &mut [Vec3],
    ) -> Result<f64, ForceError> {
        Python::attach(|py| self.call(py, positions, forces)).map_err(|e| {
            let message = e.to_string();
            if let Ok(mut slot) = self.raised.lock() {
                *slot = Some(e);
            }
            ForceError::External {
                term: self.name.clone(),
                message,
            }
        })
    }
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

/// A simulation of a case: the same validated system `selm run` builds, stepped from
/// Python. Make one with `Simulation.from_case`.
#[pyclass(module = "selm", name = "Simulation")]
struct Simulation {
    sim: Mutex<CoreSimulation>,
    /// integrator.steps of the case (what `selm run` runs).
    case_steps: u64,
    source: String,
    seed: u64,
    hash: String,
    /// The exception a Python force raised last, per Python force.
    raised: Mutex<Vec<Arc<Mutex<Option<PyErr>>>>>,
    /// Set while the simulation steps or evaluates forces.
    stepping: AtomicBool,
    /// The threads it steps on: the step runs on a worker of this pool, as `selm run`'s
    /// does (parallel regions entered from outside a pool each pay a hand-over).
    pool: rayon::ThreadPool,
    /// The case's [output] intervals and checkpoint.every, for `run(..., out=DIR)`.
    intervals: case::Intervals,
    checkpoint_every: u64,
    /// The outputs, once `run` was given a directory (or the simulation was resumed).
    recorder: Mutex<Option<Recorder>>,
}

impl Simulation {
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

    /// The case's writers in `dir` (new files, with the records of the current step), once;
    /// a later run may name the same directory again, not another.
    fn open_outputs(&self, py: Python<'_>, dir: &std::path::Path) -> PyResult<()> {
        let mut sim = self.held(py)?;
        let mut rec = self.recorder.lock().map_err(|_| poisoned())?;
        match rec.as_ref() {
            Some(r) if r.out() == dir => Ok(()),
            Some(r) => Err(PyValueError::new_err(format!(
                "out: {} while this simulation writes to {}; one simulation writes one directory",
                dir.display(),
                r.out().display()
            ))),
            None => {
                let _busy = Stepping::mark(&self.stepping);
                let r = Recorder::open(
                    dir,
                    self.hash.clone(),
                    self.case_steps,
                    self.checkpoint_every,
                    &self.intervals,
                    &mut sim,
                    None,
                )
                .map_err(output_error)?;
                *rec = Some(r);
                Ok(())
            }
        }
    }

    /// Reads, overrides, validates and builds a case (from_case, resume).
    fn build(
        path: std::path::PathBuf,
        overrides: Option<&Bound<'_, PyDict>>,
        seed: Option<u64>,
        threads: Option<usize>,
    ) -> PyResult<Self> {
        let pool = thread_pool(threads)?;
        let source = path.display().to_string();
        let text = std::fs::read_to_string(&path)
            .map_err(|e| CaseError::new_err(format!("cannot read case file {source}: {e}")))?;
        let fail = |e: case::CaseError| CaseError::new_err(format!("{source}: {e}"));
        let mut tree = case::parse_tree(&text, &[]).map_err(fail)?;
        if let Some(o) = overrides {
            for (k, v) in o.iter() {
                let k: String = k
                    .extract()
                    .map_err(|_| CaseError::new_err("overrides: the keys are key paths (str)"))?;
                let value = to_toml(&k, &v)?;
                case::apply_value(&mut tree, &k, value).map_err(fail)?;
            }
        }
        let has_seed = tree.get("seed").is_some();
        let mut c = case::from_tree(tree).map_err(fail)?;
        match seed {
            Some(s) => c.seed = s,
            None if has_seed => {}
            None => {
                return Err(CaseError::new_err(format!(
                    "{source}: seed: the case gives none; pass seed=N (selm has no hidden seed)"
                )))
            }
        }
        let built = case::build(&c).map_err(fail)?;
        let hash = c.hash().map_err(fail)?;
        let sim = CoreSimulation::new(built.system)
            .map_err(|e| CaseError::new_err(format!("{source}: {e}")))?;
        Ok(Simulation {
            sim: Mutex::new(sim),
            case_steps: built.steps,
            source,
            seed: c.seed,
            hash,
            raised: Mutex::new(Vec::new()),
            stepping: AtomicBool::new(false),
            pool,
            intervals: built.output,
            checkpoint_every: built.checkpoint_every,
            recorder: Mutex::new(None),
        })
    }

    /// Up to `left` steps, for at most about 50 ms (then the caller looks at Python's
    /// signals): the steps taken, or the error that stopped them. Without the GIL.
    fn steps(&self, left: u64) -> PyResult<Result<u64, Halt>> {
        let mut sim = self.sim()?;
        let mut rec = self.recorder.lock().map_err(|_| poisoned())?;
        let _stepping = Stepping::mark(&self.stepping);
        let t0 = Instant::now();
        let mut n = 0;
        while n < left {
            if let Err(e) = sim.step() {
                return Ok(Err(Halt::Sim(e)));
            }
            if let Some(r) = rec.as_mut() {
                if let Err(e) = r.record(&mut sim) {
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
        self.sim
            .lock()
            .map_err(|_| PyRuntimeError::new_err("the simulation is unusable after a panic"))
    }

    /// The simulation, from code that holds the GIL: while another thread steps it, waits
    /// with the GIL released (so that the stepping thread's Python forces can run); from
    /// inside a force of its own, an error instead of a deadlock.
    fn held(&self, py: Python<'_>) -> PyResult<MutexGuard<'_, CoreSimulation>> {
        loop {
            match self.sim.try_lock() {
                Ok(g) => return Ok(g),
                Err(std::sync::TryLockError::Poisoned(_)) => {
                    return Err(PyRuntimeError::new_err(
                        "the simulation is unusable after a panic",
                    ))
                }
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
}

#[pymethods]
impl Simulation {
    /// Simulation.from_case(path, overrides=None, *, seed): reads a TOML case, puts the
    /// overrides ({"key.path": value}, as `selm run --set`) into it, validates and builds
    /// it. `seed` is required: an int, or None for the seed the case file gives (a case
    /// without one is refused: no hidden seed).
    #[staticmethod]
    #[pyo3(signature = (path, overrides = None, *, seed, threads = None))]
    fn from_case(
        path: std::path::PathBuf,
        overrides: Option<&Bound<'_, PyDict>>,
        seed: Option<u64>,
        threads: Option<usize>,
    ) -> PyResult<Self> {
        Self::build(path, overrides, seed, threads)
    }

    /// Simulation.resume(path, out, overrides=None, *, seed, threads=None): the simulation
    /// that wrote `out` (with run(..., out=out)) or `selm run --out out`, continued from its
    /// checkpoint: the same case, overrides and seed are needed (the case hash is checked).
    /// Its outputs are cut back to the checkpoint and appended to by run; the continuation
    /// is bit-identical to the uninterrupted run.
    #[staticmethod]
    #[pyo3(signature = (path, out, overrides = None, *, seed, threads = None))]
    fn resume(
        py: Python<'_>,
        path: std::path::PathBuf,
        out: std::path::PathBuf,
        overrides: Option<&Bound<'_, PyDict>>,
        seed: Option<u64>,
        threads: Option<usize>,
    ) -> PyResult<Self> {
        let s = Self::build(path, overrides, seed, threads)?;
        let ck = Checkpoint::read(&out).map_err(|e| CaseError::new_err(format!("{e:#}")))?;
        if ck.case_hash != s.hash {
            return Err(CaseError::new_err(format!(
                "{}: the checkpoint was written for another case (case hash {} here, {} in the \
                 checkpoint): resume with the same case file, overrides and seed",
                out.join("checkpoint.selm").display(),
                s.hash,
                ck.case_hash
            )));
        }
        {
            let mut sim = s.held(py)?;
            let _busy = Stepping::mark(&s.stepping);
            sim.restore(ck.state.clone())
                .map_err(|e| CaseError::new_err(format!("{}: {e}", out.display())))?;
            let r = Recorder::open(
                &out,
                s.hash.clone(),
                s.case_steps,
                s.checkpoint_every,
                &s.intervals,
                &mut sim,
                Some(&ck),
            )
            .map_err(output_error)?;
            *s.recorder.lock().map_err(|_| poisoned())? = Some(r);
        }
        Ok(s)
    }

    /// Writes the checkpoint of the outputs now (run does at its end and on Ctrl-C).
    fn checkpoint(&self, py: Python<'_>) -> PyResult<()> {
        let sim = self.held(py)?;
        let mut rec = self.recorder.lock().map_err(|_| poisoned())?;
        match rec.as_mut() {
            Some(r) => r.checkpoint(&sim).map_err(output_error),
            None => Err(PyValueError::new_err(
                "checkpoint: no outputs yet; run(steps, out=DIR) first",
            )),
        }
    }

    /// Adds a force written in Python: `f(positions)` gets the wrapped (N, 3) positions
    /// [nm] and returns the (N, 3) forces [amu nm ns^-2], or (forces, energy [amu nm^2
    /// ns^-2]). It is called whenever the scheme evaluates forces (now, and once a step for
    /// Euler-Maruyama); it has no virial, so it stays out of `stress()`.
    #[pyo3(signature = (f, name = "python"))]
    fn add_force(&self, py: Python<'_>, f: Py<PyAny>, name: &str) -> PyResult<()> {
        if !f.bind(py).is_callable() {
            return Err(PyValueError::new_err(format!(
                "add_force: {} is not callable; give f(positions) -> forces",
                f.bind(py).repr().map_or("?".into(), |r| r.to_string())
            )));
        }
        let raised = Arc::new(Mutex::new(None));
        let term = PythonForce {
            name: name.to_string(),
            callable: f,
            raised: raised.clone(),
        };
        self.raised
            .lock()
            .map_err(|_| PyRuntimeError::new_err("unusable after a panic"))?
            .push(raised);
        let mut sim = self.held(py)?;
        let _stepping = Stepping::mark(&self.stepping);
        let r = sim.add_term(Box::new(term));
        r.map_err(|e| self.error(e))
    }

    /// Advances `steps` steps with the GIL released (other Python threads run meanwhile).
    /// Ctrl-C (KeyboardInterrupt) stops it at a step boundary; a run that goes unstable
    /// raises RunStopped with the diagnosis, at the last valid step.
    #[pyo3(signature = (steps, out = None))]
    fn run(&self, py: Python<'_>, steps: u64, out: Option<std::path::PathBuf>) -> PyResult<()> {
        if let Some(dir) = out {
            self.open_outputs(py, &dir)?;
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
            if let Some(r) = self.recorder.lock().map_err(|_| poisoned())?.as_mut() {
                let saved = r.checkpoint(&sim).map_err(output_error);
                if result.is_ok() {
                    saved?;
                }
            }
        }
        result
    }

    /// The directory `run` writes to (None before a run was given one).
    #[getter]
    fn out(&self) -> PyResult<Option<std::path::PathBuf>> {
        let rec = self.recorder.lock().map_err(|_| poisoned())?;
        Ok(rec.as_ref().map(|r| r.out().to_path_buf()))
    }

    /// Positions wrapped into the current frame's cell [nm], (N, 3) (a copy). Setting them
    /// (between steps) places the particles there, starts their unwrapped trajectories
    /// anew and evaluates the forces.
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        Ok(array(py, self.held(py)?.positions()))
    }

    #[setter]
    fn set_positions(&self, py: Python<'_>, value: PyReadonlyArray2<'_, f64>) -> PyResult<()> {
        let x = vec3s("positions", &value)?;
        let mut sim = self.held(py)?;
        let _stepping = Stepping::mark(&self.stepping);
        sim.set_positions(&x).map_err(|e| match e {
            SimError::Param { .. } => PyValueError::new_err(e.to_string()),
            e => self.error(e),
        })
    }

    /// Unwrapped positions [nm], (N, 3) (a copy).
    #[getter]
    fn unwrapped_positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let u: Vec<Vec3> = self.held(py)?.unwrapped_positions().collect();
        Ok(array(py, &u))
    }

    /// Forces at the current positions [amu nm ns^-2], (N, 3) (a copy).
    #[getter]
    fn forces<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        Ok(array(py, self.held(py)?.forces()))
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

    /// integrator.steps of the case (what `selm run` runs).
    #[getter]
    fn case_steps(&self) -> u64 {
        self.case_steps
    }

    /// The seed the simulation draws with.
    #[getter]
    fn seed(&self) -> u64 {
        self.seed
    }

    /// The case's identity (as summary.json's case_hash).
    #[getter]
    fn case_hash(&self) -> String {
        self.hash.clone()
    }

    /// The case file read.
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
        let s = self.held(py)?.stress().map_err(stopped)?;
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

/// A 1-D float64 series, finite, naming the argument in the error.
fn finite_series(name: &str, a: &PyReadonlyArray1<'_, f64>) -> PyResult<Vec<f64>> {
    let v: Vec<f64> = a.as_array().iter().copied().collect();
    if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{name}[{i}]: {x} is not finite"
        )));
    }
    Ok(v)
}

fn estimate(e: selm_core::rheology::Estimate) -> (f64, f64) {
    (e.mean, e.se)
}

/// blocking(series) -> (mean, se): the mean of a time-correlated series and its standard
/// error by Flyvbjerg-Petersen blocking (what summary.json's analysis uses).
#[pyfunction]
fn blocking(series: PyReadonlyArray1<'_, f64>) -> PyResult<(f64, f64)> {
    let x = finite_series("series", &series)?;
    if x.len() < 2 {
        return Err(PyValueError::new_err("series: give at least 2 samples"));
    }
    Ok(estimate(selm_core::rheology::blocking(&x)))
}

/// steady_shear(sigma13, n1, rate) -> dict: eta_p = <sigma_13>/rate and Psi_1 =
/// <sigma_11 - sigma_33>/rate^2, each (mean, se) by blocking, and the samples used.
#[pyfunction]
fn steady_shear<'py>(
    py: Python<'py>,
    sigma13: PyReadonlyArray1<'py, f64>,
    n1: PyReadonlyArray1<'py, f64>,
    rate: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let (s, n) = (
        finite_series("sigma13", &sigma13)?,
        finite_series("n1", &n1)?,
    );
    if s.len() != n.len() || s.len() < 2 {
        return Err(PyValueError::new_err(format!(
            "sigma13 and n1: {} and {} samples; give two series of the same length, at least 2",
            s.len(),
            n.len()
        )));
    }
    if !(rate.is_finite() && rate != 0.0) {
        return Err(PyValueError::new_err(format!(
            "rate: {rate}; give the shear rate [1/ns], not 0"
        )));
    }
    let r = selm_core::rheology::steady_shear(&s, &n, rate);
    let d = PyDict::new(py);
    d.set_item("eta_p", estimate(r.eta_p))?;
    d.set_item("psi_1", estimate(r.psi_1))?;
    d.set_item("samples", r.samples)?;
    Ok(d)
}

/// oscillatory_moduli(t, sigma13, gamma0, omega, start=0.0, t_min=0.0) -> dict: G' and
/// G'' by least squares of sigma_13 = gamma0 [G' sin(w (t - start)) + G'' cos(w (t -
/// start))] over t >= t_min, each (mean, se), the samples and the periods covered.
#[pyfunction]
#[pyo3(signature = (t, sigma13, gamma0, omega, start = 0.0, t_min = 0.0))]
fn oscillatory_moduli<'py>(
    py: Python<'py>,
    t: PyReadonlyArray1<'py, f64>,
    sigma13: PyReadonlyArray1<'py, f64>,
    gamma0: f64,
    omega: f64,
    start: f64,
    t_min: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let (t, s) = (finite_series("t", &t)?, finite_series("sigma13", &sigma13)?);
    if t.len() != s.len() {
        return Err(PyValueError::new_err(format!(
            "t and sigma13: {} and {} samples; give series of the same length",
            t.len(),
            s.len()
        )));
    }
    if t.iter().filter(|x| **x >= t_min).count() < 4 {
        return Err(PyValueError::new_err(format!(
            "t_min = {t_min}: fewer than 4 samples at or after it"
        )));
    }
    let m = selm_core::rheology::oscillatory_moduli(&t, &s, gamma0, omega, start, t_min);
    let d = PyDict::new(py);
    d.set_item("storage_modulus", estimate(m.storage))?;
    d.set_item("loss_modulus", estimate(m.loss))?;
    d.set_item("samples", m.samples)?;
    d.set_item("periods", m.periods)?;
    Ok(d)
}

/// Pointwise means and their errors.
type MeanAndError<'py> = (
    Bound<'py, numpy::PyArray1<f64>>,
    Bound<'py, numpy::PyArray1<f64>>,
);

/// replica_mean(replicas) -> (mean, se): pointwise over the rows of an (R, T) array of
/// independent replicas' series (se = spread / sqrt(R)).
#[pyfunction]
fn replica_mean<'py>(
    py: Python<'py>,
    replicas: PyReadonlyArray2<'py, f64>,
) -> PyResult<MeanAndError<'py>> {
    let rows: Vec<Vec<f64>> = replicas
        .as_array()
        .outer_iter()
        .map(|r| r.iter().copied().collect())
        .collect();
    if rows.len() < 2 {
        return Err(PyValueError::new_err(format!(
            "replicas: {} rows; give an (R, T) array with R >= 2",
            rows.len()
        )));
    }
    let e = selm_core::rheology::replica_mean(&rows);
    Ok((
        numpy::PyArray1::from_vec(py, e.iter().map(|x| x.mean).collect()),
        numpy::PyArray1::from_vec(py, e.iter().map(|x| x.se).collect()),
    ))
}

#[pymodule]
fn _selm(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Mobility>()?;
    m.add_class::<Simulation>()?;
    m.add_function(wrap_pyfunction!(blocking, m)?)?;
    m.add_function(wrap_pyfunction!(steady_shear, m)?)?;
    m.add_function(wrap_pyfunction!(oscillatory_moduli, m)?)?;
    m.add_function(wrap_pyfunction!(replica_mean, m)?)?;
    m.add("CaseError", m.py().get_type::<CaseError>())?;
    m.add("RunStopped", m.py().get_type::<RunStopped>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add(
        "KERNELS",
        KernelKind::ALL.iter().map(|k| k.name()).collect::<Vec<_>>(),
    )?;
    Ok(())
}
