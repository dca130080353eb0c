"""The paper's claims as data, each with a verdict computed from simulated teachings, over many teachings.

Each :class:`Claim` names a statement of Motokura et al. (2020), where it stands, and how it is measured here.
One *teaching* (a seed) is: the simulated teachers demonstrate (``teach(seed)``, a
:class:`~tea_cosim.teacher.DemonstrationSet` with held-out intermediate demonstrations), the model is learned
with some :class:`~tea_cosim.settings_selection.MethodSettings`, Table II is computed against the held-out
demonstrations, and the experiment runs ``n_leaves`` leaves with the four motions. :func:`gather_evidence` keeps
the numbers of one teaching (small and picklable); :func:`evaluate` turns them into a :class:`Verdict` per claim:

``holds``
    the effect lies on the side the paper states, beyond its 95 % interval (``reading="interval"``), or, for a
    claim with no sampling interval (a ranking of fits, a generated motion), it simply does;
``contradicted``
    the effect lies on the other side, beyond its interval;
``undecided``
    the interval straddles the line, or the evidence is missing (the reason says which).

``reading="point"`` reads the observed effect alone, as the paper read its one experiment. Across teachings
(:func:`run_claims`, :func:`across_teachings`) a claim *holds* when the Wilson 95 % interval of the fraction of
teachings in which it holds lies above one half, is *contradicted* when that of the fraction in which it is
contradicted does, and is undecided otherwise.

Which world is taught is the ``teach`` callable's business (``teach(seed) -> DemonstrationSet``; default
:class:`Teaching`, the study's current teachers): this module never imports the calibration of the world.
Every number is simulated.
"""

import math
import warnings
from dataclasses import asdict, dataclass, field

import numpy as np

from .errors import InputError
from .settings_selection import DEFAULT_SETTINGS, MethodSettings, learn_with, strategies_for

__all__ = ["Claim", "Verdict", "ClaimOptions", "CLAIMS", "Teaching", "gather_evidence", "evaluate",
           "verdict_table", "across_teachings", "run_claims", "several_readings", "settings_flips",
           "VERDICTS", "wilson", "ClaimsRun"]

#: The three verdicts.
VERDICTS = ("holds", "contradicted", "undecided")


@dataclass(frozen=True)
class Claim:
    """One statement of the paper and how it is measured here.

    Parameters
    ----------
    id : str
        Short identifier.
    statement : str
        The paper's statement (in its words where it has them).
    source : str
        Where it stands (section, figure, table, equation).
    measure : str
        How it is measured on a teaching, and what counts as holding.
    paper : str
        What the paper reports, briefly (for the report's "paper" column).
    effect : str
        The effect size's name and unit.
    """

    id: str
    statement: str
    source: str
    measure: str
    paper: str
    effect: str


@dataclass(frozen=True)
class Verdict:
    """A claim's verdict on one teaching.

    Parameters
    ----------
    claim : str
        The claim's id.
    verdict : {"holds", "contradicted", "undecided"}
    effect : float
        The effect size (see :attr:`Claim.effect`); NaN when not measurable.
    low, high : float
        Its 95 % interval (NaN when the measure has no sampling interval).
    detail : str
        The numbers behind the verdict, in words.
    """

    claim: str
    verdict: str
    effect: float
    low: float = float("nan")
    high: float = float("nan")
    detail: str = ""


@dataclass(frozen=True)
class ClaimOptions:
    """Readings of the paper's words that are ours to choose; each is named so its effect can be shown.

    Parameters
    ----------
    several : int
        "Several" in Fig. 8's description: at least this many of ``several_of`` trials.
    several_of : int
        The number of trials ``several`` refers to (the paper's 20).
    reading : {"interval", "point"}
        Decide by the 95 % interval, or by the observed effect alone (see the module docstring).
    measurement_tolerance : float
        "Measures k well enough": median absolute relative error of the measured k at most this.
    displacement : {"translational", "z"}
        "Displacement" of the stiff branches' claim: sqrt(Y^2 + Z^2), or Z alone.
    n_bootstrap : int
        Bootstrap resamples of the paired intervals.
    grid_points : int
        Stiffnesses between k1 and k2 (inclusive, geometric) at which intermediate motions are generated.
    """

    several: int = 3
    several_of: int = 20
    reading: str = "interval"
    measurement_tolerance: float = 0.05
    displacement: str = "translational"
    n_bootstrap: int = 2000
    grid_points: int = 9

    def __post_init__(self):
        for name in ("several", "several_of", "n_bootstrap", "grid_points"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < (0 if name == "several" else 1):
                raise InputError(f"Parameter `{name}`: expected a whole number >= {0 if name == 'several' else 1}, "
                                 f"got {v!r}")
        if self.several > self.several_of:
            raise InputError(f"Parameter `several`: must be <= several_of = {self.several_of}, got {self.several}")
        if self.grid_points < 3:
            raise InputError(f"Parameter `grid_points`: need at least 3, got {self.grid_points}")
        if self.reading not in ("interval", "point"):
            raise InputError(f"Parameter `reading`: expected 'interval' or 'point', got {self.reading!r}")
        if self.displacement not in ("translational", "z"):
            raise InputError(f"Parameter `displacement`: expected 'translational' or 'z', got {self.displacement!r}")
        tol = self.measurement_tolerance
        if not (isinstance(tol, (int, float)) and math.isfinite(tol) and tol > 0):
            raise InputError(f"Parameter `measurement_tolerance`: must be finite and > 0, got {tol!r}")


#: The paper's claims, in the order of the paper.
CLAIMS = (
    Claim("stiff_take_longer", "The greater the stiffness of the branches, the longer the time length of the "
          "plucking motion.", "Sec. I; Fig. 5",
          "mean T of the stiff group minus the soft group's (taught learning demonstrations); Welch 95 % interval; "
          "holds above 0", "stiff branches take longer", "difference of mean T (steps)"),
    Claim("stiff_larger_displacement", "The greater the stiffness, the larger the displacement; mature leaves need "
          "a large rotational and translational displacement.", "Sec. I, II",
          "relative difference of the stiff and soft groups' mean final displacement, translational (or Z, by "
          "option) and rotational theta_X; Welch intervals; holds when both are above 0",
          "stiff branches need larger displacements", "relative difference of mean translational displacement"),
    Claim("timing_binomial_best", "The binomial power model T = a k^b + c gives the least mean squared error of "
          "the five families.", "Sec. III-B; eq. (10); Fig. 5",
          "robust fits of the five families to the learning demonstrations, ranked by MSE; holds when the binomial "
          "power law is first", "T = 14.3 k^0.275 - 18.6 chosen as best",
          "MSE of the binomial power law / least MSE of the other four - 1"),
    Claim("fig6_closer", "The final displacement against motion time of the probabilistic combination is closer "
          "to the taught motions than the non-probabilistic one's.", "Sec. IV; Fig. 6",
          "per held-out intermediate demonstration, the distance of the generated final (Y, Z, theta_X) from the "
          "taught one, each DoF scaled by the taught spread; mean probabilistic minus mean combination, paired "
          "bootstrap interval; holds below 0", "closer for the probabilistic combination",
          "difference of mean scaled distance"),
    Claim("table2_y", "Table II: the probabilistic combination's RMSE of the final Y is below the "
          "non-probabilistic one's.", "Sec. IV; Table II",
          "RMSE(probabilistic) - RMSE(mean) of the final Y over the held-out demonstrations; paired bootstrap; "
          "holds below 0", "0.0168 m vs 0.0171 m", "RMSE difference (m)"),
    Claim("table2_z", "Table II: the probabilistic combination's RMSE of the final Z is below the "
          "non-probabilistic one's.", "Sec. IV; Table II",
          "as table2_y, for Z", "0.0119 m vs 0.0120 m", "RMSE difference (m)"),
    Claim("table2_theta", "Table II: the probabilistic combination's RMSE of the final theta_X is below the "
          "non-probabilistic one's.", "Sec. IV; Table II",
          "as table2_y, for theta_X", "0.622 rad vs 0.747 rad", "RMSE difference (rad)"),
    Claim("intermediate_motion", "An intermediate stiffness gives an intermediate motion: between the two "
          "primitives and monotone in k.", "Sec. V; Figs. 9, 10",
          "the probabilistic motion's final (Y, Z, theta_X) at stiffnesses from k1 to k2: holds when, for every "
          "DoF, it lies between the two primitives' ends and moves monotonically from one to the other",
          "intermediate displacements and time lengths were generated",
          "smallest share (over DoFs) of stiffnesses between and in order"),
    Claim("fig8_proposal_best", "The proposal had the highest success rate and the lowest failure rate among the "
          "four motions.", "Sec. V; Fig. 8",
          "success rate of probabilistic minus the best other's, and the lowest other failure rate minus "
          "probabilistic's, on the same leaves; paired bootstrap; holds when both are above 0",
          "highest success, lowest failure", "success-rate margin over the best other motion"),
    Claim("fig8_mean_more_partial", "The non-probabilistic combination had more partial successes and fewer "
          "successes than the proposal.", "Sec. V; Fig. 8",
          "partial rate of mean minus probabilistic, and success rate of probabilistic minus mean; paired "
          "bootstrap; holds when both are above 0", "more partial, fewer full successes",
          "partial-rate difference (mean - probabilistic)"),
    Claim("fig8_yz_several_partial", "Y + Z gave several partial successes.", "Sec. V; Fig. 8",
          "partial successes of Y + Z per several_of trials against `several` (option); Wilson interval",
          "several partial successes", "partial successes per 20 trials"),
    Claim("fig8_z_several_failures", "Z gave several failures.", "Sec. V; Fig. 8",
          "failures of Z per several_of trials against `several` (option); Wilson interval",
          "several failures", "failures per 20 trials"),
    Claim("fig8_z_kakitsumi", "Any success of Z was of Kakitsumi quality (a damaged cut surface).",
          "Sec. V; Figs. 7, 8",
          "the trial table's `quality` of every Z success; holds when all are Kakitsumi; undecided without a "
          "`quality` column or without a Z success", "Z successes are Kakitsumi",
          "share of Z successes labelled Kakitsumi"),
    Claim("measurement_1s", "Averaging the force over about 1 s before and after a ~1 cm lift measures k well "
          "enough.", "Sec. III-A",
          "median absolute relative error of the robot's measured k on the experiment's leaves; bootstrap "
          "interval; holds below `measurement_tolerance` (option)", "experimentally determined 1 s",
          "median |measured / true - 1|"),
)

_BY_ID = {c.id: c for c in CLAIMS}


class Teaching:
    """The study's simulated teachers, as a picklable ``teach(seed) -> DemonstrationSet``.

    Parameters
    ----------
    n_low, n_high, n_heldout : int
        Demonstrations of the soft and stiff groups and held out at intermediate stiffness (the paper's 9 and
        14; 10 held out).
    world : str
        Whose teachers and leaves (:func:`tea_cosim.world.get_world`): the calibrated world by default.
    """

    def __init__(self, n_low=9, n_high=14, n_heldout=10, world="calibrated"):
        for name, v in (("n_low", n_low), ("n_high", n_high), ("n_heldout", n_heldout)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 2:
                raise InputError(f"Parameter `{name}`: expected a whole number >= 2, got {v!r}")
        from .world import get_world

        get_world(world)  # fail here, not in a worker, on an unknown name
        self.n_low, self.n_high, self.n_heldout = int(n_low), int(n_high), int(n_heldout)
        self.world = str(world)

    def __call__(self, seed):
        from dataclasses import replace

        from .experiment import get_cosimulation
        from .world import get_world, teach

        w = replace(get_world(self.world), n_low=self.n_low, n_high=self.n_high, n_mid=self.n_heldout)
        return teach(w, seed=seed, cosim=get_cosimulation())

    def __repr__(self):
        return (f"Teaching(n_low={self.n_low}, n_high={self.n_high}, n_heldout={self.n_heldout}, "
                f"world={self.world!r})")


# ------------------------------------------------------------------------------------------------ evidence
def _finals(demos):
    from .promp import shift_to_origin

    return np.array([shift_to_origin(d.positions)[-1] for d in demos])


_TRIAL_COLUMNS = ("leaf", "strategy", "outcome", "measured_k", "true_k", "theta_x_at_event", "quality")


def gather_evidence(seed, teach=None, settings=(DEFAULT_SETTINGS,), n_leaves=20, trial_seed=None,
                    grid_points=9):
    """Teach once, then for each of ``settings`` learn, compute Table II, generate, and run the experiment.

    Parameters
    ----------
    seed : int
        The teaching seed (>= 0).
    teach : callable, optional
        ``teach(seed) -> DemonstrationSet`` with at least 3 demonstrations per learning group and 2 held out;
        :class:`Teaching` by default.
    settings : sequence of MethodSettings
        Each is learned from the same demonstrations and runs on the same leaves.
    n_leaves : int
        Leaves of the experiment (>= 1); each meets the four motions. 0 skips the experiment (the Fig. 8
        and measurement claims are then undecided).
    trial_seed : int, optional
        Seed of the experiment's leaves; the teaching seed by default (a new experiment per teaching).
    grid_points : int
        Stiffnesses from k1 to k2 at which the probabilistic motion is generated (>= 3).

    Returns
    -------
    list of dict
        One evidence record per setting: plain numbers and arrays, and ``trials`` (a pandas.DataFrame with the
        columns ``leaf``, ``strategy``, ``outcome``, ``measured_k``, ``true_k``, ``theta_x_at_event`` and
        ``quality`` when the experiment reports it), or None without an experiment.
    """
    from .experiment import run_trials
    from .motion import generate

    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"Parameter `seed`: expected a whole number >= 0, got {seed!r}")
    if isinstance(n_leaves, bool) or not isinstance(n_leaves, (int, np.integer)) or n_leaves < 0:
        raise InputError(f"Parameter `n_leaves`: expected a whole number >= 0, got {n_leaves!r}")
    settings = list(settings)
    if not settings or not all(isinstance(s, MethodSettings) for s in settings):
        raise InputError("Parameter `settings`: expected a non-empty sequence of MethodSettings")
    teach = Teaching() if teach is None else teach
    if not callable(teach):
        raise InputError(f"Parameter `teach`: expected a callable teach(seed) -> DemonstrationSet, got {teach!r}")
    demos = teach(int(seed))
    if len(demos.heldout) < 2:
        raise InputError(f"Parameter `teach`: its set has {len(demos.heldout)} held-out demonstrations; "
                         "Table II needs at least 2")
    learning = demos.learning
    base = {
        "seed": int(seed),
        "learn_k": np.array([d.stiffness for d in learning]),
        "learn_T": np.array([d.motion_time for d in learning], dtype=float),
        "learn_group": np.array([0] * len(demos.low) + [1] * len(demos.high)),
        "learn_final": _finals(learning),
        "heldout_k": np.array([d.stiffness for d in demos.heldout]),
        "heldout_T": np.array([d.motion_time for d in demos.heldout], dtype=float),
        "heldout_final": _finals(demos.heldout),
    }
    out = []
    for s in settings:
        model = learn_with(demos, s, random_state=int(seed))
        strategies = strategies_for(s)
        prob, mean = strategies[0], strategies[1]
        ev = dict(base, settings=s.to_dict(), label=s.label(), k1=model.k1, k2=model.k2, T1=model.T1,
                  T2=model.T2, timing_mse={c.family: float(c.mse) for c in model.timing_candidates},
                  timing_failed=[f for f, _ in model.timing_failures])
        gen = {st.name: [generate(model, k, st) for k in base["heldout_k"]] for st in (prob, mean)}
        ev["generated_final"] = {n: np.array([m.final_displacement for m in ms]) for n, ms in gen.items()}
        ev["generated_T"] = np.array([m.motion_time for m in gen[prob.name]], dtype=float)
        grid = np.geomspace(model.k1, model.k2, int(grid_points))
        ev["grid_k"] = grid
        on_grid = [generate(model, k, prob) for k in grid]
        ev["grid_final"] = np.array([m.final_displacement for m in on_grid])
        ev["grid_T"] = np.array([m.motion_time for m in on_grid], dtype=float)
        L = model.padded_length
        ev["low_end"] = model.low.mean_trajectory(L)[-1]
        ev["high_end"] = model.high.mean_trajectory(L)[-1]
        ev["trials"] = None
        if n_leaves:
            table = run_trials(model, int(n_leaves), strategies=strategies,
                               seed=int(seed if trial_seed is None else trial_seed))
            ev["trials"] = table[[c for c in _TRIAL_COLUMNS if c in table.columns]].copy()
            ev["trials"].attrs = {}
        out.append(ev)
    return out


# ------------------------------------------------------------------------------------------------ verdicts
def wilson(successes, n, confidence=0.95):
    """Wilson interval of a proportion (see :func:`tea_cosim.experiment.wilson_interval`).

    Parameters
    ----------
    successes, n : int
        Counts, ``0 <= successes <= n``, ``n >= 1``.
    confidence : float
        In (0, 1).

    Returns
    -------
    (float, float)
    """
    from .experiment import wilson_interval

    return wilson_interval(int(successes), int(n), confidence)


def _decide(effect, low, high, reading, side=1.0, threshold=0.0, inclusive=False):
    """holds / contradicted / undecided for "effect is above threshold" (side 1) or below it (side -1)."""
    e, lo, hi = side * (effect - threshold), side * (low - threshold), side * (high - threshold)
    lo, hi = min(lo, hi), max(lo, hi)
    if not np.isfinite(e):
        return "undecided"
    if reading == "point" or not (np.isfinite(lo) and np.isfinite(hi)):
        if e > 0 or (inclusive and e == 0):
            return "holds"
        return "contradicted" if e < 0 else "undecided"
    if lo > 0 or (inclusive and lo >= 0):
        return "holds"
    if hi < 0:
        return "contradicted"
    return "undecided"


def _both(*verdicts):
    if all(v == "holds" for v in verdicts):
        return "holds"
    return "contradicted" if "contradicted" in verdicts else "undecided"


def _rng(ev, claim_id):
    # a stream per teaching and claim: the same evidence always gives the same intervals
    return np.random.default_rng([int(ev["seed"]), sum(map(ord, claim_id))])


def _bootstrap(stat, n, rng, n_boot):
    """Percentile 95 % interval of stat(indices (B, n)) -> (B,) over resampled rows."""
    idx = rng.integers(0, n, size=(n_boot, n))
    values = stat(idx)
    return tuple(float(v) for v in np.quantile(values, [0.025, 0.975]))


def _welch(a, b):
    """mean(b) - mean(a) and its Welch 95 % interval."""
    from scipy.stats import ttest_ind

    res = ttest_ind(b, a, equal_var=False)
    ci = res.confidence_interval(0.95)
    return float(np.mean(b) - np.mean(a)), float(ci.low), float(ci.high)


def _v(claim_id, verdict, effect, low=float("nan"), high=float("nan"), detail=""):
    return Verdict(claim_id, verdict, float(effect), float(low), float(high), detail)


def _stiff_take_longer(ev, opt):
    T, g = ev["learn_T"], ev["learn_group"]
    d, lo, hi = _welch(T[g == 0], T[g == 1])
    return _v("stiff_take_longer", _decide(d, lo, hi, opt.reading), d, lo, hi,
              f"mean T {T[g == 0].mean():.1f} (soft) vs {T[g == 1].mean():.1f} (stiff) steps")


def _stiff_larger_displacement(ev, opt):
    f, g = ev["learn_final"], ev["learn_group"]
    trans = np.hypot(f[:, 0], f[:, 1]) if opt.displacement == "translational" else f[:, 1]
    parts, texts = [], []
    for name, x in ((opt.displacement, trans), ("theta_X", np.abs(f[:, 2]))):
        base = abs(float(np.mean(x[g == 0]))) or 1.0
        d, lo, hi = _welch(x[g == 0], x[g == 1])
        parts.append((d / base, lo / base, hi / base))
        texts.append(f"{name}: soft {np.mean(x[g == 0]):.4g}, stiff {np.mean(x[g == 1]):.4g} "
                     f"({100 * d / base:+.0f} %)")
    verdict = _both(*(_decide(*p, opt.reading) for p in parts))
    return _v("stiff_larger_displacement", verdict, *parts[0], detail="; ".join(texts))


def _timing_binomial_best(ev, opt):
    mse = ev["timing_mse"]
    if "binomial_power" not in mse:
        return _v("timing_binomial_best", "undecided", float("nan"),
                  detail=f"the binomial power fit did not converge (failed: {ev['timing_failed']})")
    others = {f: m for f, m in mse.items() if f != "binomial_power"}
    best_other = min(others, key=others.get)
    ratio = mse["binomial_power"] / others[best_other] - 1.0
    return _v("timing_binomial_best", "holds" if ratio < 0 else "contradicted", ratio,
              detail=f"binomial power MSE {mse['binomial_power']:.3g} vs {best_other} {others[best_other]:.3g} "
                     "steps^2")


def _fig6_closer(ev, opt):
    taught = ev["heldout_final"]
    scale = np.std(taught, axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    dist = {n: np.sqrt(np.mean(((g - taught) / scale) ** 2, axis=1)) for n, g in ev["generated_final"].items()}
    diff = dist["probabilistic"] - dist["non_probabilistic"]
    effect = float(diff.mean())
    lo, hi = _bootstrap(lambda idx: diff[idx].mean(axis=1), diff.size, _rng(ev, "fig6"), opt.n_bootstrap)
    return _v("fig6_closer", _decide(effect, lo, hi, opt.reading, side=-1.0), effect, lo, hi,
              f"mean scaled distance {dist['probabilistic'].mean():.3f} (probabilistic) vs "
              f"{dist['non_probabilistic'].mean():.3f} (mean)")


def _table2(j, claim_id):
    def evaluate_dof(ev, opt):
        taught = ev["heldout_final"][:, j]
        e_p = ev["generated_final"]["probabilistic"][:, j] - taught
        e_m = ev["generated_final"]["non_probabilistic"][:, j] - taught
        rmse = lambda e: np.sqrt(np.mean(e ** 2, axis=-1))  # noqa: E731
        effect = float(rmse(e_p) - rmse(e_m))
        lo, hi = _bootstrap(lambda idx: rmse(e_p[idx]) - rmse(e_m[idx]), taught.size, _rng(ev, claim_id),
                            opt.n_bootstrap)
        return _v(claim_id, _decide(effect, lo, hi, opt.reading, side=-1.0), effect, lo, hi,
                  f"RMSE {rmse(e_p):.4g} (probabilistic) vs {rmse(e_m):.4g} (mean)")
    return evaluate_dof


def _intermediate(ev, opt):
    ends, lo_end, hi_end = ev["grid_final"], ev["low_end"], ev["high_end"]
    shares, words = [], []
    for j, name in enumerate(("Y", "Z", "theta_X")):
        a, b = lo_end[j], hi_end[j]
        tol = 1e-6 * max(abs(b - a), 1e-12)
        between = (ends[:, j] >= min(a, b) - tol) & (ends[:, j] <= max(a, b) + tol)
        step = np.diff(ends[:, j]) * np.sign(b - a)
        ordered = np.concatenate([[True], step >= -tol])
        shares.append(float(np.mean(between & ordered)))
        mid = ends[len(ends) // 2, j]
        where = (mid - a) / (b - a) if b != a else float("nan")
        words.append(f"{name}: {100 * shares[-1]:.0f} % in order, the middle k at {where:.2f} of the way")
    effect = min(shares)
    return _v("intermediate_motion", "holds" if effect == 1.0 else "contradicted", effect,
              detail="; ".join(words))


def _outcome_matrix(trials, outcome):
    wide = trials.pivot(index="leaf", columns="strategy", values="outcome")
    return {s: (wide[s].to_numpy() == outcome) for s in wide.columns}


def _no_trials(claim_id):
    return _v(claim_id, "undecided", float("nan"), detail="no experiment was run (n_leaves = 0)")


def _fig8_proposal_best(ev, opt):
    if ev["trials"] is None:
        return _no_trials("fig8_proposal_best")
    succ, fail = _outcome_matrix(ev["trials"], "success"), _outcome_matrix(ev["trials"], "failure")
    others = [s for s in succ if s != "probabilistic"]
    S = np.stack([succ["probabilistic"]] + [succ[s] for s in others], axis=1).astype(float)
    F = np.stack([fail["probabilistic"]] + [fail[s] for s in others], axis=1).astype(float)

    def margins(idx):
        s, f = S[idx].mean(axis=-2), F[idx].mean(axis=-2)
        return s[..., 0] - s[..., 1:].max(axis=-1), f[..., 1:].min(axis=-1) - f[..., 0]

    ms, mf = margins(np.arange(S.shape[0]))
    rng = _rng(ev, "fig8_best")
    idx = rng.integers(0, S.shape[0], size=(opt.n_bootstrap, S.shape[0]))
    bs, bf = margins(idx)
    (slo, shi), (flo, fhi) = np.quantile(bs, [0.025, 0.975]), np.quantile(bf, [0.025, 0.975])
    verdict = _both(_decide(ms, slo, shi, opt.reading), _decide(mf, flo, fhi, opt.reading))
    rates = ", ".join(f"{s} {100 * succ[s].mean():.0f}/{100 * fail[s].mean():.0f}" for s in succ)
    return _v("fig8_proposal_best", verdict, ms, slo, shi,
              f"success/failure %: {rates}; failure margin {100 * mf:+.0f} points")


def _fig8_mean_more_partial(ev, opt):
    if ev["trials"] is None:
        return _no_trials("fig8_mean_more_partial")
    part, succ = _outcome_matrix(ev["trials"], "partial"), _outcome_matrix(ev["trials"], "success")
    dp = part["non_probabilistic"].astype(float) - part["probabilistic"]
    ds = succ["probabilistic"].astype(float) - succ["non_probabilistic"]
    rng = _rng(ev, "fig8_mean")
    plo, phi = _bootstrap(lambda idx: dp[idx].mean(axis=1), dp.size, rng, opt.n_bootstrap)
    slo, shi = _bootstrap(lambda idx: ds[idx].mean(axis=1), ds.size, rng, opt.n_bootstrap)
    verdict = _both(_decide(dp.mean(), plo, phi, opt.reading), _decide(ds.mean(), slo, shi, opt.reading))
    return _v("fig8_mean_more_partial", verdict, dp.mean(), plo, phi,
              f"partial {100 * part['non_probabilistic'].mean():.0f} % (mean) vs "
              f"{100 * part['probabilistic'].mean():.0f} % (probabilistic); success "
              f"{100 * succ['non_probabilistic'].mean():.0f} % vs {100 * succ['probabilistic'].mean():.0f} %")


def _several(claim_id, strategy, outcome):
    def evaluate_several(ev, opt):
        if ev["trials"] is None:
            return _no_trials(claim_id)
        x = _outcome_matrix(ev["trials"], outcome)[strategy]
        n, c = x.size, int(x.sum())
        lo, hi = wilson(c, n)
        per = opt.several_of
        threshold = opt.several / per
        verdict = _decide(c / n, lo, hi, opt.reading, threshold=threshold, inclusive=True)
        return _v(claim_id, verdict, per * c / n, per * lo, per * hi,
                  f"{c} of {n} trials ({outcome}); 'several' read as >= {opt.several} of {per}")
    return evaluate_several


def _fig8_z_kakitsumi(ev, opt):
    trials = ev["trials"]
    if trials is None:
        return _no_trials("fig8_z_kakitsumi")
    if "quality" not in trials.columns:
        return _v("fig8_z_kakitsumi", "undecided", float("nan"),
                  detail="the trial table has no `quality` column: the plant does not report how the petiole broke")
    z = trials[(trials["strategy"] == "z") & (trials["outcome"] == "success")]
    if z.empty:
        return _v("fig8_z_kakitsumi", "undecided", float("nan"),
                  detail="Z had no success, so the quality of its successes is not observed")
    kaki = z["quality"].astype(str).str.lower().str.contains("kakitsumi").to_numpy()
    lo, hi = wilson(int(kaki.sum()), kaki.size)
    return _v("fig8_z_kakitsumi", "holds" if kaki.all() else "contradicted", kaki.mean(), lo, hi,
              f"{int(kaki.sum())} of {kaki.size} Z successes Kakitsumi")


def _measurement(ev, opt):
    if ev["trials"] is None:
        return _no_trials("measurement_1s")
    leaves = ev["trials"].drop_duplicates("leaf")
    err = np.abs(leaves["measured_k"].to_numpy() / leaves["true_k"].to_numpy() - 1.0)
    effect = float(np.median(err))
    lo, hi = _bootstrap(lambda idx: np.median(err[idx], axis=1), err.size, _rng(ev, "measurement"),
                        opt.n_bootstrap)
    verdict = _decide(effect, lo, hi, opt.reading, side=-1.0, threshold=opt.measurement_tolerance)
    return _v("measurement_1s", verdict, effect, lo, hi,
              f"median |error| {100 * effect:.1f} % over {err.size} leaves (tolerance "
              f"{100 * opt.measurement_tolerance:.0f} %); largest {100 * err.max():.1f} %")


_EVALUATORS = {
    "stiff_take_longer": _stiff_take_longer,
    "stiff_larger_displacement": _stiff_larger_displacement,
    "timing_binomial_best": _timing_binomial_best,
    "fig6_closer": _fig6_closer,
    "table2_y": _table2(0, "table2_y"),
    "table2_z": _table2(1, "table2_z"),
    "table2_theta": _table2(2, "table2_theta"),
    "intermediate_motion": _intermediate,
    "fig8_proposal_best": _fig8_proposal_best,
    "fig8_mean_more_partial": _fig8_mean_more_partial,
    "fig8_yz_several_partial": _several("fig8_yz_several_partial", "y_z", "partial"),
    "fig8_z_several_failures": _several("fig8_z_several_failures", "z", "failure"),
    "fig8_z_kakitsumi": _fig8_z_kakitsumi,
    "measurement_1s": _measurement,
}


def evaluate(evidence, options=None):
    """Every claim's verdict on one teaching's evidence.

    Parameters
    ----------
    evidence : dict
        One record of :func:`gather_evidence`.
    options : ClaimOptions, optional

    Returns
    -------
    list of Verdict
        In the order of :data:`CLAIMS`.
    """
    opt = ClaimOptions() if options is None else options
    if not isinstance(opt, ClaimOptions):
        raise InputError(f"Parameter `options`: expected a ClaimOptions, got {type(opt).__name__}")
    if not isinstance(evidence, dict) or "learn_T" not in evidence:
        raise InputError("Parameter `evidence`: expected a record made by gather_evidence")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # scipy's t interval of a constant sample: NaN, undecided
        return [_EVALUATORS[c.id](evidence, opt) for c in CLAIMS]


def verdict_table(evidence, options=None):
    """Every claim's verdict on every teaching, tidy.

    Parameters
    ----------
    evidence : sequence of dict
        Records of :func:`gather_evidence` (any settings, any seeds).
    options : ClaimOptions, optional

    Returns
    -------
    pandas.DataFrame
        ``seed``, ``setting`` (label), ``claim``, ``verdict``, ``effect``, ``low``, ``high``, ``detail``.
    """
    import pandas as pd

    rows = []
    for ev in evidence:
        for v in evaluate(ev, options):
            rows.append(dict(seed=ev["seed"], setting=ev["label"], **asdict(v)))
    return pd.DataFrame(rows)


def across_teachings(verdicts):
    """Per setting and claim: how often it holds over the teachings, and the distribution of its effect.

    Parameters
    ----------
    verdicts : pandas.DataFrame
        From :func:`verdict_table`.

    Returns
    -------
    pandas.DataFrame
        ``setting``, ``claim``, ``n``, ``holds``, ``contradicted``, ``undecided`` (counts), ``holds_fraction``,
        ``holds_low``, ``holds_high`` (Wilson 95 %), ``effect_median``, ``effect_q05``, ``effect_q95`` (over the
        teachings where it was measured) and ``verdict`` (the rule of the module docstring).
    """
    import pandas as pd

    rows = []
    order = {c.id: i for i, c in enumerate(CLAIMS)}
    for (setting, claim), g in verdicts.groupby(["setting", "claim"], sort=False):
        n = len(g)
        counts = {v: int((g["verdict"] == v).sum()) for v in VERDICTS}
        lo, hi = wilson(counts["holds"], n)
        c_lo, _ = wilson(counts["contradicted"], n)
        overall = "holds" if lo > 0.5 else ("contradicted" if c_lo > 0.5 else "undecided")
        eff = g["effect"].to_numpy(dtype=float)
        eff = eff[np.isfinite(eff)]
        q = np.quantile(eff, [0.5, 0.05, 0.95]) if eff.size else [np.nan] * 3
        rows.append(dict(setting=setting, claim=claim, n=n, **counts, holds_fraction=counts["holds"] / n,
                         holds_low=lo, holds_high=hi, effect_median=q[0], effect_q05=q[1], effect_q95=q[2],
                         verdict=overall, _order=order.get(claim, 99)))
    out = pd.DataFrame(rows)
    first_seen = {s: i for i, s in enumerate(dict.fromkeys(verdicts["setting"]))}
    out["_setting"] = out["setting"].map(first_seen)
    return (out.sort_values(["_setting", "_order"], kind="stable").drop(columns=["_order", "_setting"])
            .reset_index(drop=True))


@dataclass
class ClaimsRun:
    """The evidence of a run over teachings, with the verdicts under some options.

    Attributes
    ----------
    evidence : list of dict
        One record per teaching and setting (seed order, then the settings' order).
    settings : list of MethodSettings
    seeds : list of int
    seconds : float
        Wall time of the run.
    n_workers : int
        Dask workers it ran on (0: serial).
    meta : dict
        How it was run (the teaching, the leaves).
    """

    evidence: list
    settings: list
    seeds: list
    seconds: float = 0.0
    n_workers: int = 0
    meta: dict = field(default_factory=dict)

    def verdicts(self, options=None):
        """:func:`verdict_table` of the evidence.

        Parameters
        ----------
        options : ClaimOptions, optional

        Returns
        -------
        pandas.DataFrame
        """
        return verdict_table(self.evidence, options)

    def summary(self, options=None):
        """:func:`across_teachings` of the verdicts.

        Parameters
        ----------
        options : ClaimOptions, optional

        Returns
        -------
        pandas.DataFrame
        """
        return across_teachings(self.verdicts(options))



def _teaching_task(seed, teach, settings, n_leaves, trial_seed, grid_points):
    """One Dask task: a teaching's evidence for every setting."""
    return gather_evidence(seed, teach, settings, n_leaves, trial_seed, grid_points)


def run_claims(seeds, teach=None, settings=(DEFAULT_SETTINGS,), n_leaves=20, trial_seed=None, client=None,
               progress=False, grid_points=9):
    """Gather the evidence of many teachings, one task per teaching (serial, or on a Dask client).

    Parameters
    ----------
    seeds : sequence of int
        Teaching seeds (distinct, >= 0).
    teach : callable, optional
        ``teach(seed) -> DemonstrationSet`` (picklable for Dask); :class:`Teaching` by default.
    settings : sequence of MethodSettings
        Evaluated on every teaching (the same demonstrations and leaves).
    n_leaves : int
        Leaves of each teaching's experiment.
    trial_seed : int, optional
        Seed of the leaves; each teaching's own seed by default.
    client : distributed.Client, optional
        Run the teachings on its workers (see :func:`tea_cosim.experiment.make_client`); serial when None.
    progress : bool
        Show a tqdm bar of the teachings done.
    grid_points : int
        See :func:`gather_evidence`.

    Returns
    -------
    ClaimsRun
        The same seeds give the same evidence, serial or distributed.
    """
    import time

    seeds = [int(s) for s in seeds]
    if not seeds or len(set(seeds)) != len(seeds) or min(seeds) < 0:
        raise InputError(f"Parameter `seeds`: expected distinct whole numbers >= 0, got {seeds!r}")
    settings = list(settings)
    if not settings or not all(isinstance(s, MethodSettings) for s in settings):
        raise InputError("Parameter `settings`: expected a non-empty sequence of MethodSettings")
    teach = Teaching() if teach is None else teach
    if not callable(teach):
        raise InputError(f"Parameter `teach`: expected a callable teach(seed) -> DemonstrationSet, got {teach!r}")
    start = time.perf_counter()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(seeds), unit="teaching", desc="teachings")
    results = {}
    try:
        if client is None:
            for s in seeds:
                results[s] = _teaching_task(s, teach, settings, n_leaves, trial_seed, grid_points)
                if bar:
                    bar.update(1)
            n_workers = 0
        else:
            from distributed import as_completed

            n_workers = len(client.scheduler_info().get("workers", {}))
            futures = {client.submit(_teaching_task, s, teach, settings, n_leaves, trial_seed, grid_points,
                                     pure=False): s for s in seeds}
            try:
                for fut in as_completed(futures):
                    results[futures[fut]] = fut.result()
                    if bar:
                        bar.update(1)
            finally:
                for fut in futures:
                    if not fut.done():
                        fut.cancel()
    finally:
        if bar:
            bar.close()
    evidence = [ev for s in seeds for ev in results[s]]  # seed order, whatever finished first
    return ClaimsRun(evidence=evidence, settings=settings, seeds=seeds, seconds=time.perf_counter() - start,
                     n_workers=n_workers, meta={"teach": repr(teach), "n_leaves": n_leaves, "trial_seed": trial_seed})


def several_readings(evidence, values=(1, 2, 3, 5, 10), options=None):
    """What the reading of "several" (Fig. 8) changes: the two "several" claims at each reading.

    Parameters
    ----------
    evidence : sequence of dict
        Records of :func:`gather_evidence`.
    values : sequence of int
        Readings "at least v of ``several_of``".
    options : ClaimOptions, optional
        The other options.

    Returns
    -------
    pandas.DataFrame
        ``several``, ``setting``, ``claim``, ``holds_fraction``, ``holds``, ``n``, ``verdict``.
    """
    import pandas as pd
    from dataclasses import replace

    base = ClaimOptions() if options is None else options
    frames = []
    for v in values:
        s = across_teachings(verdict_table(evidence, replace(base, several=int(v))))
        s = s[s["claim"].isin(["fig8_yz_several_partial", "fig8_z_several_failures"])]
        frames.append(s.assign(several=int(v))[["several", "setting", "claim", "holds_fraction", "holds", "n",
                                                 "verdict"]])
    return pd.concat(frames, ignore_index=True)


def settings_flips(summary, reference):
    """Which settings flip which verdicts: each claim's verdict per setting beside the reference setting's.

    Parameters
    ----------
    summary : pandas.DataFrame
        From :func:`across_teachings` over several settings.
    reference : str
        The label of the setting the others are compared with.

    Returns
    -------
    pandas.DataFrame
        Index ``claim``; one column per setting holding ``"<verdict> (x/n)"``, and ``flipped_by``: the settings
        whose verdict differs from the reference's.
    """
    if reference not in set(summary["setting"]):
        raise InputError(f"Parameter `reference`: {reference!r} is not a setting of the summary")
    cell = summary.assign(text=summary["verdict"] + " (" + summary["holds"].astype(str) + "/" +
                          summary["n"].astype(str) + ")")
    wide = cell.pivot(index="claim", columns="setting", values="text")
    verdict = summary.pivot(index="claim", columns="setting", values="verdict")
    order = [c.id for c in CLAIMS if c.id in wide.index]
    wide, verdict = wide.loc[order], verdict.loc[order]
    cols = [reference] + [c for c in dict.fromkeys(summary["setting"]) if c != reference]
    wide = wide[cols]
    wide["flipped_by"] = [", ".join(c for c in cols[1:] if verdict.loc[k, c] != verdict.loc[k, reference])
                          for k in wide.index]
    return wide
