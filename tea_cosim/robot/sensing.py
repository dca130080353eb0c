"""The hand's wrench as the arm reports it: estimated from the joint torque sensors.

The Jaco2 has a torque sensor in each actuator and estimates the end-effector wrench from them. The model: the
leaf's reaction wrench on the hand, as a 6-D wrench at the grasp point in the base frame
``w = (0, Fy, Fz, Mx, 0, 0)``, loads the joints with ``tau = J^T w`` (J the grasp frame's geometric Jacobian at the
measured joint angles); the firmware removes the gravity model, so what is left of the sensors is

    tau_meas = J^T w + b + n_k,        b ~ N(0, diag(bias_std^2)) drawn once per trial,
                                       n_k ~ N(0, diag(noise_std^2)) drawn at each 100 Hz tick,

and the estimate is ``w_hat = pinv(J^T) tau_meas`` (J is square and regular away from singularities, so
``pinv(J^T) = J^-T``), of which (Fy, Fz, Mx) are reported, optionally through a first-order low-pass filter of
cut-off ``cutoff_hz``. The bias stands for the sensors' calibration offsets and the gravity model's error; the
noise for the sensors' electrical noise and quantisation.

Noise levels are assumptions (Kinova publishes no torque-sensor accuracy): 0.05 N m noise and 0.1 N m bias (1 sigma)
per joint, a 10 Hz filter. At the default grasp this gives a noise of about 0.2 N on Fy and Fz and 0.05 N m on Mx
per tick before the filter (0.1 N and 0.03 N m after it), the order of the Jaco2's known coarse force resolution
and comparable to the leaf forces' changes: this is why the stiffness measurement averages forces over about 1 s.
A bias of 0.1 N m per joint shifts the estimate by a few tenths of a newton, constant over a trial.

Random draws come from an explicit :class:`numpy.random.Generator`, so a trial is reproducible from its seed.
"""

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .._validation import as_finite_array, check_positive
from .._validation import as_generator as _as_generator
from ..errors import InputError
from .kinematics import N_JOINTS, geometric_jacobian

__all__ = [
    "TORQUE_NOISE_STD_NM",
    "TORQUE_BIAS_STD_NM",
    "FORCE_FILTER_CUTOFF_HZ",
    "ForceSensing",
    "as_generator",
    "wrench6",
    "estimate_wrench_expr",
    "estimate_wrench",
]

TORQUE_NOISE_STD_NM = 0.05
TORQUE_BIAS_STD_NM = 0.1
FORCE_FILTER_CUTOFF_HZ = 10.0
_PLANT_AXES = (1, 2, 3)  # Fy, Fz, Mx within (Fx, Fy, Fz, Mx, My, Mz)


def as_generator(random_state, name="random_state"):
    """A :class:`numpy.random.Generator` from a Generator (returned as is), an int seed or a SeedSequence.

    Parameters
    ----------
    random_state : numpy.random.Generator or int or numpy.random.SeedSequence
        The source of randomness; None and booleans are refused, so that every draw is seeded explicitly.
    name : str
        The parameter's name in the :class:`InputError` message.

    Returns
    -------
    numpy.random.Generator

    Raises
    ------
    InputError
        For any other type (None and booleans included).
    """
    # the robot's sensor streams are always seeded explicitly, so None is refused here
    return _as_generator(random_state, name, allow_none=False)


@dataclass(frozen=True)
class ForceSensing:
    """Noise model of the joint-torque-based wrench estimate.

    Parameters
    ----------
    noise_std : float or array_like of shape (6,)
        Standard deviation of the torque noise per joint and tick (N m).
    bias_std : float or array_like of shape (6,)
        Standard deviation of the per-trial torque bias (N m).
    cutoff_hz : float or None
        Cut-off of the first-order low-pass filter on the estimate; ``None`` for no filter.

    Examples
    --------
    >>> import numpy as np
    >>> from tea_cosim.robot.sensing import ForceSensing
    >>> s = ForceSensing(noise_std=0.0, bias_std=0.0, cutoff_hz=None)
    >>> s.filter_coefficient(0.01)
    1.0
    """

    noise_std: object = TORQUE_NOISE_STD_NM
    bias_std: object = TORQUE_BIAS_STD_NM
    cutoff_hz: object = FORCE_FILTER_CUTOFF_HZ

    def __post_init__(self):
        for name in ("noise_std", "bias_std"):
            v = np.broadcast_to(as_finite_array(getattr(self, name), name), (N_JOINTS,)).copy()
            if np.any(v < 0):
                raise InputError(f"Parameter `{name}`: must be >= 0, got {v}")
            v.flags.writeable = False
            object.__setattr__(self, name, v)
        if self.cutoff_hz is not None:
            object.__setattr__(self, "cutoff_hz", check_positive(self.cutoff_hz, "cutoff_hz"))

    def filter_coefficient(self, dt):
        """Smoothing factor ``alpha`` of ``y += alpha (x - y)`` at sampling period ``dt`` (s); 1 without filter."""
        dt = check_positive(dt, "dt")
        if self.cutoff_hz is None:
            return 1.0
        return float(1.0 - np.exp(-2.0 * np.pi * self.cutoff_hz * dt))

    def draw_bias(self, rng):
        """Per-trial torque bias (N m), shape (6,), from Generator ``rng``."""
        return rng.standard_normal(N_JOINTS) * self.bias_std

    def draw_noise(self, rng, n):
        """Torque noise (N m) for ``n`` ticks, shape (n, 6), from Generator ``rng``."""
        return rng.standard_normal((n, N_JOINTS)) * self.noise_std


def wrench6(wrench):
    """Embed (Fy, Fz, Mx), shape (3,), into a 6-D base-frame wrench (Fx, Fy, Fz, Mx, My, Mz); symbolic or numeric."""
    if isinstance(wrench, (ca.SX, ca.MX)):
        return ca.vertcat(0, wrench[0], wrench[1], wrench[2], 0, 0)
    out = np.zeros(6)
    out[list(_PLANT_AXES)] = wrench
    return out


def estimate_wrench_expr(J, wrench, torque_error):
    """Estimated (Fy, Fz, Mx), shape (3,), from the joint torques (symbolic).

    Parameters
    ----------
    J : casadi matrix, shape (6, 6)
        Grasp-frame geometric Jacobian at the measured joint angles.
    wrench : casadi column, shape (3,)
        True (Fy, Fz, Mx) on the hand.
    torque_error : casadi column, shape (6,)
        Bias plus noise of the torque sensors (N m).

    Returns
    -------
    casadi column, shape (3,)
    """
    tau = ca.mtimes(J.T, wrench6(wrench)) + torque_error
    w_hat = ca.solve(J.T, tau)
    return ca.vertcat(*[w_hat[i] for i in _PLANT_AXES])


def estimate_wrench(q, wrench, torque_error=None):
    """Numerical counterpart of :func:`estimate_wrench_expr`.

    Parameters
    ----------
    q : array_like, shape (6,)
        Joint angles (rad).
    wrench : array_like, shape (3,)
        True (Fy N, Fz N, Mx N m).
    torque_error : array_like, shape (6,), optional
        Torque-sensor error (N m); zero by default.

    Returns
    -------
    numpy.ndarray, shape (3,)
        Estimated (Fy, Fz, Mx).

    Examples
    --------
    >>> from tea_cosim.robot.sensing import estimate_wrench
    >>> from tea_cosim.robot.kinematics import HOME_Q
    >>> estimate_wrench(HOME_Q, [0.5, -1.0, 0.01]).round(6)
    array([ 0.5 , -1.  ,  0.01])
    """
    J = geometric_jacobian(q)
    w = wrench6(as_finite_array(wrench, "wrench", shape=(3,)))
    err = np.zeros(N_JOINTS) if torque_error is None else as_finite_array(torque_error, "torque_error", shape=(6,))
    w_hat = np.linalg.solve(J.T, J.T @ w + err)
    return w_hat[list(_PLANT_AXES)]
