"""A plucking motion for a measured stiffness: the learned primitives and the strategies that use them.

:class:`PluckingModel` holds what is learned from the demonstrations (the paper's section III-B): the
low- and high-stiffness ProMPs, learned on trajectories shifted to the origin and padded with their end values
to a common length, the motion-time law ``T(k)`` fitted to all of them, and the group means ``k1, k2`` with
their motion times ``T1 = T(k1), T2 = T(k2)``. Beyond the paper it also learns a contextual ProMP, a joint
Gaussian over ``ln k`` and the weights.

A :class:`Strategy` turns the model and a measured ``k`` into a :class:`Motion`: a 10 Hz time grid with the
reference (y, z, theta_x). The strategies of the paper's experiment are
``probabilistic`` (the mean of the combined distribution, eqs. (11)-(16)), ``non_probabilistic`` (the
activation-weighted means), ``y_z`` (the proposal without its rotation) and ``z`` (the proposal's vertical
motion alone); ``contextual`` conditions the contextual ProMP on k. :func:`register_strategy` adds one.
"""

import warnings
from dataclasses import dataclass

import numpy as np

from ._validation import as_finite_array, as_generator, check_positive
from .demos import SAMPLE_RATE_HZ, Demonstration
from .errors import InputError
from .promp import ContextualProMP, ProMP, combine, mean_combination, pad_to_length, shift_to_origin
from .timing import ExtrapolationWarning, activations_for

__all__ = [
    "Motion",
    "PluckingModel",
    "Strategy",
    "Probabilistic",
    "NonProbabilistic",
    "WithoutRotation",
    "VerticalOnly",
    "Contextual",
    "STRATEGIES",
    "register_strategy",
    "get_strategy",
    "generate",
    "final_displacement_rmse",
    "regularizer_study",
    "RENDERINGS",
]


@dataclass(frozen=True)
class Motion:
    """A reference motion relative to the grasp pose, sampled at 10 Hz.

    Attributes
    ----------
    time : numpy.ndarray, shape (T,)
        Sample times (s), ``0, 0.1, ...``.
    positions : numpy.ndarray, shape (T, 3)
        Reference (y m, z m, theta_x rad).
    stiffness : float
        The measured k it was made for (N/m).
    strategy : str
        Name of the strategy that made it.
    extrapolated : bool
        k lay outside the fitted data or beyond the group means, so T(k) was extrapolated or the
        activations clipped (see :func:`tea_cosim.timing.activations_for`).
    """

    time: np.ndarray
    positions: np.ndarray
    stiffness: float
    strategy: str
    extrapolated: bool = False

    @property
    def motion_time(self):
        """Number of 10 Hz steps T."""
        return int(self.time.size)

    @property
    def final_displacement(self):
        """(y, z, theta_x) at the end, shape (3,)."""
        return self.positions[-1].copy()

    def reference(self):
        """The motion as a :class:`~tea_cosim.cosim.TrajectoryReference` for the co-simulation."""
        from .cosim import TrajectoryReference

        return TrajectoryReference(self.time, self.positions)

    def as_demonstration(self, metadata=None):
        """The motion in the demonstration format (to write it as CSV for a real arm).

        Parameters
        ----------
        metadata : dict of str to str or number, optional
            Extra metadata for the demonstration, added to ``{"strategy": self.strategy}`` (a ``strategy``
            key here replaces the motion's).

        Returns
        -------
        tea_cosim.demos.Demonstration
            The positions on the 10 Hz grid from 0 s, with the motion's stiffness.
        """
        meta = {"strategy": self.strategy}
        meta.update(metadata or {})
        return Demonstration.from_positions(self.positions, self.stiffness, meta)


#: How a primitive over the padded length becomes a motion of T(k) steps. The paper pads the soft
#: demonstrations to the stiff length and renders at T(k) without saying how; the two readings:
RENDERINGS = {
    "taught_speed": "the first T(k) steps of the padded 10 Hz axis (the taught speed; the hand holds still past "
                    "the padded length)",
    "stretch": "the whole padded phase squeezed or stretched into T(k) steps (the first session's rendering: "
               "faster than taught when T(k) is below the padded length)",
}


def _prepare(demos, length):
    """Shift each demonstration to the origin and pad it with its end values to ``length`` (paper III-B-2)."""
    return np.stack([pad_to_length(shift_to_origin(d.positions), length) for d in demos])


class PluckingModel:
    """Primitives and timing learned from low- and high-stiffness demonstrations.

    Use :meth:`learn`.

    Attributes
    ----------
    low, high : tea_cosim.promp.ProMP
        The two primitives over the padded length.
    contextual : tea_cosim.promp.ContextualProMP or None
    timing : tea_cosim.timing.TimingModel
        The fitted law T(k) (steps).
    k1, k2 : float
        Mean measured stiffness of the low and high groups (N/m).
    T1, T2 : float
        ``timing.predict(k1)``, ``timing.predict(k2)``.
    padded_length : int
        Length all demonstrations were padded to (steps).
    timing_candidates : list of tea_cosim.timing.TimingModel
        Every law fitted by :meth:`learn`, by increasing MSE (see :func:`tea_cosim.timing.fit_all`);
        empty unless given.
    rendering : {"taught_speed", "stretch"}
        How a primitive learned over ``padded_length`` steps becomes a motion of T(k) steps (see
        :data:`RENDERINGS`).
    """

    def __init__(self, low, high, timing, k1, k2, padded_length, contextual=None, timing_candidates=(),
                 rendering="taught_speed"):
        if rendering not in RENDERINGS:
            raise InputError(f"Parameter `rendering`: expected one of {tuple(RENDERINGS)}, got {rendering!r}")
        self.rendering = rendering
        self.low, self.high, self.timing = low, high, timing
        self.k1, self.k2 = float(k1), float(k2)
        self.padded_length = int(padded_length)
        self.contextual = contextual
        self.timing_candidates = list(timing_candidates)
        self.timing_failures = []  # (family, message) of laws that did not converge, set by learn
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ExtrapolationWarning)  # k1, k2 lie inside the data by construction
            self.T1 = float(timing.predict(self.k1))
            self.T2 = float(timing.predict(self.k2))
        if not self.T2 > self.T1:
            raise InputError(
                f"Parameter `demonstrations`: the fitted law gives T(k1) = {self.T1:.1f} >= T(k2) = {self.T2:.1f}; "
                "the stiff group's motions must take longer"
            )

    @classmethod
    def learn(cls, low, high, n_basis=12, width=None, ridge=1e-6, cov_regularizer=1e-3, timing_family=None,
              timing_criterion="mse", n_bootstrap=200, random_state=None, contextual=True, covariance="full",
              rendering="taught_speed"):
        """Learn the model from demonstrations.

        Parameters
        ----------
        low, high : sequence of Demonstration
            The operator's split into low- and high-stiffness demonstrations (at least 2 each).
        n_basis : int
            Basis functions per DoF (the paper does not give M; 12 resolves a 10 s motion at 10 Hz).
        width, ridge, cov_regularizer
            See :meth:`tea_cosim.promp.ProMP.fit`.
        timing_family : str, optional
            Fit this family only; by default the best of the five by ``timing_criterion``.
        timing_criterion : {"mse", "aic", "bic"}
            The paper selects by MSE.
        n_bootstrap : int
            Bootstrap resamples for the law's confidence intervals.
        random_state : numpy.random.Generator or int, optional
        contextual : bool
            Also learn the contextual ProMP.
        covariance : {"full", "per_dof", "diagonal"}
            Structure of the two primitives' weight covariances (see :meth:`tea_cosim.promp.ProMP.fit`).
        rendering : {"taught_speed", "stretch"}
            How a T(k)-step motion is made from the primitives (:data:`RENDERINGS`).

        Returns
        -------
        PluckingModel
        """
        low, high = list(low), list(high)
        for name, group in (("low", low), ("high", high)):
            if len(group) < 2:
                raise InputError(f"Parameter `{name}`: need at least 2 demonstrations, got {len(group)}")
            if not all(isinstance(d, Demonstration) for d in group):
                raise InputError(f"Parameter `{name}`: expected Demonstration objects")
        everyone = low + high
        length = max(d.motion_time for d in everyone)
        low_promp = ProMP.fit(_prepare(low, length), n_basis=n_basis, width=width, ridge=ridge,
                              cov_regularizer=cov_regularizer, covariance=covariance)
        high_promp = ProMP.fit(_prepare(high, length), n_basis=n_basis, width=width, ridge=ridge,
                               cov_regularizer=cov_regularizer, covariance=covariance)
        k = np.array([d.stiffness for d in everyone])
        T = np.array([d.motion_time for d in everyone], dtype=float)
        from .errors import SolverError
        from .timing import FAMILIES, fit_timing, information_criterion

        families = list(FAMILIES) if timing_family is None else [timing_family]
        rng = as_generator(random_state)
        candidates, failed = [], []
        for family in families:
            # a family that does not converge on these data drops out of the selection instead of ending it
            try:
                candidates.append(fit_timing(k, T, family, n_bootstrap=n_bootstrap, random_state=rng))
            except SolverError as exc:
                failed.append((family, str(exc)))
        if not candidates:
            raise SolverError("Parameter `demonstrations`: no motion-time law converged: "
                              + "; ".join(f"{f}: {m}" for f, m in failed))
        candidates.sort(key=lambda c: c.mse)
        if timing_criterion == "mse":
            timing = candidates[0]
        elif timing_criterion in ("aic", "bic"):
            timing = min(candidates, key=lambda c: information_criterion(c, timing_criterion))
        else:
            raise InputError(f"Parameter `timing_criterion`: expected 'mse', 'aic' or 'bic', got {timing_criterion!r}")
        ctx = None
        if contextual:
            ctx = ContextualProMP.fit([shift_to_origin(d.positions) for d in everyone], k, n_basis=n_basis,
                                      width=width, ridge=ridge, cov_regularizer=cov_regularizer)
        k1 = float(np.mean([d.stiffness for d in low]))
        k2 = float(np.mean([d.stiffness for d in high]))
        model = cls(low_promp, high_promp, timing, k1, k2, length, contextual=ctx, timing_candidates=candidates,
                    rendering=rendering)
        model.timing_failures = failed
        return model

    def render(self, primitive, T):
        """The mean of a primitive learned on this model's padded time axis, as a motion of ``T`` steps.

        Parameters
        ----------
        primitive : tea_cosim.promp.ProMP
            Learned (or combined) over :attr:`padded_length` steps.
        T : int
            Steps of the motion (T(k)).

        Returns
        -------
        numpy.ndarray, shape (T, 3)
        """
        if self.rendering == "stretch":
            return primitive.mean_trajectory(T)
        # the padded axis keeps the taught 10 Hz speed: step t is phase t / (padded_length - 1); past the
        # end the hand holds still, as the padding assumes
        phases = np.minimum(np.arange(T) / max(self.padded_length - 1, 1), 1.0)
        return primitive.mean_at_phases(phases)

    def render_steps(self, trajectory, T):
        """A motion of ``T`` steps from a trajectory that is computed at a given number of steps, by the rendering.

        For products that are not a single primitive (a trajectory-space or per-step product), which can only
        be evaluated on a whole number of steps: ``"stretch"`` evaluates them on ``T`` steps; ``"taught_speed"``
        on the padded axis, keeping its first ``T`` steps and holding the end beyond it (as :meth:`render`).

        Parameters
        ----------
        trajectory : callable
            ``trajectory(n) -> numpy.ndarray`` of shape (n, 3): the motion's mean on ``n`` steps of the phase.
        T : int
            Steps of the motion (T(k)).

        Returns
        -------
        numpy.ndarray, shape (T, 3)
        """
        if self.rendering == "stretch":
            return trajectory(T)
        full = trajectory(self.padded_length)
        return full[np.minimum(np.arange(T), self.padded_length - 1)]

    def motion_time(self, k):
        """Motion time T(k) in whole steps, by :meth:`tea_cosim.timing.TimingModel.predict_steps`.

        Parameters
        ----------
        k : float
            Measured stiffness (N/m), > 0.

        Returns
        -------
        int
            Between 2 and :data:`tea_cosim.timing.MAX_MOTION_STEPS`.

        Raises
        ------
        InputError
            When the law gives fewer than 2 steps or more than the maximum at ``k`` (far outside the taught
            stiffnesses). Such a T is refused, not clipped: a 2-step motion turns the hand by its full angle in
            0.1 s and a motion of hours is no plucking motion, and neither should look like a valid result.
        """
        return self.timing.predict_steps(check_positive(k, "k"))

    def activations(self, k):
        """(alpha1, alpha2) for a measured k (eqs. (15), (16)), clipped to [0, 1]."""
        check_positive(k, "k")
        a1, a2 = activations_for(k, self.timing, self.T1, self.T2)
        return float(a1), float(a2)


class Strategy:
    """Makes a reference motion from a learned model and a measured stiffness.

    Subclasses set ``name`` and implement :meth:`positions`; the time grid and checks are common.
    """

    name = "strategy"

    def positions(self, model, k, T):
        """Reference (y, z, theta_x) of shape (T, 3) for stiffness k and motion time T.

        Parameters
        ----------
        model : PluckingModel
            The learned primitives and timing.
        k : float
            Measured stiffness (N/m), > 0.
        T : int
            Motion time (10 Hz steps), ``model.motion_time(k)`` when called through the strategy.

        Returns
        -------
        numpy.ndarray, shape (T, 3)
            (y m, z m, theta_x rad) relative to the grasp pose; the strategy's call checks the shape and
            that the values are finite.
        """
        raise NotImplementedError

    def __call__(self, model, k):
        if not isinstance(model, PluckingModel):
            raise InputError(f"Parameter `model`: expected a PluckingModel, got {type(model).__name__}")
        k = check_positive(k, "k")
        # extrapolation is expected for the softest and stiffest branches: record it on the motion
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ExtrapolationWarning)
            T = model.motion_time(k)
            pos = as_finite_array(self.positions(model, k, T), f"{self.name} positions", shape=(T, 3))
        others = [w for w in caught if not issubclass(w.category, ExtrapolationWarning)]
        for w in others:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        extrapolated = len(others) < len(caught)
        return Motion(np.arange(T) / SAMPLE_RATE_HZ, pos, k, self.name, extrapolated)

    def __repr__(self):
        return f"{type(self).__name__}()"


class Probabilistic(Strategy):
    """The paper's proposal: the mean of the product of the two primitives with activations (eqs. (11)-(13))."""

    name = "probabilistic"

    def positions(self, model, k, T):
        """Mean of ``combine([model.low, model.high], model.activations(k))`` over T steps.

        Parameters
        ----------
        model : PluckingModel
        k : float
            Measured stiffness (N/m), which sets the activations.
        T : int
            Motion time (10 Hz steps).

        Returns
        -------
        numpy.ndarray, shape (T, 3)
        """
        return model.render(combine([model.low, model.high], model.activations(k)), T)


class NonProbabilistic(Strategy):
    """The paper's comparison: activation-weighted means, ignoring the covariances."""

    name = "non_probabilistic"

    def positions(self, model, k, T):
        """Mean of ``mean_combination([model.low, model.high], model.activations(k))`` over T steps.

        Parameters
        ----------
        model : PluckingModel
        k : float
            Measured stiffness (N/m), which sets the activations.
        T : int
            Motion time (10 Hz steps).

        Returns
        -------
        numpy.ndarray, shape (T, 3)
        """
        return model.render(mean_combination([model.low, model.high], model.activations(k)), T)


class _Stripped(Strategy):
    """A proposal's motion with some DoFs held at 0 (the paper's "Y + Z" and "Z" comparisons)."""

    _zeroed = ()

    def __init__(self, proposal=None):
        self.proposal = Probabilistic() if proposal is None else proposal

    def positions(self, model, k, T):
        """The proposal's positions with the stripped DoFs set to 0.

        Parameters
        ----------
        model : PluckingModel
        k : float
            Measured stiffness (N/m).
        T : int
            Motion time (10 Hz steps).

        Returns
        -------
        numpy.ndarray, shape (T, 3)
        """
        pos = self.proposal.positions(model, k, T)
        pos[:, list(self._zeroed)] = 0.0
        return pos

    def __repr__(self):
        return f"{type(self).__name__}(proposal={self.proposal!r})"


class WithoutRotation(_Stripped):
    """The proposal's Y and Z with no rotation (the paper's "Y + Z").

    Parameters
    ----------
    proposal : Strategy, optional
        Whose motion is stripped of its rotation; :class:`Probabilistic` by default.
    """

    name = "y_z"
    _zeroed = (2,)


class VerticalOnly(_Stripped):
    """The proposal's Z alone (the paper's "Z": Kakitsumi-like).

    Parameters
    ----------
    proposal : Strategy, optional
        Whose motion is stripped of Y and rotation; :class:`Probabilistic` by default.
    """

    name = "z"
    _zeroed = (0, 2)


class Contextual(Strategy):
    """Beyond the paper: the contextual ProMP conditioned on the measured k, rendered at T(k)."""

    name = "contextual"

    def positions(self, model, k, T):
        """Mean of ``model.contextual.condition(k)`` over T steps.

        Parameters
        ----------
        model : PluckingModel
            Must have been learned with ``contextual=True``.
        k : float
            Measured stiffness (N/m), the context.
        T : int
            Motion time (10 Hz steps).

        Returns
        -------
        numpy.ndarray, shape (T, 3)

        Raises
        ------
        InputError
            If ``model.contextual`` is None.
        """
        if model.contextual is None:
            raise InputError("Parameter `model`: it was learned without a contextual ProMP (contextual=False)")
        return model.contextual.condition(k).mean_trajectory(T)


STRATEGIES = {}


def register_strategy(strategy):
    """Add a :class:`Strategy` instance to :data:`STRATEGIES` under its ``name`` (replacing one of that name).

    Parameters
    ----------
    strategy : Strategy
        An instance (not a class); its ``name`` is the key.

    Returns
    -------
    Strategy
        ``strategy`` itself.
    """
    if not isinstance(strategy, Strategy):
        raise InputError(f"Parameter `strategy`: expected a Strategy instance, got {type(strategy).__name__}")
    STRATEGIES[strategy.name] = strategy
    return strategy


for _s in (Probabilistic(), NonProbabilistic(), WithoutRotation(), VerticalOnly(), Contextual()):
    register_strategy(_s)


def get_strategy(name):
    """The registered strategy called ``name``; a clear error naming the known ones otherwise."""
    if isinstance(name, Strategy):
        return name
    if name not in STRATEGIES:
        raise InputError(f"Parameter `strategy`: unknown strategy {name!r}; expected one of {sorted(STRATEGIES)}")
    return STRATEGIES[name]


def generate(model, k, strategy="probabilistic"):
    """A motion for a measured stiffness.

    Parameters
    ----------
    model : PluckingModel
        The learned primitives and timing.
    k : float
        Measured stiffness (N/m), > 0.
    strategy : str or Strategy
        A registered strategy's name (see :data:`STRATEGIES`) or a :class:`Strategy` instance.

    Returns
    -------
    Motion
        On the 10 Hz grid, ``model.motion_time(k)`` steps long.

    Examples
    --------
    >>> motion = generate(model, 320.0, "probabilistic")   # doctest: +SKIP
    >>> motion.motion_time, motion.final_displacement       # doctest: +SKIP
    """
    return get_strategy(strategy)(model, k)


def final_displacement_rmse(model, heldout, strategy, n_bootstrap=1000, random_state=None):
    """RMSE of the final displacement against held-out taught motions (the paper's Table II).

    For each held-out demonstration the strategy makes a motion for its measured k; the error is the
    difference of the last (y, z, theta_x), the displacement that plucks the leaf (paper section IV).

    Parameters
    ----------
    model : PluckingModel
        The learned model the strategy uses.
    heldout : sequence of Demonstration
        The held-out taught motions (at least 2), compared after shifting to the origin.
    strategy : str or Strategy
        See :func:`generate`.
    n_bootstrap : int or None
        Bootstrap resamples for the confidence intervals; 0 or None skips them (``ci_low`` and ``ci_high``
        are NaN).
    random_state : numpy.random.Generator or int, optional
        Source of the bootstrap resampling.

    Returns
    -------
    dict
        ``rmse`` (3,), ``ci_low`` (3,), ``ci_high`` (3,) (bootstrap 95 % over the held-out set),
        ``errors`` (n, 3), ``motion_times`` (n,) of the generated motions.
    """
    from scipy.stats import bootstrap

    heldout = list(heldout)
    if len(heldout) < 2:
        raise InputError(f"Parameter `heldout`: need at least 2 demonstrations, got {len(heldout)}")
    errors, times = [], []
    for d in heldout:
        m = generate(model, d.stiffness, strategy)
        errors.append(m.final_displacement - shift_to_origin(d.positions)[-1])
        times.append(m.motion_time)
    errors = np.array(errors)
    rmse = np.sqrt(np.mean(errors**2, axis=0))
    lo, hi = np.full(3, np.nan), np.full(3, np.nan)
    rng = as_generator(random_state)
    for j in range(3 if n_bootstrap else 0):
        res = bootstrap((errors[:, j],), lambda e, axis=-1: np.sqrt(np.mean(e**2, axis=axis)),
                        n_resamples=n_bootstrap, confidence_level=0.95, method="percentile", random_state=rng)
        lo[j], hi[j] = res.confidence_interval
    return {"rmse": rmse, "ci_low": lo, "ci_high": hi, "errors": errors, "motion_times": np.array(times)}


def regularizer_study(low, high, heldout, values, strategy="probabilistic", n_basis=12, random_state=None,
                      covariance="full"):
    """Table II's RMSE as a function of the ProMPs' covariance regulariser.

    With a few demonstrations per group the learned weight covariances are rank-deficient, and the
    directions the demonstrations do not span are known only through the regulariser; the probabilistic
    combination weighs every direction by its precision, so its result depends on that choice, which the
    paper does not report. The mean combination does not.

    Parameters
    ----------
    low, high, heldout : sequence of Demonstration
    values : sequence of float
        Relative regularisers (see :meth:`tea_cosim.promp.ProMP.fit`).
    strategy : str or Strategy
    n_basis : int
        Basis functions per DoF of the learned ProMPs.
    random_state : numpy.random.Generator or int, optional
        Passed to :meth:`PluckingModel.learn` and :func:`final_displacement_rmse`; neither bootstraps here,
        so it does not change the result.
    covariance : {"full", "per_dof", "diagonal"}
        Structure of the learned weight covariances (see :meth:`tea_cosim.promp.ProMP.fit`).

    Returns
    -------
    list of dict
        ``cov_regularizer``, ``covariance`` and ``rmse`` (3,) per value.
    """
    rows = []
    for v in values:
        model = PluckingModel.learn(low, high, n_basis=n_basis, cov_regularizer=float(v), n_bootstrap=0,
                                    random_state=random_state, contextual=get_strategy(strategy).name == "contextual",
                                    covariance=covariance)
        res = final_displacement_rmse(model, heldout, strategy, n_bootstrap=None, random_state=random_state)
        rows.append({"cov_regularizer": float(v), "covariance": covariance, "rmse": res["rmse"]})
    return rows
