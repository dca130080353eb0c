"""Joint servo model: the actuators' velocity loop as a saturated first-order lag.

Each joint receives a velocity command ``u`` at the arm's 100 Hz (held over the period) and follows it as

    dqd/dt = (sat_v(u) - qd) / tau,   dq/dt = qd,

with three saturations, applied on :attr:`ServoModel.substeps` sub-steps per control period:

- velocity: the command and the joint speed are clipped to :data:`~.kinematics.VELOCITY_LIMITS_RAD_S`;
- torque: the motor torque ``tau_m = I_j qdd + g_j(q) - tau_ext,j`` (point-mass inertia and gravity of
  :mod:`.dynamics`, and the external wrench's joint torque ``tau_ext = J^T w``) is kept within
  :data:`~.kinematics.TORQUE_LIMITS_NM` by limiting the acceleration; a load beyond the limit back-drives the joint;
- position: joints 2 and 3 stop at their limits (the speed into the stop is set to zero).

The time constant :data:`SERVO_TIME_CONSTANT_S` is an *assumption*: Kinova publishes no velocity-loop bandwidth.
30 ms (a 5 Hz velocity loop) is typical of harmonic-drive actuators of this size and consistent with the arm
following 100 Hz velocity commands smoothly. Gravity, inertia and the external torque are evaluated once per
control period (the arm moves less than 0.5 deg in 10 ms), which keeps the sub-steps cheap.

The lag is integrated exactly over a sub-step when no saturation is active (exponential update of the speed,
trapezoidal update of the angle).
"""

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .._validation import check_positive
from ..errors import InputError
from .kinematics import JOINT_LOWER_RAD, JOINT_UPPER_RAD, N_JOINTS, TORQUE_LIMITS_NM, VELOCITY_LIMITS_RAD_S

__all__ = ["SERVO_TIME_CONSTANT_S", "SERVO_SUBSTEPS", "ServoModel", "servo_period_expr"]

SERVO_TIME_CONSTANT_S = 0.03
SERVO_SUBSTEPS = 10
_BOUNDED = [j for j in range(N_JOINTS) if np.isfinite(JOINT_LOWER_RAD[j])]  # joints 2 and 3


@dataclass(frozen=True)
class ServoModel:
    """Parameters of the joint servo model.

    Parameters
    ----------
    time_constant : float
        Velocity-loop time constant (s), an assumption (default 30 ms).
    substeps : int
        Integration sub-steps per control period.
    """

    time_constant: float = SERVO_TIME_CONSTANT_S
    substeps: int = SERVO_SUBSTEPS

    def __post_init__(self):
        check_positive(self.time_constant, "time_constant")
        if not isinstance(self.substeps, (int, np.integer)) or self.substeps < 1:
            raise InputError(f"Parameter `substeps`: expected an integer >= 1, got {self.substeps!r}")


def servo_period_expr(q, qd, u, dt, time_constant, load_torque, inertia, substeps):
    """Advance the joints over one control period (symbolic).

    Parameters
    ----------
    q, qd : casadi column, shape (6,)
        Joint angles (rad) and speeds (rad/s) at the start of the period.
    u : casadi column, shape (6,)
        Commanded joint speeds (rad/s), held over the period.
    dt : float
        Control period (s).
    time_constant : casadi scalar or float
        Velocity-loop time constant (s).
    load_torque : casadi column, shape (6,)
        Torque the motors must supply to hold the arm still, ``g(q) - J^T w`` (N m).
    inertia : casadi column, shape (6,)
        Diagonal joint inertia (kg m^2).
    substeps : int
        Number of sub-steps.

    Returns
    -------
    dict of casadi columns
        ``q`` (6,), ``qd`` (6,), ``torque`` (6,) the motor torques of the last sub-step, ``acceleration`` (6,) the
        joint accelerations of the first sub-step (rad/s^2, those at the start of the period, where the torque
        sensors are read), ``torque_saturated`` (scalar, 1 if a torque limit was active in any sub-step, else 0).
    """
    h = dt / substeps
    vmax = ca.DM(VELOCITY_LIMITS_RAD_S)
    tmax = ca.DM(TORQUE_LIMITS_NM)
    u = ca.fmin(ca.fmax(u, -vmax), vmax)
    decay = ca.exp(-h / time_constant)
    # Accelerations the torque limits allow; the interval is empty when the load alone exceeds a limit, and then
    # fmin picks the upper end: the motor gives all it has and the joint is back-driven.
    a_lo = (-tmax - load_torque) / inertia
    a_hi = (tmax - load_torque) / inertia
    saturated = 0
    torque = load_torque
    first = None
    for _ in range(substeps):
        a_free = (u + (qd - u) * decay - qd) / h
        a = ca.fmin(ca.fmax(a_free, a_lo), a_hi)
        first = a if first is None else first
        saturated = ca.fmax(saturated, ca.mmax(ca.fabs(a - a_free) > 1e-12))
        qd_new = ca.fmin(ca.fmax(qd + a * h, -vmax), vmax)
        q_new = q + 0.5 * h * (qd + qd_new)
        # Position stops of joints 2 and 3.
        q_list = [q_new[j] for j in range(N_JOINTS)]
        qd_list = [qd_new[j] for j in range(N_JOINTS)]
        for j in _BOUNDED:
            lo, hi = float(JOINT_LOWER_RAD[j]), float(JOINT_UPPER_RAD[j])
            qd_list[j] = ca.if_else(q_list[j] <= lo, ca.fmax(qd_list[j], 0), qd_list[j])
            qd_list[j] = ca.if_else(q_list[j] >= hi, ca.fmin(qd_list[j], 0), qd_list[j])
            q_list[j] = ca.fmin(ca.fmax(q_list[j], lo), hi)
        q, qd = ca.vertcat(*q_list), ca.vertcat(*qd_list)
        torque = inertia * a + load_torque
    return {"q": q, "qd": qd, "torque": torque, "acceleration": first, "torque_saturated": saturated}
