"""Probabilistic Movement Primitives: basis, learning, conditioning, combination and blending.

This module is the Gaussian algebra of ProMPs (Paraschos et al. 2013 and 2018, refs. [19] and [21] of
Motokura et al. 2020, "Plucking Motions for Tea Harvesting Robots Using Probabilistic Movement Primitives").
It knows nothing about tea: a trajectory is any ``(T, D)`` array of ``D`` degrees of freedom (DoFs)
sampled at ``T`` time steps.

Equation numbers in comments refer to Motokura et al. 2020, counted in order of appearance:
(2) tau = Phi w + eps, (3) the basis matrix, (4)-(5) the normalised Gaussian basis, (6) ridge weights,
(7) the Gaussian over weights, (8)-(9) the trajectory distribution, (11)-(13) the combination
(product of activated distributions).

Conventions
-----------
Phase
    A motion of ``T`` steps ``t = 0 .. T-1`` is evaluated at phase ``z = t / (T - 1)`` in ``[0, 1]``, so the
    same primitive can be rendered at any motion time (the paper's motion time T is a number of steps).
Weight ordering (DoF-major)
    ``w = [w_dof0 (M), w_dof1 (M), ...]``, shape ``(D*M,)``; the covariance keeps the cross-DoF blocks.
Trajectory vector ordering (DoF-major)
    ``tau = [y_0(0..T-1), y_1(0..T-1), ...]``, shape ``(T*D,)``; the block-diagonal basis is
    ``Psi = kron(I_D, Phi)`` of shape ``(T*D, D*M)``.
Covariance regulariser
    A sample covariance of ``n`` weight vectors has rank ``<= n - 1``, usually less than ``D*M``. Every learned
    covariance is symmetrised and gets ``cov_regularizer * s_d`` added to the diagonal of DoF ``d``'s block,
    with ``s_d`` the mean weight variance of that DoF (``max(s_d, 1e-12)``). Being relative per DoF, the
    regulariser does not depend on the units of a DoF (metres or radians). The default ``1e-3`` adds about
    0.1 % to the variances, which is negligible for sampling, but it matters for :func:`combine`: eq. (12)
    weighs each direction of weight space by its precision, and with a few demonstrations the directions the
    demonstrations do not span are known only through the regulariser. Values much below ``1e-3`` let the
    demonstration noise in those directions decide the combined mean (it can then leave the range of the
    two primitives); larger values move the product towards the plain average of :func:`mean_combination`.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence

import numpy as np
from scipy.linalg import cho_factor, cho_solve, LinAlgError
from scipy.special import softmax

from ._validation import as_finite_array, as_generator, check_positive
from .errors import InputError, SolverError

__all__ = [
    "phase_grid",
    "default_width",
    "basis_centers",
    "normalized_gaussian_basis",
    "ProMP",
    "combine",
    "mean_combination",
    "blend",
    "PRODUCTS",
    "trajectory_product",
    "step_product",
    "combined_trajectory",
    "shift_to_origin",
    "pad_to_length",
    "ContextualProMP",
]

#: Floor on the per-DoF weight variance used to scale the regulariser (a DoF that never varies).
_VARIANCE_FLOOR = 1e-12
#: Tolerance on the sum of the activations of :func:`combine` and :func:`mean_combination`.
ACTIVATION_SUM_TOL = 1e-9


# ----------------------------------------------------------------------------------------------- checks
def _check_int(value, name, minimum):
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InputError(f"Parameter `{name}`: expected an integer >= {minimum}, got {value!r}")
    if value < minimum:
        raise InputError(f"Parameter `{name}`: must be >= {minimum}, got {value!r}")
    return int(value)


def _symmetrize(cov):
    return 0.5 * (cov + np.swapaxes(cov, -1, -2))


def _regularize(cov, n_dofs, rel):
    """Symmetrise ``cov`` (K, K) and add the per-DoF relative ridge described in the module docstring."""
    cov = _symmetrize(cov)
    n_basis = cov.shape[0] // n_dofs
    scale = np.maximum(np.diag(cov).reshape(n_dofs, n_basis).mean(axis=1), _VARIANCE_FLOOR)
    return cov + np.diag(np.repeat(rel * scale, n_basis))


# ----------------------------------------------------------------------------------------------- basis
def phase_grid(motion_time):
    """Phase of each of ``motion_time`` steps, ``z = t / (T - 1)``.

    Parameters
    ----------
    motion_time : int
        Number of time steps ``T >= 2``.

    Returns
    -------
    numpy.ndarray, shape (T,)
        Phases from 0 to 1 inclusive.

    Examples
    --------
    >>> phase_grid(5)
    array([0.  , 0.25, 0.5 , 0.75, 1.  ])
    """
    motion_time = _check_int(motion_time, "motion_time", 2)
    return np.linspace(0.0, 1.0, motion_time)


def basis_centers(n_basis):
    """Centres ``c_i`` of the basis functions: ``n_basis`` points uniformly spaced over ``[0, 1]``.

    Parameters
    ----------
    n_basis : int
        Number of basis functions ``M >= 2``.

    Returns
    -------
    numpy.ndarray, shape (M,)
    """
    n_basis = _check_int(n_basis, "n_basis", 2)
    return np.linspace(0.0, 1.0, n_basis)


def default_width(n_basis):
    """Default width ``h`` of the basis functions: ``h = 0.5 * dc**2`` with ``dc = 1 / (M - 1)``.

    ``h`` is the variance of each Gaussian in phase units (eq. (5)), so each Gaussian has a standard deviation
    of ``0.71 dc``: neighbours cross at 78 % of their peak, smooth enough for a 10 Hz hand motion while
    keeping ``Phi^T Phi`` well conditioned.

    Parameters
    ----------
    n_basis : int
        Number of basis functions ``M >= 2``.

    Returns
    -------
    float
    """
    n_basis = _check_int(n_basis, "n_basis", 2)
    return 0.5 / (n_basis - 1) ** 2


def normalized_gaussian_basis(phase, n_basis, width=None):
    """Normalised Gaussian basis functions evaluated at given phases (eqs. (4), (5)).

    ``b_i(z) = exp(-(z - c_i)**2 / (2 h))`` and ``Phi_i(z) = b_i(z) / sum_j b_j(z)``, with centres ``c_i``
    uniformly spaced over ``[0, 1]`` (:func:`basis_centers`). Phases outside ``[0, 1]`` are accepted
    (extrapolation). The normalisation is computed as a softmax, which stays exact where every ``b_i``
    underflows.

    Parameters
    ----------
    phase : array_like, shape (n_steps,)
        Phases ``z``; normally ``t / (T - 1)`` for steps ``t = 0 .. T-1``.
    n_basis : int
        Number of basis functions ``M >= 2``.
    width : float, optional
        Variance ``h`` of each Gaussian in phase units; default :func:`default_width`.

    Returns
    -------
    numpy.ndarray, shape (n_steps, M)
        ``Phi``; every row sums to 1.

    Examples
    --------
    >>> Phi = normalized_gaussian_basis(phase_grid(25), n_basis=8)
    >>> Phi.shape, bool(np.allclose(Phi.sum(axis=1), 1.0))
    ((25, 8), True)
    """
    z = as_finite_array(phase, "phase", ndim=1)
    centers = basis_centers(n_basis)
    h = default_width(n_basis) if width is None else check_positive(width, "width")
    return softmax(-((z[:, None] - centers[None, :]) ** 2) / (2.0 * h), axis=1)


def _ridge_weights(trajectories, n_basis, width, ridge):
    """Ridge weights of demonstrations sharing one length (eq. (6)).

    trajectories (n, T, D) -> weights (n, D*M), DoF-major.
    """
    n, T, D = trajectories.shape
    phi = normalized_gaussian_basis(np.linspace(0.0, 1.0, T), n_basis, width)
    gram = phi.T @ phi + ridge * np.eye(n_basis)
    try:
        factor = cho_factor(gram)
    except LinAlgError as exc:
        raise SolverError(
            f"ridge regression: Phi^T Phi + ridge I is not positive definite for T = {T}, "
            f"n_basis = {n_basis}; increase `ridge` (got {ridge})"
        ) from exc
    # One factorisation for all demonstrations and DoFs: right-hand sides (M, n*D).
    rhs = phi.T @ trajectories.transpose(1, 0, 2).reshape(T, n * D)
    w = cho_solve(factor, rhs).reshape(n_basis, n, D)
    return w.transpose(1, 2, 0).reshape(n, D * n_basis)


# ----------------------------------------------------------------------------------------------- ProMP
class ProMP:
    """A ProMP: a Gaussian over basis weights of ``D`` jointly modelled DoFs (eqs. (2)-(9)).

    Instances are immutable; the operations return new primitives.

    Parameters
    ----------
    weight_mean : array_like, shape (D*M,)
        Mean ``mu_w`` of the weights, DoF-major.
    weight_cov : array_like, shape (D*M, D*M)
        Covariance ``Sigma_w``; symmetrised, must be positive definite.
    n_basis : int
        Number of basis functions per DoF ``M``.
    n_dofs : int
        Number of DoFs ``D``.
    motion_time : int
        Number of steps the primitive was learned at (default rendering length).
    width : float, optional
        Basis width ``h``; default :func:`default_width`.
    ridge : float or None, optional
        Ridge factor ``lambda`` used to learn the weights (``None`` for a primitive not learned directly, such
        as a combination of primitives learned with different ridges).

    Attributes
    ----------
    n_basis, n_dofs, width, ridge, motion_time
        As above.
    weight_mean : numpy.ndarray, shape (D*M,)
        Read-only.
    weight_cov : numpy.ndarray, shape (D*M, D*M)
        Read-only.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> t = np.linspace(0, 1, 30)
    >>> demos = np.stack([np.c_[a * t, a * t**2] for a in rng.normal(1.0, 0.1, 5)])
    >>> p = ProMP.fit(demos, n_basis=6)
    >>> p.mean_trajectory().shape, p.sample(3, motion_time=40, random_state=1).shape
    ((30, 2), (3, 40, 2))
    """

    def __init__(self, weight_mean, weight_cov, *, n_basis, n_dofs, motion_time, width=None, ridge=None):
        self._n_basis = _check_int(n_basis, "n_basis", 2)
        self._n_dofs = _check_int(n_dofs, "n_dofs", 1)
        self._motion_time = _check_int(motion_time, "motion_time", 2)
        self._width = default_width(self._n_basis) if width is None else check_positive(width, "width")
        self._ridge = None if ridge is None else check_positive(ridge, "ridge", allow_zero=True)
        K = self._n_basis * self._n_dofs
        mean = as_finite_array(weight_mean, "weight_mean", shape=(K,)).copy()
        cov = _symmetrize(as_finite_array(weight_cov, "weight_cov", shape=(K, K)))
        try:
            self._chol = np.linalg.cholesky(cov)
        except np.linalg.LinAlgError as exc:
            raise InputError("Parameter `weight_cov`: must be symmetric positive definite") from exc
        for arr in (mean, cov, self._chol):
            arr.flags.writeable = False
        self._mean = mean
        self._cov = cov

    # --- attributes
    n_basis = property(lambda self: self._n_basis, doc="Number of basis functions per DoF ``M``.")
    n_dofs = property(lambda self: self._n_dofs, doc="Number of DoFs ``D``.")
    width = property(lambda self: self._width, doc="Basis width ``h`` (variance in phase units).")
    ridge = property(lambda self: self._ridge, doc="Ridge factor ``lambda`` of eq. (6), or None.")
    motion_time = property(lambda self: self._motion_time, doc="Steps the primitive was learned at.")
    weight_mean = property(lambda self: self._mean, doc="``mu_w``, shape (D*M,), read-only.")
    weight_cov = property(lambda self: self._cov, doc="``Sigma_w``, shape (D*M, D*M), read-only.")

    def __repr__(self):
        return (
            f"ProMP(n_dofs={self._n_dofs}, n_basis={self._n_basis}, width={self._width:.4g}, "
            f"motion_time={self._motion_time}, ridge={self._ridge})"
        )

    def _like(self, mean, cov, motion_time=None):
        return ProMP(
            mean, cov, n_basis=self._n_basis, n_dofs=self._n_dofs, width=self._width, ridge=self._ridge,
            motion_time=self._motion_time if motion_time is None else motion_time,
        )

    def _phi(self, motion_time):
        T = self._motion_time if motion_time is None else _check_int(motion_time, "motion_time", 2)
        return normalized_gaussian_basis(np.linspace(0.0, 1.0, T), self._n_basis, self._width)

    # --- learning
    @classmethod
    def fit(cls, trajectories, n_basis=10, width=None, ridge=1e-6, cov_regularizer=1e-3, covariance="full"):
        """Learn a ProMP from demonstrations of equal length (eqs. (6), (7)).

        Each demonstration gets ridge weights ``w = (Phi^T Phi + lambda I)^-1 Phi^T tau`` (eq. (6), computed with
        a Cholesky solve); the weights are then summarised by their sample mean and unbiased sample covariance
        (eq. (7)), regularised as described in the module docstring.

        Parameters
        ----------
        trajectories : array_like, shape (n_demos, T, D)
            Demonstrations, all ``T`` steps long (pad them first, see :func:`pad_to_length`).
        n_basis : int, optional
            Basis functions per DoF ``M >= 2``.
        width : float, optional
            Basis width ``h``; default :func:`default_width`.
        ridge : float, optional
            Ridge factor ``lambda >= 0`` of eq. (6).
        cov_regularizer : float, optional
            Relative diagonal regulariser of the weight covariance, ``> 0``.
        covariance : {"full", "per_dof", "diagonal"}, optional
            Structure kept of the sample covariance: all of it (cross-DoF blocks included, the default), the DoFs'
            own blocks only, or the variances only. The paper does not say which; with few demonstrations the
            choice moves the probabilistic combination (notebook 03).

        Returns
        -------
        ProMP
            With ``motion_time = T``.

        Raises
        ------
        InputError
            Non-finite values, wrong shape, fewer than 2 demonstrations or fewer than 2 steps.
        SolverError
            ``Phi^T Phi + lambda I`` is singular (``ridge = 0`` with fewer steps than basis functions).

        Examples
        --------
        >>> t = np.linspace(0, 1, 20)[:, None]
        >>> p = ProMP.fit(np.stack([t, 1.1 * t, 0.9 * t]), n_basis=5)
        >>> p.n_dofs, p.motion_time, p.weight_cov.shape
        (1, 20, (5, 5))
        """
        if isinstance(trajectories, Sequence) and not isinstance(trajectories, (str, bytes)):
            shapes = sorted({np.shape(tr) for tr in trajectories})
            if len(shapes) > 1:
                raise InputError(
                    f"Parameter `trajectories`: demonstrations differ in shape {shapes}; all must be (T, D) with "
                    "the same T and D (align lengths with pad_to_length)"
                )
        Y = as_finite_array(trajectories, "trajectories", ndim=3)
        n, T, D = Y.shape
        if n < 2:
            raise InputError(f"Parameter `trajectories`: need at least 2 demonstrations, got {n}")
        if T < 2:
            raise InputError(f"Parameter `trajectories`: need at least 2 time steps, got {T}")
        if D < 1:
            raise InputError("Parameter `trajectories`: need at least 1 DoF, got 0")
        n_basis = _check_int(n_basis, "n_basis", 2)
        h = default_width(n_basis) if width is None else check_positive(width, "width")
        ridge = check_positive(ridge, "ridge", allow_zero=True)
        rel = check_positive(cov_regularizer, "cov_regularizer")
        W = _ridge_weights(Y, n_basis, h, ridge)
        # eq. (7): p(w) = N(mu_w, Sigma_w)
        sample = np.cov(W, rowvar=False).reshape(D * n_basis, D * n_basis)
        if covariance == "per_dof":
            sample = sample * np.kron(np.eye(D), np.ones((n_basis, n_basis)))
        elif covariance == "diagonal":
            sample = np.diag(np.diag(sample))
        elif covariance != "full":
            raise InputError(
                f"Parameter `covariance`: expected 'full', 'per_dof' or 'diagonal', got {covariance!r}"
            )
        cov = _regularize(sample, D, rel)
        return cls(W.mean(axis=0), cov, n_basis=n_basis, n_dofs=D, width=h, ridge=ridge, motion_time=T)

    # --- rendering
    def basis(self, motion_time=None):
        """Block-diagonal basis ``Psi = kron(I_D, Phi)`` (eq. (3) for every DoF).

        Parameters
        ----------
        motion_time : int, optional
            Steps ``T``; default :attr:`motion_time`.

        Returns
        -------
        numpy.ndarray, shape (T*D, D*M)
            Row ``d*T + t`` (DoF-major trajectory), column ``d*M + m`` (DoF-major weights).
        """
        return np.kron(np.eye(self._n_dofs), self._phi(motion_time))

    def trajectory_distribution(self, motion_time=None, noise_var=0.0):
        """Gaussian over whole trajectories, ``N(Psi mu_w, Psi Sigma_w Psi^T + sigma^2 I)`` (eqs. (8), (9)).

        Parameters
        ----------
        motion_time : int, optional
            Steps ``T`` to render at (the basis is evaluated at ``T`` phases); default :attr:`motion_time`.
        noise_var : float, optional
            Observation noise variance ``sigma^2 >= 0`` of eq. (2), added to the diagonal.

        Returns
        -------
        mean : numpy.ndarray, shape (T, D)
        cov : numpy.ndarray, shape (T*D, T*D)
            DoF-major ordering (entry ``d*T + t``).

        Examples
        --------
        >>> t = np.linspace(0, 1, 20)[:, None]
        >>> mean, cov = ProMP.fit(np.stack([t, 1.1 * t]), n_basis=5).trajectory_distribution(motion_time=7)
        >>> mean.shape, cov.shape
        ((7, 1), (7, 7))
        """
        noise_var = check_positive(noise_var, "noise_var", allow_zero=True)
        phi = self._phi(motion_time)
        T, M, D = phi.shape[0], self._n_basis, self._n_dofs
        mean = phi @ self._mean.reshape(D, M).T
        # Block (d, e) of Psi Sigma Psi^T is Phi Sigma_de Phi^T: never build the (T*D, D*M) Psi.
        cov = np.einsum("tm,dmen,sn->dtes", phi, self._cov.reshape(D, M, D, M), phi).reshape(D * T, D * T)
        cov = _symmetrize(cov) + noise_var * np.eye(D * T)
        return mean, cov

    def mean_trajectory(self, motion_time=None):
        """Mean trajectory ``Psi mu_w``.

        Parameters
        ----------
        motion_time : int, optional
            Steps ``T``; default :attr:`motion_time`.

        Returns
        -------
        numpy.ndarray, shape (T, D)
        """
        return self._phi(motion_time) @ self._mean.reshape(self._n_dofs, self._n_basis).T

    def mean_at_phases(self, phases):
        """Mean trajectory at given phases, ``Psi(phases) mu_w``.

        Parameters
        ----------
        phases : array_like, shape (T,)
            Phases in [0, 1] (0 the start, 1 the end of the learned length).

        Returns
        -------
        numpy.ndarray, shape (T, D)
        """
        z = as_finite_array(phases, "phases", ndim=1)
        if z.size < 1 or z.min() < 0 or z.max() > 1:
            raise InputError(f"Parameter `phases`: expected values in [0, 1], got range "
                             f"[{z.min() if z.size else 'empty'}, {z.max() if z.size else 'empty'}]")
        phi = normalized_gaussian_basis(z, self._n_basis, self._width)
        return phi @ self._mean.reshape(self._n_dofs, self._n_basis).T

    def step_covariances(self, motion_time=None):
        """Covariance between the DoFs at each step, ``Psi_t Sigma_w Psi_t^T``.

        Parameters
        ----------
        motion_time : int, optional
            Steps ``T``; default :attr:`motion_time`.

        Returns
        -------
        numpy.ndarray, shape (T, D, D)
        """
        phi = self._phi(motion_time)
        D, M = self._n_dofs, self._n_basis
        return _symmetrize(np.einsum("tm,dmen,tn->tde", phi, self._cov.reshape(D, M, D, M), phi))

    def std_trajectory(self, motion_time=None, noise_var=0.0):
        """Standard deviation of each DoF at each step.

        Parameters
        ----------
        motion_time : int, optional
            Steps ``T``; default :attr:`motion_time`.
        noise_var : float, optional
            Observation noise variance added to the variances.

        Returns
        -------
        numpy.ndarray, shape (T, D)
        """
        noise_var = check_positive(noise_var, "noise_var", allow_zero=True)
        var = np.diagonal(self.step_covariances(motion_time), axis1=1, axis2=2)
        return np.sqrt(np.maximum(var, 0.0) + noise_var)

    def sample(self, n_samples, motion_time=None, random_state=None):
        """Draw trajectories by sampling weights ``w ~ N(mu_w, Sigma_w)``.

        Parameters
        ----------
        n_samples : int
            Number of trajectories ``n >= 1``.
        motion_time : int, optional
            Steps ``T``; default :attr:`motion_time`.
        random_state : numpy.random.Generator or int or None
            Source of randomness (``None``: fresh entropy, not reproducible).

        Returns
        -------
        numpy.ndarray, shape (n, T, D)

        Examples
        --------
        >>> t = np.linspace(0, 1, 20)[:, None]
        >>> ProMP.fit(np.stack([t, 1.1 * t]), n_basis=5).sample(4, random_state=0).shape
        (4, 20, 1)
        """
        n = _check_int(n_samples, "n_samples", 1)
        rng = as_generator(random_state)
        phi = self._phi(motion_time)
        w = self._mean + rng.standard_normal((n, self._mean.size)) @ self._chol.T
        return np.einsum("tm,ndm->ntd", phi, w.reshape(n, self._n_dofs, self._n_basis))

    # --- conditioning
    def condition(self, phase_or_step, value, var, dofs=None, motion_time=None):
        """Condition on a via-point: the DoFs ``dofs`` pass through ``value`` with noise ``var`` (ref. [19]).

        With ``H`` the rows of ``Psi`` at the via-point and ``S = H Sigma H^T + R``, the gain is
        ``K = Sigma H^T S^-1`` (a Cholesky solve), ``mu' = mu + K (value - H mu)`` and
        ``Sigma' = (I - K H) Sigma (I - K H)^T + K R K^T`` (Joseph form, which stays symmetric positive
        definite even for a tiny ``var``).

        Parameters
        ----------
        phase_or_step : int or float
            An ``int`` is a step ``0 .. T-1`` of ``motion_time`` (default :attr:`motion_time`); a ``float``
            is a phase in ``[0, 1]``.
        value : float or array_like, shape (q,)
            Via-point value of each conditioned DoF.
        var : float or array_like, shape (q,) or (q, q)
            Observation noise variance ``R`` (scalar, per DoF, or a full SPD matrix), ``> 0``.
        dofs : sequence of int, optional
            Indices of the ``q`` conditioned DoFs; default all ``D``.
        motion_time : int, optional
            Steps used to turn an integer step into a phase.

        Returns
        -------
        ProMP
            The conditioned primitive (same basis and motion time).

        Examples
        --------
        >>> t = np.linspace(0, 1, 20)[:, None]
        >>> p = ProMP.fit(np.stack([t, 1.2 * t, 0.8 * t]), n_basis=5).condition(1.0, [2.0], 1e-10)
        >>> round(float(p.mean_trajectory()[-1, 0]), 6)
        2.0
        """
        D, M = self._n_dofs, self._n_basis
        if isinstance(phase_or_step, bool):
            raise InputError(f"Parameter `phase_or_step`: expected an int step or a float phase, got {phase_or_step!r}")
        if isinstance(phase_or_step, numbers.Integral):
            T = self._motion_time if motion_time is None else _check_int(motion_time, "motion_time", 2)
            if not 0 <= phase_or_step <= T - 1:
                raise InputError(f"Parameter `phase_or_step`: step must be in [0, {T - 1}], got {phase_or_step}")
            z = phase_or_step / (T - 1)
        else:
            z = float(as_finite_array(phase_or_step, "phase_or_step", shape=()))
            if not 0.0 <= z <= 1.0:
                raise InputError(f"Parameter `phase_or_step`: phase must be in [0, 1], got {z}")
        if dofs is None:
            dofs = list(range(D))
        else:
            dofs = [_check_int(d, "dofs", 0) for d in np.atleast_1d(dofs).tolist()]
            if any(d >= D for d in dofs) or len(set(dofs)) != len(dofs) or not dofs:
                raise InputError(f"Parameter `dofs`: expected distinct indices in [0, {D - 1}], got {dofs}")
        q = len(dofs)
        v = as_finite_array(value, "value").reshape(-1)
        if v.size != q:
            raise InputError(f"Parameter `value`: expected {q} value(s) for dofs {dofs}, got {v.size}")
        R = as_finite_array(var, "var")
        if R.ndim == 0:
            R = np.full(q, float(R))
        if R.ndim == 1:
            if R.shape != (q,) or np.any(R <= 0):
                raise InputError(f"Parameter `var`: must be {q} variance(s) > 0, got {np.asarray(var).tolist()}")
            R = np.diag(R)
        elif R.shape != (q, q):
            raise InputError(f"Parameter `var`: expected a scalar, shape ({q},) or ({q}, {q}), got {R.shape}")
        R = _symmetrize(R)
        if R.shape == (q, q) and np.any(np.linalg.eigvalsh(R) <= 0):
            raise InputError("Parameter `var`: covariance must be positive definite")
        phi = normalized_gaussian_basis(np.array([z]), M, self._width)[0]
        H = np.zeros((q, D * M))
        for j, d in enumerate(dofs):
            H[j, d * M:(d + 1) * M] = phi
        HS = H @ self._cov
        factor = cho_factor(_symmetrize(HS @ H.T) + R)
        K = cho_solve(factor, HS).T
        mean = self._mean + K @ (v - H @ self._mean)
        A = np.eye(D * M) - K @ H
        cov = _symmetrize(A @ self._cov @ A.T + K @ R @ K.T)
        return self._like(mean, cov)

    # --- serialisation
    def to_dict(self):
        """Plain-Python (JSON-ready) description of the primitive.

        Returns
        -------
        dict
            Keys ``kind``, ``version``, ``n_basis``, ``n_dofs``, ``width``, ``ridge``, ``motion_time``,
            ``weight_mean`` (list, D*M) and ``weight_cov`` (list of D*M lists).
        """
        return {
            "kind": "tea_cosim.ProMP",
            "version": 1,
            "n_basis": self._n_basis,
            "n_dofs": self._n_dofs,
            "width": self._width,
            "ridge": self._ridge,
            "motion_time": self._motion_time,
            "weight_mean": self._mean.tolist(),
            "weight_cov": self._cov.tolist(),
        }

    @classmethod
    def from_dict(cls, data):
        """Rebuild a primitive from :meth:`to_dict` output (validated as in the constructor).

        Parameters
        ----------
        data : dict

        Returns
        -------
        ProMP

        Examples
        --------
        >>> t = np.linspace(0, 1, 20)[:, None]
        >>> p = ProMP.fit(np.stack([t, 1.1 * t]), n_basis=5)
        >>> bool(np.array_equal(ProMP.from_dict(p.to_dict()).weight_cov, p.weight_cov))
        True
        """
        if not isinstance(data, dict) or data.get("kind") != "tea_cosim.ProMP":
            raise InputError("Parameter `data`: not a dict made by ProMP.to_dict (missing kind 'tea_cosim.ProMP')")
        if data.get("version") != 1:
            raise InputError(f"Parameter `data`: unsupported version {data.get('version')!r}, expected 1")
        keys = ("n_basis", "n_dofs", "width", "ridge", "motion_time", "weight_mean", "weight_cov")
        missing = [k for k in keys if k not in data]
        if missing:
            raise InputError(f"Parameter `data`: missing key(s) {missing}")
        return cls(
            data["weight_mean"], data["weight_cov"], n_basis=data["n_basis"], n_dofs=data["n_dofs"],
            width=data["width"], ridge=data["ridge"], motion_time=data["motion_time"],
        )


# ----------------------------------------------------------------------------------------------- products
def _check_compatible(primitives):
    if isinstance(primitives, ProMP) or not isinstance(primitives, Sequence) or len(primitives) == 0:
        raise InputError("Parameter `primitives`: expected a non-empty sequence of ProMP")
    for i, p in enumerate(primitives):
        if not isinstance(p, ProMP):
            raise InputError(f"Parameter `primitives`: item {i} is a {type(p).__name__}, not a ProMP")
    first = primitives[0]
    for i, p in enumerate(primitives[1:], start=1):
        for attr in ("n_basis", "n_dofs"):
            if getattr(p, attr) != getattr(first, attr):
                raise InputError(
                    f"Parameter `primitives`: primitive {i} has {attr} = {getattr(p, attr)}, primitive 0 has "
                    f"{getattr(first, attr)}; combination needs the same basis"
                )
        if not np.isclose(p.width, first.width, rtol=1e-12, atol=0.0):
            raise InputError(
                f"Parameter `primitives`: primitive {i} has width = {p.width:.6g}, primitive 0 has "
                f"{first.width:.6g}; combination needs the same basis"
            )


def _check_activations(activations, n):
    a = as_finite_array(activations, "activations", ndim=1)
    if a.size != n:
        raise InputError(f"Parameter `activations`: expected {n} activation(s), one per primitive, got {a.size}")
    if np.any((a < 0) | (a > 1)):
        raise InputError(f"Parameter `activations`: each must be in [0, 1], got {a.tolist()}")
    if abs(a.sum() - 1.0) > ACTIVATION_SUM_TOL:
        raise InputError(f"Parameter `activations`: must sum to 1 (within {ACTIVATION_SUM_TOL}), got sum {a.sum()!r}")
    return a


def _result_motion_time(primitives, motion_time):
    if motion_time is not None:
        return _check_int(motion_time, "motion_time", 2)
    times = sorted({p.motion_time for p in primitives})
    if len(times) > 1:
        raise InputError(
            f"Parameter `motion_time`: the primitives were learned at different motion times {times}; "
            "give the motion time of the result"
        )
    return times[0]


def _common_ridge(primitives):
    ridges = {p.ridge for p in primitives}
    return ridges.pop() if len(ridges) == 1 else None


#: Activations below this are treated as zero in the product (their factor is flat to double precision).
_NEGLIGIBLE_ACTIVATION = 1e-12


def _gaussian_product(means, covs, alphas):
    """Product of activated Gaussians ``prod_i N(mu_i, Sigma_i)^alpha_i`` (eqs. (11)-(13)), batched.

    Parameters
    ----------
    means : ndarray, shape (N, *batch, K)
    covs : ndarray, shape (N, *batch, K, K)
    alphas : ndarray, shape (N, *batch)
        >= 0, with at least one > 0 in every batch entry.

    Returns
    -------
    mean (*batch, K), cov (*batch, K, K)

    Notes
    -----
    Instead of inverting every ``Sigma_i`` (eq. (12)), the factors are folded in covariance form: a running
    ``N(m, C / a)`` times ``N(mu, Sigma / alpha)`` is ``N(m + alpha C S^-1 (mu - m), C S^-1 Sigma)`` with
    ``S = a Sigma + alpha C``. Only the sum ``S`` is solved, which is far better conditioned than the
    regularised, nearly singular ``Sigma_i``; a factor with ``alpha = 0`` is skipped exactly (``p^0 = 1``).
    """
    # an activation this small contributes nothing at double precision, but C / a would overflow: drop it
    alphas = np.where(np.asarray(alphas, dtype=float) < _NEGLIGIBLE_ACTIVATION, 0.0, alphas)
    m = means[0].copy()
    C = covs[0].copy()
    a = np.array(alphas[0], dtype=float)
    K = m.shape[-1]
    for mu, sig, al in zip(means[1:], covs[1:], alphas[1:]):
        both = (a > 0) & (al > 0)
        take_new = (a == 0) & (al > 0)
        S = a[..., None, None] * sig + al[..., None, None] * C
        S = np.where(both[..., None, None], S, np.eye(K))  # placeholder where the formula is not used
        gain = np.linalg.solve(S, np.concatenate([sig, (mu - m)[..., None]], axis=-1))
        C_new = _symmetrize(C @ gain[..., :K])
        m_new = m + al[..., None] * (C @ gain[..., K:])[..., 0]
        m = np.where(both[..., None], m_new, np.where(take_new[..., None], mu, m))
        C = np.where(both[..., None, None], C_new, np.where(take_new[..., None, None], sig, C))
        a = np.where(both, 1.0, np.where(take_new, al, a))
    return m, _symmetrize(C / a[..., None, None])


def combine(primitives, activations, motion_time=None):
    """Probabilistic combination of primitives with fixed activations (eqs. (11)-(13)).

    ``p_new(tau) ∝ prod_i p_i(tau)^alpha_i``, i.e. ``Sigma* = (sum_i alpha_i Sigma_i^-1)^-1`` and
    ``mu* = Sigma* sum_i alpha_i Sigma_i^-1 mu_i``. The product is taken in weight space: when every
    primitive has the same basis ``Psi`` of full column rank, the trajectory distributions are
    ``N(Psi mu_i, Psi Sigma_i Psi^T)`` and their product on the span of ``Psi`` is ``N(Psi mu*, Psi Sigma* Psi^T)``
    with ``mu*, Sigma*`` the product of the weight Gaussians. The trajectory covariances (T*D, T*D) are
    singular when ``T > M``, so eq. (12) cannot be applied to them literally; the weight space is
    smaller (D*M) and well conditioned, and the result can be rendered at any motion time.

    Parameters
    ----------
    primitives : sequence of ProMP, length N
        Primitives with the same ``n_basis``, ``width`` and ``n_dofs``.
    activations : array_like, shape (N,)
        ``alpha_i`` in ``[0, 1]``, summing to 1 within 1e-9 (eq. (14): ``alpha_1 = 1 - alpha_2``).
    motion_time : int, optional
        Motion time of the result (e.g. from the timing law, eq. (10)); default the primitives' common one.

    Returns
    -------
    ProMP

    Examples
    --------
    >>> t = np.linspace(0, 1, 20)[:, None]
    >>> low = ProMP.fit(np.stack([t, 1.1 * t]), n_basis=5)
    >>> high = ProMP.fit(np.stack([3 * t, 3.3 * t]), n_basis=5)
    >>> mid = combine([low, high], [0.5, 0.5], motion_time=30)
    >>> mid.motion_time, bool(np.allclose(combine([low, high], [1, 0]).weight_mean, low.weight_mean))
    (30, True)
    """
    _check_compatible(primitives)
    a = _check_activations(activations, len(primitives))
    T = _result_motion_time(primitives, motion_time)
    mean, cov = _gaussian_product(
        np.stack([p.weight_mean for p in primitives]), np.stack([p.weight_cov for p in primitives]), a
    )
    first = primitives[0]
    return ProMP(mean, cov, n_basis=first.n_basis, n_dofs=first.n_dofs, width=first.width,
                 ridge=_common_ridge(primitives), motion_time=T)


def mean_combination(primitives, activations, motion_time=None):
    """The paper's non-probabilistic comparison: activation-weighted average of the primitives.

    ``mu = sum_i alpha_i mu_i`` (means only, as in Section IV); the covariance, which the paper does not use,
    is the same weighted sum ``sum_i alpha_i Sigma_i`` so that the result is still a valid primitive.

    Parameters
    ----------
    primitives : sequence of ProMP, length N
        Same basis, as for :func:`combine`.
    activations : array_like, shape (N,)
        In ``[0, 1]``, summing to 1.
    motion_time : int, optional
        Motion time of the result; default the primitives' common one.

    Returns
    -------
    ProMP

    Examples
    --------
    >>> t = np.linspace(0, 1, 20)[:, None]
    >>> low = ProMP.fit(np.stack([t, 1.1 * t]), n_basis=5)
    >>> high = ProMP.fit(np.stack([3 * t, 3.3 * t]), n_basis=5)
    >>> mid = mean_combination([low, high], [0.5, 0.5])
    >>> bool(np.allclose(mid.mean_trajectory(), 0.5 * (low.mean_trajectory() + high.mean_trajectory())))
    True
    """
    _check_compatible(primitives)
    a = _check_activations(activations, len(primitives))
    T = _result_motion_time(primitives, motion_time)
    mean = np.einsum("i,ik->k", a, np.stack([p.weight_mean for p in primitives]))
    cov = np.einsum("i,ikl->kl", a, np.stack([p.weight_cov for p in primitives]))
    first = primitives[0]
    return ProMP(mean, cov, n_basis=first.n_basis, n_dofs=first.n_dofs, width=first.width,
                 ridge=_common_ridge(primitives), motion_time=T)


def blend(primitives, activation_functions, motion_time=None):
    """Blend primitives with time-varying activations (Paraschos et al. 2013, ref. [19]).

    At each step ``t`` the per-step distributions ``N(Psi_t mu_i, Psi_t Sigma_i Psi_t^T)`` are multiplied with
    exponents ``alpha_i(t)`` (eqs. (11)-(13) applied step by step).

    Parameters
    ----------
    primitives : sequence of ProMP, length N
        Same basis, as for :func:`combine`.
    activation_functions : array_like, shape (T, N)
        ``alpha_i(t)`` in ``[0, 1]``; they need not sum to 1, but each row needs one value > 0.
    motion_time : int, optional
        Steps ``T``; must equal ``activation_functions.shape[0]`` (default: taken from it).

    Returns
    -------
    mean : numpy.ndarray, shape (T, D)
    cov : numpy.ndarray, shape (T, D, D)
        Covariance between the DoFs at each step.

    Examples
    --------
    >>> t = np.linspace(0, 1, 20)[:, None]
    >>> a = ProMP.fit(np.stack([t, 1.1 * t]), n_basis=5)
    >>> b = ProMP.fit(np.stack([-t, -1.1 * t]), n_basis=5)
    >>> s = np.linspace(0, 1, 20)
    >>> mean, cov = blend([a, b], np.c_[1 - s, s])
    >>> mean.shape, cov.shape
    ((20, 1), (20, 1, 1))
    """
    _check_compatible(primitives)
    alpha = as_finite_array(activation_functions, "activation_functions", ndim=2)
    T, N = alpha.shape
    if N != len(primitives):
        raise InputError(
            f"Parameter `activation_functions`: expected {len(primitives)} column(s), one per primitive, got {N}"
        )
    if motion_time is not None and _check_int(motion_time, "motion_time", 2) != T:
        raise InputError(f"Parameter `motion_time`: {motion_time} does not match activation_functions with {T} rows")
    if T < 2:
        raise InputError(f"Parameter `activation_functions`: need at least 2 rows (steps), got {T}")
    if np.any((alpha < 0) | (alpha > 1)):
        raise InputError("Parameter `activation_functions`: each value must be in [0, 1]")
    dead = np.flatnonzero(~np.any(alpha > 0, axis=1))
    if dead.size:
        raise InputError(f"Parameter `activation_functions`: row {int(dead[0])} has no activation > 0")
    means = np.stack([p.mean_trajectory(T) for p in primitives])
    covs = np.stack([p.step_covariances(T) for p in primitives])
    return _gaussian_product(means, covs, alpha.T)


#: How the product of activated primitives can be taken (:func:`combined_trajectory`): over the basis weights
#: (:func:`combine`, the default), over whole trajectories with a small observation noise
#: (:func:`trajectory_product`), or step by step (:func:`step_product`, the ProMP literature's blending).
PRODUCTS = ("weight", "trajectory", "per_step")


def _relative_noise(primitives, T, noise_var):
    """Per-DoF observation noise ``noise_var * s_d``, ``s_d`` the mean step variance of DoF d (shape (D,))."""
    var = np.stack([np.diagonal(p.step_covariances(T), axis1=1, axis2=2) for p in primitives])  # (N, T, D)
    return noise_var * np.maximum(var.mean(axis=(0, 1)), _VARIANCE_FLOOR)


def trajectory_product(primitives, activations, motion_time=None, noise_var=1e-4):
    """Product of activated trajectory distributions, ``prod_i N(Psi mu_i, Psi Sigma_i Psi^T + R)^alpha_i``.

    The literal reading of eqs. (11)-(13) over whole trajectories. Without noise the trajectory covariances are
    singular when ``T > M`` (see :func:`combine`); a small observation noise ``R`` makes them invertible. ``R``
    is diagonal with DoF ``d``'s entries ``noise_var * s_d``, ``s_d`` the mean over steps and primitives of that
    DoF's variance, so that it does not depend on the DoF's unit. As ``noise_var -> 0`` the mean tends to the
    weight-space product's.

    Parameters
    ----------
    primitives : sequence of ProMP, length N
        Same basis, as for :func:`combine`.
    activations : array_like, shape (N,)
        In ``[0, 1]``, summing to 1.
    motion_time : int, optional
        Steps ``T`` to render at; default the primitives' common motion time.
    noise_var : float, optional
        Relative observation noise, ``> 0``.

    Returns
    -------
    mean : numpy.ndarray, shape (T, D)
    cov : numpy.ndarray, shape (T*D, T*D)
        DoF-major ordering (entry ``d*T + t``), as :meth:`ProMP.trajectory_distribution`.

    Examples
    --------
    >>> t = np.linspace(0, 1, 20)[:, None]
    >>> low = ProMP.fit(np.stack([t, 1.1 * t]), n_basis=5)
    >>> high = ProMP.fit(np.stack([3 * t, 3.3 * t]), n_basis=5)
    >>> mean, cov = trajectory_product([low, high], [0.5, 0.5], motion_time=12)
    >>> mean.shape, cov.shape
    ((12, 1), (12, 12))
    """
    _check_compatible(primitives)
    a = _check_activations(activations, len(primitives))
    noise_var = check_positive(noise_var, "noise_var")
    T = _result_motion_time(primitives, motion_time)
    D = primitives[0].n_dofs
    noise = np.repeat(_relative_noise(primitives, T, noise_var), T)  # DoF-major, (T*D,)
    means, covs = [], []
    for p in primitives:
        psi = p.basis(T)  # (T*D, D*M): two products are much faster here than the einsum of trajectory_distribution
        means.append(psi @ p.weight_mean)
        covs.append(_symmetrize(psi @ p.weight_cov @ psi.T) + np.diag(noise))
    m, c = _gaussian_product(np.stack(means), np.stack(covs), a)
    return m.reshape(D, T).T, c


def step_product(primitives, activations, motion_time=None):
    """Product of activated distributions taken at each step separately (the ProMP literature's blending).

    At every step ``t``, ``prod_i N(Psi_t mu_i, Psi_t Sigma_i Psi_t^T)^alpha_i`` over the ``D`` DoFs, with
    activations constant in time: :func:`blend` with every row equal to ``activations``. The steps are
    combined independently, so the correlation between steps is not kept.

    Parameters
    ----------
    primitives : sequence of ProMP, length N
        Same basis, as for :func:`combine`.
    activations : array_like, shape (N,)
        In ``[0, 1]``, summing to 1.
    motion_time : int, optional
        Steps ``T``; default the primitives' common motion time.

    Returns
    -------
    mean : numpy.ndarray, shape (T, D)
    cov : numpy.ndarray, shape (T, D, D)
        Covariance between the DoFs at each step.

    Examples
    --------
    >>> t = np.linspace(0, 1, 20)[:, None]
    >>> low = ProMP.fit(np.stack([t, 1.1 * t]), n_basis=5)
    >>> high = ProMP.fit(np.stack([3 * t, 3.3 * t]), n_basis=5)
    >>> step_product([low, high], [0.5, 0.5])[0].shape
    (20, 1)
    """
    _check_compatible(primitives)
    a = _check_activations(activations, len(primitives))
    T = _result_motion_time(primitives, motion_time)
    return blend(primitives, np.tile(a, (T, 1)))


def combined_trajectory(primitives, activations, motion_time=None, product="weight", noise_var=1e-4):
    """Mean and per-step covariances of the activated product, taken as ``product`` says.

    Parameters
    ----------
    primitives : sequence of ProMP, length N
        Same basis, as for :func:`combine`.
    activations : array_like, shape (N,)
        In ``[0, 1]``, summing to 1.
    motion_time : int, optional
        Steps ``T``; default the primitives' common motion time.
    product : {"weight", "trajectory", "per_step"}
        :func:`combine` rendered at ``T``, :func:`trajectory_product` or :func:`step_product`
        (:data:`PRODUCTS`).
    noise_var : float, optional
        Relative observation noise of the trajectory product (unused by the other two).

    Returns
    -------
    mean : numpy.ndarray, shape (T, D)
    step_cov : numpy.ndarray, shape (T, D, D)

    Examples
    --------
    >>> t = np.linspace(0, 1, 20)[:, None]
    >>> low = ProMP.fit(np.stack([t, 1.1 * t]), n_basis=5)
    >>> high = ProMP.fit(np.stack([3 * t, 3.3 * t]), n_basis=5)
    >>> [combined_trajectory([low, high], [0.5, 0.5], 10, p)[1].shape for p in PRODUCTS]
    [(10, 1, 1), (10, 1, 1), (10, 1, 1)]
    """
    if product == "weight":
        p = combine(primitives, activations, motion_time)
        return p.mean_trajectory(), p.step_covariances()
    if product == "trajectory":
        mean, cov = trajectory_product(primitives, activations, motion_time, noise_var)
        T, D = mean.shape
        blocks = cov.reshape(D, T, D, T)
        return mean, np.einsum("dtet->tde", blocks)
    if product == "per_step":
        return step_product(primitives, activations, motion_time)
    raise InputError(f"Parameter `product`: expected one of {list(PRODUCTS)}, got {product!r}")


# ----------------------------------------------------------------------------------------------- preparation
def shift_to_origin(trajectory):
    """Shift a trajectory so its initial values are 0 (the paper's spatial alignment, Section III-B-2).

    Parameters
    ----------
    trajectory : array_like, shape (T,) or (T, D)

    Returns
    -------
    numpy.ndarray, same shape

    Examples
    --------
    >>> shift_to_origin([[1.0, 2.0], [1.5, 2.5]])
    array([[0. , 0. ],
           [0.5, 0.5]])
    """
    arr = as_finite_array(trajectory, "trajectory")
    if arr.ndim not in (1, 2) or arr.shape[0] < 1:
        raise InputError(f"Parameter `trajectory`: expected shape (T,) or (T, D) with T >= 1, got {arr.shape}")
    return arr - arr[0]


def pad_to_length(trajectory, length):
    """Pad a trajectory with its end values up to ``length`` steps (the paper's time alignment).

    The hand is assumed to stay still after plucking, so the last sample is repeated.

    Parameters
    ----------
    trajectory : array_like, shape (T,) or (T, D)
    length : int
        Target number of steps, ``>= T``.

    Returns
    -------
    numpy.ndarray, shape (length,) or (length, D)

    Examples
    --------
    >>> pad_to_length([0.0, 1.0], 4)
    array([0., 1., 1., 1.])
    """
    arr = as_finite_array(trajectory, "trajectory")
    if arr.ndim not in (1, 2) or arr.shape[0] < 1:
        raise InputError(f"Parameter `trajectory`: expected shape (T,) or (T, D) with T >= 1, got {arr.shape}")
    length = _check_int(length, "length", 1)
    if length < arr.shape[0]:
        raise InputError(f"Parameter `length`: {length} is shorter than the trajectory ({arr.shape[0]} steps)")
    pad = [(0, length - arr.shape[0])] + [(0, 0)] * (arr.ndim - 1)
    return np.pad(arr, pad, mode="edge")


# ----------------------------------------------------------------------------------------------- contextual
class ContextualProMP:
    """A joint Gaussian over a scalar context (e.g. a stiffness k) and the basis weights.

    Each demonstration is fitted at its own length: its steps are mapped to phase ``[0, 1]`` and its ridge
    weights computed there (eq. (6)), so demonstrations of different motion times share one weight space.
    The motion time itself is not modelled here (use a timing law, eq. (10)). The weights and the context
    coordinate ``c`` are then modelled jointly, ``[c, w] ~ N(mu, Sigma)``; :meth:`condition` returns
    ``p(w | c)``.

    By default ``c = ln(context)``: a stiffness spans about an order of magnitude and the motion grows like a
    power of it (eq. (10)), so a linear-Gaussian dependence on ``ln k`` fits better and keeps the context's
    variance comparable across the range.

    Parameters
    ----------
    joint_mean : array_like, shape (1 + D*M,)
        Mean of ``[c, w]``.
    joint_cov : array_like, shape (1 + D*M, 1 + D*M)
        Covariance of ``[c, w]``, symmetric positive definite.
    n_basis, n_dofs : int
        Basis functions per DoF and number of DoFs.
    reference_motion_time : int
        Motion time given to conditioned primitives when none is asked for.
    width : float, optional
        Basis width; default :func:`default_width`.
    ridge : float, optional
        Ridge factor used for the weights.
    log_context : bool, optional
        Whether ``c = ln(context)`` (contexts then must be > 0).
    context_range : tuple of float, optional
        Range of the training contexts, for information.

    Examples
    --------
    >>> t = np.linspace(0, 1, 30)[:, None]
    >>> ks = np.array([100.0, 150.0, 220.0, 300.0, 450.0])
    >>> demos = [np.log(k) * t[: 10 + 5 * i] for i, k in enumerate(ks)]
    >>> cp = ContextualProMP.fit(demos, ks, n_basis=5)
    >>> cp.condition(200.0, motion_time=25).mean_trajectory().shape
    (25, 1)
    """

    def __init__(self, joint_mean, joint_cov, *, n_basis, n_dofs, reference_motion_time, width=None,
                 ridge=None, log_context=True, context_range=None):
        self._n_basis = _check_int(n_basis, "n_basis", 2)
        self._n_dofs = _check_int(n_dofs, "n_dofs", 1)
        self._reference_motion_time = _check_int(reference_motion_time, "reference_motion_time", 2)
        self._width = default_width(self._n_basis) if width is None else check_positive(width, "width")
        self._ridge = None if ridge is None else check_positive(ridge, "ridge", allow_zero=True)
        self._log_context = bool(log_context)
        self._context_range = None if context_range is None else tuple(float(c) for c in context_range)
        K = 1 + self._n_basis * self._n_dofs
        mean = as_finite_array(joint_mean, "joint_mean", shape=(K,)).copy()
        cov = _symmetrize(as_finite_array(joint_cov, "joint_cov", shape=(K, K)))
        try:
            np.linalg.cholesky(cov)
        except np.linalg.LinAlgError as exc:
            raise InputError("Parameter `joint_cov`: must be symmetric positive definite") from exc
        mean.flags.writeable = False
        cov.flags.writeable = False
        self._mean, self._cov = mean, cov

    n_basis = property(lambda self: self._n_basis, doc="Basis functions per DoF ``M``.")
    n_dofs = property(lambda self: self._n_dofs, doc="Number of DoFs ``D``.")
    width = property(lambda self: self._width, doc="Basis width ``h``.")
    ridge = property(lambda self: self._ridge, doc="Ridge factor of eq. (6).")
    log_context = property(lambda self: self._log_context, doc="Whether the context coordinate is ln(context).")
    context_range = property(lambda self: self._context_range, doc="(min, max) of the training contexts.")
    reference_motion_time = property(lambda self: self._reference_motion_time,
                                     doc="Default motion time of conditioned primitives.")
    joint_mean = property(lambda self: self._mean, doc="Mean of ``[c, w]``, shape (1 + D*M,).")
    joint_cov = property(lambda self: self._cov, doc="Covariance of ``[c, w]``, shape (1 + D*M, 1 + D*M).")

    def __repr__(self):
        return (f"ContextualProMP(n_dofs={self._n_dofs}, n_basis={self._n_basis}, log_context={self._log_context}, "
                f"context_range={self._context_range})")

    def _coordinate(self, context, name):
        c = as_finite_array(context, name)
        if self._log_context:
            if np.any(c <= 0):
                raise InputError(f"Parameter `{name}`: must be > 0 when log_context is True, got {c.min()!r}")
            return np.log(c)
        return c

    @classmethod
    def fit(cls, trajectories, contexts, n_basis=10, width=None, ridge=1e-6, cov_regularizer=1e-3,
            log_context=True):
        """Learn the joint Gaussian of context and weights.

        Parameters
        ----------
        trajectories : sequence of array_like, each shape (T_i, D)
            Demonstrations; lengths may differ, the number of DoFs may not.
        contexts : array_like, shape (n,)
            Context of each demonstration (e.g. stiffness in N/m); not all equal.
        n_basis : int, optional
            Basis functions per DoF.
        width : float, optional
            Basis width; default :func:`default_width`.
        ridge : float, optional
            Ridge factor of eq. (6).
        cov_regularizer : float, optional
            Relative diagonal regulariser (module docstring); the context's variance gets the same relative term.
        log_context : bool, optional
            Use ``ln(context)`` as the context coordinate.

        Returns
        -------
        ContextualProMP
            Its reference motion time is the median demonstration length (rounded).

        Examples
        --------
        >>> t = np.linspace(0, 1, 30)[:, None]
        >>> cp = ContextualProMP.fit([t[:20], 2 * t[:25], 3 * t], [1.0, 2.0, 3.0], n_basis=5)
        >>> cp.joint_mean.shape
        (6,)
        """
        if isinstance(trajectories, np.ndarray) and trajectories.ndim == 3:
            trajectories = list(trajectories)
        if not isinstance(trajectories, Sequence) or isinstance(trajectories, (str, bytes)):
            raise InputError("Parameter `trajectories`: expected a sequence of (T_i, D) arrays")
        n = len(trajectories)
        if n < 2:
            raise InputError(f"Parameter `trajectories`: need at least 2 demonstrations, got {n}")
        arrays = [as_finite_array(tr, f"trajectories[{i}]", ndim=2) for i, tr in enumerate(trajectories)]
        D = arrays[0].shape[1]
        for i, arr in enumerate(arrays):
            if arr.shape[1] != D:
                raise InputError(f"Parameter `trajectories`: item {i} has {arr.shape[1]} DoF(s), item 0 has {D}")
            if arr.shape[0] < 2:
                raise InputError(f"Parameter `trajectories`: item {i} has {arr.shape[0]} step(s), need >= 2")
        k = as_finite_array(contexts, "contexts", shape=(n,))
        n_basis = _check_int(n_basis, "n_basis", 2)
        h = default_width(n_basis) if width is None else check_positive(width, "width")
        ridge = check_positive(ridge, "ridge", allow_zero=True)
        rel = check_positive(cov_regularizer, "cov_regularizer")
        if log_context and np.any(k <= 0):
            raise InputError(f"Parameter `contexts`: must be > 0 when log_context is True, got {k.min()!r}")
        c = np.log(k) if log_context else k
        if np.ptp(c) == 0:
            raise InputError("Parameter `contexts`: all equal; a dependence on the context cannot be learned")
        W = np.empty((n, D * n_basis))
        lengths = np.array([arr.shape[0] for arr in arrays])
        for T in np.unique(lengths):  # one factorisation per distinct length
            idx = np.flatnonzero(lengths == T)
            W[idx] = _ridge_weights(np.stack([arrays[i] for i in idx]), n_basis, h, ridge)
        X = np.column_stack([c, W])
        cov = _symmetrize(np.cov(X, rowvar=False))
        reg = np.concatenate([[rel * max(cov[0, 0], _VARIANCE_FLOOR)],
                              np.diag(_regularize(cov[1:, 1:], D, rel) - cov[1:, 1:])])
        return cls(X.mean(axis=0), cov + np.diag(reg), n_basis=n_basis, n_dofs=D, width=h, ridge=ridge,
                   log_context=log_context, reference_motion_time=int(round(float(np.median(lengths)))),
                   context_range=(float(k.min()), float(k.max())))

    def condition(self, context, motion_time=None):
        """The primitive for one context, ``p(w | c)`` by Gaussian conditioning.

        ``mu_w|c = mu_w + Sigma_wc Sigma_cc^-1 (c - mu_c)`` and the Schur complement
        ``Sigma_w|c = Sigma_ww - Sigma_wc Sigma_cc^-1 Sigma_cw``, both with a solve. Contexts outside
        :attr:`context_range` are extrapolated linearly in ``c``.

        Parameters
        ----------
        context : float
            The context (e.g. stiffness in N/m).
        motion_time : int, optional
            Motion time of the result (e.g. from the timing law); default :attr:`reference_motion_time`.

        Returns
        -------
        ProMP

        Examples
        --------
        >>> t = np.linspace(0, 1, 30)[:, None]
        >>> cp = ContextualProMP.fit([t[:20], 2 * t[:25], 3 * t], [1.0, 2.0, 3.0], n_basis=5)
        >>> cp.condition(2.0).motion_time
        25
        """
        if np.ndim(context) != 0:
            raise InputError(f"Parameter `context`: expected a single number, got shape {np.shape(context)}")
        c = float(self._coordinate(context, "context"))
        T = self._reference_motion_time if motion_time is None else _check_int(motion_time, "motion_time", 2)
        s_cc = self._cov[:1, :1]
        s_wc = self._cov[1:, :1]
        gain = np.linalg.solve(s_cc, s_wc.T).T  # Sigma_wc Sigma_cc^-1, shape (D*M, 1)
        mean = self._mean[1:] + gain @ np.array([c - self._mean[0]])
        cov = _symmetrize(self._cov[1:, 1:] - gain @ s_wc.T)
        return ProMP(mean, cov, n_basis=self._n_basis, n_dofs=self._n_dofs, width=self._width, ridge=self._ridge,
                     motion_time=T)
