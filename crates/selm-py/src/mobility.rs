//! `selm.Mobility`: the mobility H of the method as operators on particle positions
//! (libMobility's shape), on the core's `hydro::mobility::MobilityOperator` (paper eqs.
//! 7.3, 7.14, 7.15): the same numbers as `selm mobility`.

use crate::convert::{array, kernel_named, positions_in, thread_pool, vec3s, within_budget, Whole};
use numpy::{PyArray2, PyArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use selm_core::hydro::mobility::MobilityOperator;
use std::sync::{Mutex, MutexGuard};

/// The mobility H of the method on a periodic mesh, as operators on particle positions.
///
/// Mobility(cells, dx, viscosity, kernel="peskin4", strain=0.0): `cells` nodes per axis
/// (N1, N2, N3) of spacing `dx` [nm], fluid viscosity [amu nm^-1 ns^-1], the
/// immersed-boundary kernel (a name of `selm.KERNELS`) and the Lees-Edwards
/// strain of the frame (|strain| > 1/2 is remapped as a run would). Positions and forces are
/// (N, 3) float64 arrays; results are new arrays. The same numbers as `selm mobility`.
#[pyclass(module = "selm", name = "Mobility")]
pub(crate) struct Mobility {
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

    /// Positions as a simulation takes them: an (N, 3) array of finite numbers near the cell.
    fn positions(&self, obj: &Bound<'_, PyAny>) -> PyResult<Vec<selm_core::Vec3>> {
        let lengths = self.op()?.grid().lengths();
        positions_in("positions", obj, lengths)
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
        py: Python<'_>,
        cells: (Whole, Whole, Whole),
        dx: f64,
        viscosity: f64,
        kernel: &str,
        strain: f64,
        threads: Option<Whole>,
    ) -> PyResult<Self> {
        let size = |w: Whole| usize::try_from(w.0).unwrap_or(usize::MAX);
        let cells = (size(cells.0), size(cells.1), size(cells.2));
        let pool = thread_pool(py, threads)?;
        let grid = selm_core::mesh::Grid::new([cells.0, cells.1, cells.2], dx);
        // the mesh buffers of a quasi-steady run (checked after the core's own checks of
        // the arguments would be too late: they allocate)
        if cells.0.max(cells.1).max(cells.2) <= 1 << 14 {
            let need = selm_core::sim::MemoryEstimate::of(
                grid,
                selm_core::Regime::QuasiSteady,
                0,
                pool.current_num_threads(),
            );
            within_budget(
                &format!("cells: {cells:?}: the operator's mesh"),
                need.total(),
                pool.current_num_threads(),
                "use a coarser mesh, or run where more memory is available",
            )?;
        }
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
        positions: &Bound<'py, PyAny>,
        forces: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let x = self.positions(positions)?;
        let f = vec3s("forces", forces)?;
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
        positions: &Bound<'py, PyAny>,
        seed: Whole,
        step: Whole,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (seed, step) = (seed.0, step.0);
        let x = self.positions(positions)?;
        let mut v = vec![[0.0; 3]; x.len()];
        self.with_op(py, |op| op.sqrt_mdot_w(&x, seed, step, &mut v))?;
        Ok(array(py, &v))
    }

    /// div_X H (what k_B T times adds to the drift), by central differences: 6N
    /// applications of H.
    fn div_m<'py>(
        &self,
        py: Python<'py>,
        positions: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let x = self.positions(positions)?;
        let mut v = vec![[0.0; 3]; x.len()];
        self.with_op(py, |op| op.div_m(&x, &mut v))?;
        Ok(array(py, &v))
    }

    /// The dense (3N, 3N) matrix H (row 3i+a: particle i, component a): for small systems.
    fn matrix<'py>(
        &self,
        py: Python<'py>,
        positions: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let x = self.positions(positions)?;
        // the matrix as the core builds it (rows) and its copy into the array: twice its size
        let n = 3 * x.len() as u64;
        within_budget(
            &format!(
                "positions: {} particles: the dense ({n}, {n}) matrix",
                x.len()
            ),
            n.saturating_mul(n).saturating_mul(16),
            self.pool.current_num_threads(),
            "use mdot (H F) and sqrt_mdot_w for large systems, or fewer particles",
        )?;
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

    /// The immersed-boundary kernel's name.
    #[getter]
    fn kernel(&self) -> PyResult<&'static str> {
        Ok(self.op()?.kernel().name())
    }

    /// Nodes per axis (N1, N2, N3).
    #[getter]
    fn cells(&self) -> PyResult<(usize, usize, usize)> {
        let n = self.op()?.grid().n;
        Ok((n[0], n[1], n[2]))
    }

    /// The mesh spacing [nm].
    #[getter]
    fn dx(&self) -> PyResult<f64> {
        Ok(self.op()?.grid().dx)
    }

    /// The fluid viscosity [amu nm^-1 ns^-1].
    #[getter]
    fn viscosity(&self) -> PyResult<f64> {
        Ok(self.op()?.viscosity())
    }
}
