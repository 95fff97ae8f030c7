"""A system described in code: the same tables a TOML case holds, as objects.

``selm.Model(seed=..., mesh=..., integrator=..., particles=[...], ...)`` is handed to
``selm.Simulation(model)``, which reads it into the core's system description (the Rust
``selm_core::model::Model``) and validates and builds it there, as for a case file: the
same keys, defaults and checks, errors naming the same key paths (``particles[0].count``).
Nothing goes through TOML. Every class here is a frozen dataclass; its fields are the keys
of the case-file table of the same name (docs/case-file.md), in the units of the case files
(amu, nm, ns, K).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, Any, Callable, Mapping, Optional, Sequence, Tuple, Union, get_args

from ._selm import BOLTZMANN, WATER_DENSITY, WATER_VISCOSITY



def _plain(v: Any) -> Any:
    """numpy arrays and scalars, tuples and mappings as plain Python values."""
    if hasattr(v, "tolist"):
        return v.tolist()
    if isinstance(v, Mapping):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    return v


class _Table:
    """A case-file table: its fields, those set (not None), as a dict."""

    _tag: Tuple[str, str] = ("", "")

    def _table(self) -> dict:
        t = {f.name: _plain(getattr(self, f.name)) for f in fields(self)}  # type: ignore[arg-type]
        t = {k: v for k, v in t.items() if v is not None}
        key, name = self._tag
        if key:
            t[key] = name
        return t


@dataclass(frozen=True)
class Mesh(_Table):
    """``[mesh]``: nodes per axis (N1, N2, N3), spacing dx [nm], the kernel (``selm.KERNELS``)."""

    cells: Sequence[int]
    spacing: float
    kernel: str = "peskin4"


@dataclass(frozen=True)
class Fluid(_Table):
    """``[fluid]``: viscosity [amu nm^-1 ns^-1], density [amu nm^-3], temperature [K],
    thermal fluctuations on or off, and what a net external force means ("error",
    "backflow", "accelerate")."""

    viscosity: float = WATER_VISCOSITY
    density: float = WATER_DENSITY
    temperature: float = 300.0
    fluctuations: bool = True
    net_force: str = "error"


@dataclass(frozen=True)
class Integrator(_Table):
    """``[integrator]``: the time step dt [ns], the regime ("quasi_steady", Regime II;
    "time_dependent", Regime I), the scheme ("euler_maruyama", "midpoint",
    "leimkuhler_matthews") and the thermal drift ("none", "rfd"; None: the default of the
    model's version: "rfd" wherever it applies in version 2, the scheme's own in version 1).
    A model has no step count: a script runs as many steps as it asks for."""

    dt: float
    regime: str = "quasi_steady"
    scheme: str = "euler_maruyama"
    drift: Optional[str] = None


@dataclass(frozen=True)
class Guards(_Table):
    """``[guards]``: thresholds of the per-step checks (None: the kernel's defaults)."""

    step_warn: Optional[float] = None
    step_stop: Optional[float] = None
    fene_warn: Optional[float] = None
    energy_jump_warn: Optional[float] = None


@dataclass(frozen=True)
class SteadyShear(_Table):
    """``[shear] protocol = "steady"``: shear rate [1/ns] from ``start`` [ns] on; flow
    along x1, gradient along x3."""

    rate: float
    start: float = 0.0
    #: the flow and gradient directions: "x1" and "x3", the only ones (None: those)
    flow: Optional[str] = None
    gradient: Optional[str] = None
    _tag = ("protocol", "steady")


@dataclass(frozen=True)
class OscillatoryShear(_Table):
    """``[shear] protocol = "oscillatory"``: strain amplitude * sin(omega (t - start)),
    omega [rad/ns], start [ns]."""

    amplitude: float
    omega: float
    start: float = 0.0
    #: the flow and gradient directions: "x1" and "x3", the only ones (None: those)
    flow: Optional[str] = None
    gradient: Optional[str] = None
    _tag = ("protocol", "oscillatory")


@dataclass(frozen=True)
class SteadySegment(_Table):
    """A ``[[shear.segment]]`` of ``type = "steady"``: shear rate [1/ns] (negative: back) for
    ``duration`` [ns]; from rest it is a start-up."""

    rate: float
    duration: float
    _tag = ("type", "steady")


@dataclass(frozen=True)
class RestSegment(_Table):
    """A ``[[shear.segment]]`` of ``type = "rest"``: no shear for ``duration`` [ns]
    (cessation, relaxation after a step)."""

    duration: float
    _tag = ("type", "rest")


@dataclass(frozen=True)
class StepSegment(_Table):
    """A ``[[shear.segment]]`` of ``type = "step"``: the strain jumps by ``strain`` at once,
    every point moving affinely (the quasi-steady regime)."""

    strain: float
    _tag = ("type", "step")


@dataclass(frozen=True)
class OscillatorySegment(_Table):
    """A ``[[shear.segment]]`` of ``type = "oscillatory"``: strain s0 + amplitude
    exp(-decay tau) sin(omega tau), tau from the segment's start, for ``duration`` [ns];
    omega [rad/ns], decay [1/ns]."""

    amplitude: float
    omega: float
    duration: float
    decay: float = 0.0
    _tag = ("type", "oscillatory")


Segment = Union[SteadySegment, RestSegment, StepSegment, OscillatorySegment]


@dataclass(frozen=True)
class ScheduleShear(_Table):
    """``[shear] protocol = "schedule"``: the segments one after another from ``start`` [ns]
    (before: at rest; after the last: at rest at the strain reached). The strain is a closed
    form of the segments, continuous but at steps."""

    segment: Sequence[Segment]
    start: float = 0.0
    #: the flow and gradient directions: "x1" and "x3", the only ones (None: those)
    flow: Optional[str] = None
    gradient: Optional[str] = None
    _tag = ("protocol", "schedule")

    def _table(self) -> dict:
        for i, s in enumerate(self.segment):
            if not isinstance(s, get_args(Segment)):
                names = ", ".join(f"selm.{t.__name__}" for t in get_args(Segment))
                raise TypeError(f"shear.segment[{i}]: {s!r} is not one of {names}")
        t = super()._table()
        t["segment"] = [s._table() for s in self.segment]
        return t


@dataclass(frozen=True)
class CreepShear(_Table):
    """``[shear] protocol = "creep"``: stress control. The target shear stress ``stress``
    [amu nm^-1 ns^-2] from ``start`` for ``duration`` [ns], then 0 for ``recovery`` [ns]; the
    rate follows from sigma = mu gamma_dot + sigma_micro (exact in the quasi-steady regime, a
    controller of ``response_time`` [ns] in the time-dependent one), |gamma_dot| <=
    ``rate_cap`` [1/ns] (None: 2 |stress|/mu)."""

    stress: float
    duration: float
    recovery: float = 0.0
    start: float = 0.0
    rate_cap: Optional[float] = None
    response_time: Optional[float] = None
    #: the flow and gradient directions: "x1" and "x3", the only ones (None: those)
    flow: Optional[str] = None
    gradient: Optional[str] = None
    _tag = ("protocol", "creep")


@dataclass(frozen=True)
class FunctionShear(_Table):
    """``[shear] protocol = "function"``: the strain s(t) and rate ds/dt of two Python
    callables of the time [ns], from ``start`` (at rest before; s need not start at 0), called
    at both ends and the middle of every step, so the strain is a closed form of time. The
    rate must stay within ``max_rate`` [1/ns] (the bound the face's displacement per step is
    validated against; a rate past it stops the run). The callables are not part of the
    model's hash: a run resumed with other functions is not detected."""

    strain: Callable[[float], float]
    rate: Callable[[float], float]
    max_rate: float
    start: float = 0.0
    #: the flow and gradient directions: "x1" and "x3", the only ones (None: those)
    flow: Optional[str] = None
    gradient: Optional[str] = None
    _tag = ("protocol", "function")
    #: fields the core does not see (the callables are handed to the simulation)
    _python_only = ("strain", "rate")

    def _table(self) -> dict:
        t = {"max_rate": self.max_rate, "start": self.start, "protocol": "function"}
        t.update({k: v for k, v in (("flow", self.flow), ("gradient", self.gradient)) if v is not None})
        return t


@dataclass(frozen=True)
class Fene(_Table):
    """A FENE bond type (eq. 8.8): stiffness K [amu ns^-2], maximum extension r0 [nm]."""

    stiffness: float
    max_extension: float
    _tag = ("type", "fene")


@dataclass(frozen=True)
class Harmonic(_Table):
    """A harmonic bond type (eq. 8.11): stiffness K [amu ns^-2], rest length [nm]."""

    stiffness: float
    rest_length: float = 0.0
    _tag = ("type", "harmonic")


@dataclass(frozen=True)
class GaussianWell(_Table):
    """The gel's breakable bond type (eq. 8.19): stiffness, rest length r0 [nm], width
    sigma [nm]; it breaks past ``break_at`` widths."""

    stiffness: float
    rest_length: float
    width: float
    break_at: float = 3.0
    _tag = ("type", "gaussian_well")


@dataclass(frozen=True)
class Bending(_Table):
    """A bending angle type (eq. 8.12): stiffness K [amu nm^2 ns^-2]."""

    stiffness: float
    _tag = ("type", "bending")


@dataclass(frozen=True)
class Cosine(_Table):
    """A cosine angle type (eq. 8.20): stiffness K [amu nm^2 ns^-2], theta0 [degrees]."""

    stiffness: float
    angle: float
    _tag = ("type", "cosine")


@dataclass(frozen=True)
class RandomDimers(_Table):
    """``count`` dimers of the bond type ``bond`` (a name in ``Model.bonds``), at
    equilibrium lengths, random positions and orientations (drawn from the model's seed)."""

    count: int
    bond: str
    species: Optional[str] = None
    _tag = ("builder", "random_dimers")


@dataclass(frozen=True)
class Explicit(_Table):
    """Particles at given positions (an (N, 3) array [nm]), with bonded pairs (indices
    within the group) of the bond type ``bond`` and triples (i, j, k; vertex j) of the
    angle type ``angle``."""

    positions: Any
    bonds: Optional[Any] = None
    bond: Optional[str] = None
    triples: Optional[Any] = None
    angle: Optional[str] = None
    species: Optional[str] = None
    _tag = ("builder", "explicit")


@dataclass(frozen=True)
class Vesicle(_Table):
    """A triangulated vesicle (sec. 8.3): ``level`` refinements of the icosahedron (0-5,
    None: 2), diameter [nm], centre [nm] (None: the cell's), a harmonic ``bond`` type (the
    edges' stiffness) and a bending ``angle`` type."""

    diameter: float
    bond: str
    angle: str
    level: Optional[int] = None
    center: Optional[Sequence[float]] = None
    species: Optional[str] = None
    _tag = ("builder", "vesicle")


@dataclass(frozen=True)
class Gel(_Table):
    """Chains joined by breakable links (sec. 8.4): ``chains`` of ``points`` points, the
    binding ``sites`` within a chain, the chains' harmonic ``bond`` and bending ``angle``
    types, the links' gaussian-well ``link`` and cosine ``link_angle`` types."""

    chains: int
    bond: str
    angle: str
    link: str
    link_angle: str
    points: Optional[int] = None
    sites: Optional[Sequence[int]] = None
    min_distance: Optional[float] = None
    species: Optional[str] = None
    _tag = ("builder", "gel")


@dataclass(frozen=True)
class ExternalForce(_Table):
    """A constant force [amu nm ns^-2] on every particle of some groups (indices into
    ``Model.particles``) or of a list of particles (global indices); on all without either."""

    force: Sequence[float]
    groups: Optional[Sequence[int]] = None
    particles: Optional[Sequence[int]] = None


@dataclass(frozen=True)
class Structure(_Table):
    """A structure made by another tool: positions (N, 3) [nm], the species of each particle
    (None: all "structure"), bonded pairs and triples by type name (``{"fene": [(0, 1),
    ...]}``, indices within the group), and the box it was made in (``cell`` [nm], which must
    be the mesh's, and its ``xz_tilt``). The case files' ``lammps_data`` and ``xyz``
    builders read such structures from files."""

    positions: Any
    species: Optional[Sequence[str]] = None
    bonds: Mapping[str, Any] = field(default_factory=dict)
    angles: Mapping[str, Any] = field(default_factory=dict)
    cell: Optional[Sequence[float]] = None
    xz_tilt: Optional[float] = None
    source: Optional[str] = None
    _tag = ("builder", "structure")


class _Pairs(_Table):
    """A pair type's table: the potential's parameters for every pair of species (its own
    fields), per species (``species={"A": ...}``, combined by ``mixing``) or per pair
    (``between={"A:B": ...}``), the bonded neighbours left out (``exclude``: "none",
    "bonds" = 1-2, "angles" = 1-2 and 1-3) and the Verlet skin [nm]."""

    def _table(self) -> dict:
        t = super()._table()
        for key in ("species", "between"):
            t[key] = {k: _params(v) for k, v in getattr(self, key).items()}
        return t


def _params(v: Any) -> dict:
    """A potential's parameters for one species or pair: a mapping, or the same class."""
    if isinstance(v, _Pairs):
        t = v._table()
        return {k: x for k, x in t.items() if k not in ("type", "species", "between", "mixing", "exclude", "skin")}
    return _plain(v)


@dataclass(frozen=True)
class Wca(_Pairs):
    """Weeks-Chandler-Andersen pairs: 4 eps [(sigma/r)^12 - (sigma/r)^6] + eps for
    r < 2^(1/6) sigma; eps [amu nm^2 ns^-2], sigma [nm]."""

    epsilon: Optional[float] = None
    sigma: Optional[float] = None
    species: Mapping[str, Any] = field(default_factory=dict)
    between: Mapping[str, Any] = field(default_factory=dict)
    mixing: str = "lorentz_berthelot"
    exclude: str = "bonds"
    skin: Optional[float] = None
    _tag = ("type", "wca")


@dataclass(frozen=True)
class LennardJones(_Pairs):
    """Lennard-Jones pairs cut at ``cutoff`` [nm] and shifted to 0 there."""

    epsilon: Optional[float] = None
    sigma: Optional[float] = None
    cutoff: Optional[float] = None
    species: Mapping[str, Any] = field(default_factory=dict)
    between: Mapping[str, Any] = field(default_factory=dict)
    mixing: str = "lorentz_berthelot"
    exclude: str = "bonds"
    skin: Optional[float] = None
    _tag = ("type", "lennard_jones")


@dataclass(frozen=True)
class SoftRepulsion(_Pairs):
    """A harmonic overlap penalty K/2 (d - r)^2 for r < d: stiffness K [amu ns^-2],
    diameter d [nm]."""

    stiffness: Optional[float] = None
    diameter: Optional[float] = None
    species: Mapping[str, Any] = field(default_factory=dict)
    between: Mapping[str, Any] = field(default_factory=dict)
    mixing: str = "lorentz_berthelot"
    exclude: str = "bonds"
    skin: Optional[float] = None
    _tag = ("type", "soft")


@dataclass(frozen=True)
class Yukawa(_Pairs):
    """Screened Coulomb A exp(-r / lambda_D) / r, cut at ``cutoff`` and shifted: strength
    A = k_B T l_B Z_i Z_j [amu nm^3 ns^-2], debye_length [nm], cutoff [nm]; unlike species
    are given in ``between`` (not mixed)."""

    strength: Optional[float] = None
    debye_length: Optional[float] = None
    cutoff: Optional[float] = None
    species: Mapping[str, Any] = field(default_factory=dict)
    between: Mapping[str, Any] = field(default_factory=dict)
    mixing: str = "lorentz_berthelot"
    exclude: str = "bonds"
    skin: Optional[float] = None
    _tag = ("type", "yukawa")


Group = Union[RandomDimers, Explicit, Vesicle, Gel, Structure]
if TYPE_CHECKING:
    PairType = _Pairs
else:
    # every pair type's class, in the order of definition: a new potential's class joins by
    # being defined (test_every_registry_entry_has_its_class_with_the_core_s_keys checks them
    # against the core's registry)
    PairType = Union[tuple(_Pairs.__subclasses__())]
BondType = Union[Fene, Harmonic, GaussianWell]
AngleType = Union[Bending, Cosine]
Shear = Union[SteadyShear, OscillatoryShear, ScheduleShear, CreepShear, FunctionShear]


@dataclass(frozen=True)
class Model:
    """A whole system: the seed (required: every random stream, the builders' and the
    noise's, is drawn from it), the mesh, the integrator, the particle groups, and
    optionally the fluid (water at 300 K), named bond, angle and non-bonded pair types, the
    shear protocol (none), external forces, guards and the description's ``version`` (2, the
    newest: the thermal drift by default wherever it applies; 1 is the paper's choices, what
    a version-1 case file means). ``selm.Simulation(model)`` builds it."""

    seed: int
    mesh: Mesh
    integrator: Integrator
    particles: Sequence[Group]
    fluid: Fluid = field(default_factory=Fluid)
    bonds: Mapping[str, BondType] = field(default_factory=dict)
    angles: Mapping[str, AngleType] = field(default_factory=dict)
    pairs: Mapping[str, PairType] = field(default_factory=dict)
    shear: Optional[Shear] = None
    external_force: Sequence[ExternalForce] = ()
    guards: Guards = field(default_factory=Guards)
    version: int = 2

    def _tree(self) -> dict:
        """The case file's system tables (what the Rust side reads)."""

        def table(v: Any, what: str, types: tuple) -> dict:
            if not isinstance(v, types):
                names = ", ".join(f"selm.{t.__name__}" for t in types)
                raise TypeError(f"{what}: {v!r} is not one of {names}")
            return v._table()

        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or not 0 <= self.seed < 2**64:
            raise TypeError(f"seed: {self.seed!r}; give an int from 0 to 2^64 - 1 (selm has no hidden seed)")
        if isinstance(self.version, bool) or self.version not in (1, 2):
            raise TypeError(f"version: {self.version!r}; give 2 (the newest) or 1 (a version-1 case's meaning)")
        t = {
            "version": self.version,
            "seed": self.seed,
            "mesh": table(self.mesh, "mesh", (Mesh,)),
            "fluid": table(self.fluid, "fluid", (Fluid,)),
            "integrator": table(self.integrator, "integrator", (Integrator,)),
            "guards": table(self.guards, "guards", (Guards,)),
            "bonds": {n: table(b, f"bonds[{n!r}]", get_args(BondType)) for n, b in self.bonds.items()},
            "angles": {n: table(a, f"angles[{n!r}]", get_args(AngleType)) for n, a in self.angles.items()},
            "pairs": {n: table(p, f"pairs[{n!r}]", get_args(PairType)) for n, p in self.pairs.items()},
            "particles": [table(g, f"particles[{i}]", get_args(Group)) for i, g in enumerate(self.particles)],
            "external_force": [
                table(e, f"external_force[{i}]", (ExternalForce,)) for i, e in enumerate(self.external_force)
            ],
        }
        if self.shear is not None:
            t["shear"] = table(self.shear, "shear", get_args(Shear))
        return t


# the constants and every public class of this module: a new table's class is exported by
# being defined
__all__ = ["BOLTZMANN", "WATER_DENSITY", "WATER_VISCOSITY"] + [
    n for n, v in list(globals().items()) if isinstance(v, type) and v.__module__ == __name__ and not n.startswith("_")
]
