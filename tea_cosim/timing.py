"""Motion time law ``T(k)``: model families, robust fits, selection and combination activations.

Motokura et al. 2020 relate the motion time ``T`` (number of 10 Hz steps) of a taught plucking motion to the
branch stiffness ``k`` (N/m). Among robust regressions with five families the binomial power model had the
least mean squared error, giving eq. (10): ``T = 14.3 k^0.275 - 18.6`` (:data:`PAPER_LAW`).

Families (coefficients ``a, b[, c]``)
-------------------------------------
============== ====================== ===========================================================
name           model                  starting point of the robust fit
============== ====================== ===========================================================
linear         ``a k + b``            ordinary least squares
exponential    ``a exp(b k)``         least squares of ``ln T`` on ``k`` (two parameters, like the
                                      logarithmic and unary power models)
logarithmic    ``a ln k + b``         ordinary least squares on ``ln k``
unary_power    ``a k^b``              least squares of ``ln T`` on ``ln k`` (log-log line)
binomial_power ``a k^b + c``          best exponent on a grid (with ``a, c`` by least squares)
============== ====================== ===========================================================

The robust fit is :func:`scipy.optimize.least_squares` with a robust loss (``soft_l1`` by default) and
``f_scale`` in steps; the MSE reported is the plain mean squared residual on the data, which is what the
paper compares. Confidence intervals come from a paired bootstrap (:func:`scipy.stats.bootstrap`,
percentile method).
"""

from __future__ import annotations

import dataclasses
import numbers
import types
import warnings

import numpy as np
from scipy.optimize import least_squares
from scipy.stats import bootstrap

from ._validation import as_finite_array, as_generator, check_positive
from .errors import InputError, SolverError

__all__ = [
    "ExtrapolationWarning",
    "FAMILIES",
    "TimingModel",
    "fit_timing",
    "fit_all",
    "select_best",
    "information_criterion",
    "activations_for",
    "mean_squared_error",
    "PAPER_LAW",
    "MAX_MOTION_STEPS",
    "MAX_NFEV",
    "TimingFits",
]

#: Longest motion :meth:`TimingModel.predict_steps` renders: 1,200 steps, 2 minutes at 10 Hz. Taught plucking
#: motions last seconds; a law that gives minutes is extrapolated far beyond its data (an exponential law at
#: k = 1e4 N/m gave 23 million steps) and its motion is refused rather than rendered.
MAX_MOTION_STEPS = 1200

#: Evaluation limit of each robust fit (``max_nfev`` of :func:`scipy.optimize.least_squares`). SciPy's default
#: (100 x the number of parameters for ``trf``) stopped 27-29 % of the binomial-power bootstrap refits before
#: they converged, and dropping them narrowed the intervals; 2,000 already dropped none of 200 on the default
#: demonstrations. The drops that remain are counted in :attr:`TimingModel.n_bootstrap_failed`.
MAX_NFEV = 5000

ROBUST_LOSSES = ("linear", "soft_l1", "huber", "cauchy", "arctan")


class ExtrapolationWarning(UserWarning):
    """A value lies outside the range the law or the activations were made for; the result is extrapolated."""


# ----------------------------------------------------------------------------------------------- families
def _lstsq_line(x, y):
    """Intercept-slope least squares of y on x -> (slope, intercept)."""
    A = np.column_stack([x, np.ones_like(x)])
    (slope, intercept), *_ = np.linalg.lstsq(A, y, rcond=None)
    return slope, intercept


def _start_linear(k, T):
    return np.array(_lstsq_line(k, T))


def _start_logarithmic(k, T):
    return np.array(_lstsq_line(np.log(k), T))


def _start_exponential(k, T):
    if np.all(T > 0):
        b, ln_a = _lstsq_line(k, np.log(T))
        return np.array([np.exp(ln_a), b])
    return np.array([np.mean(T), 0.0])


def _start_unary_power(k, T):
    if np.all(T > 0):
        b, ln_a = _lstsq_line(np.log(k), np.log(T))
        return np.array([np.exp(ln_a), b])
    return np.array([np.mean(T), 0.0])


def _start_binomial_power(k, T):
    # For a fixed exponent the model is linear in (a, c): scan exponents, keep the least squares best.
    grid = np.concatenate([np.linspace(-2.0, 2.0, 81), _start_unary_power(k, T)[1:]])
    grid = grid[np.abs(grid) > 1e-6]
    X = k[None, :] ** grid[:, None]  # (n_grid, n)
    Xc = X - X.mean(axis=1, keepdims=True)
    a = (Xc @ (T - T.mean())) / np.maximum(np.einsum("gi,gi->g", Xc, Xc), 1e-300)
    c = T.mean() - a * X.mean(axis=1)
    sse = np.sum((a[:, None] * X + c[:, None] - T[None, :]) ** 2, axis=1)
    i = int(np.argmin(sse))
    return np.array([a[i], grid[i], c[i]])


def _f_linear(k, p):
    return p[0] * k + p[1]


def _j_linear(k, p):
    return np.column_stack([k, np.ones_like(k)])


def _f_exponential(k, p):
    return p[0] * np.exp(p[1] * k)


def _j_exponential(k, p):
    e = np.exp(p[1] * k)
    return np.column_stack([e, p[0] * k * e])


def _f_logarithmic(k, p):
    return p[0] * np.log(k) + p[1]


def _j_logarithmic(k, p):
    return np.column_stack([np.log(k), np.ones_like(k)])


def _f_unary_power(k, p):
    return p[0] * k ** p[1]


def _j_unary_power(k, p):
    kb = k ** p[1]
    return np.column_stack([kb, p[0] * kb * np.log(k)])


def _f_binomial_power(k, p):
    return p[0] * k ** p[1] + p[2]


def _j_binomial_power(k, p):
    kb = k ** p[1]
    return np.column_stack([kb, p[0] * kb * np.log(k), np.ones_like(k)])


@dataclasses.dataclass(frozen=True)
class _Family:
    params: tuple
    formula: str
    f: object
    jac: object
    start: object


#: The five model families of the paper, by name: parameter names, formula, model, Jacobian, start.
FAMILIES = types.MappingProxyType({
    "linear": _Family(("a", "b"), "T = {a:.4g} k + {b:.4g}", _f_linear, _j_linear, _start_linear),
    "exponential": _Family(("a", "b"), "T = {a:.4g} exp({b:.4g} k)", _f_exponential, _j_exponential,
                           _start_exponential),
    "logarithmic": _Family(("a", "b"), "T = {a:.4g} ln k + {b:.4g}", _f_logarithmic, _j_logarithmic,
                           _start_logarithmic),
    "unary_power": _Family(("a", "b"), "T = {a:.4g} k^{b:.4g}", _f_unary_power, _j_unary_power,
                           _start_unary_power),
    "binomial_power": _Family(("a", "b", "c"), "T = {a:.4g} k^{b:.4g} + {c:.4g}", _f_binomial_power,
                              _j_binomial_power, _start_binomial_power),
})


def _check_family(family):
    if family not in FAMILIES:
        raise InputError(f"Parameter `family`: expected one of {sorted(FAMILIES)}, got {family!r}")
    return FAMILIES[family]


def _check_stiffness(k, name="k"):
    arr = as_finite_array(k, name)
    if np.any(arr <= 0):
        bad = float(arr[arr <= 0].reshape(-1)[0])
        raise InputError(f"Parameter `{name}`: stiffness must be finite and > 0, got {bad!r}")
    return arr


# ----------------------------------------------------------------------------------------------- model
@dataclasses.dataclass(frozen=True)
class TimingModel:
    """A motion time law ``T(k)`` of one family.

    Parameters
    ----------
    family : str
        One of :data:`FAMILIES`.
    coefficients : dict of str -> float
        Exactly the family's parameters (stored read-only).
    k_range : tuple of float, optional
        ``(k_min, k_max)`` of the data the law was fitted to (N/m); :meth:`predict` warns outside it.
        ``None`` (e.g. :data:`PAPER_LAW`, whose range is unknown) never warns.
    mse : float, optional
        Mean squared residual on the fitted data (steps^2).
    ci : dict of str -> (float, float), optional
        Bootstrap confidence interval of each coefficient.
    confidence_level : float, optional
        Level of ``ci``.
    loss : str, optional
        Robust loss of the fit.
    n_points : int, optional
        Number of data points fitted.
    n_bootstrap_failed : int, optional
        Bootstrap resamples whose fit did not converge (left out of ``ci``).

    Examples
    --------
    >>> round(PAPER_LAW.predict(300.0), 2)
    50.03
    >>> PAPER_LAW.formula
    'T = 14.3 k^0.275 - 18.6'
    """

    family: str
    coefficients: dict
    k_range: tuple | None = None
    mse: float | None = None
    ci: dict | None = None
    confidence_level: float = 0.95
    loss: str | None = None
    n_points: int | None = None
    n_bootstrap_failed: int = 0

    def __post_init__(self):
        fam = _check_family(self.family)
        coeffs = dict(self.coefficients)
        if set(coeffs) != set(fam.params):
            raise InputError(
                f"Parameter `coefficients`: family {self.family!r} needs {list(fam.params)}, got {sorted(coeffs)}"
            )
        values = as_finite_array([coeffs[p] for p in fam.params], "coefficients")
        object.__setattr__(self, "coefficients",
                           types.MappingProxyType({p: float(v) for p, v in zip(fam.params, values)}))
        if self.k_range is not None:
            lo, hi = (float(v) for v in _check_stiffness(self.k_range, "k_range").reshape(2))
            if lo > hi:
                raise InputError(f"Parameter `k_range`: expected (min, max), got ({lo}, {hi})")
            object.__setattr__(self, "k_range", (lo, hi))
        if self.ci is not None:
            object.__setattr__(self, "ci", types.MappingProxyType(
                {p: tuple(float(v) for v in self.ci[p]) for p in fam.params}))

    def __reduce__(self):
        # the read-only mapping proxies do not pickle; rebuild from plain dicts (so plain pickle works too)
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        fields["coefficients"] = dict(self.coefficients)
        if self.ci is not None:
            fields["ci"] = {k: tuple(v) for k, v in self.ci.items()}
        return (_rebuild_timing_model, (fields,))

    @property
    def params(self):
        """Coefficient values in the family's order, shape (n_params,)."""
        return np.array([self.coefficients[p] for p in FAMILIES[self.family].params])

    @property
    def formula(self):
        """Human-readable law, e.g. ``'T = 14.3 k^0.275 - 18.6'``."""
        return FAMILIES[self.family].formula.format(**self.coefficients).replace("+ -", "- ")

    def predict(self, k):
        """Motion time at stiffness ``k`` (continuous, in steps).

        Parameters
        ----------
        k : float or array_like, shape (n,)
            Stiffness (N/m), > 0.

        Returns
        -------
        float or numpy.ndarray, shape (n,)

        Warns
        -----
        ExtrapolationWarning
            When some ``k`` lies outside :attr:`k_range`.

        Examples
        --------
        >>> PAPER_LAW.predict([100.0, 400.0]).round(1)
        array([32.1, 55.7])
        """
        arr = _check_stiffness(k)
        if self.k_range is not None and (np.any(arr < self.k_range[0]) or np.any(arr > self.k_range[1])):
            warnings.warn(
                ExtrapolationWarning(
                    f"k = {arr.min():.4g}..{arr.max():.4g} N/m is outside the fitted range "
                    f"{self.k_range[0]:.4g}..{self.k_range[1]:.4g} N/m of the {self.family} law; extrapolating"
                ),
                stacklevel=2,
            )
        with np.errstate(over="ignore"):
            out = FAMILIES[self.family].f(arr, self.params)
        return float(out) if out.ndim == 0 else out

    def predict_steps(self, k, max_steps=MAX_MOTION_STEPS):
        """Motion time rounded to a whole number of steps, as needed to render a primitive.

        Parameters
        ----------
        k : float
            Stiffness (N/m), > 0.
        max_steps : int
            The longest motion accepted (steps); :data:`MAX_MOTION_STEPS` by default.

        Returns
        -------
        int
            ``round(T(k))``, between 2 and ``max_steps``.

        Raises
        ------
        InputError
            When the law gives fewer than 2 steps, more than ``max_steps`` or a non-finite value at ``k``: such
            a T is an extrapolation the law cannot support, and neither a 2-step jerk nor a motion of hours is
            clipped into something that looks valid.
        """
        if np.ndim(k) != 0:
            raise InputError(f"Parameter `k`: expected a single stiffness, got shape {np.shape(k)}")
        T = self.predict(k)
        where = (f" (the law was fitted on k = {self.k_range[0]:.4g}..{self.k_range[1]:.4g} N/m)"
                 if self.k_range is not None else "")
        if not np.isfinite(T) or round(T) < 2:
            raise InputError(f"Parameter `k`: the {self.family} law gives T = {T:.4g} steps at k = {k:g} N/m, "
                             f"need >= 2{where}")
        if T > max_steps:
            raise InputError(f"Parameter `k`: the {self.family} law gives T = {T:.4g} steps at k = {k:g} N/m, more "
                             f"than the {max_steps} steps a motion may last{where}")
        return int(round(T))


#: Eq. (10) of the paper, ``T = 14.3 k^0.275 - 18.6`` (k in N/m, T in steps); its k range is unknown.
PAPER_LAW = TimingModel("binomial_power", {"a": 14.3, "b": 0.275, "c": -18.6})


# ----------------------------------------------------------------------------------------------- fitting
def _rebuild_timing_model(fields):
    return TimingModel(**fields)


def _robust_fit(fam, name, k, T, x0, loss, f_scale):
    def residuals(p):
        with np.errstate(over="ignore", invalid="ignore"):
            return fam.f(k, p) - T

    def jacobian(p):
        with np.errstate(over="ignore", invalid="ignore"):
            return fam.jac(k, p)

    try:
        res = least_squares(residuals, x0, jac=jacobian, loss=loss, f_scale=f_scale, x_scale="jac", method="trf",
                            max_nfev=MAX_NFEV)
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise SolverError(f"timing fit `{name}`: least_squares failed: {exc}") from exc
    if not res.success or not np.all(np.isfinite(res.x)) or not np.all(np.isfinite(res.fun)):
        raise SolverError(f"timing fit `{name}`: least_squares did not converge ({res.message})")
    return res.x


def fit_timing(k, T, family, loss="soft_l1", f_scale=1.0, n_bootstrap=200, random_state=None,
               confidence_level=0.95):
    """Robust regression of motion time on stiffness for one family (as for eq. (10)).

    Parameters
    ----------
    k : array_like, shape (n,)
        Stiffness of each demonstration (N/m), > 0.
    T : array_like, shape (n,)
        Motion time of each demonstration (steps).
    family : str
        One of :data:`FAMILIES`.
    loss : str, optional
        Loss of :func:`scipy.optimize.least_squares`: ``'soft_l1'`` (default), ``'huber'``, ``'cauchy'``,
        ``'arctan'`` or ``'linear'`` (ordinary least squares).
    f_scale : float, optional
        Residual (in steps) beyond which the robust loss down-weights a point.
    n_bootstrap : int, optional
        Paired bootstrap resamples for the confidence intervals; 0 skips them (``ci = None``).
    random_state : numpy.random.Generator or int or None, optional
        Source of the bootstrap resamples (``None``: fresh entropy, not reproducible).
    confidence_level : float, optional
        Level of the intervals, in (0, 1).

    Returns
    -------
    TimingModel

    Raises
    ------
    InputError
        Invalid data (non-finite, ``k <= 0``, mismatched lengths, fewer points than parameters + 1).
    SolverError
        The fit did not converge; the message names the family.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> k = rng.uniform(50, 600, 30)
    >>> T = PAPER_LAW.predict(k) + rng.normal(0, 0.5, 30)
    >>> m = fit_timing(k, T, "binomial_power", n_bootstrap=50, random_state=1)
    >>> m.family, m.ci["b"][0] < 0.275 < m.ci["b"][1]
    ('binomial_power', True)
    """
    fam = _check_family(family)
    k = _check_stiffness(as_finite_array(k, "k", ndim=1))
    T = as_finite_array(T, "T", ndim=1)
    if T.shape != k.shape:
        raise InputError(f"Parameter `T`: expected {k.size} motion times, one per stiffness, got {T.size}")
    n_params = len(fam.params)
    if k.size < n_params + 1:
        raise InputError(f"Parameter `k`: the {family} family needs at least {n_params + 1} points, got {k.size}")
    if np.ptp(k) == 0:
        raise InputError("Parameter `k`: all stiffnesses are equal; no law can be fitted")
    if loss not in ROBUST_LOSSES:
        raise InputError(f"Parameter `loss`: expected one of {list(ROBUST_LOSSES)}, got {loss!r}")
    f_scale = check_positive(f_scale, "f_scale")
    if isinstance(n_bootstrap, bool) or not isinstance(n_bootstrap, numbers.Integral) or n_bootstrap < 0:
        raise InputError(f"Parameter `n_bootstrap`: expected an integer >= 0, got {n_bootstrap!r}")
    if not 0.0 < float(confidence_level) < 1.0:
        raise InputError(f"Parameter `confidence_level`: must be in (0, 1), got {confidence_level!r}")
    rng = as_generator(random_state)

    x = _robust_fit(fam, family, k, T, fam.start(k, T), loss, f_scale)
    mse = float(np.mean((fam.f(k, x) - T) ** 2))

    ci, n_failed = None, 0
    if n_bootstrap > 0:
        def statistic(kb, Tb):
            # Resamples restart from the full-data estimate: fast, and the same basin.
            try:
                return _robust_fit(fam, family, kb, Tb, x, loss, f_scale)
            except SolverError:
                return np.full(n_params, np.nan)

        with warnings.catch_warnings():
            # A failed resample gives NaNs, for which scipy warns; they are counted and left out below.
            warnings.simplefilter("ignore", RuntimeWarning)
            res = bootstrap((k, T), statistic, n_resamples=int(n_bootstrap), paired=True, vectorized=False,
                            method="percentile", confidence_level=float(confidence_level), rng=rng)
        dist = res.bootstrap_distribution  # (n_params, n_bootstrap)
        ok = np.all(np.isfinite(dist), axis=0)
        n_failed = int(np.count_nonzero(~ok))
        if n_failed > n_bootstrap // 2:
            raise SolverError(f"timing fit `{family}`: {n_failed} of {n_bootstrap} bootstrap refits did not converge")
        if n_failed:
            q = 0.5 * (1.0 - float(confidence_level))
            lo, hi = np.quantile(dist[:, ok], [q, 1.0 - q], axis=1)
        else:
            lo, hi = res.confidence_interval.low, res.confidence_interval.high
        ci = {p: (float(a), float(b)) for p, a, b in zip(fam.params, lo, hi)}

    return TimingModel(family, dict(zip(fam.params, x)), k_range=(float(k.min()), float(k.max())), mse=mse,
                       ci=ci, confidence_level=float(confidence_level), loss=loss, n_points=int(k.size),
                       n_bootstrap_failed=n_failed)


class TimingFits(list):
    """The laws :func:`fit_all` fitted, by increasing MSE (a list), and the families that did not converge.

    Parameters
    ----------
    models : iterable of TimingModel
        The fitted laws.
    failures : sequence of (str, str), optional
        ``(family, message)`` of each family whose fit did not converge.

    Attributes
    ----------
    failures : list of (str, str)
    n_bootstrap_failed : dict of str -> int
        Dropped bootstrap refits of each fitted family (see :attr:`TimingModel.n_bootstrap_failed`).
    """

    def __init__(self, models=(), failures=()):
        super().__init__(models)
        self.failures = list(failures)

    @property
    def n_bootstrap_failed(self):
        """Dropped bootstrap refits of each fitted family, ``{family: count}``."""
        return {m.family: m.n_bootstrap_failed for m in self}


def fit_all(k, T, families=None, **kwargs):
    """Fit every family and sort the laws by MSE on the data (the paper's selection).

    Parameters
    ----------
    k, T : array_like, shape (n,)
        Stiffness (N/m) and motion time (steps) of each demonstration.
    families : sequence of str, optional
        Families to fit; default all five of :data:`FAMILIES`.
    **kwargs
        Passed to :func:`fit_timing` (``loss``, ``f_scale``, ``n_bootstrap``, ``random_state``...). One
        random generator is shared by the fits, so a seed makes the whole set reproducible.

    Returns
    -------
    TimingFits
        The converged laws by increasing MSE; a family whose fit does not converge drops out and is listed in
        ``failures`` (as :meth:`tea_cosim.motion.PluckingModel.learn` does).

    Raises
    ------
    SolverError
        If no family's fit converges.

    Examples
    --------
    >>> k = np.linspace(50, 600, 20)
    >>> [m.family for m in fit_all(k, PAPER_LAW.predict(k), n_bootstrap=0)][0]
    'binomial_power'
    """
    names = list(FAMILIES) if families is None else list(families)
    if not names:
        raise InputError("Parameter `families`: expected at least one family")
    for name in names:
        _check_family(name)
    kwargs = dict(kwargs)
    kwargs["random_state"] = as_generator(kwargs.get("random_state"))
    models, failures = [], []
    for name in names:
        try:
            models.append(fit_timing(k, T, name, **kwargs))
        except SolverError as exc:
            failures.append((name, str(exc)))
    if not models:
        raise SolverError("no motion-time law converged: " + "; ".join(f"{f}: {m}" for f, m in failures))
    return TimingFits(sorted(models, key=lambda m: m.mse), failures)


def mean_squared_error(model, k, T):
    """Mean squared error of a law on data (steps^2), e.g. the paper's law on our demonstrations.

    Parameters
    ----------
    model : TimingModel
    k, T : array_like, shape (n,)
        Stiffness (N/m) and motion time (steps).

    Returns
    -------
    float
    """
    k = _check_stiffness(k)
    T = as_finite_array(T, "T", shape=k.shape)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExtrapolationWarning)
        return float(np.mean((np.asarray(model.predict(k)) - T) ** 2))


def information_criterion(model, criterion="bic"):
    """Information criterion of a fitted law, penalising its number of coefficients.

    With ``n`` points, ``p`` coefficients and ``SSE = n * mse``: ``AIC = n ln(SSE/n) + 2 p`` and
    ``BIC = n ln(SSE/n) + p ln n`` (Gaussian residuals). The paper selects by MSE alone, which always
    favours the three-coefficient binomial power law over the nested unary power law.

    Parameters
    ----------
    model : TimingModel
        A fitted law (with ``mse`` and ``n_points``).
    criterion : {"aic", "bic"}, optional

    Returns
    -------
    float
        Lower is better.
    """
    if criterion not in ("aic", "bic"):
        raise InputError(f"Parameter `criterion`: expected 'aic' or 'bic', got {criterion!r}")
    if not isinstance(model, TimingModel) or model.mse is None or model.n_points is None:
        raise InputError("Parameter `model`: expected a fitted TimingModel (with mse and n_points)")
    n, p = model.n_points, len(FAMILIES[model.family].params)
    fit = n * np.log(max(model.mse, np.finfo(float).tiny))
    return float(fit + (2.0 * p if criterion == "aic" else p * np.log(n)))


def select_best(k, T, families=None, criterion="mse", **kwargs):
    """The best law among the families: least MSE as in the paper, or least AIC / BIC.

    Parameters
    ----------
    k, T : array_like, shape (n,)
        Stiffness (N/m) and motion time (steps).
    families : sequence of str, optional
        Families to compare; default all five.
    criterion : {"mse", "aic", "bic"}, optional
        ``"mse"`` (the paper's choice) or an information criterion (:func:`information_criterion`).
    **kwargs
        Passed to :func:`fit_timing`.

    Returns
    -------
    TimingModel

    Examples
    --------
    >>> k = np.linspace(50, 600, 20)
    >>> T = PAPER_LAW.predict(k) + np.random.default_rng(0).normal(0, 0.5, 20)
    >>> select_best(k, T, n_bootstrap=0).family
    'binomial_power'
    """
    if criterion not in ("mse", "aic", "bic"):
        raise InputError(f"Parameter `criterion`: expected 'mse', 'aic' or 'bic', got {criterion!r}")
    models = fit_all(k, T, families=families, **kwargs)
    if criterion == "mse":
        return models[0]
    return min(models, key=lambda m: information_criterion(m, criterion))


# ----------------------------------------------------------------------------------------------- activations
def activations_for(k, timing_model, T1, T2):
    """Activations of the low- and high-stiffness primitives for a measured stiffness (eqs. (14)-(16)).

    ``T = T(k)`` from the law, then ``alpha1 = (T2 - T) / (T2 - T1)`` and ``alpha2 = (T - T1) / (T2 - T1)``,
    so ``alpha1 = 1 - alpha2``. When ``T`` falls outside ``[T1, T2]`` (a stiffness beyond the group means
    ``k1, k2`` for a monotone law) the activations are clipped to ``[0, 1]``: the nearer primitive is used
    alone, since a product of Gaussians with a negative exponent is not a distribution. An
    :class:`ExtrapolationWarning` says so.

    Parameters
    ----------
    k : float or array_like, shape (n,)
        Measured stiffness (N/m), > 0.
    timing_model : TimingModel
        The law ``T(k)``, e.g. :data:`PAPER_LAW`.
    T1, T2 : float
        Motion times of the low- and high-stiffness groups (``T(k1)``, ``T(k2)``), different.

    Returns
    -------
    alpha1, alpha2 : float or numpy.ndarray, shape (n,)

    Warns
    -----
    ExtrapolationWarning
        When clipping happened (and, from :meth:`TimingModel.predict`, for ``k`` outside the law's range).

    Examples
    --------
    >>> T1, T2 = PAPER_LAW.predict(100.0), PAPER_LAW.predict(400.0)
    >>> a1, a2 = activations_for(200.0, PAPER_LAW, T1, T2)
    >>> round(a1 + a2, 12), 0 < a2 < 1
    (1.0, True)
    """
    if not isinstance(timing_model, TimingModel):
        raise InputError(f"Parameter `timing_model`: expected a TimingModel, got {type(timing_model).__name__}")
    T1 = float(as_finite_array(T1, "T1", shape=()))
    T2 = float(as_finite_array(T2, "T2", shape=()))
    if T1 == T2:
        raise InputError(f"Parameter `T2`: must differ from T1, both are {T1}")
    T = np.asarray(timing_model.predict(k))
    alpha2 = (T - T1) / (T2 - T1)  # eq. (16)
    if np.any((alpha2 < 0) | (alpha2 > 1)):
        warnings.warn(
            ExtrapolationWarning(
                f"T(k) = {T.min():.4g}..{T.max():.4g} steps lies outside [{min(T1, T2):.4g}, {max(T1, T2):.4g}]; "
                "activations clipped to [0, 1] (the nearer primitive alone)"
            ),
            stacklevel=2,
        )
        alpha2 = np.clip(alpha2, 0.0, 1.0)
    alpha1 = 1.0 - alpha2  # eqs. (14), (15)
    if alpha2.ndim == 0:
        return float(alpha1), float(alpha2)
    return alpha1, alpha2
