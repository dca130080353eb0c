"""Cartesian tracking controller of the hand at the arm's 100 Hz, and the design of its gains.

Control law (differential inverse kinematics on the full 6-D task of the grasp frame)::

    v   = k_ff * v_ref + K e,          e = (p_ref - p, vee_sin(R_ref R^T))      (6,)
    qd* = J^T (J J^T + lambda^2 I)^-1 v                                       (damped least squares)
    qd* = qd* / max(1, max_j |qd*_j| / qd_max_j)                              (uniform speed scaling)

The reference pose is the grasp pose moved by (0, y, z) and turned by ``Rx(theta_x)`` about the world X axis:
``p_ref = p_grasp + (0, y, z)``, ``R_ref = Rx(theta_x) R_grasp``; x and the rotations about Y and Z are held. The
orientation error ``vee_sin`` is ``sin(angle) * axis`` of the error rotation (the skew part of ``R_ref R^T``),
smooth everywhere and exact to first order. Scaling the whole joint-speed vector, rather than clipping joints one
by one, keeps the hand on the commanded Cartesian direction when a limit is hit.

Design model, per task axis (the DLS makes the axes decoupled and unit-gain away from singularities): the
commanded axis speed goes through ``delay_steps`` samples of computation/communication delay, the servo lag
``1/(tau s + 1)`` and an integrator, sampled with a zero-order hold at ``dt``. The proportional gain is the largest
that meets both a phase margin and a gain margin; :func:`design_tracking_controller` checks the result with
python-control (margins of the discrete loop, closed-loop poles, -3 dB bandwidth).
"""

from dataclasses import asdict, dataclass

import casadi as ca
import control
import numpy as np

from .._validation import check_positive
from ..errors import InputError, SolverError
from .servo import SERVO_TIME_CONSTANT_S

__all__ = [
    "DLS_DAMPING",
    "TrackingGains",
    "tracking_loop",
    "design_tracking_controller",
    "orientation_error_expr",
    "tracking_command_expr",
]

#: Damped-least-squares factor lambda (mixed units, m and rad): it changes the loop gain by less than 1 % where
#: the Jacobian's smallest singular value exceeds 0.07, and bounds joint speeds near singularities.
DLS_DAMPING = 0.01


@dataclass(frozen=True)
class TrackingGains:
    """Gains of the Cartesian tracking controller.

    Parameters
    ----------
    kp_translation : float
        Proportional gain on the position error (1/s).
    kp_rotation : float
        Proportional gain on the orientation error (1/s).
    feedforward : float
        Weight of the reference velocity (1 = full feedforward, 0 = none).
    damping : float
        Damped-least-squares factor lambda.
    """

    kp_translation: float
    kp_rotation: float
    feedforward: float = 1.0
    damping: float = DLS_DAMPING

    def __post_init__(self):
        check_positive(self.kp_translation, "kp_translation")
        check_positive(self.kp_rotation, "kp_rotation")
        check_positive(self.feedforward, "feedforward", allow_zero=True)
        check_positive(self.damping, "damping", allow_zero=True)

    def as_dict(self):
        """The gains as a plain dict."""
        return asdict(self)


def tracking_loop(kp, servo_time_constant=SERVO_TIME_CONSTANT_S, dt=0.01, delay_steps=1):
    """Open-loop transfer function of one task axis (python-control, discrete).

    Parameters
    ----------
    kp : float
        Proportional gain (1/s).
    servo_time_constant : float
        Servo lag (s).
    dt : float
        Sampling period (s).
    delay_steps : int
        Samples of delay between the measurement and the command reaching the actuators.

    Returns
    -------
    control.TransferFunction
        ``L(z) = kp z^-delay ZOH[1 / (s (tau s + 1))]``.

    Examples
    --------
    >>> from tea_cosim.robot.controller import tracking_loop
    >>> tracking_loop(10.0).dt
    0.01
    """
    check_positive(kp, "kp")
    tau = check_positive(servo_time_constant, "servo_time_constant")
    dt = check_positive(dt, "dt")
    if not isinstance(delay_steps, (int, np.integer)) or delay_steps < 0:
        raise InputError(f"Parameter `delay_steps`: expected an integer >= 0, got {delay_steps!r}")
    plant = control.c2d(control.tf([1.0], [tau, 1.0, 0.0]), dt, "zoh")
    delay = control.tf([1.0], [1.0] + [0.0] * int(delay_steps), dt)
    return kp * plant * delay


def design_tracking_controller(
    servo_time_constant=SERVO_TIME_CONSTANT_S,
    dt=0.01,
    delay_steps=1,
    phase_margin_deg=60.0,
    gain_margin_db=10.0,
    feedforward=1.0,
    damping=DLS_DAMPING,
):
    """Largest proportional gain meeting the margins, checked with python-control.

    Parameters
    ----------
    servo_time_constant : float
        Servo lag (s).
    dt : float
        Control period (s), 0.01 for the Jaco2.
    delay_steps : int
        Samples of delay in the loop (1: the command computed at a tick acts from the next tick).
    phase_margin_deg, gain_margin_db : float
        Required margins.
    feedforward, damping : float
        Passed to :class:`TrackingGains`.

    Returns
    -------
    gains : TrackingGains
        Same proportional gain on translation and rotation (the axis dynamics are the same).
    report : dict
        ``kp`` (1/s), ``bandwidth_hz`` (closed loop, -3 dB), ``crossover_hz``, ``gain_margin_db``,
        ``phase_margin_deg``, ``max_pole_magnitude`` (closed loop), ``servo_time_constant``, ``dt``,
        ``delay_steps``.

    Raises
    ------
    SolverError
        If no gain meets the margins or the closed loop is not stable.

    Examples
    --------
    >>> from tea_cosim.robot.controller import design_tracking_controller
    >>> gains, report = design_tracking_controller()
    >>> report["phase_margin_deg"] >= 59.9 and report["max_pole_magnitude"] < 1
    True
    """
    pm_req = check_positive(phase_margin_deg, "phase_margin_deg")
    gm_req = check_positive(gain_margin_db, "gain_margin_db")
    if pm_req >= 90.0:
        raise InputError(f"Parameter `phase_margin_deg`: must be below 90 deg, got {phase_margin_deg!r}")
    base = tracking_loop(1.0, servo_time_constant, dt, delay_steps)
    w = np.geomspace(1e-3, np.pi / dt, 20001)[:-1]  # below Nyquist; 0 excluded (integrator)
    H = np.asarray(base(np.exp(1j * w * dt))).ravel()
    mag = np.abs(H)
    phase = np.unwrap(np.angle(H))
    phase = phase - 2 * np.pi * np.round(phase[0] / (2 * np.pi) + 0.25)  # integrator: starts at -90 deg
    # The phase does not depend on kp: the gain for a phase margin is 1/|H| where the phase is -180 + PM, the
    # gain for a gain margin is 10^(-GM/20)/|H| at the phase crossover.
    target = -np.pi + np.deg2rad(pm_req)
    if phase.min() > target:
        kp_pm = np.inf
    else:
        i = int(np.argmax(phase <= target))
        kp_pm = 1.0 / np.interp(target, [phase[i], phase[i - 1]], [mag[i], mag[i - 1]])
    if phase.min() > -np.pi:
        kp_gm = np.inf
    else:
        i = int(np.argmax(phase <= -np.pi))
        kp_gm = 10 ** (-gm_req / 20.0) / np.interp(-np.pi, [phase[i], phase[i - 1]], [mag[i], mag[i - 1]])
    kp = 0.999 * min(kp_pm, kp_gm)  # a hair below, so that interpolation cannot leave the margin short
    if not np.isfinite(kp):
        raise SolverError("design_tracking_controller: the loop meets the margins at any gain; choose a gain")
    report = _check_loop(kp, servo_time_constant, dt, delay_steps, w)
    if report["max_pole_magnitude"] >= 1.0:
        raise SolverError(f"design_tracking_controller: closed loop unstable at kp = {kp:.4g}")
    gains = TrackingGains(kp_translation=float(kp), kp_rotation=float(kp), feedforward=feedforward, damping=damping)
    return gains, report


def _check_loop(kp, tau, dt, delay_steps, w):
    """Margins, poles and bandwidth of the loop at gain ``kp``, with python-control."""
    L = tracking_loop(kp, tau, dt, delay_steps)
    # Margins from the frequency response: the 'poly' method warns about the integrator at z = 1.
    # (a 2000-point response is enough: stability_margins refines the crossings itself).
    gm, pm, _, w_pc, w_gc, _ = control.stability_margins(control.frd(L, w[::10]))
    T = control.feedback(L, 1)
    poles = T.poles()
    mag_T = np.abs(np.asarray(T(np.exp(1j * w * dt))).ravel())
    below = np.flatnonzero(mag_T < 10 ** (-3.0 / 20.0))
    bandwidth = float(w[below[0]]) if below.size else float("inf")
    return {
        "kp": float(kp),
        "bandwidth_hz": bandwidth / (2 * np.pi),
        "crossover_hz": float(w_gc) / (2 * np.pi),
        "gain_margin_db": float(20 * np.log10(gm)),
        "phase_margin_deg": float(pm),
        "max_pole_magnitude": float(np.max(np.abs(poles))),
        "servo_time_constant": float(tau),
        "dt": float(dt),
        "delay_steps": int(delay_steps),
    }


def orientation_error_expr(R_ref, R):
    """``sin(angle) * axis`` of the rotation from ``R`` to ``R_ref`` (base frame), shape (3,); symbolic."""
    E = ca.mtimes(R_ref, R.T)
    return 0.5 * ca.vertcat(E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1])


def tracking_command_expr(J, task_error, task_velocity, kp_translation, kp_rotation, feedforward, damping, vmax):
    """Joint-speed command of the damped-least-squares tracking law (symbolic).

    Parameters
    ----------
    J : casadi matrix, shape (6, 6)
        Geometric Jacobian of the grasp frame at the measured joint angles.
    task_error : casadi column, shape (6,)
        Position error (m) and orientation error (rad, :func:`orientation_error_expr`).
    task_velocity : casadi column, shape (6,)
        Reference linear and angular velocity (m/s, rad/s).
    kp_translation, kp_rotation, feedforward, damping : casadi scalars or floats
    vmax : array_like, shape (6,)
        Joint speed limits (rad/s).

    Returns
    -------
    command : casadi column, shape (6,)
        Joint speeds (rad/s) within the limits.
    scaled : casadi scalar
        1 if the command had to be scaled down to the limits, else 0.
    """
    gain = ca.vertcat(kp_translation, kp_translation, kp_translation, kp_rotation, kp_rotation, kp_rotation)
    v = feedforward * task_velocity + gain * task_error
    A = ca.mtimes(J, J.T) + damping**2 * ca.SX.eye(6)
    qd = ca.mtimes(J.T, ca.solve(A, v))
    ratio = ca.mmax(ca.fabs(qd) / ca.DM(np.asarray(vmax, dtype=float)))
    scale = ca.fmax(1.0, ratio)
    return qd / scale, ratio > 1.0
