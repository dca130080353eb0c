"""Sensitivity of the experiment's ranking to the study's assumptions, one factor at a time.

Each factor is varied about the baseline with everything else held, and every condition runs the same leaves
with the same seeds (common random numbers), so a change in the ranking comes from the factor, not from a new
draw. The factors:

=======================  ===================================================================================
``sensor_noise``         scale on the arm's torque-sensor noise and bias (:class:`~tea_cosim.robot.ForceSensing`;
                         1 is 0.05 N m noise and 0.1 N m bias per joint, 10 is 0.5 N m noise); it enters through
                         the stiffness measurement and the force the controller feels
``grip_force``           the gripper's pinch force (N), :attr:`LeafPopulation.grip_normal_force`
``teacher_variability``  scale on the teachers' ``person_scatter`` and ``trial_scatter``
                         (:class:`~tea_cosim.teacher.TeacherModel`): the demonstrations are taught again and the
                         model learned again for each value
``teacher_pull_exponent``  how the teachers' felt pull rate scales with k
                         (:attr:`~tea_cosim.teacher.TeacherModel.pull_force_rate_exponent`, -0.05 by default):
                         at 1 they lift at the same speed on every branch, near 0 they pull to the same force, so
                         the soft group's lift varies less as it grows; taught and learned again for each value
``step``                 the co-simulation's communication step (s)
``world``                another named world (:mod:`tea_cosim.world`, e.g. ``"felt_force"``): its teachers
                         teach again, and its leaves and measurement are used
=======================  ===================================================================================

For each condition the reference strategy (the paper's proposal) is compared with each other one by the paired
McNemar test on success (:func:`~tea_cosim.statistics.mcnemar_test`): it *wins* when its success rate is higher
and ``p < alpha``, *loses* when lower and ``p < alpha``, and *ties* otherwise. All of it is simulated.
"""

from dataclasses import dataclass, replace

import numpy as np

from .errors import InputError
from .experiment import PAPER_STRATEGIES, run_trials
from .statistics import mcnemar_test, outcome_rates, ranking
from .trial_setup import TrialSetup, resolve_strategies
from .population import LeafPopulation

__all__ = ["FACTORS", "DEFAULT_LEVELS", "SensitivityResult", "sensitivity_study", "teach_and_learn",
           "verdict_sentences"]

#: What each factor means (its unit or what it scales).
FACTORS = {
    "sensor_noise": "scale on the torque sensors' noise and bias (1 = the arm's default, 0.05 N m noise per joint)",
    "grip_force": "gripper pinch force (N)",
    "teacher_variability": "scale on the teachers' person and trial scatter (1 = TeacherModel's default)",
    "teacher_pull_exponent": "exponent of the teachers' felt pull rate in k (TeacherModel.pull_force_rate_exponent)",
    "step": "communication step (s)",
    "world": "another named world (tea_cosim.world): its teachers taught again, its leaves and its measurement",
}

#: Levels of each factor studied by default (the baseline's own value included).
DEFAULT_LEVELS = {
    "sensor_noise": (0.0, 1.0, 3.0, 10.0),  # 10: 0.5 N m of torque noise per joint
    "grip_force": (6.0, 10.0, 16.0),
    "teacher_variability": (0.5, 1.0, 2.0),
    "step": (0.002, 0.01, 0.02),
    "world": ("felt_force",),
}


@dataclass
class SensitivityResult:
    """Tidy tables of a sensitivity study.

    Attributes
    ----------
    trials : pandas.DataFrame
        Every trial row of every condition, with ``factor``, ``value`` and ``condition`` (a label such as
        ``"grip_force = 6"``) columns added; the baseline condition appears once, as ``factor = "baseline"``
        with ``value`` NaN.
    rates : pandas.DataFrame
        ``factor``, ``value``, ``condition``, ``strategy``, ``outcome``, ``count``, ``n``, ``rate``, ``ci_low``,
        ``ci_high``.
    ranks : pandas.DataFrame
        ``factor``, ``value``, ``condition``, ``strategy``, ``success``, ``partial``, ``failure``, ``n``,
        ``rank``.
    comparisons : pandas.DataFrame
        ``factor``, ``value``, ``condition``, ``reference``, ``opponent``, ``rate_reference``, ``rate_opponent``,
        ``difference``, ``reference_only``, ``opponent_only``, ``p_value``, ``verdict``
        (``wins``/``ties``/``loses``).
    alpha : float
        The significance level of the verdicts.
    """

    trials: object
    rates: object
    ranks: object
    comparisons: object
    alpha: float


def teach_and_learn(seed=0, teacher_model=None, cosim=None, learn_options=None, world=None):
    """Teach a world's demonstration set, optionally with another teacher model, and learn the plucking model.

    With ``teacher_model=None`` this is exactly ``tea_cosim.world.teach(world, seed, cosim)`` then
    ``PluckingModel.learn(low, high, **learn_options)``.

    Parameters
    ----------
    seed : int
        The teaching seed (teachers' traits, leaves, sensors).
    teacher_model : tea_cosim.teacher.TeacherModel, optional
        Replaces the world's teachers.
    world : str or tea_cosim.world.World, optional
        The world taught in (:func:`tea_cosim.world.get_world`; the calibrated one by default).
    cosim : tea_cosim.cosim.CoSimulation, optional
        Teaching runs through it (the baseline configuration's cached one by default).
    learn_options : dict, optional
        Passed to :meth:`~tea_cosim.motion.PluckingModel.learn` (``random_state`` defaults to ``seed``).

    Returns
    -------
    (tea_cosim.teacher.DemonstrationSet, tea_cosim.motion.PluckingModel)
    """
    from .trial_setup import get_cosimulation
    from .motion import PluckingModel
    from .teacher import TeacherModel
    from .world import get_world, teach

    if teacher_model is not None and not isinstance(teacher_model, TeacherModel):
        raise InputError(f"Parameter `teacher_model`: expected a TeacherModel, got {type(teacher_model).__name__}")
    cosim = get_cosimulation() if cosim is None else cosim
    w = get_world(world)
    if teacher_model is not None:
        from dataclasses import replace as _replace

        w = _replace(w, teacher=teacher_model)
    demos = teach(w, seed=seed, cosim=cosim)
    options = {"random_state": seed}
    options.update(learn_options or {})
    return demos, PluckingModel.learn(demos.low, demos.high, **options)


def _check_levels(factors):
    if factors is None:
        return {k: tuple(v) for k, v in DEFAULT_LEVELS.items()}
    if not isinstance(factors, dict) or not factors:
        raise InputError(f"Parameter `factors`: expected a non-empty dict of factor -> levels, got {factors!r}")
    out = {}
    for name, levels in factors.items():
        if name not in FACTORS:
            raise InputError(f"Parameter `factors`: unknown factor {name!r}; expected some of {sorted(FACTORS)}")
        if name == "world":
            from .world import WORLD_NAMES

            vals = tuple(str(v) for v in levels)
            if not vals or not set(vals) <= set(WORLD_NAMES):
                raise InputError(f"Parameter `factors`: levels of 'world' must be among {WORLD_NAMES}, got {levels!r}")
            out[name] = vals
            continue
        try:
            vals = tuple(float(v) for v in levels)
        except (TypeError, ValueError) as exc:
            raise InputError(f"Parameter `factors`: levels of {name!r} must be numbers, got {levels!r}") from exc
        if not vals or not all(np.isfinite(vals)):
            raise InputError(f"Parameter `factors`: levels of {name!r} must be finite numbers, got {levels!r}")
        # an exponent may be any finite number; the other factors are scales or physical sizes
        if name != "teacher_pull_exponent" and (min(vals) < 0 or (name != "sensor_noise" and min(vals) <= 0)):
            raise InputError(f"Parameter `factors`: levels of {name!r} must be finite and positive, got {levels!r}")
        out[name] = vals
    return out


def _scaled_sensing(setup, scale):
    from .robot import ForceSensing

    base = setup.sensing if setup.sensing is not None else ForceSensing()
    # replace keeps the rest of the sensing model (filter, the firmware model's error)
    return replace(setup, sensing=replace(base, noise_std=base.noise_std * scale, bias_std=base.bias_std * scale))


def sensitivity_study(model, n_leaves, factors=None, strategies=PAPER_STRATEGIES, reference="probabilistic",
                      population=None, setup=None, seed=0, teacher_seed=0, client=None, alpha=0.05,
                      learn_options=None, progress=False):
    """How the strategies' ranking moves with sensor noise, grip force, teacher variability and the step.

    Parameters
    ----------
    model : tea_cosim.motion.PluckingModel
        The baseline model (used by every condition except those of the teacher factors, which teach and learn
        again).
    n_leaves : int
        Leaves per condition, each met by every strategy.
    factors : dict of str to sequence of float, optional
        Levels of each factor (see :data:`FACTORS`); :data:`DEFAULT_LEVELS` by default.
    strategies : sequence of (str or Strategy)
        Must include ``reference``.
    reference : str
        The strategy compared with each other one.
    population : LeafPopulation, optional
        Baseline population.
    setup : tea_cosim.experiment.TrialSetup, optional
        Baseline machine.
    seed : int
        Trial seed, the same for every condition.
    teacher_seed : int
        Teaching seed for the re-taught models (see :func:`teach_and_learn`).
    client : distributed.Client, optional
    alpha : float
        Significance level of the verdicts.
    learn_options : dict, optional
        For re-learning (``teacher_variability``, ``teacher_pull_exponent``); by default ``{"n_bootstrap": 0, "timing_family":
        model.timing.family}``: the law's confidence intervals are not needed here (the law itself does not
        depend on them), and keeping the baseline's law family isolates the teachers' effect on the primitives
        (it also avoids a failed fit of another family stopping the study).
    progress : bool

    Returns
    -------
    SensitivityResult
    """
    import pandas as pd

    levels = _check_levels(factors)
    strategies = resolve_strategies(strategies)
    names = [s.name for s in strategies]
    if reference not in names or len(names) < 2:
        raise InputError(f"Parameter `reference`: {reference!r} must be one of at least two strategies {names}")
    if not 0 < alpha < 1:
        raise InputError(f"Parameter `alpha`: must lie in (0, 1), got {alpha!r}")
    if population is None:
        from .world import get_world

        population = get_world().population
    setup = TrialSetup() if setup is None else setup
    if learn_options is None:
        learn_options = {"n_bootstrap": 0, "timing_family": model.timing.family}
    learn_options = dict(learn_options)

    conditions = [("baseline", np.nan, model, population, setup)]
    for factor, values in levels.items():
        for v in values:
            if factor == "sensor_noise":
                conditions.append((factor, v, model, population, _scaled_sensing(setup, v)))
            elif factor == "grip_force":
                conditions.append((factor, v, model, replace(population, grip_normal_force=v), setup))
            elif factor == "step":
                conditions.append((factor, v, model, population, replace(setup, step=v)))
            elif factor == "world":
                from .world import get_world

                other = get_world(v)
                conditions.append((factor, v, "world", other.population, replace(setup, procedure=other.procedure)))
            else:
                conditions.append((factor, v, None, population, setup))

    tables, done, models = [], {}, []
    from .world import get_world

    for factor, value, m, pop, stp in conditions:
        if isinstance(m, str):  # another world: its own teachers taught again
            _, m = teach_and_learn(teacher_seed, learn_options=learn_options, world=value)
        elif m is None:
            base = get_world().teacher
            if factor == "teacher_pull_exponent":
                field_name = "pull_force_rate_exponent" if base.pull_mode == "felt_force" else "lift_rate_exponent"
                teacher = replace(base, **{field_name: value})
            else:
                teacher = replace(base, person_scatter=base.person_scatter * value,
                                  trial_scatter=base.trial_scatter * value)
            if teacher == base:
                m = model  # the baseline's own teachers: no need to teach again
            else:
                _, m = teach_and_learn(teacher_seed, teacher, learn_options=learn_options)
        models.append(m)  # held, so that no id below is reused by a later model
        # a level equal to the baseline's (same model, population and machine) is not run twice
        key = (id(m), repr(pop), stp.key())
        if key in done:
            table = done[key].copy()
        else:
            table = run_trials(m, n_leaves, strategies=strategies, population=pop, seed=seed, client=client,
                               setup=stp, progress=progress)
            done[key] = table
        tables.append(table.assign(factor=factor, value=value, condition=_condition(factor, value)))
    trials = pd.concat(tables, ignore_index=True)

    rates, ranks, comps = [], [], []
    for (factor, value, condition), group in trials.groupby(["factor", "value", "condition"], sort=False,
                                                            dropna=False):
        labels = {"factor": factor, "value": value, "condition": condition}
        rates.append(outcome_rates(group).assign(**labels))
        ranks.append(ranking(group).reset_index().assign(**labels))
        for opp in names:
            if opp == reference:
                continue
            t = mcnemar_test(group, reference, opp)
            significant = t["p_value"] < alpha
            verdict = "ties" if not significant or t["difference"] == 0 else (
                "wins" if t["difference"] > 0 else "loses")
            comps.append({**labels, "reference": reference, "opponent": opp,
                          "rate_reference": t["rate_a"], "rate_opponent": t["rate_b"],
                          "difference": t["difference"], "reference_only": t["a_only"],
                          "opponent_only": t["b_only"], "p_value": t["p_value"], "verdict": verdict})
    front = ["factor", "value", "condition"]

    def tidy(frames):
        out = pd.concat(frames, ignore_index=True)
        return out[front + [c for c in out.columns if c not in front]]

    return SensitivityResult(trials=trials, rates=tidy(rates), ranks=tidy(ranks),
                             comparisons=tidy([pd.DataFrame(comps)]), alpha=float(alpha))


def _condition(factor, value):
    if factor == "baseline":
        return "baseline"
    return f"{factor} = {value}" if isinstance(value, str) else f"{factor} = {value:g}"


def verdict_sentences(comparisons):
    """Plain sentences, one per opponent, saying under which conditions the reference wins, ties or loses.

    Parameters
    ----------
    comparisons : pandas.DataFrame
        :attr:`SensitivityResult.comparisons`.

    Returns
    -------
    list of str
    """
    need = {"factor", "value", "reference", "opponent", "verdict"}
    if not need <= set(comparisons.columns):
        raise InputError(f"Parameter `comparisons`: missing columns {sorted(need - set(comparisons.columns))}")
    out = []
    for opp, group in comparisons.groupby("opponent", sort=False):
        ref = group["reference"].iloc[0]
        parts = []
        for verdict in ("wins", "ties", "loses"):
            sub = group[group["verdict"] == verdict]
            if sub.empty:
                continue
            where = ", ".join(_condition(f, v) for f, v in zip(sub["factor"], sub["value"]))
            parts.append(f"{verdict} at {where}")
        out.append(f"{ref} against {opp}: " + "; ".join(parts) + ".")
    return out
