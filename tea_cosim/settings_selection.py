"""The method settings the paper does not report, and their choice by cross-validation on taught motions only.

The paper gives neither the number of basis functions, their width, the ridge factor, the covariance
regulariser and structure, nor how the product of the two primitives is taken. :class:`MethodSettings` names
one choice of each; :func:`learn_with` and :func:`strategies_for` turn it into a model and the experiment's four
motions.

:func:`cross_validate` scores each candidate by the leave-one-out log-likelihood of the *taught learning*
demonstrations: each demonstration of each group is left out in turn, both primitives and the motion-time law
are learned from the others, the primitives are combined at the left-out demonstration's measured k (so
demonstrations between the group means test the product too), and the left-out trajectory (shifted and padded
like the learning data) is scored under the combined distribution plus the observation noise of eq. (2),
estimated per DoF from the ridge fits' residuals. The held-out intermediate demonstrations, Table II and every
plucking outcome stay out of it: the settings are chosen before anything they will be judged by is seen.
"""

import itertools
import warnings
from dataclasses import asdict, dataclass, replace

import numpy as np
from scipy.linalg import solve_triangular

from .errors import InputError, SolverError
from .motion import NonProbabilistic, PluckingModel, Strategy, VerticalOnly, WithoutRotation, _prepare
from .promp import (PRODUCTS, ProMP, combine, combined_trajectory, default_width, normalized_gaussian_basis,
                    trajectory_product)
from .timing import FAMILIES, ExtrapolationWarning, activations_for, fit_all

__all__ = ["MethodSettings", "DEFAULT_SETTINGS", "learn_with", "strategies_for", "ProductProbabilistic",
           "ProductWithoutRotation", "ProductVerticalOnly", "settings_grid", "one_at_a_time", "cross_validate",
           "CV_GRID", "CV_GRID_FAST", "COVARIANCES", "select_settings"]

#: Covariance structures of :meth:`tea_cosim.promp.ProMP.fit`.
COVARIANCES = ("full", "per_dof", "diagonal")


@dataclass(frozen=True)
class MethodSettings:
    """One choice of the settings the paper leaves open.

    Parameters
    ----------
    n_basis : int
        Basis functions per DoF (>= 2).
    width_scale : float
        Basis width as a multiple of :func:`tea_cosim.promp.default_width` (> 0).
    ridge : float
        Ridge factor of eq. (6) (>= 0).
    cov_regularizer : float
        Relative covariance regulariser (> 0), see :mod:`tea_cosim.promp`.
    covariance : {"full", "per_dof", "diagonal"}
        Structure kept of each group's weight covariance.
    product : {"weight", "trajectory", "per_step"}
        How the product of the activated primitives is taken (:data:`tea_cosim.promp.PRODUCTS`).
    noise_var : float
        Relative observation noise of the trajectory product (> 0; unused by the other products).
    """

    n_basis: int = 12
    width_scale: float = 1.0
    ridge: float = 1e-6
    cov_regularizer: float = 1e-3
    covariance: str = "full"
    product: str = "weight"
    noise_var: float = 1e-4

    def __post_init__(self):
        if isinstance(self.n_basis, bool) or not isinstance(self.n_basis, (int, np.integer)) or self.n_basis < 2:
            raise InputError(f"Parameter `n_basis`: expected a whole number >= 2, got {self.n_basis!r}")
        object.__setattr__(self, "n_basis", int(self.n_basis))
        for name, allow_zero in (("width_scale", False), ("ridge", True), ("cov_regularizer", False),
                                 ("noise_var", False)):
            v = getattr(self, name)
            try:
                v = float(v)
            except (TypeError, ValueError) as exc:
                raise InputError(f"Parameter `{name}`: expected a number, got {v!r}") from exc
            if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
                raise InputError(f"Parameter `{name}`: must be finite and {'>=' if allow_zero else '>'} 0, got {v!r}")
            object.__setattr__(self, name, v)
        if self.covariance not in COVARIANCES:
            raise InputError(f"Parameter `covariance`: expected one of {list(COVARIANCES)}, got {self.covariance!r}")
        if self.product not in PRODUCTS:
            raise InputError(f"Parameter `product`: expected one of {list(PRODUCTS)}, got {self.product!r}")

    @property
    def width(self):
        """The basis width ``h`` (variance in phase units)."""
        return self.width_scale * default_width(self.n_basis)

    def label(self):
        """A short name, e.g. ``'M=12 h=1x ridge=1e-06 reg=0.001 full weight'``."""
        noise = f" noise={self.noise_var:g}" if self.product == "trajectory" else ""
        return (f"M={self.n_basis} h={self.width_scale:g}x ridge={self.ridge:g} reg={self.cov_regularizer:g} "
                f"{self.covariance} {self.product}{noise}")

    def to_dict(self):
        """The settings as a plain dict."""
        return asdict(self)


#: The settings the rest of the study uses (``PluckingModel.learn``'s defaults, the weight-space product).
DEFAULT_SETTINGS = MethodSettings()


def _check_settings(settings):
    if not isinstance(settings, MethodSettings):
        raise InputError(f"Parameter `settings`: expected a MethodSettings, got {type(settings).__name__}")
    return settings


def learn_with(demonstrations, settings=DEFAULT_SETTINGS, random_state=0):
    """Learn the plucking model from a demonstration set with these settings (no bootstrap, no contextual).

    Parameters
    ----------
    demonstrations : tea_cosim.teacher.DemonstrationSet
        Its ``low`` and ``high`` groups are learned from.
    settings : MethodSettings
    random_state : int or numpy.random.Generator
        Passed to :meth:`~tea_cosim.motion.PluckingModel.learn` (no resampling is done, so it changes nothing).

    Returns
    -------
    tea_cosim.motion.PluckingModel
    """
    s = _check_settings(settings)
    return PluckingModel.learn(demonstrations.low, demonstrations.high, n_basis=s.n_basis, width=s.width,
                               ridge=s.ridge, cov_regularizer=s.cov_regularizer, covariance=s.covariance,
                               n_bootstrap=0, contextual=False, random_state=random_state)


class ProductProbabilistic(Strategy):
    """The proposal with the product taken as ``product`` says (``"weight"`` is :class:`~tea_cosim.motion.Probabilistic`).

    Parameters
    ----------
    product : {"weight", "trajectory", "per_step"}
    noise_var : float
        Relative observation noise of the trajectory product.
    """

    name = "probabilistic"

    def __init__(self, product="weight", noise_var=1e-4):
        if product not in PRODUCTS:
            raise InputError(f"Parameter `product`: expected one of {list(PRODUCTS)}, got {product!r}")
        self.product, self.noise_var = product, float(noise_var)

    def positions(self, model, k, T):
        """Mean of the activated product over T steps.

        Parameters
        ----------
        model : tea_cosim.motion.PluckingModel
        k : float
            Measured stiffness (N/m), which sets the activations.
        T : int
            Motion time (10 Hz steps).

        Returns
        -------
        numpy.ndarray, shape (T, 3)
        """
        a = model.activations(k)
        if self.product == "weight":
            return model.render(combine([model.low, model.high], a), T)
        return model.render_steps(
            lambda n: combined_trajectory([model.low, model.high], a, n, self.product, self.noise_var)[0], T)

    def __repr__(self):
        return f"{type(self).__name__}(product={self.product!r}, noise_var={self.noise_var:g})"


class ProductWithoutRotation(WithoutRotation):
    """Y + Z: :class:`ProductProbabilistic` with theta_x set to 0.

    Parameters
    ----------
    product : {"weight", "trajectory", "per_step"}
    noise_var : float
        Relative observation noise of the trajectory product.
    """

    def __init__(self, product="weight", noise_var=1e-4):
        super().__init__(ProductProbabilistic(product, noise_var))


class ProductVerticalOnly(VerticalOnly):
    """Z: :class:`ProductProbabilistic` with y and theta_x set to 0.

    Parameters
    ----------
    product : {"weight", "trajectory", "per_step"}
    noise_var : float
        Relative observation noise of the trajectory product.
    """

    def __init__(self, product="weight", noise_var=1e-4):
        super().__init__(ProductProbabilistic(product, noise_var))


def strategies_for(settings=DEFAULT_SETTINGS):
    """The paper's four motions (probabilistic, non_probabilistic, y_z, z) with the product of ``settings``.

    Parameters
    ----------
    settings : MethodSettings

    Returns
    -------
    tuple of tea_cosim.motion.Strategy
    """
    s = _check_settings(settings)
    return (ProductProbabilistic(s.product, s.noise_var), NonProbabilistic(),
            ProductWithoutRotation(s.product, s.noise_var), ProductVerticalOnly(s.product, s.noise_var))


# ------------------------------------------------------------------------------------------ candidates
#: The cross-validated grid (every combination is scored).
CV_GRID = {"n_basis": (8, 12, 16, 24, 32), "width_scale": (0.5, 1.0, 2.0), "ridge": (1e-6, 1e-1),
           "cov_regularizer": (1e-4, 1e-3, 1e-2, 1e-1, 1.0), "covariance": COVARIANCES, "product": PRODUCTS}
#: A small grid for the fast mode.
CV_GRID_FAST = {"n_basis": (8, 12), "cov_regularizer": (1e-3, 1e-1), "covariance": ("full", "diagonal"),
                "product": PRODUCTS}


def settings_grid(grid, base=DEFAULT_SETTINGS):
    """Every combination of the values in ``grid`` (the other fields from ``base``).

    Parameters
    ----------
    grid : dict of str to sequence
        Field name of :class:`MethodSettings` -> its candidate values.
    base : MethodSettings

    Returns
    -------
    list of MethodSettings
    """
    names = list(grid)
    unknown = set(names) - set(asdict(base))
    if unknown:
        raise InputError(f"Parameter `grid`: unknown settings {sorted(unknown)}; known: {sorted(asdict(base))}")
    return [replace(base, **dict(zip(names, values))) for values in itertools.product(*(grid[n] for n in names))]


def one_at_a_time(center, grid):
    """``center`` and every setting that differs from it in one field, taking that field's values in ``grid``.

    Parameters
    ----------
    center : MethodSettings
    grid : dict of str to sequence

    Returns
    -------
    list of (str, MethodSettings)
        ``("center", center)`` first, then ``(field, settings)`` for each other value of each field.
    """
    out = [("center", _check_settings(center))]
    for name, values in grid.items():
        for v in values:
            s = replace(center, **{name: v})
            if s != center and all(s != o for _, o in out):
                out.append((name, s))
    return out


# ---------------------------------------------------------------------------------------- cross-validation
def _residual_variance(Y, n_basis, width, ridge):
    """Per-DoF mean squared residual of the ridge fits of Y (n, T, D) (the observation noise of eq. (2))."""
    n, T, D = Y.shape
    phi = normalized_gaussian_basis(np.linspace(0.0, 1.0, T), n_basis, width)
    gram = phi.T @ phi + ridge * np.eye(n_basis)
    W = np.linalg.solve(gram, phi.T @ Y.transpose(1, 0, 2).reshape(T, n * D))
    resid = Y.transpose(1, 0, 2).reshape(T, n * D) - phi @ W
    return np.maximum((resid ** 2).reshape(T, n, D).mean(axis=(0, 1)), 1e-14)


def _log_density(traj, mean, step_cov, full_cov, noise):
    """log N(traj | mean, cov + noise) for a (T, D) trajectory; full_cov (T*D, T*D) DoF-major, or per step."""
    T, D = traj.shape
    if full_cov is not None:
        r = (traj - mean).T.reshape(-1)
        C = full_cov + np.diag(np.repeat(noise, T))
        L = np.linalg.cholesky(0.5 * (C + C.T))
        z = solve_triangular(L, r, lower=True)
        return float(-0.5 * z @ z - np.log(np.diag(L)).sum() - 0.5 * r.size * np.log(2 * np.pi))
    C = step_cov + np.diag(noise)[None]
    L = np.linalg.cholesky(C)
    r = (traj - mean)[..., None]
    z = np.linalg.solve(L, r)[..., 0]
    return float(-0.5 * np.sum(z ** 2) - np.log(np.diagonal(L, axis1=1, axis2=2)).sum()
                 - 0.5 * T * D * np.log(2 * np.pi))


def _weight_log_density(traj, promp, noise):
    """log N(traj | Psi mu, Psi Sigma Psi^T + noise) in the weight space (Woodbury), for a (T, D) trajectory.

    With ``Sigma = L L^T``, ``R`` the diagonal noise and ``G = I + L^T Psi^T R^-1 Psi L`` (D*M square):
    ``log det = log det R + log det G`` and ``r^T C^-1 r = r^T R^-1 r - v^T G^-1 v``, ``v = L^T Psi^T R^-1 r``.
    """
    T, D = traj.shape
    psi = promp.basis(T)
    r = traj.T.reshape(-1) - psi @ promp.weight_mean
    rinv = 1.0 / np.repeat(noise, T)
    L = np.linalg.cholesky(promp.weight_cov)
    PL = psi @ L
    G = np.eye(L.shape[0]) + PL.T @ (rinv[:, None] * PL)
    cg = np.linalg.cholesky(G)
    v = solve_triangular(cg, PL.T @ (rinv * r), lower=True)
    quad = r @ (rinv * r) - v @ v
    logdet = -np.log(rinv).sum() + 2.0 * np.log(np.diag(cg)).sum()
    return float(-0.5 * (quad + logdet + r.size * np.log(2 * np.pi)))


def _fold_timings(low, high):
    """Per left-out demonstration (low then high): (law, T1, T2) learned from the others."""
    everyone = list(low) + list(high)
    out = []
    for i in range(len(everyone)):
        rest = [d for j, d in enumerate(everyone) if j != i]
        lo = [d for j, d in enumerate(low) if j != i]
        hi = [d for j, d in enumerate(high) if j + len(low) != i]
        k = np.array([d.stiffness for d in rest])
        T = np.array([d.motion_time for d in rest], dtype=float)
        # the study's own selection: least MSE of the five; a family that does not converge drops out
        candidates = []
        for family in FAMILIES:
            try:
                candidates.append(fit_all(k, T, families=[family], n_bootstrap=0)[0])
            except SolverError:
                pass
        law = min(candidates, key=lambda c: c.mse)
        k1 = float(np.mean([d.stiffness for d in lo]))
        k2 = float(np.mean([d.stiffness for d in hi]))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ExtrapolationWarning)
            T1, T2 = float(law.predict(k1)), float(law.predict(k2))
        out.append((law, T1, T2))
    return out


def _prepare_sets(demonstration_sets):
    """Per teaching: the padded groups, the learning demonstrations and the folds' timing laws."""
    sets = list(demonstration_sets)
    if not sets:
        raise InputError("Parameter `demonstration_sets`: need at least one demonstration set")
    prepared = []
    for ds in sets:
        low, high = list(ds.low), list(ds.high)
        if len(low) < 3 or len(high) < 3:
            raise InputError(f"Parameter `demonstration_sets`: each group needs >= 3 demonstrations for leave-one-"
                             f"out, got {len(low)} and {len(high)}")
        everyone = low + high
        length = max(d.motion_time for d in everyone)
        Y = {"low": _prepare(low, length), "high": _prepare(high, length)}
        prepared.append((Y, len(low), everyone, _fold_timings(low, high)))
    return prepared


def _scores(prepared, candidates):
    """Summed leave-one-out log-likelihood of each candidate over the prepared teachings, shape (n,)."""
    totals = np.zeros(len(candidates))
    for Y, n_low, everyone, timings in prepared:
        for c_index, s in enumerate(candidates):
            fit = lambda arr: ProMP.fit(arr, n_basis=s.n_basis, width=s.width, ridge=s.ridge,  # noqa: E731
                                        cov_regularizer=s.cov_regularizer, covariance=s.covariance)
            full = {g: fit(Y[g]) for g in Y}
            noise_full = {g: _residual_variance(Y[g], s.n_basis, s.width, s.ridge) for g in Y}
            for i, d in enumerate(everyone):
                group, j = ("low", i) if i < n_low else ("high", i - n_low)
                rest = np.delete(Y[group], j, axis=0)
                prims = dict(full)
                prims[group] = fit(rest)
                noise = dict(noise_full)
                noise[group] = _residual_variance(rest, s.n_basis, s.width, s.ridge)
                law, T1, T2 = timings[i]
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", ExtrapolationWarning)
                    a1, a2 = activations_for(d.stiffness, law, T1, T2)
                a = np.array([a1, a2])
                obs = a1 * noise["low"] + a2 * noise["high"]
                pair = [prims["low"], prims["high"]]
                if s.product == "weight":
                    ll = _weight_log_density(Y[group][j], combine(pair, a), obs)
                elif s.product == "trajectory":
                    mean, cov = trajectory_product(pair, a, noise_var=s.noise_var)
                    ll = _log_density(Y[group][j], mean, None, cov, obs)
                else:
                    mean, step_cov = combined_trajectory(pair, a, product="per_step")
                    ll = _log_density(Y[group][j], mean, step_cov, None, obs)
                totals[c_index] += ll
    return totals


def cross_validate(demonstration_sets, candidates):
    """Leave-one-out log-likelihood of the taught learning demonstrations under each candidate's combination.

    Parameters
    ----------
    demonstration_sets : sequence of tea_cosim.teacher.DemonstrationSet
        One or more teachings; only their ``low`` and ``high`` groups are read (never ``heldout``). The score of
        a candidate is the sum over teachings and folds.
    candidates : sequence of MethodSettings

    Returns
    -------
    pandas.DataFrame
        One row per candidate, best first: the settings' fields, ``label``, ``candidate`` (its index in
        ``candidates``), ``log_likelihood`` (summed over all
        folds, nats), ``per_demo`` (its mean per left-out demonstration), ``delta`` (best's total minus this
        one's, >= 0) and ``n_folds``.
    """
    import pandas as pd

    candidates = [_check_settings(c) for c in candidates]
    prepared = _prepare_sets(demonstration_sets)
    if not candidates:
        raise InputError("Parameter `candidates`: need at least one candidate")
    totals = _scores(prepared, candidates)
    n_folds = sum(len(p[2]) for p in prepared)
    rows = [dict(s.to_dict(), label=s.label(), candidate=i, log_likelihood=float(t), per_demo=float(t / n_folds),
                 n_folds=n_folds) for i, (s, t) in enumerate(zip(candidates, totals))]
    table = pd.DataFrame(rows).sort_values("log_likelihood", ascending=False, kind="stable").reset_index(drop=True)
    table["delta"] = table["log_likelihood"].iloc[0] - table["log_likelihood"]
    return table


def select_settings(demonstration_sets, grid=None, start=DEFAULT_SETTINGS, max_passes=3, progress=False):
    """Choose the settings by cross-validated log-likelihood, one field at a time until nothing improves.

    From ``start``, each field in turn takes the value of ``grid`` that scores best with the others held
    (:func:`cross_validate`); passes repeat until a whole pass changes nothing (or ``max_passes``). A full
    factorial of :data:`CV_GRID` has 810 candidates; this search scores a few dozen, and every candidate it
    scored is in the returned table.

    Parameters
    ----------
    demonstration_sets : sequence of tea_cosim.teacher.DemonstrationSet
        Only their learning groups are read.
    grid : dict of str to sequence, optional
        Candidate values per field; :data:`CV_GRID` by default.
    start : MethodSettings
        Where the search starts (the study's defaults).
    max_passes : int
        At most this many passes over the fields (>= 1).
    progress : bool
        Show a tqdm bar of the candidates scored.

    Returns
    -------
    dict
        ``best`` (MethodSettings), ``table`` (pandas.DataFrame of every scored candidate, best first, as
        :func:`cross_validate` returns), ``margins`` (pandas.DataFrame: per field, the best value, the runner-up
        value with the others at ``best``, and ``delta``, how many nats of summed log-likelihood the runner-up
        loses), ``passes`` (int).
    """
    import pandas as pd

    grid = dict(CV_GRID if grid is None else grid)
    if isinstance(max_passes, bool) or not isinstance(max_passes, (int, np.integer)) or max_passes < 1:
        raise InputError(f"Parameter `max_passes`: expected a whole number >= 1, got {max_passes!r}")
    settings_grid(grid, start)  # validates the field names
    sets = list(demonstration_sets)
    scores = {}
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(unit="candidate", desc="cross-validation")

    prepared = _prepare_sets(sets)

    def score(candidates):
        new = [c for c in candidates if c not in scores]
        for c in new:
            scores[c] = float(_scores(prepared, [c])[0])
            if bar is not None:
                bar.update(1)
        return [scores[c] for c in candidates]

    best = _check_settings(start)
    passes = 0
    for passes in range(1, int(max_passes) + 1):
        changed = False
        for name, values in grid.items():
            candidates = [replace(best, **{name: v}) for v in values]
            if best not in candidates:
                candidates.append(best)
            values_ll = score(candidates)
            winner = candidates[int(np.argmax(values_ll))]
            if scores[winner] > scores[best]:
                best, changed = winner, True
        if not changed:
            break
    rows = []
    for name, values in grid.items():
        others = [replace(best, **{name: v}) for v in values]
        others = [o for o in others if o != best]
        if not others:
            continue
        lls = score(others)
        j = int(np.argmax(lls))
        rows.append({"setting": name, "best": getattr(best, name), "runner_up": getattr(others[j], name),
                     "delta": scores[best] - lls[j]})
    if bar is not None:
        bar.close()
    table = pd.DataFrame([dict(s.to_dict(), label=s.label(), log_likelihood=ll) for s, ll in scores.items()])
    table = table.sort_values("log_likelihood", ascending=False, kind="stable").reset_index(drop=True)
    table["delta"] = table["log_likelihood"].iloc[0] - table["log_likelihood"]
    return {"best": best, "table": table, "margins": pd.DataFrame(rows), "passes": passes}
