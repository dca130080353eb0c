"""What every trial of the plucking experiment shares: the machine, its cached co-simulation, the seeds, the strategies.

:class:`TrialSetup` describes the machine (communication step, force sensing, plant FMU, measurement procedure,
stop condition); :func:`get_cosimulation` opens it once per process, thread and configuration and reuses it;
:func:`leaf_streams` gives a leaf's random streams from ``(seed, index, attempt)`` alone; and
:func:`resolve_strategies` turns names into :class:`~tea_cosim.motion.Strategy` objects. All of them are used by
:mod:`tea_cosim.experiment`, which also exports them.
"""

import json
import math
import threading
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .cosim import CoSimulation, StopCondition
from .errors import InputError
from .motion import Strategy, get_strategy

__all__ = ["TrialSetup", "get_cosimulation", "leaf_streams", "resolve_strategies"]


@dataclass(frozen=True)
class TrialSetup:
    """The machine every trial runs on: the same for every leaf and strategy of a run.

    Parameters
    ----------
    step : float
        Communication step between the arm and the plant (s), see :class:`~tea_cosim.cosim.CoSimulation`.
    sensing : tea_cosim.robot.ForceSensing, optional
        The arm's force-sensor noise model (the arm's default when None).
    fmu_path : str, optional
        The plant FMU (the project's by default).
    procedure : tea_cosim.stiffness.StiffnessProcedure, optional
        The stiffness measurement's settings (its defaults when None).
    stop : tea_cosim.cosim.StopCondition, optional
        When a plucking trial ends (the master's default when None).
    """

    step: float = 0.01
    sensing: object = None
    fmu_path: object = None
    procedure: object = None
    stop: object = None

    def __post_init__(self):
        from .robot import ForceSensing
        from .stiffness import StiffnessProcedure

        try:
            step = float(self.step)
        except (TypeError, ValueError) as exc:
            raise InputError(f"Parameter `step`: expected a number of seconds, got {self.step!r}") from exc
        if not math.isfinite(step) or step <= 0:
            raise InputError(f"Parameter `step`: must be finite and > 0, got {self.step!r}")
        object.__setattr__(self, "step", step)
        for name, cls in (("sensing", ForceSensing), ("procedure", StiffnessProcedure), ("stop", StopCondition)):
            value = getattr(self, name)
            if value is not None and not isinstance(value, cls):
                raise InputError(f"Parameter `{name}`: expected a {cls.__name__} or None, got {type(value).__name__}")
        if self.fmu_path is not None:
            object.__setattr__(self, "fmu_path", str(Path(self.fmu_path).resolve()))

    @property
    def stop_condition(self):
        return StopCondition() if self.stop is None else self.stop

    def to_dict(self):
        """JSON-ready settings (arrays as lists, None where the component's default applies)."""
        def plain(obj):
            if obj is None:
                return None
            return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in asdict(obj).items()}

        return {"step": self.step, "sensing": plain(self.sensing), "fmu_path": self.fmu_path,
                "procedure": plain(self.procedure), "stop": plain(self.stop)}

    def key(self):
        """A string that identifies the configuration (the cache key of :func:`get_cosimulation`)."""
        return json.dumps(self.to_dict(), sort_keys=True)


# One plant per (thread, FMU), one arm per (thread, sensing), one master per (thread, configuration): opening the
# FMU and designing the arm cost tens of ms, a trial about 10 ms. Keyed by thread because a Plant is stateful.
_PLANTS, _ARMS, _COSIMS = {}, {}, {}
_OPENED = {"plants": 0, "arms": 0}
_LOCK = threading.Lock()


def get_cosimulation(setup=None):
    """The co-simulation for ``setup``, created on first use in this process and thread, then reused.

    Parameters
    ----------
    setup : TrialSetup, optional

    Returns
    -------
    tea_cosim.cosim.CoSimulation
    """
    from .plant import Plant
    from .robot import Jaco2

    setup = TrialSetup() if setup is None else setup
    if not isinstance(setup, TrialSetup):
        raise InputError(f"Parameter `setup`: expected a TrialSetup, got {type(setup).__name__}")
    tid = threading.get_ident()
    key = (tid, setup.key())
    with _LOCK:
        cosim = _COSIMS.get(key)
        if cosim is not None:
            return cosim
        pkey = (tid, setup.fmu_path)
        if pkey not in _PLANTS:
            _PLANTS[pkey] = Plant(setup.fmu_path)
            _OPENED["plants"] += 1
        akey = (tid, json.dumps(setup.to_dict()["sensing"], sort_keys=True))
        if akey not in _ARMS:
            _ARMS[akey] = Jaco2(sensing=setup.sensing)
            _OPENED["arms"] += 1
        cosim = CoSimulation(plant=_PLANTS[pkey], arm=_ARMS[akey], step=setup.step)
        _COSIMS[key] = cosim
        return cosim


def _opened_counts():
    """How many plants and arms this process has opened (for tests and benchmarks)."""
    return dict(_OPENED)


def leaf_streams(seed, index, attempt=0):
    """The random streams of one leaf: its properties, its measurement's sensor, the strategies' sensor.

    Parameters
    ----------
    seed : int
        Base seed of the run (>= 0).
    index : int
        Leaf index (>= 0).
    attempt : int
        Measurement attempt (0 unless an earlier measurement of this leaf index failed).

    Returns
    -------
    tuple of 3 numpy.random.SeedSequence
        ``(leaf, measurement, sensor)``; build a Generator with ``numpy.random.default_rng`` (the same
        SeedSequence always gives the same stream, which is how every strategy gets the same sensor noise).
    """
    seed = _check_seed(seed)
    for name, v in (("index", index), ("attempt", attempt)):
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)) or v < 0:
            raise InputError(f"Parameter `{name}`: expected a whole number >= 0, got {v!r}")
    root = np.random.SeedSequence(seed, spawn_key=(int(index), int(attempt)))
    return tuple(root.spawn(3))


def _check_seed(seed):
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"Parameter `seed`: expected a whole number >= 0, got {seed!r}")
    return int(seed)


def resolve_strategies(strategies):
    """Strategies from names or :class:`~tea_cosim.motion.Strategy` instances.

    Parameters
    ----------
    strategies : str or Strategy or sequence of them

    Returns
    -------
    tuple of Strategy

    Raises
    ------
    InputError
        For an unknown name (naming the known ones), a non-strategy, an empty list or two of the same name.
    """
    if isinstance(strategies, (str, Strategy)):
        strategies = [strategies]
    try:
        items = list(strategies)
    except TypeError as exc:
        raise InputError(f"Parameter `strategies`: expected names or Strategy objects, got {strategies!r}") from exc
    if not items:
        raise InputError("Parameter `strategies`: expected at least one strategy")
    out = []
    for s in items:
        if not isinstance(s, (str, Strategy)):
            raise InputError(f"Parameter `strategies`: expected names or Strategy objects, got {s!r}")
        try:
            out.append(get_strategy(s))
        except InputError as exc:
            raise InputError(f"Parameter `strategies`: {exc}".replace("Parameter `strategy`: ", "")) from None
    names = [s.name for s in out]
    if len(set(names)) != len(names):
        raise InputError(f"Parameter `strategies`: each name may appear once, got {names}")
    return tuple(out)

