"""What the paper reports about its inputs, as targets a simulated world must meet, and the fit that meets them.

The paper's demonstrations and leaves are not public, so the study simulates them (:mod:`tea_cosim.world`).
A reproduction is only as good as that world's agreement with what the paper *does* say about them: how the
taught motions depend on the stiffness (their time, their displacement), the motion-time law of eq. (10), the
measurement of section III-A, and the failure mechanisms of section V. Each such statement is a
:class:`Target` in :data:`TARGETS`, with where it stands, the quantity measured and its tolerance;
:func:`check_world` measures them all on demonstrations taught through the co-simulation and on the plant, and
:func:`calibrate` fits the world's named free parameters (:data:`FREE_PARAMETERS`) to them with
:func:`scipy.optimize.minimize`, seeded, over several teach seeds.

One teaching's binomial-power exponent is a loose estimate: :func:`exponent_identifiability` measures how often
teachings that follow eq. (10) *exactly*, at a teaching's own scatter, would put it in T3-exponent's band, and
:func:`law_over_seeds` fits the law over the pooled demonstrations of many teachings (the world's own T(k)), which
the objective also holds to the paper's law (:data:`POOLED_TERMS`).

What is **never** a target: any plucking outcome of the strategies (Fig. 8, its counts or ranking), Table II, or
anything computed from the probabilistic or mean combination's generated motions other than R1's timing. Those
are what the study tests. This module does not import the experiment, the claims or the sweep, and the tests
patch them to raise while a calibration runs.

Targets
-------
======  ==================================================================================================
T1      each taught group's mean T within 15 % of eq. (10) at the group's mean measured k
T2      the stiff/soft ratio of mean T within 15 % of eq. (10)'s ratio at (k1, k2)
T3      the taught set spans the population's k range without a gap (intermediate demonstrations included);
        eq. (10) fits all taught demonstrations within 15 % of the best family's MSE; the binomial power fit
        has 0.15 <= b <= 0.40
D1      the stiff group's final theta_X and sqrt(Y^2 + Z^2) each >= 1.2 x the soft group's (Welch p < 0.05),
        Spearman with k >= 0.5; final Z does not shrink with k
R1      the generated motion at k1 and k2 reaches 90 % of its final theta_X within 15 % of the step the taught
        group does
M1      the 1 cm, 1 s measurement as written: <= 1 % of leaves break, tear or slip; a force cap engages in
        <= 5 %; median |error| <= 5 %
P1      the plant's mechanisms on designed motions: taught pull-and-turn breaks the petiole; 1.5 x the taught
        Y tears the blade; a diagonal pull without rotation tears at the grip; a vertical pull slips out or
        ends without a break; half the taught displacement leaves the leaf on (each in a majority of leaves)
======  ==================================================================================================
"""

import datetime as _dt
import math
import warnings
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy import optimize, stats

from ._validation import as_generator
from .errors import InputError, TeaCosimError
from .outcome import Outcome
from .timing import FAMILIES, PAPER_LAW, ExtrapolationWarning, fit_timing, mean_squared_error
from .world import GROUPS, World, get_world, teach

__all__ = [
    "Target",
    "TARGETS",
    "FreeParameter",
    "FREE_PARAMETERS",
    "WorldEvidence",
    "gather_evidence",
    "check_world",
    "check_world_seeds",
    "objective_terms",
    "POOLED_TERMS",
    "exponent_identifiability",
    "EXPONENT_BAND",
    "law_over_seeds",
    "calibrate",
    "CalibrationResult",
    "designed_motions",
    "conflict_scan",
    "GIVES_WAY",
    "LARGE_ANGLE_CONFLICTS",
    "TARGET_BY_ID",
    "CALIBRATION_VERSION",
]

#: Version of the targets and the objective; stored with every calibrated world.
CALIBRATION_VERSION = 2


# ------------------------------------------------------------------------------------------------ evidence
@dataclass
class WorldEvidence:
    """Everything the targets are measured on, for one world and one teach seed.

    Attributes
    ----------
    world : World
    seed : int
    demos : tea_cosim.teacher.DemonstrationSet
        Taught through the co-simulation (``heldout`` is the intermediate group).
    population_k : numpy.ndarray, shape (n,)
        Branch stiffness of a large draw from the population (N/m), for T3's span.
    model : tea_cosim.motion.PluckingModel or None
        Learned from ``demos`` (for R1 only).
    measurements : pandas.DataFrame or None
        One row per population leaf measured with the world's procedure (M1): ``true_k``, ``measured_k``,
        ``failed`` (reason or ""), ``force_limited``.
    mechanisms : pandas.DataFrame or None
        One row per (leaf, designed motion) (P1): ``leaf``, ``motion``, ``outcome``, ``event``.
    """

    world: World
    seed: int
    demos: object
    population_k: np.ndarray
    model: object = None
    measurements: pd.DataFrame = None
    mechanisms: pd.DataFrame = None

    def group(self, name):
        """The demonstrations of one group.

        Parameters
        ----------
        name : {"low", "high", "mid", "all"}

        Returns
        -------
        list of tea_cosim.demos.Demonstration
        """
        d = self.demos
        return {"low": d.low, "high": d.high, "mid": d.heldout, "all": d.low + d.high + d.heldout}[name]


def _finals(demos):
    """(y, z, theta_x) final displacement of each demonstration, shape (n, 3)."""
    return np.array([d.positions[-1] - d.positions[0] for d in demos])


def _step_at_fraction(theta, fraction=0.9):
    """First step at which |theta| reaches ``fraction`` of its final |value|."""
    theta = np.abs(np.asarray(theta, dtype=float) - theta[0])
    final = theta[-1]
    if final <= 0:
        return float("nan")
    return float(np.argmax(theta >= fraction * final))


def designed_motions(time, positions):
    """The designed variants of a taught motion that show the plant's mechanisms (P1).

    Parameters
    ----------
    time : numpy.ndarray, shape (n,)
        Times of the taught motion (s).
    positions : numpy.ndarray, shape (n, 3)
        The taught (y, z, theta_x) motion.

    Returns
    -------
    dict of str to numpy.ndarray, each shape (n, 3)
        ``taught`` (as is), ``wide_y`` (1.5 x Y), ``diagonal`` (Y and Z, no rotation), ``vertical`` (Z only),
        ``half`` (the taught path stopped where the rotation reaches half its final value, then held: half the
        displacement along the same path; scaling every DoF by 0.5 instead would leave the no-shear arc, whose
        Y and Z are not linear in theta).
    """
    p = np.asarray(positions, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] != np.asarray(time).shape[0]:
        raise InputError(f"Parameter `positions`: expected shape ({np.asarray(time).shape[0]}, 3), got {p.shape}")
    theta = np.abs(p[:, 2] - p[0, 2])
    stop = int(np.argmax(theta >= 0.5 * theta[-1])) if theta[-1] > 0 else 0
    half = p.copy()
    half[stop:] = p[stop]
    return {
        "taught": p.copy(),
        "wide_y": p * [1.5, 1.0, 1.0],
        "diagonal": p * [1.0, 1.0, 0.0],
        "vertical": p * [0.0, 1.0, 0.0],
        "half": half,
    }


def _measure_population(world, cosim, n, rng):
    from .stiffness import StiffnessMeasurementError, leaf_stiffness, measure_stiffness

    rows = []
    for leaf in world.population.draw(n, rng):
        true_k = leaf_stiffness(cosim.plant, leaf.parameters)
        try:
            m = measure_stiffness(cosim, leaf=leaf.parameters, procedure=world.procedure, random_state=rng)
            rows.append({"true_k": true_k, "measured_k": m.stiffness, "failed": "",
                         "force_limited": bool(m.force_limited)})
        except StiffnessMeasurementError as exc:
            rows.append({"true_k": true_k, "measured_k": np.nan, "failed": exc.reason, "force_limited": False})
    return pd.DataFrame(rows)


def _run_mechanisms(world, cosim, n, rng):
    from .cosim import StopCondition, TrajectoryReference
    from .teacher import SimulatedTeacher

    teacher = SimulatedTeacher(model=world.teacher, population=world.population,
                               measure=lambda c, leaf, r: leaf["branchStiffness"], random_state=rng)
    rows = []
    flags = ("detached", "torn", "pulledOut")
    for i, leaf in enumerate(world.population.draw(n, rng)):
        params = leaf.parameters
        person = teacher.people[i % len(teacher.people)]
        t, pos = teacher.intended_motion(params, person, rng)
        seed = int(rng.integers(2**31))
        # the taught motion ends a reaction time after the first flag, as a teacher stops
        rec = cosim.run(TrajectoryReference(t, pos), leaf=params, random_state=seed,
                        stop=StopCondition(on_flags=flags, after_event=world.teacher.reaction_time, hold=0.0))
        t_end = float(rec.data["time"][-1])
        keep = t <= t_end + 1e-9
        for name, motion in designed_motions(t[keep], pos[keep]).items():
            r = rec if name == "taught" else cosim.run(
                TrajectoryReference(t[keep], motion), leaf=params, random_state=seed,
                stop=StopCondition(on_flags=flags, after_event=0.0, hold=0.5))
            event = next((f for f in flags if r.data[f].any()), "")
            rows.append({"leaf": i, "k": params["branchStiffness"], "motion": name,
                         "outcome": Outcome(r.outcome).label, "event": event})
    return pd.DataFrame(rows)


def gather_evidence(world=None, seed=0, cosim=None, n_measure=100, n_mechanisms=40, learn=True, population_draw=4000,
                    measure=None, max_attempts_per_demo=10):
    """Teach the world's groups and run its measurement and mechanism checks, for one seed.

    Parameters
    ----------
    world : str or World, optional
        See :func:`tea_cosim.world.get_world`.
    seed : int
        Teach seed (the leaves, the teachers, the sensors); the checks draw from ``seed`` too.
    cosim : tea_cosim.cosim.CoSimulation, optional
    n_measure : int
        Population leaves measured for M1 (0 skips M1).
    n_mechanisms : int
        Population leaves the designed motions run on for P1 (0 skips P1).
    learn : bool
        Learn the primitives from the taught groups, for R1.
    population_draw : int
        Leaves drawn (not simulated) for the population's stiffness range (T3).
    measure : callable, optional
        Stand-in for the robot's measurement while teaching (see :func:`tea_cosim.world.teach`).
    max_attempts_per_demo : int
        See :func:`tea_cosim.world.teach`.

    Returns
    -------
    WorldEvidence
    """
    from .cosim import CoSimulation

    w = get_world(world)
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0:
        raise InputError(f"Parameter `seed`: expected a whole number >= 0, got {seed!r}")
    for name, v in (("n_measure", n_measure), ("n_mechanisms", n_mechanisms), ("population_draw", population_draw)):
        if not isinstance(v, (int, np.integer)) or v < 0:
            raise InputError(f"Parameter `{name}`: expected a whole number >= 0, got {v!r}")
    cosim = CoSimulation() if cosim is None else cosim
    ss = np.random.SeedSequence([int(seed), 9])
    s_teach, s_pop, s_meas, s_mech = ss.spawn(4)
    demos = teach(w, seed=np.random.default_rng(s_teach), cosim=cosim, measure=measure,
                  max_attempts_per_demo=max_attempts_per_demo)
    population_k = np.array([leaf.stiffness for leaf in w.population.draw(max(population_draw, 1),
                                                                          np.random.default_rng(s_pop))])
    ev = WorldEvidence(world=w, seed=int(seed), demos=demos, population_k=population_k)
    if learn:
        from .motion import PluckingModel

        ev.model = PluckingModel.learn(demos.low, demos.high, n_bootstrap=0, contextual=False, random_state=0)
    if n_measure:
        ev.measurements = _measure_population(w, cosim, n_measure, np.random.default_rng(s_meas))
    if n_mechanisms:
        ev.mechanisms = _run_mechanisms(w, cosim, n_mechanisms, np.random.default_rng(s_mech))
    return ev


# ------------------------------------------------------------------------------------------------- targets
@dataclass(frozen=True)
class Target:
    """One statement of the paper about its inputs, and how our world is held to it.

    Parameters
    ----------
    id : str
        Short identifier (``"T1-low"``...).
    statement : str
        What the paper says, in brief.
    source : str
        Where it stands (section, equation, figure).
    quantity : str
        What is measured on our world.
    target : str
        The value aimed at and its tolerance, in words.
    measure : callable
        ``measure(evidence) -> dict`` with ``value`` (float), ``holds`` (bool), ``detail`` (str) and, for the
        objective, ``shortfall`` (>= 0, 0 when met with margin); ``None`` values when the evidence lacks what
        it needs.
    calibrated : bool
        Whether the calibration's objective uses it.
    gives_way : str
        Empty, or why this statement cannot hold together with the others in a physically sensible world (it
        is then measured and shown, but neither fitted nor counted as a failure by ``tea-cosim check-world``).
    """

    id: str
    statement: str
    source: str
    quantity: str
    target: str
    measure: object = field(repr=False)
    calibrated: bool = True
    gives_way: str = ""


def _band(value, centre, tol):
    """Shortfall of a value meant to lie within ``centre * (1 +- tol)``, aiming at the middle half."""
    dev = abs(value / centre - 1.0)
    return max(0.0, dev - 0.5 * tol) / tol


def _at_least(value, bound, scale):
    """Shortfall of a value meant to be >= ``bound`` (with a margin of a tenth of ``scale``)."""
    return max(0.0, bound + 0.1 * scale - value) / scale


def _law(k):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExtrapolationWarning)
        return float(PAPER_LAW.predict(float(k)))


def _mean_T_k(demos):
    return float(np.mean([d.motion_time for d in demos])), float(np.mean([d.stiffness for d in demos]))


def _t1(group):
    def measure(ev):
        T, k = _mean_T_k(ev.group(group))
        law = _law(k)
        ratio = T / law
        return {"value": ratio, "holds": abs(ratio - 1) <= 0.15, "shortfall": _band(T, law, 0.15),
                "detail": f"mean T {T:.1f} steps at mean k {k:.0f} N/m; eq. (10) gives {law:.1f}"}
    return measure


def _t2(ev):
    T1, k1 = _mean_T_k(ev.group("low"))
    T2, k2 = _mean_T_k(ev.group("high"))
    ours, law = T2 / T1, _law(k2) / _law(k1)
    return {"value": ours / law, "holds": abs(ours / law - 1) <= 0.15, "shortfall": _band(ours, law, 0.15),
            "detail": f"T2/T1 = {ours:.2f} taught vs {law:.2f} from eq. (10) at k1 = {k1:.0f}, k2 = {k2:.0f} N/m"}


#: The largest gap in ln k between neighbouring taught demonstrations that T3 accepts, and the share of the
#: population's range (2.5 % to 97.5 % quantiles, in ln k) the taught set must cover.
MAX_LN_GAP = 0.5
MIN_MID = 5


def _t3_span(ev):
    k = np.sort([d.stiffness for d in ev.group("all")])
    lo, hi = np.quantile(ev.population_k, [0.025, 0.975])
    gaps = np.diff(np.log(k))
    biggest = float(gaps.max()) if gaps.size else float("inf")
    covers = k[0] <= lo * 1.15 and k[-1] >= hi / 1.15
    n_mid = len(ev.group("mid"))
    holds = bool(covers and biggest <= MAX_LN_GAP and n_mid >= MIN_MID)
    shortfall = (max(0.0, biggest - 0.8 * MAX_LN_GAP) / MAX_LN_GAP + max(0.0, math.log(k[0] / (lo * 1.15)))
                 + max(0.0, math.log(hi / 1.15 / k[-1])) + (0.0 if n_mid >= MIN_MID else 1.0))
    return {"value": biggest, "holds": holds, "shortfall": shortfall,
            "detail": f"taught k {k[0]:.0f}-{k[-1]:.0f} N/m vs population 95 % range {lo:.0f}-{hi:.0f}; largest "
                      f"gap {biggest:.2f} in ln k (<= {MAX_LN_GAP}); {n_mid} intermediate (>= {MIN_MID})"}


def _fit_families(k, T):
    fitted = {}
    for family in FAMILIES:
        try:
            fitted[family] = fit_timing(k, T, family, n_bootstrap=0)
        except TeaCosimError:
            continue
    return fitted


def _fits(ev):
    cache = getattr(ev, "_fits", None)
    if cache is None:
        demos = ev.group("all")
        k = np.array([d.stiffness for d in demos])
        T = np.array([d.motion_time for d in demos], dtype=float)
        cache = (k, T, _fit_families(k, T))
        ev._fits = cache
    return cache


def _law_ratio(k, T, fitted):
    best = min(m.mse for m in fitted.values())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExtrapolationWarning)
        law = mean_squared_error(PAPER_LAW, k, T)
    ratio = law / best
    winner = min(fitted, key=lambda f: fitted[f].mse)
    # in log ratio, so that a law far off does not drown every other target in the objective
    return {"value": ratio, "holds": ratio <= 1.15, "shortfall": max(0.0, math.log(ratio / 1.07)) / math.log(1.15),
            "detail": f"MSE of eq. (10) {law:.1f} vs best ({winner}) {best:.1f} steps^2 over {k.size} demonstrations"}


#: T3-exponent's tolerance on the binomial power fit's exponent b.
EXPONENT_BAND = (0.15, 0.40)
#: Where the fit aims, 0.02 inside the band (written out: the stored fit's objective used these numbers).
_EXPONENT_AIM = (0.17, 0.38)


def _exponent(fitted):
    if "binomial_power" not in fitted:
        return {"value": float("nan"), "holds": False, "shortfall": 1.0, "detail": "binomial power did not converge"}
    b = float(fitted["binomial_power"].coefficients["b"])
    short = max(0.0, _EXPONENT_AIM[0] - b) / 0.1 + max(0.0, b - _EXPONENT_AIM[1]) / 0.1
    return {"value": b, "holds": EXPONENT_BAND[0] <= b <= EXPONENT_BAND[1], "shortfall": short,
            "detail": f"binomial power fit {fitted['binomial_power'].formula}"}


def _pooled(samples):
    """The (k, T) samples of several teachings as one, with the five families fitted to them."""
    k = np.concatenate([kT[0] for kT in samples])
    T = np.concatenate([kT[1] for kT in samples])
    return k, T, _fit_families(k, T)


def _t3_law(ev):
    k, T, fitted = _fits(ev)
    return _law_ratio(k, T, fitted)


def _t3_exponent(ev):
    return _exponent(_fits(ev)[2])


def exponent_identifiability(k, T, n_synthetic=200, band=EXPONENT_BAND, random_state=0):
    """How often one teaching like this one would give a binomial-power exponent in ``band`` if eq. (10) held exactly.

    Synthetic teachings keep the taught stiffnesses and follow eq. (10) exactly, with this teaching's own
    scatter: each demonstration keeps its relative residual about the best-fitting family with a random sign
    (``T*_i = law(k_i) (1 + v_i r_i)``, ``v_i = +-1``: a wild bootstrap, so scatter that grows with k stays
    where it is). The share whose fitted ``b`` lies in ``band`` is the most T3-exponent can pass
    at this scatter, whatever the world's T(k) is: it says whether one teaching can pin the exponent down.

    Parameters
    ----------
    k : array_like, shape (n,)
        Measured stiffness of each taught demonstration (N/m), > 0.
    T : array_like, shape (n,)
        Its motion time (steps).
    n_synthetic : int
        Synthetic teachings.
    band : (float, float)
        The exponent's tolerance (T3-exponent's by default).
    random_state : int or numpy.random.Generator
        Source of the resampling.

    Returns
    -------
    dict
        ``share_in_band`` (of the synthetic fits that converged), ``b_quantiles`` (10, 50, 90 %),
        ``relative_scatter`` (standard deviation of the relative residuals), ``n_converged`` and ``b`` (the
        synthetic exponents, an array of shape (n_converged,)).

    Examples
    --------
    >>> import numpy as np
    >>> k = np.geomspace(20, 500, 30)
    >>> out = exponent_identifiability(k, 14.3 * k**0.275 - 18.6, n_synthetic=20)
    >>> out["share_in_band"]  # no scatter: every synthetic teaching recovers b = 0.275
    1.0
    """
    k = np.asarray(k, dtype=float)
    T = np.asarray(T, dtype=float)
    if k.ndim != 1 or k.shape != T.shape or k.size < 4:
        raise InputError(f"Parameter `k`: expected two 1-D arrays of the same length >= 4, got shapes {k.shape}, "
                         f"{T.shape}")
    if not (np.all(np.isfinite(k)) and np.all(np.isfinite(T)) and np.all(k > 0)):
        raise InputError("Parameter `k`: stiffness must be finite and > 0 and T finite")
    if not isinstance(n_synthetic, (int, np.integer)) or n_synthetic < 1:
        raise InputError(f"Parameter `n_synthetic`: expected a whole number >= 1, got {n_synthetic!r}")
    return _identifiability(k, T, _fit_families(k, T), int(n_synthetic), band,
                            as_generator(random_state, allow_none=False))


def _identifiability(k, T, fitted, n_synthetic, band, rng):
    """:func:`exponent_identifiability` on validated data whose families are already fitted."""
    if not fitted:
        raise InputError("Parameter `T`: no timing family could be fitted to these data")
    best = min(fitted.values(), key=lambda m: m.mse)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExtrapolationWarning)
        relative = T / best.predict(k) - 1.0
        law = PAPER_LAW.predict(k)
    bs = []
    for _ in range(n_synthetic):
        synthetic = law * (1.0 + relative * rng.choice([-1.0, 1.0], size=k.size))
        try:
            bs.append(float(fit_timing(k, synthetic, "binomial_power", n_bootstrap=0).coefficients["b"]))
        except TeaCosimError:
            continue
    bs = np.array(bs)
    share = float(np.mean((bs >= band[0]) & (bs <= band[1]))) if bs.size else float("nan")
    return {"share_in_band": share, "b_quantiles": tuple(float(q) for q in np.quantile(bs, [0.1, 0.5, 0.9]))
            if bs.size else (float("nan"),) * 3, "relative_scatter": float(np.std(relative)),
            "n_converged": int(bs.size), "b": bs}


def _welch_ratio(high, low):
    ratio = float(np.mean(high) / np.mean(low))
    p = float(stats.ttest_ind(high, low, equal_var=False, alternative="greater").pvalue)
    return ratio, p


def _d1(column):
    def measure(ev):
        finals = {g: _finals(ev.group(g)) for g in ("low", "high", "all")}

        def q(f):
            return np.abs(f[:, 2]) if column == "theta" else np.hypot(f[:, 0], f[:, 1])

        ratio, p = _welch_ratio(q(finals["high"]), q(finals["low"]))
        k_all = [d.stiffness for d in ev.group("all")]
        rho = float(stats.spearmanr(k_all, q(finals["all"])).statistic)
        holds = ratio >= 1.2 and p < 0.05 and rho >= 0.5
        short = _at_least(ratio, 1.2, 0.2) + _at_least(rho, 0.5, 0.3) + (0.0 if p < 0.01 else 0.5)
        return {"value": ratio, "holds": bool(holds), "shortfall": short,
                "detail": f"high/low {ratio:.2f} (Welch p = {p:.2g}), Spearman with k {rho:.2f}"}
    return measure


def _d1_z(ev):
    zl, zh = _finals(ev.group("low"))[:, 1], _finals(ev.group("high"))[:, 1]
    z_all = _finals(ev.group("all"))[:, 1]
    rho = float(stats.spearmanr([d.stiffness for d in ev.group("all")], z_all).statistic)
    ratio = float(zh.mean() / zl.mean())
    holds = zh.mean() >= zl.mean() and rho >= 0
    return {"value": ratio, "holds": bool(holds), "shortfall": _at_least(ratio, 1.0, 0.3) + _at_least(rho, 0.0, 0.3),
            "detail": f"mean final Z {zl.mean() * 100:.2f} cm soft vs {zh.mean() * 100:.2f} cm stiff; Spearman {rho:.2f}"}


def _r1(group):
    def measure(ev):
        if ev.model is None:
            return {"value": None, "holds": None, "shortfall": 0.0, "detail": "not learned"}
        from .motion import get_strategy

        model = ev.model
        k = model.k1 if group == "low" else model.k2
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ExtrapolationWarning)
            motion = get_strategy("probabilistic")(model, k)
        generated = _step_at_fraction(motion.positions[:, 2])
        taught = float(np.nanmean([_step_at_fraction(d.positions[:, 2]) for d in ev.group(group)]))
        ratio = generated / taught
        return {"value": ratio, "holds": abs(ratio - 1) <= 0.15, "shortfall": _band(generated, taught, 0.15),
                "detail": f"90 % of final theta_X at step {generated:.0f} generated ({model.rendering}) vs "
                          f"{taught:.1f} taught, at k = {k:.0f} N/m"}
    return measure


def _m1(part):
    def measure(ev):
        m = ev.measurements
        if m is None or m.empty:
            return {"value": None, "holds": None, "shortfall": 0.0, "detail": "not measured"}
        if part == "safe":
            bad = m["failed"].isin(["detached", "torn", "pulledOut", "slip"])
            frac = float(bad.mean())
            return {"value": frac, "holds": frac <= 0.01, "shortfall": max(0.0, frac - 0.0) / 0.01,
                    "detail": f"{int(bad.sum())} of {len(m)} leaves broke, tore or slipped "
                              f"({ {k: int(v) for k, v in m.loc[bad, 'failed'].value_counts().items()} })"}
        if part == "cap":
            frac = float(m["force_limited"].mean())
            cap = ev.world.procedure.max_force
            return {"value": frac, "holds": frac <= 0.05, "shortfall": max(0.0, frac - 0.025) / 0.05,
                    "detail": f"force cap {'none' if cap is None else f'{cap:g} N'}; engaged in {frac:.0%}"}
        ok = m["failed"] == ""
        err = np.abs(m.loc[ok, "measured_k"] / m.loc[ok, "true_k"] - 1)
        med = float(np.median(err)) if ok.any() else float("inf")
        return {"value": med, "holds": med <= 0.05, "shortfall": max(0.0, med - 0.03) / 0.05,
                "detail": f"median |error| {med:.1%} over {int(ok.sum())} measured leaves"}
    return measure


#: P1: which outcomes each designed motion should end in, for a majority of the leaves.
MECHANISMS = {
    "taught": (("success",), "pulling and turning as taught breaks the petiole"),
    "wide_y": (("partial",), "1.5 x the taught Y slips at the fingers and tears the blade"),
    "diagonal": (("partial",), "a diagonal pull without rotation tears at the grip"),
    "vertical": (("failure",), "a pure vertical pull slips out or ends without a break"),
    "half": (("failure",), "half the taught displacement leaves the leaf on"),
}


#: The share of leaves the calibration aims at for each mechanism (P1 holds above one half).
P1_AIM = 0.6


def _p1(name):
    def measure(ev):
        m = ev.mechanisms
        if m is None or m.empty:
            return {"value": None, "holds": None, "shortfall": 0.0, "detail": "not run"}
        rows = m[m["motion"] == name]
        wanted, _ = MECHANISMS[name]
        frac = float(rows["outcome"].isin(wanted).mean())
        if name == "half":
            # "leaves the leaf on": nothing broke, tore or slipped out
            frac = float((rows["event"] == "").mean())
        counts = {k: int(v) for k, v in rows["outcome"].value_counts().items()}
        events = {k: int(v) for k, v in rows["event"].replace("", "none").value_counts().items()}
        # the fit aims at a clear majority (0.6): the check runs on 40 leaves, whose share scatters by ~0.08
        return {"value": frac, "holds": frac > 0.5, "shortfall": max(0.0, P1_AIM - frac) / 0.25,
                "detail": f"{frac:.0%} of {len(rows)} leaves; outcomes {counts}; first events {events}"}
    return measure


#: Statements that give way in the study's world, and why; none in the calibrated world on its plant.
GIVES_WAY = {}

#: What gives way on the large-angle petiole (``LeafOnBranchLargeAngle``), and why; notebook 05 shows the numbers
#: with :func:`conflict_scan` on that plant.
LARGE_ANGLE_CONFLICTS = {
    "D1-z": "A petiole turned through theta folds, and its tip comes nearer the node by L (1 - sin theta / theta): "
            "about 1 cm for a soft branch's leaf turned 1.6 rad, 1.5-2 cm for a stiff branch's longer petiole turned "
            "2 rad. A stiff branch does not follow, so a hand that does not come down with the tip stretches the "
            "petiole by that much, pulling k times it (3-6 N at 300 N/m); pulled along its chord, the folded "
            "petiole then loads the blade sideways by about T tan(theta / 2), which tears it. Teachers whose "
            "demonstrations do not tear must come down more on stiffer branches, so the final Z shrinks with k "
            "while theta and the total translation grow. Raising the teachers' height (less compensation) "
            "raises Z but makes the stiff group's demonstrations tear (conflict_scan).",
}

_LAW = "T = 14.3 k^0.275 - 18.6"
#: Every target, in the order the table shows them.
TARGETS = (
    Target("T1-low", "soft branches' taught motions follow eq. (10)", "III-B-2, eq. (10), Fig. 5",
           "mean T of the soft group / eq. (10) at its mean measured k", "1 +- 0.15", _t1("low")),
    Target("T1-high", "stiff branches' taught motions follow eq. (10)", "III-B-2, eq. (10), Fig. 5",
           "mean T of the stiff group / eq. (10) at its mean measured k", "1 +- 0.15", _t1("high")),
    Target("T2", "stiff branches take longer, as eq. (10) says", "I; III-B-2, eq. (10)",
           "(T2/T1 taught) / (T2/T1 of eq. (10) at k1, k2)", "1 +- 0.15", _t2),
    Target("T3-span", "the taught data cover the branches, intermediate ones included", "III-B-2, IV, Fig. 5",
           "largest gap in ln k between taught demonstrations; coverage of the population's 95 % range",
           f"gap <= {MAX_LN_GAP}, >= {MIN_MID} intermediate", _t3_span),
    Target("T3-law", f"{_LAW} is the least-MSE law of the five families", "III-B-2, eq. (10)",
           "MSE of eq. (10) / MSE of the best family, over all taught demonstrations", "<= 1.15", _t3_law),
    Target("T3-exponent", "the binomial power law is convex-rising with b = 0.275", "III-B-2, eq. (10)",
           "b of the binomial power fit over all taught demonstrations",
           f"{EXPONENT_BAND[0]:.2f} <= b <= {EXPONENT_BAND[1]:.2f}", _t3_exponent),
    Target("D1-theta", "stiffer branches need more rotation", "I, II-A",
           "mean final theta_X stiff / soft (Welch), Spearman with k", ">= 1.2, p < 0.05, rho >= 0.5", _d1("theta")),
    Target("D1-translation", "stiffer branches need more translation", "I, II-A",
           "mean final sqrt(Y^2 + Z^2) stiff / soft (Welch), Spearman with k", ">= 1.2, p < 0.05, rho >= 0.5",
           _d1("translation")),
    Target("D1-z", "the pull does not shrink on stiffer branches", "I",
           "mean final Z stiff / soft, Spearman with k", ">= 1, rho >= 0", _d1_z),
    Target("R1-k1", "generated motions keep the taught speed (soft)", "III-B-2, Fig. 10",
           "step of 90 % final theta_X, generated at k1 / taught soft group", "1 +- 0.15", _r1("low"),
           calibrated=False),
    Target("R1-k2", "generated motions keep the taught speed (stiff)", "III-B-2, Fig. 10",
           "step of 90 % final theta_X, generated at k2 / taught stiff group", "1 +- 0.15", _r1("high"),
           calibrated=False),
    Target("M1-safe", "the 1 cm lift does not harm the leaf", "III-A",
           "share of population leaves broken, torn or slipped by the measurement", "<= 0.01", _m1("safe")),
    Target("M1-cap", "the lift is the paper's ~1 cm", "III-A",
           "share of measurements in which a force cap engaged", "<= 0.05", _m1("cap")),
    Target("M1-error", "1 s of averaging measures k", "III-A",
           "median |measured / true - 1| over the population", "<= 0.05", _m1("error")),
) + tuple(
    Target(f"P1-{name}", text, "V, Figs. 7, 8 (mechanisms only)",
           f"share of population leaves whose '{name}' motion ends {'/'.join(wanted)}", "> 0.5", _p1(name))
    for name, (wanted, text) in MECHANISMS.items()
)


#: The targets by id.
TARGET_BY_ID = {t.id: t for t in TARGETS}


def _table(evidence, targets=TARGETS):
    rows = []
    for t in targets:
        r = t.measure(evidence)
        rows.append({"id": t.id, "paper": t.statement, "source": t.source, "quantity": t.quantity,
                     "tolerance": t.target, "ours": r["value"], "holds": r["holds"], "detail": r["detail"],
                     "shortfall": r["shortfall"], "calibrated": t.calibrated, "gives_way": bool(t.gives_way)})
    return pd.DataFrame(rows)


def check_world(world=None, seed=0, cosim=None, n_measure=100, n_mechanisms=40, evidence=None):
    """Measure every target on one teaching of a world.

    Parameters
    ----------
    world : str or World, optional
        See :func:`tea_cosim.world.get_world`; the calibrated world by default.
    seed : int
        Teach seed.
    cosim : tea_cosim.cosim.CoSimulation, optional
    n_measure, n_mechanisms : int
        Population leaves for M1 and P1 (see :func:`gather_evidence`).
    evidence : WorldEvidence, optional
        Use this instead of gathering it.

    Returns
    -------
    pandas.DataFrame
        One row per target: ``id``, ``paper``, ``source``, ``quantity``, ``tolerance``, ``ours`` (the measured
        value), ``holds`` (bool, None when not measured), ``detail``, ``shortfall``, ``calibrated``,
        ``gives_way`` (the statement cannot hold together with the others: see :data:`GIVES_WAY`).
    """
    ev = evidence if evidence is not None else gather_evidence(world, seed, cosim, n_measure, n_mechanisms)
    return _table(ev)


def check_world_seeds(world=None, seeds=range(10), cosim=None, n_measure=40, n_mechanisms=20):
    """Every target over several teach seeds, as pass counts.

    Parameters
    ----------
    world : str or World, optional
    seeds : iterable of int
    cosim : tea_cosim.cosim.CoSimulation, optional
    n_measure, n_mechanisms : int
        Per seed (see :func:`gather_evidence`).

    Returns
    -------
    (pandas.DataFrame, pandas.DataFrame)
        Per target: ``id``, ``passes``, ``seeds``, ``min``, ``median``, ``max`` of the measured value; and the
        long table of every seed's rows (with a ``seed`` column).
    """
    from .cosim import CoSimulation

    cosim = CoSimulation() if cosim is None else cosim
    tables = []
    for s in seeds:
        tab = check_world(world, int(s), cosim, n_measure, n_mechanisms)
        tab.insert(0, "seed", int(s))
        tables.append(tab)
    long = pd.concat(tables, ignore_index=True)
    summary = (long.assign(ours=pd.to_numeric(long["ours"], errors="coerce"))
               .groupby("id", sort=False)
               .agg(passes=("holds", lambda h: int(sum(bool(x) for x in h))), seeds=("seed", "nunique"),
                    min=("ours", "min"), median=("ours", "median"), max=("ours", "max"))
               .reset_index())
    return summary, long


def law_over_seeds(world=None, seeds=range(10), cosim=None, n_synthetic=200):
    """The motion-time law over several teachings: each teaching's exponent, and the world's own over them all.

    One teaching's binomial-power exponent scatters from seed to seed (:func:`exponent_identifiability`); the
    fit over the pooled demonstrations of every seed is the world's T(k) itself.

    Parameters
    ----------
    world : str or World, optional
    seeds : iterable of int
        Teach seeds (the same teachings as :func:`check_world` at those seeds).
    cosim : tea_cosim.cosim.CoSimulation, optional
    n_synthetic : int
        Synthetic teachings per seed for :func:`exponent_identifiability`.

    Returns
    -------
    (dict, pandas.DataFrame)
        The pooled fit (``b``, ``formula``, ``law_mse_ratio``: eq. (10)'s MSE over the best family's,
        ``n_demonstrations``), and one row per seed: ``seed``, ``b``, ``holds`` (b in T3-exponent's band),
        ``share_in_band`` (the most that band can pass at the seed's scatter), ``relative_scatter``.
    """
    from .cosim import CoSimulation

    cosim = CoSimulation() if cosim is None else cosim
    if not isinstance(n_synthetic, (int, np.integer)) or n_synthetic < 1:
        raise InputError(f"Parameter `n_synthetic`: expected a whole number >= 1, got {n_synthetic!r}")
    rows, samples = [], []
    for s in seeds:
        ev = gather_evidence(world, int(s), cosim, n_measure=0, n_mechanisms=0, learn=False, population_draw=1)
        k, T, fitted = _fits(ev)
        # the teaching's own fits serve the identifiability too (as exponent_identifiability(k, T) would refit them)
        ident = _identifiability(k, T, fitted, int(n_synthetic), EXPONENT_BAND,
                                 as_generator(int(s), allow_none=False))
        b = _exponent(fitted)
        rows.append({"seed": int(s), "b": b["value"], "holds": b["holds"], "share_in_band": ident["share_in_band"],
                     "relative_scatter": ident["relative_scatter"]})
        samples.append((k, T))
    k, T, fitted = _pooled(samples)
    b = _exponent(fitted)
    pooled = {"b": b["value"], "formula": b["detail"], "law_mse_ratio": _law_ratio(k, T, fitted)["value"],
              "n_demonstrations": int(k.size)}
    return pooled, pd.DataFrame(rows)


def conflict_scan(world=None, parameter="teacher__foreshortening_compensation", values=(1.0, 0.8, 0.6, 0.4),
                  seed=0, cosim=None, targets=("D1-z", "D1-theta", "T1-high", "T2")):
    """How targets and the teachers' discards move as one parameter is varied: the evidence of a conflict.

    Parameters
    ----------
    world : str or World, optional
    parameter : str
        A parameter name of :meth:`tea_cosim.world.World.with_parameters`.
    values : sequence of float
        Its values.
    seed : int
        Teach seed (the same at every value).
    cosim : tea_cosim.cosim.CoSimulation, optional
    targets : sequence of str
        Target ids to measure at each value.

    Returns
    -------
    pandas.DataFrame
        One row per value: the parameter, ``discarded_share`` (torn or slipped demonstrations over all tried),
        ``final_z_low_cm``, ``final_z_high_cm`` and each target's value and whether it holds (``<id>``,
        ``<id> holds``); a value at which teaching failed altogether has NaN values.
    """
    from .cosim import CoSimulation

    w0 = get_world(world)
    cosim = CoSimulation() if cosim is None else cosim
    rows = []
    for v in values:
        row = {parameter: float(v)}
        try:
            ev = gather_evidence(w0.with_parameters(**{parameter: v}), seed, cosim, n_measure=0, n_mechanisms=0,
                                 learn=False, population_draw=2000, max_attempts_per_demo=60)
        except TeaCosimError:
            row["discarded_share"] = 1.0
            rows.append(row)
            continue
        lost, kept = sum(ev.demos.discarded.values()), len(ev.group("all"))
        row["discarded_share"] = lost / (lost + kept)
        row["final_z_low_cm"] = 100 * float(np.mean(_finals(ev.group("low"))[:, 1]))
        row["final_z_high_cm"] = 100 * float(np.mean(_finals(ev.group("high"))[:, 1]))
        for tid in targets:
            r = TARGET_BY_ID[tid].measure(ev)
            row[tid], row[f"{tid} holds"] = r["value"], r["holds"]
        rows.append(row)
    return pd.DataFrame(rows)


# ------------------------------------------------------------------------------------------------ the fit
@dataclass(frozen=True)
class FreeParameter:
    """A world parameter the calibration may move.

    Parameters
    ----------
    name : str
        Dotted path understood by :meth:`tea_cosim.world.World.with_parameters` (``teacher__rotation_rate``).
    unit : str
    bounds : (float, float)
        Physically sensible range.
    log : bool
        Search in log space (for rates and scales).
    why : str
        Why it is free: what the paper leaves open, and which targets it moves.
    """

    name: str
    unit: str
    bounds: tuple
    log: bool
    why: str


#: The parameters :func:`calibrate` fits, with their units, bounds and why each is free.
FREE_PARAMETERS = (
    FreeParameter("teacher__rotation_rate", "rad/s", (0.15, 1.5), True,
                  "how fast the people turn the hand is not reported; sets the motion time (T1, T2)"),
    FreeParameter("teacher__rotation_rate_exponent", "1", (-0.9, 0.2), False,
                  "how much slower they turn on stiffer branches; sets T's growth with k (T2, T3)"),
    FreeParameter("teacher__lift_rate", "m/s", (0.0001, 0.01), True,
                  "how fast they lift is not reported; sets the final Z and the share of tension in the break (D1)"),
    FreeParameter("teacher__lift_rate_exponent", "1", (-1.2, 0.3), False,
                  "how the lift rate changes with k; sets whether Z grows with k (D1-z)"),
    FreeParameter("teacher__reaction_time", "s", (0.08, 0.4), False,
                  "how long a person goes on after the snap is not reported; it adds to every taught T alike and so "
                  "sets the law's offset against its exponent (T3)"),
    FreeParameter("teacher__foreshortening_compensation", "1", (0.0, 1.0), False,
                  "how closely a person's hand follows the folding petiole's tip down; what is not followed "
                  "stretches the petiole by k x L (1 - sin theta / theta) (D1-z, teaching without tearing)"),
    FreeParameter("population__ranges__petioleBendingStrength__mature", "N m", (1.5e-3, 2.5e-2), True,
                  "a mature petiole's base strength in bending is not measured (1-2.5 mm thick petioles span "
                  "this); sets how far a stiff branch's leaf must be turned (T2, D1-theta)"),
    FreeParameter("population__ranges__petioleFractureTime__young", "s", (0.05, 0.4), False,
                  "how long a young petiole must carry its breaking load before it parts is not measured; it adds "
                  "to the soft branches' motion times more than to the stiff ones' (T1-low, the law's offset)"),
    FreeParameter("population__ranges__petioleLength__mature", "m", (0.02, 0.035), False,
                  "how far from the node the fingers hold a mature leaf is not reported; sets the sideways motion "
                  "of stiff branches (D1-translation)"),
    FreeParameter("teacher__lateral_yield", "N/m", (25.0, 400.0), True,
                  "how stiffly a person's hand holds its sideways path against the felt pull is not reported; a "
                  "softer hand absorbs the misjudged no-shear path (teaching without tearing)"),
    FreeParameter("population__ranges__bladeTearStrength__young", "N", (0.02, 0.4), True,
                  "the load across a young blade that tears it at the fingers is not measured; sets which motions "
                  "tear (P1) and how often a teacher's own demonstration tears"),
    FreeParameter("population__ranges__bladeTearStrength__mature", "N", (0.03, 0.6), True,
                  "the same for a mature blade"),
)


def _vector_to_world(base, x, free):
    values = {}
    for p, v in zip(free, x):
        lo, hi = p.bounds
        values[p.name] = float(math.exp(v)) if p.log else float(v)
        values[p.name] = min(max(values[p.name], lo), hi)
    return base.with_parameters(**values), values


#: Share of taught demonstrations the operator may discard (torn or slipped) before the objective objects.
MAX_DISCARD_SHARE = 0.25


def _fitted_targets():
    """The targets the objective holds the world to: the taught motions' (T, D) and the mechanisms' (P)."""
    return [t for t in TARGETS if t.calibrated and t.id[0] in "TDP"]


def _seed_terms(world, seed, cosim, measure, n_mechanisms):
    """One teach seed's shortfalls, and its taught (k, T) for the pooled terms."""
    from .cosim import CoSimulation

    try:
        # generous attempts: the share discarded is measured (below) rather than ending the evaluation
        ev = gather_evidence(world, int(seed), CoSimulation() if cosim is None else cosim, n_measure=0,
                             n_mechanisms=n_mechanisms, learn=False, population_draw=2000, measure=measure,
                             max_attempts_per_demo=60)
    except TeaCosimError:
        return {"teaching": 10.0}, None
    # an operator discards demonstrations that tore or slipped; a world where most do is not the paper's
    n_kept = len(ev.group("all"))
    lost = sum(ev.demos.discarded.values())
    terms = {"teaching": max(0.0, lost / (lost + n_kept) - MAX_DISCARD_SHARE) / MAX_DISCARD_SHARE}
    for t in _fitted_targets():
        terms[t.id] = float(t.measure(ev)["shortfall"])
    k, T, _ = _fits(ev)
    return terms, (k, T)


def _seed_terms_in_worker(args):
    return _seed_terms(*args)


#: Terms of the objective measured on the taught demonstrations of all seeds together (see :func:`objective_terms`).
POOLED_TERMS = ("T3-law pooled", "T3-exponent pooled")


def objective_terms(world, seeds=(0, 1), cosim=None, measure=None, n_mechanisms=12, workers=1):
    """The calibration's objective at one world: the shortfall of each calibrated target, averaged over seeds.

    The taught demonstrations (T1-T3, D1, and how many of them the operator had to discard) and the designed
    motions on the plant (P1) enter; the measurement (M1) is verified by :func:`check_world` after the fit. No
    strategy, no combination and no experiment is run.

    One teaching's binomial-power exponent is a noisy estimate (33 scattered times hardly pin down three
    coefficients), so the law's shape also enters as it is over the pooled demonstrations of every seed
    (:data:`POOLED_TERMS`): the world's own T(k), of which each teaching is a sample.

    Parameters
    ----------
    world : World
    seeds : sequence of int
        Teach seeds (common random numbers: the same seeds at every evaluation).
    cosim : tea_cosim.cosim.CoSimulation, optional
        Used when ``workers`` is 1; each worker process makes its own.
    measure : callable, optional
        Stand-in for the robot's measurement while teaching (faster fits); see :func:`tea_cosim.world.teach`.
        Must be picklable when ``workers`` > 1.
    n_mechanisms : int
        Population leaves for the designed motions (P1) per seed.
    workers : int
        Processes the seeds are spread over (1: in this process). The terms do not depend on it.

    Returns
    -------
    dict of str to float
        Mean shortfall per target id (0 when met with margin) and the pooled terms; ``"teaching"`` grows with
        the share of discarded demonstrations beyond :data:`MAX_DISCARD_SHARE`, and is 10 when a teaching failed.
    """
    if not isinstance(workers, (int, np.integer)) or workers < 1:
        raise InputError(f"Parameter `workers`: expected a whole number >= 1, got {workers!r}")
    seeds = [int(s) for s in seeds]
    if workers == 1 or len(seeds) == 1:
        results = [_seed_terms(world, s, cosim, measure, n_mechanisms) for s in seeds]
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        # forked workers share the loaded FMU library and make their own co-simulation; results in seed order
        jobs = [(world, s, None, measure, n_mechanisms) for s in seeds]
        with ProcessPoolExecutor(min(int(workers), len(jobs)), mp_context=multiprocessing.get_context("fork")) as ex:
            results = list(ex.map(_seed_terms_in_worker, jobs))
    sums = {t.id: 0.0 for t in _fitted_targets()}
    sums["teaching"] = 0.0
    for terms, _ in results:
        for key, value in terms.items():
            sums[key] += value
    out = {key: value / len(results) for key, value in sums.items()}
    samples = [kT for _, kT in results if kT is not None]
    if samples:
        k, T, fitted = _pooled(samples)
        out["T3-law pooled"] = _law_ratio(k, T, fitted)["shortfall"]
        out["T3-exponent pooled"] = _exponent(fitted)["shortfall"]
    else:
        out.update({name: 1.0 for name in POOLED_TERMS})
    return out


@dataclass
class CalibrationResult:
    """What :func:`calibrate` found.

    Attributes
    ----------
    world : World
        The fitted world (its ``provenance`` holds the record below).
    values : dict of str to float
        The fitted free parameters.
    objective : float
        Final objective (sum of squared shortfalls).
    terms : dict of str to float
        Final shortfall per target.
    history : list of (dict, float)
        Every evaluation: parameters and objective.
    optimizer : dict
        scipy's message, number of evaluations, success flag.
    """

    world: World
    values: dict
    objective: float
    terms: dict
    history: list
    optimizer: dict


def calibrate(base=None, free=FREE_PARAMETERS, seeds=(0, 1), start=None, max_evaluations=60, cosim=None,
              name="calibrated", measure=None, random_state=0, progress=None, workers=1):
    """Fit the free parameters of a world to the targets (Nelder-Mead on the squared shortfalls).

    Parameters
    ----------
    base : str or World, optional
        The world whose other parameters stay as they are; the calibrated world by default (so a rerun starts
        from the stored fit's structure).
    free : sequence of FreeParameter
        What to fit.
    seeds : sequence of int
        Teach seeds evaluated at every step (common random numbers).
    start : dict of str to float, optional
        Starting values by parameter name; the base world's values by default.
    max_evaluations : int
        Budget of objective evaluations.
    cosim : tea_cosim.cosim.CoSimulation, optional
    name : str
        Name of the fitted world.
    measure : callable, optional
        Stand-in for the robot's measurement while teaching (see :func:`objective_terms`).
    random_state : int
        Seeds the initial simplex's perturbation, so a calibration is reproducible from it.
    progress : callable, optional
        Called as ``progress(evaluation, objective, values)`` after each evaluation.
    workers : int
        Processes each evaluation's seeds are spread over (see :func:`objective_terms`); the fit does not
        depend on it.

    Returns
    -------
    CalibrationResult
    """
    from .cosim import CoSimulation

    w0 = get_world(base)
    free = tuple(free)
    if not free:
        raise InputError("Parameter `free`: nothing to fit")
    if not isinstance(max_evaluations, (int, np.integer)) or max_evaluations < 1:
        raise InputError(f"Parameter `max_evaluations`: expected a whole number >= 1, got {max_evaluations!r}")
    seeds = tuple(int(s) for s in seeds)
    if not seeds or any(s < 0 for s in seeds):
        raise InputError(f"Parameter `seeds`: expected whole numbers >= 0, got {seeds!r}")
    cosim = CoSimulation() if cosim is None else cosim
    start = dict(start or {})
    x0, lo, hi = [], [], []
    for p in free:
        v = float(start.get(p.name, w0.get_parameter(p.name)))
        v = min(max(v, p.bounds[0]), p.bounds[1])
        x0.append(math.log(v) if p.log else v)
        lo.append(math.log(p.bounds[0]) if p.log else p.bounds[0])
        hi.append(math.log(p.bounds[1]) if p.log else p.bounds[1])
    x0, lo, hi = np.array(x0), np.array(lo), np.array(hi)
    rng = as_generator(random_state, allow_none=False)
    # a simplex of a tenth of each range, in a seeded random orientation
    step = 0.1 * (hi - lo)
    simplex = [x0] + [np.clip(x0 + step * e * rng.choice([-1.0, 1.0]), lo, hi) for e in np.eye(len(free))]
    history = []

    def f(x):
        world, values = _vector_to_world(w0, x, free)
        terms = objective_terms(world, seeds, cosim, measure, workers=workers)
        value = float(sum(v * v for v in terms.values()))
        history.append((values, value))
        if progress is not None:
            progress(len(history), value, values)
        return value

    res = optimize.minimize(f, x0, method="Nelder-Mead", bounds=list(zip(lo, hi)),
                            options={"maxfev": int(max_evaluations), "initial_simplex": np.array(simplex),
                                     "xatol": 1e-3, "fatol": 1e-4})
    best_values, best = min(history, key=lambda h: h[1])
    world, _ = _vector_to_world(w0, [math.log(best_values[p.name]) if p.log else best_values[p.name] for p in free],
                                free)
    terms = objective_terms(world, seeds, cosim, measure, workers=workers)
    provenance = {
        "calibration_version": CALIBRATION_VERSION,
        "date": _dt.date.today().isoformat(),
        "base": w0.name,
        "seeds": list(seeds),
        "random_state": random_state,
        "max_evaluations": int(max_evaluations),
        "evaluations": len(history),
        "objective": best,
        "residuals": terms,
        "free_parameters": {p.name: {"value": best_values[p.name], "unit": p.unit, "bounds": list(p.bounds),
                                     "why": p.why} for p in free},
        "optimizer": {"method": "Nelder-Mead", "message": str(res.message), "success": bool(res.success)},
        "history": [round(h[1], 6) for h in history],
        # the command that repeats this fit (the same numbers: common random numbers, a seeded simplex)
        "rerun": (f"tea-cosim calibrate --base {w0.name} --free {' '.join(p.name for p in free)} --seeds "
                  f"{' '.join(str(s) for s in seeds)} --evaluations {int(max_evaluations)} --random-state "
                  f"{random_state} --out {name}.json"),
    }
    from dataclasses import replace

    world = replace(world, name=name, provenance=provenance)
    return CalibrationResult(world=world, values=best_values, objective=best, terms=terms, history=history,
                             optimizer=provenance["optimizer"])


if GROUPS != ("low", "high", "mid"):  # pragma: no cover - the targets name these groups
    raise ImportError("tea_cosim.world.GROUPS changed; update the calibration targets")
