"""A point-mass model of the Jaco2's loads: gravity torques and the diagonal joint inertia.

Only what the servo model needs to estimate motor torques (and so saturate them) is modelled. Simplifications,
all assumptions of the study:

- Each link is a point mass (masses from ``kinova_inertial.xacro``, see :data:`LINK_MASSES_KG`) placed on the DH
  chain: the upper arm halfway between DH origins 1 and 2, the forearm halfway between origins 3 and 4, each wrist
  link at its DH origin (4 and 5), and the hand with its three fingers on the hand axis
  :data:`HAND_COM_BEHIND_EE_M` behind the end-effector frame (the URDF hand's centre of mass lies 6 cm from the
  wrist's last joint frame, which is 16 cm behind the end effector). The shoulder's mass sits on the axis of joint 1
  and the base does not move, so they load no joint.
- The inertia seen by joint j is the j-th diagonal entry of the point-mass inertia matrix,
  ``sum_i m_i |dp_i/dq_j|^2``, plus the motor rotor's inertia reflected through the gearbox,
  :data:`REFLECTED_ROTOR_INERTIA_KGM2` (*unknown* for the Jaco2; estimated as a 75 mm / 58 mm brushless rotor,
  about 1.4e-5 / 3e-6 kg m^2, times a 100:1 harmonic-drive ratio squared). Link self-inertias, coupling terms and
  Coriolis forces are neglected: at the arm's speeds (< 0.84 rad/s) they are small next to gravity.
"""

import functools

import casadi as ca
import numpy as np

from .._validation import as_finite_array
from .kinematics import N_JOINTS, link_transforms

__all__ = [
    "GRAVITY_M_S2",
    "LINK_MASSES_KG",
    "HAND_COM_BEHIND_EE_M",
    "REFLECTED_ROTOR_INERTIA_KGM2",
    "mass_points_expr",
    "gravity_torque_expr",
    "inertia_diagonal_expr",
    "gravity_torque",
    "inertia_diagonal",
]

GRAVITY_M_S2 = 9.81
LINK_MASSES_KG = {
    "base": 0.46784,
    "shoulder": 0.7477,
    "arm": 0.99,
    "forearm": 0.6763,
    "wrist_1": 0.426367,
    "wrist_2": 0.426367,
    "hand": 0.99 + 3 * 0.01,  # 3-finger hand with its fingers
}
HAND_COM_BEHIND_EE_M = 0.10
REFLECTED_ROTOR_INERTIA_KGM2 = np.array([0.14, 0.14, 0.14, 0.03, 0.03, 0.03])


def mass_points_expr(q):
    """Masses (kg) and base-frame positions (m) of the moving point masses.

    Parameters
    ----------
    q : casadi.SX or casadi.MX, shape (6,)

    Returns
    -------
    list of (float, casadi column of shape (3,))
    """
    T = link_transforms(q)
    o = [Ti[:3, 3] for Ti in T]  # DH origins 1..6
    m = LINK_MASSES_KG
    return [
        (m["arm"], 0.5 * (o[0] + o[1])),
        (m["forearm"], 0.5 * (o[2] + o[3])),
        (m["wrist_1"], o[3]),
        (m["wrist_2"], o[4]),
        (m["hand"], o[5] - HAND_COM_BEHIND_EE_M * T[5][:3, 2]),
    ]


def gravity_torque_expr(q):
    """Joint torques (6,) that hold the arm still against gravity, ``dV/dq`` with ``V = g sum m_i z_i``.

    Parameters
    ----------
    q : casadi.SX or casadi.MX, shape (6,)
        Joint angles (rad): a purely symbolic column, since the torques are its gradient.

    Returns
    -------
    casadi.SX or casadi.MX, shape (6,)
        Torques (N m).
    """
    V = sum(GRAVITY_M_S2 * mi * pi[2] for mi, pi in mass_points_expr(q))
    return ca.gradient(V, q)


def inertia_diagonal_expr(q):
    """Inertia (6,) seen by each joint: point-mass diagonal plus reflected rotor inertia (kg m^2).

    Parameters
    ----------
    q : casadi.SX or casadi.MX, shape (6,)
        Joint angles (rad): a purely symbolic column, since the point masses' Jacobians are taken in it.

    Returns
    -------
    casadi.SX or casadi.MX, shape (6,)
        Inertias (kg m^2).
    """
    diag = ca.DM(REFLECTED_ROTOR_INERTIA_KGM2)
    for mi, pi in mass_points_expr(q):
        Jp = ca.jacobian(pi, q)
        diag = diag + mi * ca.sum1(Jp * Jp).T
    return diag


@functools.lru_cache(maxsize=None)
def _functions():
    q = ca.SX.sym("q", N_JOINTS)
    return (
        ca.Function("gravity_torque", [q], [gravity_torque_expr(q)]),
        ca.Function("inertia_diagonal", [q], [inertia_diagonal_expr(q)]),
    )


def gravity_torque(q):
    """Gravity-holding joint torques (N m) at ``q``.

    Parameters
    ----------
    q : array_like, shape (6,)

    Returns
    -------
    numpy.ndarray, shape (6,)

    Examples
    --------
    >>> from tea_cosim.robot.dynamics import gravity_torque
    >>> from tea_cosim.robot.kinematics import HOME_Q
    >>> gravity_torque(HOME_Q).shape
    (6,)
    """
    q = as_finite_array(q, "q", shape=(N_JOINTS,))
    return np.asarray(_functions()[0](q)).ravel()


def inertia_diagonal(q):
    """Diagonal joint inertia (kg m^2) at ``q`` (6,), shape (6,)."""
    q = as_finite_array(q, "q", shape=(N_JOINTS,))
    return np.asarray(_functions()[1](q)).ravel()
