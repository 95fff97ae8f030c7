"""selm: the Stochastic Eulerian-Lagrangian Method from Python.

Fluctuating hydrodynamics on a periodic FFT mesh coupled through immersed-boundary kernels
to elastic microstructures, under Lees-Edwards shear (docs/python.md).

- ``selm.Simulation(selm.Model(seed=..., mesh=selm.Mesh(...), integrator=selm.Integrator(...),
  particles=[selm.RandomDimers(...)], bonds={...}, shear=selm.SteadyShear(...)))``: a
  system built in code, validated by the core as a case file is (the same keys, checks and
  key paths).
- ``selm.Simulation.from_case(path, overrides={...}, seed=...)``: the system a TOML case
  describes, built by the same code as ``selm run`` (same case and seed, same numbers).
- ``sim.run(steps, out=DIR, writers=[selm.writers.Thermo(100), ...])`` steps with the GIL
  released and writes ``selm run``'s files; ``sim.forces.append(f)`` adds a force written
  in Python; the state as numpy arrays.
- ``selm.Mobility(cells, dx, viscosity, kernel=..., strain=...)``: the mobility H of the
  method as operators (``mdot``, ``sqrt_mdot_w``, ``div_m``, ``matrix``), seedable.
- ``selm.analysis``: blocking errors, eta_p and Psi_1, G' and G'', replica means of arrays.
- ``selm.CaseError`` (a case or model that cannot run: key path, value, fix) and
  ``selm.RunStopped`` (the diagnosis of a run that stopped).
"""

from . import analysis, writers
from ._selm import (
    KERNELS,
    FEATURES,
    CaseError,
    Forces,
    Mobility,
    RunStopped,
    Simulation,
    __version__,
)
from . import model as _model
from .model import *  # noqa: F401,F403  (the classes of a model: selm.Model, selm.Mesh, ...)

__all__ = [
    "analysis",
    "writers",
    "KERNELS",
    "FEATURES",
    "CaseError",
    "RunStopped",
    "Forces",
    "Mobility",
    "Simulation",
    "__version__",
] + _model.__all__
