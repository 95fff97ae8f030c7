"""Type stubs of the compiled module selm._selm (crates/selm-py)."""

from os import PathLike
from typing import Any, Callable, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from .model import Model

__version__: str
KERNELS: list[str]
FEATURES: list[str]
BOLTZMANN: float
WATER_VISCOSITY: float
WATER_DENSITY: float

Array = npt.NDArray[np.float64]

class CaseError(ValueError):
    """A case that cannot be run: names the key path, the value and the fix."""

class RunStopped(RuntimeError):
    """A run stopped by its physics (a FENE bond past r0, a runaway step): the diagnosis."""

class Mobility:
    """The mobility H of the method on a periodic mesh, as operators on positions.

    Positions and forces are (N, 3) float64 arrays [nm], [amu nm ns^-2]; results are new
    (N, 3) arrays. The same numbers as ``selm mobility``.
    """

    def __init__(
        self,
        cells: Tuple[int, int, int],
        dx: float,
        viscosity: float,
        kernel: str = "peskin4",
        strain: float = 0.0,
        threads: Optional[int] = None,
    ) -> None: ...
    def mdot(self, positions: npt.ArrayLike, forces: npt.ArrayLike) -> Array:
        """H F: the velocity of each particle under the forces [nm/ns]."""
    def sqrt_mdot_w(self, positions: npt.ArrayLike, seed: int, step: int) -> Array:
        """A Gaussian sample of covariance H, keyed by (seed, step)."""
    def div_m(self, positions: npt.ArrayLike) -> Array:
        """div_X H by central differences (6N applications of H)."""
    def matrix(self, positions: npt.ArrayLike) -> Array:
        """The dense (3N, 3N) matrix H (row 3i+a: particle i, component a)."""
    def hydrodynamic_radius(self) -> float:
        """The kernel's hydrodynamic radius [nm]."""
    @property
    def frame_strain(self) -> float: ...
    @property
    def kernel(self) -> str: ...
    @property
    def cells(self) -> Tuple[int, int, int]: ...
    @property
    def dx(self) -> float: ...
    @property
    def viscosity(self) -> float: ...

class Forces:
    """The force terms of a simulation, by name, in evaluation order."""

    def append(self, f: Callable[[Array], Any], name: str = "python", virial: bool = False) -> None:
        """Adds f(positions) -> forces, or -> (forces, energy), or with virial=True ->
        (forces, energy, virial 3x3: W = -sum_j f_j (x) x_j), called whenever the scheme
        evaluates forces; with a virial the term is in stress() and stress.csv."""
    @property
    def names(self) -> list[str]: ...
    @property
    def total(self) -> Array:
        """The total force (N, 3) at the current positions [amu nm ns^-2], a copy."""
    def __array__(self, dtype: Any = None, copy: Optional[bool] = None) -> Array: ...
    def __len__(self) -> int: ...
    def __contains__(self, name: str) -> bool: ...

class Simulation:
    """A simulation of a selm.Model, or of a TOML case built by the same code as ``selm run``."""

    def __init__(self, model: Model, *, threads: Optional[int] = None) -> None:
        """The system a selm.Model describes, validated and built by the core (the checks
        and key paths of a case file). ``threads``: the simulation's own pool (all cores by
        default); the numbers do not depend on it."""
    @staticmethod
    def from_case(
        path: Union[str, PathLike[str]],
        overrides: Optional[Mapping[str, Any]] = None,
        *,
        seed: Optional[int],
        threads: Optional[int] = None,
    ) -> "Simulation":
        """Reads, overrides ({"key.path": value}), validates and builds a TOML case.

        ``seed`` is required: an int, or None for the case file's own seed.
        """
    @staticmethod
    def resume(
        path: Union[str, PathLike[str]],
        out: Union[str, PathLike[str]],
        overrides: Optional[Mapping[str, Any]] = None,
        *,
        seed: Optional[int],
        threads: Optional[int] = None,
    ) -> "Simulation":
        """from_case, then restore(out): the simulation that wrote ``out``, continued."""
    def restore(self, out: Union[str, PathLike[str]], writers: Optional[Sequence[Any]] = None) -> None:
        """Continues from the checkpoint in ``out`` (same case or model, overrides and seed;
        the hash is checked), the outputs (the same writers) cut back to it."""
    def run(
        self,
        steps: int,
        out: Optional[Union[str, PathLike[str]]] = None,
        writers: Optional[Sequence[Any]] = None,
    ) -> None:
        """Advances ``steps`` steps with the GIL released; with ``out``, writes the outputs
        there (``writers`` from selm.writers, or the case's [output]) and a checkpoint at
        the end; Ctrl-C stops at a step boundary, with a checkpoint."""
    def checkpoint(self) -> None:
        """Writes the checkpoint of the outputs now."""
    @property
    def forces(self) -> Forces:
        """The force terms; ``.append(f)`` adds one written in Python, ``.total`` the sum."""
    @property
    def out(self) -> Optional[PathLike[str]]: ...
    @property
    def positions(self) -> Array:
        """Wrapped positions (N, 3) [nm], a copy; settable between steps."""
    @positions.setter
    def positions(self, value: npt.ArrayLike) -> None: ...
    @property
    def unwrapped_positions(self) -> Array: ...
    def velocity_field(self) -> Array:
        """The fluid velocity on the mesh, (N1, N2, N3, 3) [nm/ns], a copy."""
    @property
    def step(self) -> int: ...
    @property
    def time(self) -> float: ...
    @property
    def dt(self) -> float: ...
    @property
    def case_steps(self) -> Optional[int]: ...
    @property
    def seed(self) -> int: ...
    @property
    def case_hash(self) -> str: ...
    @property
    def source(self) -> str: ...
    def observables(self) -> dict[str, Any]:
        """step, time, strain, frame_strain, shear_rate, remaps, energies, bonds, msd, ..."""
    def stress(self) -> dict[str, Array]:
        """The stress per term and "total", each 3x3 [amu nm^-1 ns^-2]."""

def blocking(series: npt.ArrayLike) -> Tuple[float, float]: ...
def steady_shear(sigma13: npt.ArrayLike, n1: npt.ArrayLike, rate: float) -> dict[str, Any]: ...
def oscillatory_moduli(
    t: npt.ArrayLike,
    sigma13: npt.ArrayLike,
    gamma0: float,
    omega: float,
    start: float = 0.0,
    t_min: float = 0.0,
) -> dict[str, Any]: ...
def replica_mean(replicas: npt.ArrayLike) -> Tuple[Array, Array]: ...
def dynamic_moduli(
    t: npt.ArrayLike, g: npt.ArrayLike, omega: npt.ArrayLike, oversample: int = 1
) -> Tuple[Array, Array]: ...
def maxwell_modes(t: npt.ArrayLike, g: npt.ArrayLike, per_decade: int = 8) -> Tuple[Array, Array]: ...
def laos(t: npt.ArrayLike, stress: npt.ArrayLike, gamma0: float, omega: float, start: float = 0.0) -> str: ...
