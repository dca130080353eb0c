"""The plucking experiment (the paper's section V): leaves, a measured k, a motion per strategy, the outcome.

A *trial* is one leaf met by one strategy. For each leaf, in order:

1. the leaf is drawn from the documented population (:class:`~tea_cosim.population.LeafPopulation`);
2. the robot measures its stiffness once (:func:`~tea_cosim.stiffness.measure_stiffness`, noisy, through the
   co-simulation); a measurement that fails (the leaf came off or slipped during the lift) makes the robot move
   on to another leaf, drawn from the same leaf's random stream, as an operator would;
3. every strategy makes its motion from the *same* measured k (:mod:`tea_cosim.motion`) and runs it through
   the robot and the plant (:meth:`~tea_cosim.cosim.CoSimulation.run`) with the *same* sensor seed;
4. the outcome is read from the plant's flags (:attr:`~tea_cosim.cosim.TrialRecord.outcome`), never from the
   strategy's name.

So the design is paired: the strategies differ by their motion only, and a paired test (McNemar) applies.

**Seeds.** Every random stream of leaf ``i`` comes from ``numpy.random.SeedSequence(seed, spawn_key=(i, a))``
(``a`` the measurement attempt, 0 unless a measurement failed), spawned into three children: the leaf's
properties, the measurement's sensor noise, the strategies' sensor noise. A leaf's trials therefore depend on
``(seed, i)`` alone, not on which worker ran them or in which order, and serial and Dask runs give identical
tables.

**Workers.** The FMU and the arm are opened once per process (and thread) and configuration
(:func:`get_cosimulation`), not once per trial; with a ``dask.distributed`` client, leaves are mapped over the
workers in chunks and the learned model is sent once (``client.scatter``).

All numbers are simulated: the population, the teachers, the sensors and the plant are assumptions of the study.
"""

import json
import math
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ._atomic import write_atomic
from .cosim import CoSimulation, CoSimulationError, StopCondition
from .errors import InputError, TeaCosimError
from .motion import PluckingModel, Strategy, get_strategy
from .outcome import Outcome, first_event
from .population import Leaf, LeafPopulation

__all__ = [
    "PAPER_STRATEGIES",
    "OUTCOMES",
    "TrialSetup",
    "TrialResult",
    "leaf_streams",
    "trial_summary",
    "get_cosimulation",
    "resolve_strategies",
    "run_trial",
    "run_trials",
    "make_client",
    "write_results",
    "read_results",
    "wilson_interval",
    "outcome_rates",
    "outcome_table",
    "mcnemar_test",
    "ranking",
    "ranking_text",
    "stiffness_outcomes",
]

#: The four motions of the paper's experiment, in its order.
PAPER_STRATEGIES = ("probabilistic", "non_probabilistic", "y_z", "z")
#: Outcome labels from best to worst.
OUTCOMES = tuple(o.label for o in Outcome)

_MAX_MEASUREMENT_ATTEMPTS = 10


# ------------------------------------------------------------------------------------------ configuration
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


# ------------------------------------------------------------------------------------------------- trials
@dataclass
class TrialResult:
    """One leaf's trials in full, for figures: what :func:`run_trials` tabulates, with the records kept.

    Attributes
    ----------
    index : int
        The leaf index.
    leaf : tea_cosim.population.Leaf
    measurement : tea_cosim.stiffness.StiffnessMeasurement
    motions : dict of str to tea_cosim.motion.Motion
    records : dict of str to tea_cosim.cosim.TrialRecord
    rows : list of dict
        The table rows, one per strategy.
    """

    index: int
    leaf: Leaf
    measurement: object
    motions: dict = field(default_factory=dict)
    records: dict = field(default_factory=dict)
    rows: list = field(default_factory=list)


def _measure(cosim, population, setup, seed, index):
    """Draw leaf ``index`` and measure it, moving on to a fresh leaf if the measurement fails."""
    from .stiffness import StiffnessMeasurementError, measure_stiffness

    reasons = []
    for attempt in range(_MAX_MEASUREMENT_ATTEMPTS):
        leaf_ss, meas_ss, sensor_ss = leaf_streams(seed, index, attempt)
        leaf = population.draw(1, np.random.default_rng(leaf_ss))[0]
        try:
            m = measure_stiffness(cosim, leaf=leaf.parameters, procedure=setup.procedure,
                                  random_state=np.random.default_rng(meas_ss))
        except StiffnessMeasurementError as exc:
            reasons.append(exc.reason)
            continue
        return leaf, m, attempt, sensor_ss
    raise TeaCosimError(
        f"leaf {index}: {_MAX_MEASUREMENT_ATTEMPTS} stiffness measurements in a row failed ({', '.join(reasons)}); "
        "the population and the measurement procedure do not suit each other"
    )


def trial_summary(record, motion):
    """The table's numbers of one plucking trial: only the plant's signals and flags decide the outcome.

    Parameters
    ----------
    record : tea_cosim.cosim.TrialRecord
        The trial's record (it needs ``time``, ``pose_theta_x``, ``Fz`` and the flags ``detached``, ``torn``,
        ``pulledOut``; other plant outputs are reported as NaN when the FMU has none of that name).
    motion : tea_cosim.motion.Motion
        The motion that was run (for its time, final reference and extrapolation flag only).

    Returns
    -------
    dict
        The per-trial columns of :func:`run_trials`, from ``outcome`` to ``trial_duration``.
    """
    d = record.data
    nan = float("nan")
    event, t_event = first_event(d["time"], d["detached"], d["torn"], d["pulledOut"])
    at = int(np.searchsorted(d["time"], t_event)) if event is not None else len(d["time"]) - 1

    def last(name):
        return float(d[name][-1]) if name in d else nan

    def peak(name, sign=1.0):
        return float(np.max(sign * d[name])) if name in d else nan

    return {
        "outcome": Outcome(record.outcome).label,
        "stop_reason": record.stop_reason,
        "first_event": "none" if event is None else event,
        "event_time": nan if t_event is None else float(t_event),
        "peak_pull": peak("Fz", -1.0),
        "peak_lateral_grip_force": float(np.max(np.abs(d["gripLateralForce"]))) if "gripLateralForce" in d else nan,
        # the hand's rotation when the leaf came off: Oritsumi turns it, Kakitsumi (a straight pull) does not
        "theta_x_at_event": float(d["pose_theta_x"][at]),
        "final_petiole_damage": last("petioleDamage"),
        "final_tear_damage": last("tearDamage"),
        "final_slip": last("slip"),
        "motion_steps": int(motion.motion_time),
        "motion_duration": float(motion.time[-1]),
        "final_ref_y": float(motion.positions[-1, 0]),
        "final_ref_z": float(motion.positions[-1, 1]),
        "final_ref_theta_x": float(motion.positions[-1, 2]),
        "extrapolated": bool(motion.extrapolated),
        "trial_duration": float(d["time"][-1]),
    }


def _leaf_trials(model, strategies, population, setup, seed, index, keep_records=False):
    cosim = get_cosimulation(setup)
    leaf, m, attempt, sensor_ss = _measure(cosim, population, setup, seed, index)
    result = TrialResult(index=int(index), leaf=leaf, measurement=m)
    base = {
        "leaf": int(index),
        "maturity": leaf.maturity,
        "branch_k": leaf.stiffness,
        "true_k": float(m.true_stiffness),
        "measured_k": float(m.stiffness),
        "measured_k_se": float(m.standard_error),
        "measurement_force_limited": bool(m.force_limited),
        "measurement_attempts": attempt + 1,
    }
    stop = setup.stop_condition
    for strategy in strategies:
        motion = strategy(model, m.stiffness)
        try:
            record = cosim.run(motion.reference(), leaf=leaf.parameters,
                               random_state=np.random.default_rng(sensor_ss), stop=stop)
        except CoSimulationError as exc:
            raise CoSimulationError(f"leaf {index}, strategy {strategy.name}: {exc}", exc.record) from exc
        row = dict(base, strategy=strategy.name)
        row.update(trial_summary(record, motion))
        result.rows.append(row)
        if keep_records:
            result.motions[strategy.name] = motion
            result.records[strategy.name] = record
    return result


def _run_chunk(context, indices):
    """One Dask task: the rows of a chunk of leaves (runs in a worker, reusing its cached co-simulation).

    ``context`` is ``(model, strategies, population, setup, seed)``, scattered to every worker once per run, so a
    task carries only its leaf indices.
    """
    model, strategies, population, setup, seed = context
    rows = []
    for i in indices:
        rows.extend(_leaf_trials(model, strategies, population, setup, seed, i).rows)
    return rows


def _check_common(model, population, setup, options):
    if not isinstance(model, PluckingModel):
        raise InputError(f"Parameter `model`: expected a PluckingModel, got {type(model).__name__}")
    population = LeafPopulation() if population is None else population
    if not isinstance(population, LeafPopulation):
        raise InputError(f"Parameter `population`: expected a LeafPopulation, got {type(population).__name__}")
    if setup is None:
        setup = TrialSetup(**options)
    elif options:
        raise InputError(f"Parameter `setup`: give either a TrialSetup or its fields ({sorted(options)}), not both")
    elif not isinstance(setup, TrialSetup):
        raise InputError(f"Parameter `setup`: expected a TrialSetup, got {type(setup).__name__}")
    return population, setup


def run_trial(model, index, strategies=PAPER_STRATEGIES, population=None, seed=0, setup=None, **options):
    """Re-run leaf ``index`` of a run exactly as :func:`run_trials` did, keeping its records (for figures).

    Parameters
    ----------
    model : tea_cosim.motion.PluckingModel
    index : int
        Leaf index (>= 0).
    strategies, population, seed, setup, **options
        As in :func:`run_trials`.

    Returns
    -------
    TrialResult
    """
    population, setup = _check_common(model, population, setup, options)
    strategies = resolve_strategies(strategies)
    return _leaf_trials(model, strategies, population, setup, _check_seed(seed), index, keep_records=True)


def run_trials(model, n_leaves, strategies=PAPER_STRATEGIES, population=None, seed=0, client=None, setup=None,
               progress=False, chunk_size=None, **options):
    """Run the experiment: ``n_leaves`` leaves, each met by every strategy.

    Parameters
    ----------
    model : tea_cosim.motion.PluckingModel
        The learned primitives and timing.
    n_leaves : int
        Leaves (>= 1); the table has ``n_leaves * len(strategies)`` rows. The paper: 20.
    strategies : sequence of (str or tea_cosim.motion.Strategy)
        Names of registered strategies or strategy objects; :data:`PAPER_STRATEGIES` by default.
    population : tea_cosim.population.LeafPopulation, optional
    seed : int
        Base seed; leaf ``i``'s streams derive from ``(seed, i)`` (see :func:`leaf_streams`).
    client : distributed.Client, optional
        Map chunks of leaves over its workers; serial in this process when None.
    setup : TrialSetup, optional
        The machine (the default :class:`TrialSetup` when None and no ``options``).
    progress : bool
        Show a tqdm progress bar (leaves done).
    chunk_size : int, optional
        Leaves per Dask task; by default about 16 tasks per worker.
    **options
        The fields of a :class:`TrialSetup` instead of ``setup`` (``step=``, ``sensing=``, ``procedure=``,
        ``stop=``, ``fmu_path=``).

    Returns
    -------
    pandas.DataFrame
        One row per leaf and strategy, sorted by leaf then in the strategies' order. Columns: ``leaf``,
        ``maturity``, ``branch_k`` and ``true_k`` (N/m, the branch and the branch in series with the petiole),
        ``measured_k``, ``measured_k_se`` (N/m), ``measurement_force_limited``, ``measurement_attempts``,
        ``strategy``, ``outcome`` (``success``/``partial``/``failure``), ``stop_reason``, ``first_event``
        (flag name or ``none``), ``event_time`` (s, NaN if none), ``peak_pull`` (N, the largest -Fz),
        ``peak_lateral_grip_force`` (N), ``theta_x_at_event`` (rad, the hand's rotation at the first event, or at
        the end), ``final_petiole_damage``, ``final_tear_damage``, ``final_slip`` (m), ``motion_steps`` (T at
        10 Hz), ``motion_duration`` (s), ``final_ref_y``, ``final_ref_z`` (m), ``final_ref_theta_x`` (rad),
        ``extrapolated`` (T(k) or the activations extrapolated), ``trial_duration`` (s). ``attrs["config"]``
        holds the run's configuration and seeds (written by :func:`write_results`).

    Raises
    ------
    InputError
        Bad arguments, an unknown strategy (naming the known ones).
    tea_cosim.cosim.CoSimulationError
        A trial's co-simulation failed (the message names the leaf and the strategy).

    Examples
    --------
    >>> table = run_trials(model, 20, seed=0)                                  # doctest: +SKIP
    >>> outcome_table(table)                                                   # doctest: +SKIP
    """
    import pandas as pd

    population, setup = _check_common(model, population, setup, options)
    if isinstance(n_leaves, (bool, np.bool_)) or not isinstance(n_leaves, (int, np.integer)) or n_leaves < 1:
        raise InputError(f"Parameter `n_leaves`: expected a whole number >= 1, got {n_leaves!r}")
    n_leaves = int(n_leaves)
    strategies = resolve_strategies(strategies)
    seed = _check_seed(seed)
    if chunk_size is not None and (isinstance(chunk_size, bool) or not isinstance(chunk_size, (int, np.integer))
                                   or chunk_size < 1):
        raise InputError(f"Parameter `chunk_size`: expected a whole number >= 1, got {chunk_size!r}")
    start = time.perf_counter()
    bar = _progress_bar(n_leaves, progress)
    try:
        if client is None:
            rows = []
            for i in range(n_leaves):
                rows.extend(_leaf_trials(model, strategies, population, setup, seed, i).rows)
                bar.update(1)
            n_workers = 0
        else:
            rows, n_workers = _run_on_dask(client, model, strategies, population, setup, seed, n_leaves,
                                           chunk_size, bar)
    finally:
        bar.close()
    table = pd.DataFrame(rows)
    order = {s.name: j for j, s in enumerate(strategies)}
    table = table.sort_values(["leaf", "strategy"], key=lambda c: c.map(order) if c.name == "strategy" else c,
                              kind="stable").reset_index(drop=True)
    table.attrs["config"] = {
        "n_leaves": n_leaves,
        "seed": seed,
        "seed_rule": "leaf i, measurement attempt a: numpy.random.SeedSequence(seed, spawn_key=(i, a)).spawn(3) "
                     "-> (leaf properties, measurement sensor, strategies' sensor)",
        "strategies": [{"name": s.name, "class": f"{type(s).__module__}.{type(s).__qualname__}"} for s in strategies],
        "population": _jsonable(population.to_dict()),
        "setup": setup.to_dict(),
        "model": _model_summary(model),
        "n_workers": n_workers,
        "wall_time_s": time.perf_counter() - start,
        "simulated": True,
    }
    return table


# Dask tasks per worker when ``chunk_size`` is not given. A leaf takes about 50 ms and a task's round trip a few
# ms, so ~16 tasks of some 0.3 s each per worker keep the overhead near 1 % while the last task, the one the other
# worker may wait for at the end, is short: with 4 tasks per worker, one worker sat idle for 2.2 s of a 13 s run
# of 250 leaves when the other shared its core with another process.
_TASKS_PER_WORKER = 16


def _run_on_dask(client, model, strategies, population, setup, seed, n_leaves, chunk_size, bar):
    from distributed import as_completed

    n_workers = max(1, len(client.scheduler_info().get("workers", {})))
    if chunk_size is None:
        chunk_size = max(1, math.ceil(n_leaves / (_TASKS_PER_WORKER * n_workers)))
    chunks = [list(range(a, min(a + chunk_size, n_leaves))) for a in range(0, n_leaves, chunk_size)]
    # The model and the run's settings go to every worker once, not with every task; a fresh key per run, so
    # that releasing it after one run cannot race with the next run's scatter of the same objects.
    # (a list of one: scattering the tuple itself would send its items as separate futures)
    [context] = client.scatter([(model, strategies, population, setup, seed)], broadcast=True, hash=False)
    # earlier chunks first (priority): the order of work follows the table's
    futures = [client.submit(_run_chunk, context, c, pure=False, priority=-j) for j, c in enumerate(chunks)]
    size = {f.key: len(c) for f, c in zip(futures, chunks)}
    results = {}
    try:
        for fut in as_completed(futures):
            results[fut.key] = fut.result()
            bar.update(size[fut.key])
    finally:
        for fut in futures:
            if not fut.done():
                fut.cancel()
        context.release()
    rows = []
    for fut in futures:  # chunk order: the table does not depend on which chunk finished first
        rows.extend(results[fut.key])
    return rows, n_workers


class _NoBar:
    def update(self, n):
        pass

    def close(self):
        pass


def _progress_bar(total, progress):
    if not progress:
        return _NoBar()
    from tqdm import tqdm  # plain tqdm: tqdm.auto needs ipywidgets in a notebook and warns without them

    return tqdm(total=total, unit="leaf", desc="trials")


def _model_summary(model):
    return {"k1": model.k1, "k2": model.k2, "T1": model.T1, "T2": model.T2, "timing": model.timing.formula,
            "timing_k_range": list(model.timing.k_range) if model.timing.k_range else None,
            "padded_length": model.padded_length}


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


# --------------------------------------------------------------------------------------------- dask client
def make_client(address=None, n_workers=2, timeout=5.0):
    """A ``dask.distributed`` client: a local cluster of processes, or a running scheduler.

    Parameters
    ----------
    address : str, optional
        A scheduler address such as ``"tcp://host:8786"``; None starts a
        ``LocalCluster(n_workers, threads_per_worker=1, processes=True, dashboard_address=None)``. In a script,
        a local cluster must be started under ``if __name__ == "__main__":``.
    n_workers : int
        Workers of the local cluster (ignored with ``address``).
    timeout : float
        Seconds to wait for a scheduler at ``address`` to answer.

    Returns
    -------
    distributed.Client
        Close it (``client.close()``, or use it as a context manager) when done; a local cluster closes with it.

    Raises
    ------
    InputError
        A malformed address or worker count.
    TeaCosimError
        No scheduler answered at ``address`` within ``timeout``.
    """
    from distributed import Client

    if address is None:
        if isinstance(n_workers, (bool, np.bool_)) or not isinstance(n_workers, (int, np.integer)) or n_workers < 1:
            raise InputError(f"Parameter `n_workers`: expected a whole number >= 1, got {n_workers!r}")
        # no dashboard, and the scheduler's small HTTP server (health routes) on a free port: its default, 8787,
        # may be held by another cluster on the machine, which would only raise a warning (an error in the tests)
        return Client(n_workers=int(n_workers), threads_per_worker=1, processes=True, dashboard_address=None,
                      scheduler_kwargs={"dashboard": False, "dashboard_address": ":0"})
    if not isinstance(address, str) or "://" not in address:
        raise InputError(f"Parameter `address`: expected a scheduler address like 'tcp://host:8786', got {address!r}")
    try:
        timeout = float(timeout)
    except (TypeError, ValueError) as exc:
        raise InputError(f"Parameter `timeout`: expected a number of seconds, got {timeout!r}") from exc
    if not (math.isfinite(timeout) and timeout > 0):
        raise InputError(f"Parameter `timeout`: must be finite and > 0, got {timeout!r}")
    try:
        return Client(address, timeout=timeout)
    except (OSError, TimeoutError) as exc:
        raise TeaCosimError(
            f"Parameter `address`: no Dask scheduler answered at {address} within {timeout:g} s ({exc})"
        ) from exc


# ------------------------------------------------------------------------------------------- results file
def write_results(table, path, metadata=None):
    """Write a trial table as CSV with its configuration and seeds in a JSON sidecar, each file atomically.

    Each file is written to a temporary file in the same folder and moved into place (``os.replace``), so an
    interrupted write leaves the previous file intact.

    Parameters
    ----------
    table : pandas.DataFrame
        A table from :func:`run_trials` (or any tidy table).
    path : path-like
        The CSV path; the sidecar is ``path`` with suffix ``.json``.
    metadata : dict, optional
        Written to the sidecar; ``table.attrs["config"]`` by default.

    Returns
    -------
    (pathlib.Path, pathlib.Path)
        The CSV and the JSON paths.
    """
    import pandas as pd

    if not isinstance(table, pd.DataFrame):
        raise InputError(f"Parameter `table`: expected a pandas DataFrame, got {type(table).__name__}")
    path = Path(path)
    if not path.parent.is_dir():
        raise InputError(f"Parameter `path`: folder {path.parent} does not exist")
    meta = dict(table.attrs.get("config", {}) if metadata is None else metadata)
    meta["columns"] = {c: str(t) for c, t in table.dtypes.items()}
    sidecar = path.with_suffix(".json")
    text = table.to_csv(index=False)  # built in memory first: a failing conversion touches no file
    write_atomic(sidecar, json.dumps(_jsonable(meta), indent=2, sort_keys=True) + "\n")
    write_atomic(path, text)
    return path, sidecar


def read_results(path):
    """Read a table written by :func:`write_results`.

    Parameters
    ----------
    path : path-like
        The CSV file; its JSON sidecar, if present, restores the column types and ``attrs["config"]``.

    Returns
    -------
    pandas.DataFrame
    """
    import pandas as pd

    path = Path(path)
    if not path.is_file():
        raise InputError(f"Parameter `path`: {path} does not exist")
    sidecar = path.with_suffix(".json")
    meta = json.loads(sidecar.read_text()) if sidecar.is_file() else {}
    columns = meta.get("columns", {})
    # pandas >= 3 parses floats with round-trip precision by default (its float_precision is deprecated)
    table = pd.read_csv(path, keep_default_na=False,
                        na_values={c: ["", "NaN", "nan"] for c, t in columns.items() if t.startswith("float")})
    for c, t in columns.items():
        if c in table and t in ("bool", "int64", "float64", "object"):
            table[c] = table[c].astype(t)
    meta.pop("columns", None)
    table.attrs["config"] = meta
    return table


# ------------------------------------------------------------------------------------------------- analysis
def wilson_interval(successes, n, confidence=0.95):
    """Wilson score interval of a binomial proportion.

    Parameters
    ----------
    successes : int or array_like of int
    n : int or array_like of int
        Trials (>= 1), broadcast with ``successes``.
    confidence : float
        In (0, 1).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Lower and upper bounds, the broadcast shape (floats for scalar input).

    Examples
    --------
    >>> [round(v, 4) for v in wilson_interval(18, 20)]
    [0.699, 0.9721]
    """
    from scipy.stats import norm

    x, n = np.asarray(successes, dtype=float), np.asarray(n, dtype=float)
    if np.any(n < 1) or np.any(x < 0) or np.any(x > n) or np.any(x != np.round(x)) or np.any(n != np.round(n)):
        raise InputError(f"Parameter `successes`: need whole numbers 0 <= successes <= n, n >= 1; got {x}, {n}")
    if not 0 < confidence < 1:
        raise InputError(f"Parameter `confidence`: must lie in (0, 1), got {confidence!r}")
    z = norm.ppf(0.5 + confidence / 2)
    p = x / n
    denom = 1 + z**2 / n
    centre = (p + z**2 / (2 * n)) / denom
    half = z * np.sqrt(p * (1 - p) / n + z**2 / (4 * n**2)) / denom
    lo, hi = np.clip(centre - half, 0, 1), np.clip(centre + half, 0, 1)
    # exact ends: no success gives a lower bound of 0, all successes an upper bound of 1
    lo, hi = np.where(x == 0, 0.0, lo), np.where(x == n, 1.0, hi)
    if lo.ndim == 0:
        return float(lo), float(hi)
    return lo, hi


def _check_table(table, columns=("strategy", "outcome")):
    import pandas as pd

    if not isinstance(table, pd.DataFrame):
        raise InputError(f"Parameter `table`: expected a pandas DataFrame, got {type(table).__name__}")
    missing = [c for c in columns if c not in table]
    if missing:
        raise InputError(f"Parameter `table`: missing columns {missing}")
    if table.empty:
        raise InputError("Parameter `table`: it has no rows")
    bad = set(table["outcome"]) - set(OUTCOMES) if "outcome" in columns else set()
    if bad:
        raise InputError(f"Parameter `table`: unknown outcome labels {sorted(bad)}; expected {list(OUTCOMES)}")


def _strategy_order(table):
    return list(dict.fromkeys(table["strategy"]))


def outcome_rates(table, confidence=0.95, by=("strategy",)):
    """Counts, percentages and Wilson intervals of each outcome (the paper's Fig. 8), tidy.

    Parameters
    ----------
    table : pandas.DataFrame
        From :func:`run_trials`.
    confidence : float
    by : sequence of str
        Grouping columns (``strategy`` first, more for a sweep).

    Returns
    -------
    pandas.DataFrame
        One row per group and outcome: the ``by`` columns, ``outcome``, ``count``, ``n``, ``rate`` (fraction),
        ``percent``, ``ci_low``, ``ci_high`` (fractions).
    """
    import pandas as pd

    by = list(by)
    _check_table(table, by + ["outcome"])
    rows = []
    for keys, group in table.groupby(by, sort=False):
        keys = keys if isinstance(keys, tuple) else (keys,)
        n = len(group)
        counts = group["outcome"].value_counts()
        for label in OUTCOMES:
            c = int(counts.get(label, 0))
            lo, hi = wilson_interval(c, n, confidence)
            rows.append(dict(zip(by, keys), outcome=label, count=c, n=n, rate=c / n, percent=100.0 * c / n,
                             ci_low=lo, ci_high=hi))
    return pd.DataFrame(rows)


def outcome_table(table):
    """Counts of each outcome per strategy, wide, with ``n``.

    Parameters
    ----------
    table : pandas.DataFrame
        From :func:`run_trials`.

    Returns
    -------
    pandas.DataFrame
        Index ``strategy`` (in the table's order); columns ``success``, ``partial``, ``failure``, ``n``.
    """
    rates = outcome_rates(table)
    wide = rates.pivot(index="strategy", columns="outcome", values="count").reindex(
        index=_strategy_order(table), columns=list(OUTCOMES))
    wide.columns.name = None
    wide["n"] = wide.sum(axis=1)
    return wide


def _paired(table, a, b, outcome):
    _check_table(table, ("leaf", "strategy", "outcome"))
    names = _strategy_order(table)
    for s in (a, b):
        if s not in names:
            raise InputError(f"Parameter `a`/`b`: strategy {s!r} is not in the table ({names})")
    if outcome not in OUTCOMES:
        raise InputError(f"Parameter `outcome`: expected one of {list(OUTCOMES)}, got {outcome!r}")
    wide = table.pivot(index="leaf", columns="strategy", values="outcome")
    if wide[[a, b]].isna().any().any():
        raise InputError("Parameter `table`: the two strategies did not meet the same leaves")
    return wide[a].to_numpy() == outcome, wide[b].to_numpy() == outcome


def mcnemar_test(table, a="probabilistic", b="non_probabilistic", outcome="success"):
    """Paired exact McNemar test of two strategies on the same leaves.

    Only discordant leaves carry information: with ``n_ab`` leaves where only ``a`` reached ``outcome`` and
    ``n_ba`` where only ``b`` did, under the null hypothesis each discordant leaf goes either way with
    probability 1/2, and the two-sided p-value is the exact binomial test of ``n_ab`` in ``n_ab + n_ba``.

    Parameters
    ----------
    table : pandas.DataFrame
        From :func:`run_trials`; both strategies must have met the same leaves.
    a, b : str
        Strategy names.
    outcome : str
        The outcome compared (``success`` by default).

    Returns
    -------
    dict
        ``a``, ``b``, ``outcome``, ``n_pairs``, ``both``, ``a_only``, ``b_only``, ``neither``, ``rate_a``,
        ``rate_b``, ``difference`` (``rate_a - rate_b``), ``p_value`` (1.0 with no discordant leaf).
    """
    from scipy.stats import binomtest

    xa, xb = _paired(table, a, b, outcome)
    a_only, b_only = int(np.sum(xa & ~xb)), int(np.sum(~xa & xb))
    discordant = a_only + b_only
    p = 1.0 if discordant == 0 else float(binomtest(a_only, discordant, 0.5).pvalue)
    n = len(xa)
    return {"a": a, "b": b, "outcome": outcome, "n_pairs": n, "both": int(np.sum(xa & xb)), "a_only": a_only,
            "b_only": b_only, "neither": int(np.sum(~xa & ~xb)), "rate_a": float(xa.mean()),
            "rate_b": float(xb.mean()), "difference": float(xa.mean() - xb.mean()), "p_value": p}


def ranking(table):
    """Strategies ranked by success rate, then by failure rate (fewer is better), then by partial rate.

    Parameters
    ----------
    table : pandas.DataFrame
        From :func:`run_trials`.

    Returns
    -------
    pandas.DataFrame
        Index ``strategy``; columns ``success``, ``partial``, ``failure`` (rates), ``n`` and ``rank`` (1 best;
        strategies with identical rates share a rank).
    """
    rates = outcome_rates(table).pivot(index="strategy", columns="outcome", values="rate")
    rates = rates.reindex(index=_strategy_order(table), columns=list(OUTCOMES))
    rates.columns.name = None
    rates["n"] = table.groupby("strategy").size().reindex(rates.index)
    keys = list(zip(-rates["success"], rates["failure"], rates["partial"]))
    distinct = sorted(set(keys))
    rates["rank"] = [distinct.index(k) + 1 for k in keys]
    return rates.sort_values("rank", kind="stable")


def ranking_text(ranks):
    """A ranking as text, best first, ``>`` between ranks and ``=`` within one: ``"a > b = c > d"``.

    Parameters
    ----------
    ranks : pandas.DataFrame
        :func:`ranking`'s output, or any frame with ``rank`` and the strategy as index or in a ``strategy``
        column.

    Returns
    -------
    str
    """
    frame = ranks.reset_index() if "strategy" not in ranks.columns else ranks
    if not {"strategy", "rank"} <= set(frame.columns):
        raise InputError("Parameter `ranks`: expected columns `strategy` and `rank` (the output of ranking)")
    frame = frame.sort_values("rank", kind="stable")
    groups = [" = ".join(g["strategy"]) for _, g in frame.groupby("rank", sort=True)]
    return " > ".join(groups)


def stiffness_outcomes(table, bins=None):
    """Measured stiffness against outcome (the paper's Fig. 9), per strategy and stiffness band.

    Parameters
    ----------
    table : pandas.DataFrame
        From :func:`run_trials`.
    bins : array_like, optional
        Edges of the measured-k bands (N/m), increasing; by default 5 bands equally spaced in log k over the
        measured range.

    Returns
    -------
    pandas.DataFrame
        One row per strategy, band and outcome: ``strategy``, ``k_low``, ``k_high`` (N/m), ``k_mid`` (geometric
        mean), ``outcome``, ``count``, ``n``, ``rate``, ``ci_low``, ``ci_high``.
    """
    import pandas as pd

    _check_table(table, ("strategy", "outcome", "measured_k"))
    k = table["measured_k"].to_numpy(dtype=float)
    if bins is None:
        edges = np.geomspace(k.min(), k.max() * (1 + 1e-9), 6)
    else:
        edges = np.asarray(bins, dtype=float)
        if edges.ndim != 1 or edges.size < 2 or np.any(np.diff(edges) <= 0) or not np.all(np.isfinite(edges)):
            raise InputError(f"Parameter `bins`: expected at least 2 finite increasing edges, got {bins!r}")
    band = np.searchsorted(edges, k, side="right") - 1
    inside = (band >= 0) & (band < edges.size - 1)
    sub = table.loc[inside].assign(_band=band[inside])
    rows = []
    for (name, b), group in sub.groupby(["strategy", "_band"], sort=False):
        n = len(group)
        counts = group["outcome"].value_counts()
        for label in OUTCOMES:
            c = int(counts.get(label, 0))
            lo, hi = wilson_interval(c, n)
            rows.append({"strategy": name, "k_low": edges[b], "k_high": edges[b + 1],
                         "k_mid": float(np.sqrt(edges[b] * edges[b + 1])), "outcome": label, "count": c, "n": n,
                         "rate": c / n, "ci_low": lo, "ci_high": hi})
    out = pd.DataFrame(rows)
    order = {s: j for j, s in enumerate(_strategy_order(table))}
    return out.sort_values(["strategy", "k_low"], key=lambda c: c.map(order) if c.name == "strategy" else c,
                           kind="stable").reset_index(drop=True)
