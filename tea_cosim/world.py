"""A simulated world by name: the teachers, the leaf population, the measurement and the taught stiffness bands.

The paper's teachers and leaves are not public, so everything that stands in for them is one :class:`World`:

* ``teacher`` — how the simulated people move (:class:`~tea_cosim.teacher.TeacherModel`);
* ``population`` — the leaves and their branches (:class:`~tea_cosim.population.LeafPopulation`);
* ``procedure`` — how the robot measures k (:class:`~tea_cosim.stiffness.StiffnessProcedure`);
* ``k_bands`` and the group sizes — which branches the operator has taught on: the paper's soft (9) and stiff
  (14) groups, plus intermediate ones held out from learning, as the paper's Table II needs.

Two worlds ship. ``"calibrated"`` (the default) is the parameter set :func:`tea_cosim.calibration.calibrate`
fitted to what the paper reports about its inputs, stored with its residuals, seeds and date in
``tea_cosim/data/worlds/calibrated.json``. ``"felt_force"`` is the study's first world, kept by name for
comparison: its teachers pull to a felt force, so the lift shrinks with k, against the paper. ``"large_angle"`` is
the calibration's best fit on the large-rotation petiole (``fmus/LeafOnBranchLargeAngle.fmu``), for use with that
plant. ``"calibration_start"`` is the world the stored calibrated world's fit started from (its provenance's
``rerun`` command repeats that fit).

Examples
--------
>>> from tea_cosim.world import get_world
>>> get_world("felt_force").teacher.pull_mode
'felt_force'
"""

import functools
import json
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from ._validation import as_generator
from .errors import InputError
from .population import LeafPopulation
from .stiffness import StiffnessProcedure
from .teacher import DEFAULT_K_RANGES, SPREADS, DemonstrationSet, SimulatedTeacher, TeacherModel

__all__ = ["World", "WORLD_NAMES", "WORLD_DIR", "DEFAULT_WORLD", "get_world", "teach", "GROUPS"]

#: Where the stored worlds live.
WORLD_DIR = Path(__file__).resolve().parent / "data" / "worlds"
#: The world the study uses unless told otherwise.
DEFAULT_WORLD = "calibrated"
#: The taught groups, in the order they are taught: learned from (low, high), held out (mid).
GROUPS = ("low", "high", "mid")


@dataclass(frozen=True)
class World:
    """One complete set of the study's assumptions about what the paper does not publish.

    Parameters
    ----------
    name : str
        The world's name.
    teacher : tea_cosim.teacher.TeacherModel
        The simulated teachers.
    population : tea_cosim.population.LeafPopulation
        The leaves.
    procedure : tea_cosim.stiffness.StiffnessProcedure
        The robot's stiffness measurement, used for every taught demonstration.
    k_bands : dict of str to (float, float)
        Branch-stiffness band (N/m) of each taught group, ``"low"``, ``"mid"`` and ``"high"``.
    n_low, n_high, n_mid : int
        Demonstrations per group (the paper's 9 and 14; ``n_mid`` held out at intermediate stiffness).
    spread : {"random", "stratified"}
        How the operator picks the branches within each band (see
        :meth:`~tea_cosim.teacher.SimulatedTeacher.teach`); the paper does not say, and ``"random"`` can leave
        a gap in k by chance.
    description : str
        One sentence on what sets this world apart.
    provenance : dict
        How the world was made (for ``"calibrated"``: the fit's version, date, seeds, objective and residuals).
    """

    name: str
    teacher: TeacherModel = field(default_factory=TeacherModel)
    population: LeafPopulation = field(default_factory=LeafPopulation)
    procedure: StiffnessProcedure = field(default_factory=StiffnessProcedure)
    k_bands: dict = field(default_factory=lambda: {"low": DEFAULT_K_RANGES["low"], "mid": DEFAULT_K_RANGES["heldout"],
                                                   "high": DEFAULT_K_RANGES["high"]})
    n_low: int = 9
    n_high: int = 14
    n_mid: int = 10
    spread: str = "random"
    description: str = ""
    provenance: dict = field(default_factory=dict)

    def __post_init__(self):
        if set(self.k_bands) != set(GROUPS):
            raise InputError(f"Parameter `k_bands`: expected the bands {GROUPS}, got {sorted(self.k_bands)}")
        bands = {}
        for g in GROUPS:
            lo, hi = (float(v) for v in self.k_bands[g])
            if not (0 < lo < hi and np.isfinite(hi)):
                raise InputError(f"Parameter `k_bands`: band {g!r} must satisfy 0 < low < high, got {(lo, hi)}")
            bands[g] = (lo, hi)
        if not bands["low"][1] <= bands["mid"][0] + 1e-9 or not bands["mid"][1] <= bands["high"][0] + 1e-9:
            raise InputError(f"Parameter `k_bands`: the bands must be ordered low <= mid <= high, got {bands}")
        object.__setattr__(self, "k_bands", bands)
        for name in ("n_low", "n_high"):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or v < 2:
                raise InputError(f"Parameter `{name}`: expected a whole number >= 2, got {v!r}")
        if not isinstance(self.n_mid, (int, np.integer)) or self.n_mid < 0:
            raise InputError(f"Parameter `n_mid`: expected a whole number >= 0, got {self.n_mid!r}")
        if self.spread not in SPREADS:
            raise InputError(f"Parameter `spread`: expected one of {SPREADS}, got {self.spread!r}")

    def with_parameters(self, **values):
        """A copy with some parameters changed, by dotted name.

        Parameters
        ----------
        **values
            ``teacher__rotation_rate=0.4``, ``population__k_max=500``, ``n_mid=5``... (a double underscore
            separates the part from its field); ``population__ranges__gripFriction=(0.5, 0.8, 0.08)`` sets
            one property range and ``population__ranges__gripFriction__mature=0.8`` one of its three numbers.

        Returns
        -------
        World
        """
        parts = {}
        top = {}
        for key, value in values.items():
            path = key.split("__")
            if len(path) == 1:
                top[key] = value
                continue
            parts.setdefault(path[0], []).append((path[1:], value))
        out = replace(self, **top) if top else self
        for part, items in parts.items():
            if part not in ("teacher", "population", "procedure"):
                raise InputError(f"Parameter `{part}`: a world has no part {part!r}")
            obj = getattr(out, part)
            changes = {}
            for path, value in items:
                if len(path) in (2, 3) and path[0] == "ranges":
                    ranges = dict(changes.get("ranges", obj.ranges))
                    if len(path) == 2:
                        ranges[path[1]] = tuple(value)
                    else:  # one of (young, mature, scatter)
                        slots = ("young", "mature", "scatter")
                        if path[1] not in ranges or path[2] not in slots:
                            raise InputError(f"Parameter `{key}`: expected ranges__<property>__<young|mature|scatter> "
                                             f"with a property among {sorted(ranges)}")
                        entry = list(ranges[path[1]])
                        entry[slots.index(path[2])] = float(value)
                        ranges[path[1]] = tuple(entry)
                    changes["ranges"] = ranges
                elif len(path) == 1 and path[0] in {f.name for f in fields(obj)}:
                    changes[path[0]] = value
                else:
                    raise InputError(f"Parameter `{part}__{'__'.join(path)}`: {type(obj).__name__} has no such field")
            out = replace(out, **{part: replace(obj, **changes)})
        return out

    def get_parameter(self, key):
        """A parameter's value by the dotted name :meth:`with_parameters` takes.

        Parameters
        ----------
        key : str
            For example ``"teacher__rotation_rate"`` or ``"population__ranges__petioleLength__mature"``.

        Returns
        -------
        object
        """
        path = key.split("__")
        try:
            if len(path) == 1:
                return getattr(self, key)
            obj = getattr(self, path[0])
            if path[1] == "ranges" and len(path) == 4:
                return obj.ranges[path[2]][("young", "mature", "scatter").index(path[3])]
            if path[1] == "ranges" and len(path) == 3:
                return obj.ranges[path[2]]
            if len(path) == 2:
                return getattr(obj, path[1])
        except (AttributeError, KeyError, ValueError):
            pass
        raise InputError(f"Parameter `key`: the world has no parameter {key!r}")

    def to_dict(self):
        """The world as plain data (JSON-ready)."""
        return {
            "name": self.name,
            "description": self.description,
            "teacher": _plain(asdict(self.teacher)),
            "population": _plain(asdict(self.population)),
            "procedure": _plain(asdict(self.procedure)),
            "k_bands": {g: list(self.k_bands[g]) for g in GROUPS},
            "n_low": self.n_low, "n_high": self.n_high, "n_mid": self.n_mid, "spread": self.spread,
            "provenance": self.provenance,
        }

    @classmethod
    def from_dict(cls, data):
        """The world written by :meth:`to_dict`.

        Parameters
        ----------
        data : dict
            As :meth:`to_dict` returns it.

        Returns
        -------
        World
        """
        try:
            teacher = dict(data["teacher"])
            teacher["onset_time"] = tuple(teacher["onset_time"])
            population = dict(data["population"])
            for key in ("petiole_length", "grip_length"):
                population[key] = tuple(population[key])
            population["ranges"] = {k: tuple(v) for k, v in population["ranges"].items()}
            return cls(
                name=str(data["name"]),
                teacher=TeacherModel(**teacher),
                population=LeafPopulation(**population),
                procedure=StiffnessProcedure(**data["procedure"]),
                k_bands={g: tuple(v) for g, v in data["k_bands"].items()},
                n_low=int(data["n_low"]), n_high=int(data["n_high"]), n_mid=int(data["n_mid"]),
                # worlds stored before the operator's spread was a choice drew at random
                spread=str(data.get("spread", "random")),
                description=str(data.get("description", "")),
                provenance=dict(data.get("provenance", {})),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(f"Parameter `data`: not a world ({type(exc).__name__}: {exc})") from exc

    def write(self, path):
        """Write the world as JSON, atomically.

        Parameters
        ----------
        path : path-like
            The file to write.
        """
        from ._atomic import write_atomic

        write_atomic(Path(path), json.dumps(self.to_dict(), indent=2) + "\n")


def _plain(value):
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    return value


def _felt_force():
    return World(
        name="felt_force",
        description="The study's first world: teachers pull to a felt force (lift ~ force / k), small-angle "
                    "coordination, the force-limited lift for measuring k.",
        provenance={"made_by": "hand (the first session's assumptions)"},
    )


def _uncalibrated():
    """The calibrated world's structure before its free parameters are fitted (the fit's starting point)."""
    from .stiffness import PAPER_PROCEDURE

    ranges = dict(LeafPopulation().ranges)
    # mature leaves are larger, so the fingers, placed by the leaf's shape, hold them farther from the node
    ranges["petioleLength"] = (0.018, 0.032, 0.08)
    ranges["bladeTearStrength"] = (0.04, 0.07, 0.12)
    return World(
        name="uncalibrated",
        teacher=TeacherModel(pull_mode="displacement", coordination="arc", rotation_rate=0.75,
                             rotation_rate_exponent=-0.25, lift_rate=0.0001, lift_rate_exponent=-1.0, k_ref=50.0,
                             foreshortening_compensation=1.0, length_perception=0.015, coordination_scatter=0.01,
                             lateral_yield=60.0),
        population=LeafPopulation(k_min=20.0, k_max=500.0, ranges=ranges),
        procedure=PAPER_PROCEDURE,
        k_bands={"low": (20.0, 60.0), "mid": (60.0, 180.0), "high": (180.0, 550.0)},
        description="The structure of the calibrated world with its free parameters at their starting values: "
                    "teachers lifting at a rate and turning along the petiole's no-shear arc, the paper's 1 cm "
                    "measurement, branches of 20-500 N/m whose stiffest still pull less at 1 cm than the grip "
                    "and the petiole hold, petioles growing longer with maturity.",
        provenance={"made_by": "hand: the structural choices calibrate() starts from"},
    )


@functools.lru_cache(maxsize=8)
def _stored(name):
    path = WORLD_DIR / f"{name}.json"
    if not path.is_file():
        raise InputError(f"Parameter `world`: no stored world {name!r} (looked for {path})")
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise InputError(f"Parameter `world`: {path} is not a readable world file: {exc}") from exc
    return World.from_dict(data)


#: The worlds that can be named.
WORLD_NAMES = ("calibrated", "felt_force", "uncalibrated", "large_angle", "calibration_start")


def get_world(world=None):
    """A world by name (or the world itself).

    Parameters
    ----------
    world : str or World, optional
        ``"calibrated"`` (default), ``"felt_force"``, the path of a world JSON file, or a :class:`World`.

    Returns
    -------
    World
    """
    if world is None:
        world = DEFAULT_WORLD
    if isinstance(world, World):
        return world
    if not isinstance(world, (str, Path)):
        raise InputError(f"Parameter `world`: expected a name, a path or a World, got {type(world).__name__}")
    if world == "felt_force":
        return _felt_force()
    if world == "uncalibrated":
        return _uncalibrated()
    if str(world) in WORLD_NAMES:
        return _stored(str(world))
    path = Path(world)
    if path.suffix == ".json" and path.is_file():
        try:
            return World.from_dict(json.loads(path.read_text()))
        except ValueError as exc:
            raise InputError(f"Parameter `world`: {path} is not a world file: {exc}") from exc
    raise InputError(f"Parameter `world`: expected one of {WORLD_NAMES} or a world .json file, got {world!r}")


def _measure_with(procedure):
    def measure(cosim, leaf, rng):
        from .stiffness import measure_stiffness

        return measure_stiffness(cosim, leaf=leaf, procedure=procedure, random_state=rng).stiffness

    return measure


def teach(world=None, seed=0, cosim=None, measure=None, max_attempts_per_demo=10):
    """The world's simulated teachers teach its three groups (soft, stiff, and intermediate held out).

    Parameters
    ----------
    world : str or World, optional
        See :func:`get_world`.
    seed : int or numpy.random.Generator
        One seed for the teachers' traits, the leaves and the sensors.
    cosim : tea_cosim.cosim.CoSimulation, optional
        The co-simulation to teach through; a new default one if None.
    measure : callable, optional
        ``measure(cosim, leaf, rng) -> k``; by default the robot's measurement with the world's procedure.
    max_attempts_per_demo : int
        Leaves tried in a row for one demonstration before the teaching is given up
        (see :meth:`~tea_cosim.teacher.SimulatedTeacher.teach`).

    Returns
    -------
    tea_cosim.teacher.DemonstrationSet
        ``low`` and ``high`` for learning, ``heldout`` the intermediate group; ``k_ranges`` the world's bands
        (``"heldout"`` for ``"mid"``).
    """
    from .cosim import CoSimulation

    w = get_world(world)
    rng = as_generator(seed, "seed", allow_none=False)
    cosim = CoSimulation() if cosim is None else cosim
    teacher = SimulatedTeacher(model=w.teacher, population=w.population,
                               measure=_measure_with(w.procedure) if measure is None else measure, random_state=rng)
    out, discarded = {}, {}
    for group, n in (("low", w.n_low), ("high", w.n_high), ("mid", w.n_mid)):
        if n == 0:
            out[group], discarded[group] = [], 0
            continue
        demos, lost = teacher.teach(cosim, n, *w.k_bands[group], random_state=rng,
                                    max_attempts_per_demo=max_attempts_per_demo, spread=w.spread)
        for d in demos:
            d.metadata["group"] = group
            d.metadata["world"] = w.name
        out[group], discarded[group] = demos, lost
    ranges = {"low": w.k_bands["low"], "high": w.k_bands["high"], "heldout": w.k_bands["mid"]}
    return DemonstrationSet(low=out["low"], high=out["high"], heldout=out["mid"], k_ranges=ranges,
                            discarded={"low": discarded["low"], "high": discarded["high"], "heldout": discarded["mid"]})
