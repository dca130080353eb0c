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

**Modules.** The machine, seeds and strategies live in :mod:`tea_cosim.trial_setup`, the statistics of a table
(Wilson intervals, McNemar, rankings, rates by k) in :mod:`tea_cosim.statistics`, the results files in
:mod:`tea_cosim.results_file`; their public names are exported from here too.

All numbers are simulated: the population, the teachers, the sensors and the plant are assumptions of the study.
"""

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .cosim import CoSimulationError
from .errors import InputError, TeaCosimError
from .motion import PluckingModel
from .outcome import Outcome
from .population import Leaf, LeafPopulation
# the parts that stand on their own live in their own modules and are exported from here as before
from .dask_client import SCHEDULER_SCHEMES, check_scheduler_address, make_client
from .results_file import _jsonable, check_results_path, read_results, write_results
from .statistics import (OUTCOMES, mcnemar_test, outcome_rates, outcome_table, ranking, ranking_text,
                         stiffness_outcomes, wilson_interval)
from .trial_setup import (TrialSetup, _check_seed, _opened_counts, get_cosimulation, leaf_streams,
                          resolve_strategies)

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
    "check_scheduler_address",
    "SCHEDULER_SCHEMES",
    "check_results_path",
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

_MAX_MEASUREMENT_ATTEMPTS = 10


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
            m = measure_stiffness(cosim, leaf=leaf.parameters, procedure=_procedure(setup),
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
    event, t_event = record.first_event
    at = int(np.searchsorted(d["time"], t_event)) if event is not None else len(d["time"]) - 1

    def last(name):
        return float(d[name][-1]) if name in d else nan

    def peak(name, sign=1.0):
        return float(np.max(sign * d[name])) if name in d else nan

    return {
        "outcome": Outcome(record.outcome).label,
        "quality": record.quality or "",  # Oritsumi / Kakitsumi for a success, "" otherwise (see outcome.py)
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
        try:
            motion = strategy(model, m.stiffness)
            no_motion = None
        except InputError as exc:
            # the law gives no motion for this measured k (too short or too long): the robot does not pluck, and
            # the leaf stays on; the trial is recorded, with why, instead of ending the experiment
            from .motion import Motion

            motion = Motion(np.array([0.0, 0.1]), np.zeros((2, 3)), float(m.stiffness), strategy.name, True)
            no_motion = f"no motion: {exc}"
        try:
            record = cosim.run(motion.reference(), leaf=leaf.parameters,
                               random_state=np.random.default_rng(sensor_ss), stop=stop)
        except CoSimulationError as exc:
            raise CoSimulationError(f"leaf {index}, strategy {strategy.name}: {exc}", exc.record) from exc
        row = dict(base, strategy=strategy.name)
        row.update(trial_summary(record, motion))
        if no_motion is not None:
            row["stop_reason"] = no_motion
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


def _procedure(setup):
    """The setup's measurement procedure, or the default world's (the paper's 1 cm lift in the calibrated world)."""
    from .world import get_world

    return get_world().procedure if setup.procedure is None else setup.procedure


def _check_common(model, population, setup, options):
    from .world import get_world

    if not isinstance(model, PluckingModel):
        raise InputError(f"Parameter `model`: expected a PluckingModel, got {type(model).__name__}")
    population = get_world().population if population is None else population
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
        ``strategy``, ``outcome`` (``success``/``partial``/``failure``), ``quality`` (``Oritsumi``/``Kakitsumi``
        for a success when the FMU reports ``fractureBendingShare``, else empty), ``stop_reason``, ``first_event``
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
