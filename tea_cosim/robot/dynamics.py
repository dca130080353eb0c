"""The Jaco2's rigid-body loads: gravity torques, the joint inertia the servo sees, and the inertial torques.

Two models of the same links, for two purposes:

- **Servo** (torque limits): each link is a point mass (masses from ``kinova_inertial.xacro``, see
  :data:`LINK_MASSES_KG`) placed on the DH chain: the upper arm halfway between DH origins 1 and 2, the forearm
  halfway between origins 3 and 4, each wrist link at its DH origin (4 and 5), and the hand with its three fingers
  on the hand axis :data:`HAND_COM_BEHIND_EE_M` behind the end-effector frame (the URDF hand's centre of mass lies
  6 cm from the wrist's last joint frame, which is 16 cm behind the end effector). The shoulder's mass sits on the
  axis of joint 1 and the base does not move, so they load no joint. The inertia seen by joint j is the j-th
  diagonal entry of the point-mass inertia matrix, ``sum_i m_i |dp_i/dq_j|^2``, plus the motor rotor's inertia
  reflected through the gearbox, :data:`REFLECTED_ROTOR_INERTIA_KGM2` (*unknown* for the Jaco2; estimated as a
  75 mm / 58 mm brushless rotor, about 1.4e-5 / 3e-6 kg m^2, times a 100:1 harmonic-drive ratio squared).
  Coupling terms and Coriolis forces are neglected there: at the arm's speeds (< 0.84 rad/s) they are small next
  to gravity for the torque limits.
- **Torque sensors** (what the joints transmit, :func:`inertial_torque_expr`): the full rigid-body torques
  ``M(q) qdd + C(q, qd) qd`` of the same masses at the same centres of mass, each link also a uniform solid
  cylinder with the URDF's cylinder approximation (:data:`LINK_CYLINDERS_M`, radius and length): the upper arm
  and the forearm along their DH segments, the wrist links along the next joint's axis, the hand along the hand
  axis. They come from the kinetic energy ``K = 1/2 sum_i (m_i |v_i|^2 + w_i^T I_i w_i)`` by Lagrange's equation,
  ``d/dt dK/dqd - dK/dq``, differentiated by CasADi. The sensors sit at the actuators' outputs, so the rotors'
  reflected inertia (on the motor side) is not part of what they see.

Link masses are the URDF's (``REFERENCE.md``); the cylinders' radii and lengths are those of the URDF's
``inertia_cylinder`` calls (kinova-ros ``kinova_inertial.xacro``), themselves approximations of the links.
"""

import functools

import casadi as ca
import numpy as np

from .._validation import as_finite_array
from .kinematics import DH_THETA_SIGN, N_JOINTS, link_transforms

__all__ = [
    "GRAVITY_M_S2",
    "LINK_MASSES_KG",
    "HAND_COM_BEHIND_EE_M",
    "REFLECTED_ROTOR_INERTIA_KGM2",
    "LINK_CYLINDERS_M",
    "mass_points_expr",
    "rigid_bodies_expr",
    "kinetic_energy_expr",
    "inertial_torque_expr",
    "gravity_torque_expr",
    "inertia_diagonal_expr",
    "gravity_torque",
    "inertia_diagonal",
    "kinetic_energy",
    "mass_matrix",
    "inertial_torque",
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
#: (radius m, length m) of each moving link's uniform-cylinder inertia, from the URDF's ``inertia_cylinder``.
LINK_CYLINDERS_M = {
    "arm": (0.04, 0.4),
    "forearm": (0.03, 0.2),
    "wrist_1": (0.03, 0.06),
    "wrist_2": (0.03, 0.06),
    "hand": (0.04, 0.05),
}
_BODY_NAMES = ("arm", "forearm", "wrist_1", "wrist_2", "hand")
_BODY_FRAMES = (1, 2, 3, 4, 5)  # each link's frame, as an index into link_transforms (DH frames 2 to 6)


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


def rigid_bodies_expr(q):
    """The moving links as rigid bodies: mass, centre of mass, rotation, cylinder axis and size.

    The centres of mass are those of :func:`mass_points_expr`; each link's rotation is that of the DH frame it is
    rigidly attached to (frames 2 to 6).

    Parameters
    ----------
    q : casadi.SX or casadi.MX, shape (6,)

    Returns
    -------
    list of dict
        One per link of :data:`LINK_CYLINDERS_M`, with ``name`` (str), ``mass`` (kg), ``com`` (casadi column,
        shape (3,), base frame, m), ``rotation`` (casadi matrix, shape (3, 3), the body frame in the base frame),
        ``axis`` (casadi column, shape (3,), the cylinder's unit axis in the base frame), ``radius`` and ``length``
        (m).
    """
    T = link_transforms(q)
    o = [Ti[:3, 3] for Ti in T]
    segment_arm = o[1] - o[0]
    segment_forearm = o[3] - o[2]
    axes = (
        segment_arm / ca.norm_2(segment_arm),
        segment_forearm / ca.norm_2(segment_forearm),
        T[3][:3, 2],
        T[4][:3, 2],
        T[5][:3, 2],
    )
    bodies = []
    for name, (_, com), axis, f in zip(_BODY_NAMES, mass_points_expr(q), axes, _BODY_FRAMES):
        radius, length = LINK_CYLINDERS_M[name]
        bodies.append({"name": name, "mass": LINK_MASSES_KG[name], "com": com, "rotation": T[f][:3, :3],
                       "axis": axis, "radius": radius, "length": length})
    return bodies


def kinetic_energy_expr(q, qd):
    """Kinetic energy (J) of the moving links, translation of their centres of mass and rotation (symbolic).

    Parameters
    ----------
    q : casadi.SX or casadi.MX, shape (6,)
        Joint angles (rad): a purely symbolic column, since velocities are its directional derivatives.
    qd : casadi.SX or casadi.MX, shape (6,)
        Joint speeds (rad/s), a purely symbolic column.

    Returns
    -------
    casadi scalar
        ``1/2 sum_i (m_i |v_i|^2 + w_i^T I_i w_i)``, with ``I_i`` the cylinder's inertia about its centre of mass
        in the base frame, ``I_perp (E - a a^T) + I_axial a a^T``.
    """
    T = link_transforms(q)
    # joint j turns about the z axis of DH frame j-1 (the base's z for joint 1) at sign_j * qd_j
    axes = [ca.DM([0.0, 0.0, 1.0])] + [Ti[:3, 2] for Ti in T]
    rates = [float(DH_THETA_SIGN[j]) * qd[j] for j in range(N_JOINTS)]
    energy = 0
    for f, body in zip(_BODY_FRAMES, rigid_bodies_expr(q)):
        m, r, h, a = body["mass"], body["radius"], body["length"], body["axis"]
        v = ca.jtimes(body["com"], q, qd)
        w = sum(axes[j] * rates[j] for j in range(f + 1))  # cheaper than dR/dt R^T, and equal to it
        i_axial = 0.5 * m * r**2
        i_perp = m * (3.0 * r**2 + h**2) / 12.0
        wa = ca.dot(w, a)
        energy = energy + 0.5 * m * ca.dot(v, v) + 0.5 * (i_perp * (ca.dot(w, w) - wa**2) + i_axial * wa**2)
    return energy


def inertial_torque_expr(q, qd, qdd):
    """Joint torques (6,) that the links' motion needs, ``M(q) qdd + C(q, qd) qd`` (symbolic).

    From Lagrange's equation on :func:`kinetic_energy_expr`: ``d/dt (dK/dqd) - dK/dq``, where the time derivative
    of the momenta ``p = dK/dqd = M(q) qd`` is ``dp/dq qd + M(q) qdd``.

    Parameters
    ----------
    q, qd : casadi.SX or casadi.MX, shape (6,)
        Joint angles (rad) and speeds (rad/s): purely symbolic columns.
    qdd : casadi column, shape (6,)
        Joint accelerations (rad/s^2), any expression.

    Returns
    -------
    casadi column, shape (6,)
        Torques (N m); gravity excluded (see :func:`gravity_torque_expr`).
    """
    energy = kinetic_energy_expr(q, qd)
    momenta = ca.gradient(energy, qd)
    return ca.jtimes(momenta, q, qd) + ca.jtimes(momenta, qd, qdd) - ca.gradient(energy, q)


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
    q, qd, qdd = ca.SX.sym("q", N_JOINTS), ca.SX.sym("qd", N_JOINTS), ca.SX.sym("qdd", N_JOINTS)
    energy = kinetic_energy_expr(q, qd)
    return (
        ca.Function("gravity_torque", [q], [gravity_torque_expr(q)]),
        ca.Function("inertia_diagonal", [q], [inertia_diagonal_expr(q)]),
        ca.Function("kinetic_energy", [q, qd], [energy]),
        ca.Function("mass_matrix", [q], [ca.substitute(ca.hessian(energy, qd)[0], qd, ca.DM.zeros(N_JOINTS))]),
        ca.Function("inertial_torque", [q, qd, qdd], [inertial_torque_expr(q, qd, qdd)]),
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


def kinetic_energy(q, qd):
    """Kinetic energy (J) of the moving links at joint angles ``q`` (6,) and speeds ``qd`` (6,), a float."""
    q = as_finite_array(q, "q", shape=(N_JOINTS,))
    qd = as_finite_array(qd, "qd", shape=(N_JOINTS,))
    return float(_functions()[2](q, qd))


def mass_matrix(q):
    """Joint-space mass matrix ``M(q)`` (kg m^2) of the links (no rotors) at ``q`` (6,), shape (6, 6)."""
    q = as_finite_array(q, "q", shape=(N_JOINTS,))
    return np.asarray(_functions()[3](q))


def inertial_torque(q, qd, qdd):
    """Inertial joint torques ``M(q) qdd + C(q, qd) qd`` (N m), shape (6,).

    Parameters
    ----------
    q, qd, qdd : array_like, shape (6,)
        Joint angles (rad), speeds (rad/s) and accelerations (rad/s^2).

    Returns
    -------
    numpy.ndarray, shape (6,)

    Examples
    --------
    >>> import numpy as np
    >>> from tea_cosim.robot.dynamics import inertial_torque
    >>> from tea_cosim.robot.kinematics import HOME_Q
    >>> np.abs(inertial_torque(HOME_Q, np.zeros(6), np.zeros(6))).max()
    0.0
    """
    q = as_finite_array(q, "q", shape=(N_JOINTS,))
    qd = as_finite_array(qd, "qd", shape=(N_JOINTS,))
    qdd = as_finite_array(qdd, "qdd", shape=(N_JOINTS,))
    return np.asarray(_functions()[4](q, qd, qdd)).ravel()
