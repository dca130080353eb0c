"""The hand's wrench as the arm reports it: estimated from the joint torque sensors.

The Jaco2 has a torque sensor in each actuator and estimates the end-effector wrench from them. The model: the
leaf's reaction wrench on the hand, as a 6-D wrench at the grasp point in the base frame
``w = (0, Fy, Fz, Mx, 0, 0)``, loads the joints with ``J^T w`` (J the grasp frame's geometric Jacobian at the
measured joint angles). The sensors measure what the joints transmit: the links' gravity ``g(q)``, their inertial
torques ``M(q) qdd + C(q, qd) qd`` (:func:`~.dynamics.inertial_torque_expr`, the rigid links of
:mod:`.dynamics`; the rotors are on the motor side of the sensors) and the wrench,

    tau_sensor = g(q) + M(q) qdd + C(q, qd) qd - J^T w + b + n_k,

with ``b ~ N(0, diag(bias_std^2))`` drawn once per trial and ``n_k ~ N(0, diag(noise_std^2))`` at each 100 Hz
tick. The firmware subtracts its *model* of the links, whose masses and inertias are ``model_mass_ratio`` times
the arm's (the model error): always its gravity ``r g(q)``, and, with ``compensate_inertia`` (the default), also
its inertial torques ``r (M qdd + C qd)`` (with the true accelerations; a real firmware differentiates its
encoders). What is left is read as the external torque,

    tau_ext = J^T w - (1 - r) g(q) - (1 - c r) (M qdd + C qd) + b + n_k,      c = 1 if compensated else 0,

and the estimate is ``w_hat = pinv(J^T) tau_ext`` (J is square and regular away from singularities, so
``pinv(J^T) = J^-T``), of which (Fy, Fz, Mx) are reported, optionally through a first-order low-pass filter of
cut-off ``cutoff_hz``.

Sizes at the default grasp (measured in the tests, no noise, no filter): the stiffness measurement's 1 cm
minimum-jerk lift in 0.5 s accelerates the hand at up to 0.3 m/s^2, and the links' inertial torques read as up to
1.0 N in Fz and 0.2 N in Fy when not compensated (``compensate_inertia=False``, a quasi-static estimate);
compensated with the default 3 % model error, 0.03 N is left. The residual gravity ``(1 - r) g(q)`` is a
pose-dependent offset, -0.76 N in Fz at the default grasp, that changes by about 0.01 N over the lift. The
stiffness measurement takes its force windows when the arm is still and uses force differences, so neither
changes its k beyond its noise (tested with inertia compensated and not).

Values (all *assumptions*: Kinova publishes no torque-sensor accuracy, and the firmware's model is not public):

- ``noise_std`` :data:`TORQUE_NOISE_STD_NM` = 0.05 N m per joint and tick (1 sigma): the sensors' electrical
  noise and quantisation. No source: Kinova gives no noise figure for the Jaco2's torque sensors, so this is an
  assumption, chosen as 0.06 % to 0.25 % of the joints' torque limits (20 to 80 N m); it gives a noise of about
  0.2 N on Fy and Fz per tick at the default grasp before the filter (0.1 N after it), comparable to the leaf
  forces' changes: this is why the stiffness measurement averages forces over about 1 s. The sensitivity study
  (:mod:`tea_cosim.sweep`) scales it up to 10 times (0.5 N m per joint) to show what a noisier sensor changes.
- ``bias_std`` :data:`TORQUE_BIAS_STD_NM` = 0.1 N m per joint (1 sigma, drawn per trial): calibration offsets;
  a few tenths of a newton on the estimate, constant over a trial.
- ``model_mass_ratio`` :data:`MODEL_MASS_RATIO` = 0.97: the firmware's link model is 3 % lighter than the arm
  (the CAD masses miss cables and fasteners); this leaves 3 % of the gravity torques in the estimate.
- ``compensate_inertia`` True: the firmware subtracts its dynamic model, not only gravity. With False the hand's
  acceleration during the lift counts towards the stiffness measurement's force limit, which then trips up to
  about 0.9 N early.
- ``cutoff_hz`` :data:`FORCE_FILTER_CUTOFF_HZ` = 10 Hz, first order.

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
    "MODEL_MASS_RATIO",
    "ForceSensing",
    "as_generator",
    "wrench6",
    "unmodelled_torque_expr",
    "estimate_wrench_expr",
    "estimate_wrench",
]

TORQUE_NOISE_STD_NM = 0.05
TORQUE_BIAS_STD_NM = 0.1
FORCE_FILTER_CUTOFF_HZ = 10.0
MODEL_MASS_RATIO = 0.97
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
    model_mass_ratio : float
        The firmware model's link masses and inertias relative to the arm's (> 0); 1 is a perfect model, and
        ``1 - model_mass_ratio`` of the gravity (and of uncompensated inertial) torques stays in the estimate.
    compensate_inertia : bool
        Whether the estimate also subtracts the model's inertial torques ``r (M qdd + C qd)`` (default True);
        with False only gravity is subtracted, and the links' inertial torques read as force.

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
    model_mass_ratio: float = MODEL_MASS_RATIO
    compensate_inertia: bool = True

    def __post_init__(self):
        for name in ("noise_std", "bias_std"):
            v = np.broadcast_to(as_finite_array(getattr(self, name), name), (N_JOINTS,)).copy()
            if np.any(v < 0):
                raise InputError(f"Parameter `{name}`: must be >= 0, got {v}")
            v.flags.writeable = False
            object.__setattr__(self, name, v)
        if self.cutoff_hz is not None:
            object.__setattr__(self, "cutoff_hz", check_positive(self.cutoff_hz, "cutoff_hz"))
        object.__setattr__(self, "model_mass_ratio", check_positive(self.model_mass_ratio, "model_mass_ratio"))
        if not isinstance(self.compensate_inertia, (bool, np.bool_)):
            raise InputError(f"Parameter `compensate_inertia`: expected True or False, got {self.compensate_inertia!r}")
        object.__setattr__(self, "compensate_inertia", bool(self.compensate_inertia))

    @property
    def inertia_weight(self):
        """Share of the inertial torques left in the estimate, ``1 - r`` compensated, else 1."""
        return 1.0 - self.model_mass_ratio if self.compensate_inertia else 1.0

    def unmodelled_torque(self, gravity, inertial):
        """Torques (N m) the firmware's model leaves in the external-torque estimate, shape (6,).

        Parameters
        ----------
        gravity : array_like, shape (6,)
            The links' gravity torques ``g(q)`` (N m).
        inertial : array_like, shape (6,)
            Their inertial torques ``M(q) qdd + C(q, qd) qd`` (N m).

        Returns
        -------
        numpy.ndarray, shape (6,)
            ``(1 - r) g + w_i (M qdd + C qd)``, with ``w_i`` :attr:`inertia_weight`.
        """
        g = as_finite_array(gravity, "gravity", shape=(N_JOINTS,))
        i = as_finite_array(inertial, "inertial", shape=(N_JOINTS,))
        return unmodelled_torque_expr(g, i, 1.0 - self.model_mass_ratio, self.inertia_weight)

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


def unmodelled_torque_expr(gravity, inertial, gravity_weight, inertia_weight):
    """What the firmware's link model leaves of the links' own torques, symbolic or numeric, shape (6,).

    Parameters
    ----------
    gravity : casadi column or numpy.ndarray, shape (6,)
        Gravity torques of the links (N m).
    inertial : casadi column or numpy.ndarray, shape (6,)
        Their inertial torques ``M qdd + C qd`` (N m).
    gravity_weight : casadi scalar or float
        ``1 - model_mass_ratio``.
    inertia_weight : casadi scalar or float
        :attr:`ForceSensing.inertia_weight`.

    Returns
    -------
    casadi column or numpy.ndarray, shape (6,)
    """
    return gravity_weight * gravity + inertia_weight * inertial


def estimate_wrench_expr(J, wrench, torque_error):
    """Estimated (Fy, Fz, Mx), shape (3,), from the joint torques (symbolic).

    Parameters
    ----------
    J : casadi matrix, shape (6, 6)
        Grasp-frame geometric Jacobian at the measured joint angles.
    wrench : casadi column, shape (3,)
        True (Fy, Fz, Mx) on the hand.
    torque_error : casadi column, shape (6,)
        Bias plus noise of the torque sensors minus the unmodelled link torques (:func:`unmodelled_torque_expr`)
        (N m).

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
        Error of the external-torque estimate (N m): sensor bias and noise minus the unmodelled link torques
        (:meth:`ForceSensing.unmodelled_torque`); zero by default.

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
