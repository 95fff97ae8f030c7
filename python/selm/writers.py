"""The outputs of ``sim.run(steps, out=DIR, writers=[...])``: the writers of ``selm run``
(the same files and bytes), each with the steps between its records.

A writer records on the steps that are multiples of ``every`` (and, for a case, on the
case's last step). Without ``writers`` a run writes what the case's ``[output]`` and
``[checkpoint]`` tables ask for (a ``selm.Model``: ``Thermo(100)`` and ``Trajectory(1000)``,
checkpoints at the end of each run). The files are those of docs/case-file.md (``[output]``).
"""

from __future__ import annotations

from dataclasses import dataclass



class _Writer:
    _key = ""

    def __post_init__(self) -> None:
        every = getattr(self, "every")
        if isinstance(every, bool) or not isinstance(every, int) or every < 1:
            raise ValueError(f"{type(self).__name__}: every = {every!r}; give the steps between records, an int >= 1")


@dataclass(frozen=True)
class Thermo(_Writer):
    """thermo.csv: step, time, strain, energies, bond statistics, msd, ..."""

    every: int = 100
    _key = "thermo"


@dataclass(frozen=True)
class Trajectory(_Writer):
    """trajectory.xyz: extended XYZ frames of the wrapped positions (ASE, OVITO and MDAnalysis
    read it)."""

    every: int = 1000
    _key = "trajectory"


@dataclass(frozen=True)
class Stress(_Writer):
    """stress.csv: the microstructure stress (eq. 8.6), per term and total, six components."""

    every: int
    _key = "stress"


@dataclass(frozen=True)
class Velocity(_Writer):
    """velocity-STEP.vti and velocity.pvd: the mesh velocity for ParaView."""

    every: int
    _key = "velocity"


@dataclass(frozen=True)
class Spectrum(_Writer):
    """spectrum.csv (Regime I): the shell spectrum of the fluid velocity."""

    every: int
    _key = "spectrum"


@dataclass(frozen=True)
class Snapshot(_Writer):
    """particles-STEP.vtp and particles.pvd: particles, bonds and triangles for ParaView."""

    every: int
    _key = "snapshot"


@dataclass(frozen=True)
class H5md(_Writer):
    """trajectory.h5 (H5MD 1.1: h5py; MDAnalysis with ``format="H5MD"``): positions, the Lees-Edwards box,
    species, bonds, energy, strain and the stress of each term. Needs a package built with
    the cargo feature ``h5md`` (``"h5md" in selm.FEATURES``)."""

    every: int
    _key = "h5md"


@dataclass(frozen=True)
class Checkpoint(_Writer):
    """checkpoint.selm every ``every`` steps (besides the end of each run and Ctrl-C)."""

    every: int
    _key = "checkpoint"


# every writer class of this module: a new writer's class is exported by being defined
__all__ = [c.__name__ for c in _Writer.__subclasses__()]
