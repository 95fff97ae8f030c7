"""selm: the Stochastic Eulerian-Lagrangian Method from Python.

Fluctuating hydrodynamics on a periodic FFT mesh coupled through immersed-boundary kernels
to elastic microstructures, under Lees-Edwards shear (docs/python.md).

- ``selm.Simulation.from_case(path, overrides={...}, seed=...)``: the system a TOML case
  describes, built by the same code as ``selm run`` (same case and seed, same numbers),
  stepped with ``sim.run(steps)``; its state as numpy arrays.
- ``selm.Mobility(cells, dx, viscosity, kernel=..., strain=...)``: the mobility H of the
  method as operators (``mdot``, ``sqrt_mdot_w``, ``div_m``, ``matrix``), seedable.
- ``selm.analysis``: blocking errors, eta_p and Psi_1, G' and G'', replica means of arrays.
- ``selm.CaseError`` (a case that cannot run: key path, value, fix) and
  ``selm.RunStopped`` (the diagnosis of a run that stopped).
"""

from . import analysis
from ._selm import (
    KERNELS,
    CaseError,
    Mobility,
    RunStopped,
    Simulation,
    __version__,
)

__all__ = ["analysis", "KERNELS", "CaseError", "Mobility", "RunStopped", "Simulation", "__version__"]
