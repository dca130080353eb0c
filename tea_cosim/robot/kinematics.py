"""Kinematics of the Kinova Jaco2 j2n6s300 (6-DOF, curved 60 deg wrist), symbolic in CasADi.

The model is the classic Denavit-Hartenberg table of Kinova's ROS driver (``kinova_arm_kinematics.cpp``,
branch j2n6), with the values, signs and offsets copied as they are (see ``REFERENCE.md``)::

    theta_i = sign_i * q_i + offset_i
    T_{i-1,i} = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)

The last DH frame is the driver's ``j2n6s300_end_effector`` frame (on the hand axis, +z out of the hand).
The *grasp point* is the meeting point of the closed fingertips, :data:`GRASP_OFFSET_M` further along that +z.

Every expression is built with CasADi operations only, so the same functions accept ``SX``/``MX`` symbols (to
build larger Functions, e.g. the compiled robot step) and numbers. Numerical helpers
(:func:`forward_kinematics`, :func:`geometric_jacobian`) evaluate CasADi Functions built once per process.

Check against Kinova's firmware Cartesian home (done in the tests and reported by :func:`firmware_home_check`):
at :data:`HOME_Q` the model puts the end effector at (0.21278, -0.25665, 0.50692) m, i.e. 2.8 mm from the
firmware's (0.21232, -0.25720, 0.50965) m, and its Euler XYZ angles (intrinsic X-Y-Z, Kinova's convention)
at (1.6527, 1.1164, 0.1206) rad against (1.6377, 1.1132, 0.1341) rad, a rotation of 0.42 deg. Sign or offset
mistakes give errors of centimetres to metres (flipping the sign of ``e2`` alone gives 1.9 cm, the sign of joint
1 (+1 instead of -1) 66 cm), so the convention is right; joint angles within 0.28 deg of :data:`HOME_Q` reproduce
the firmware pose exactly, so the remaining gap is the rounding of the SRDF "Home" angles relative to the
firmware's own home, not the model.
"""

import functools

import casadi as ca
import numpy as np

from .._validation import as_finite_array
from ..errors import InputError

__all__ = [
    "D1",
    "D2",
    "D3",
    "D4",
    "D5",
    "D6",
    "E2",
    "WRIST_ANGLE_RAD",
    "DH_A",
    "DH_D",
    "DH_ALPHA",
    "DH_THETA_SIGN",
    "DH_THETA_OFFSET",
    "GRASP_OFFSET_M",
    "N_JOINTS",
    "JOINT_LOWER_RAD",
    "JOINT_UPPER_RAD",
    "VELOCITY_LIMITS_RAD_S",
    "TORQUE_LIMITS_NM",
    "HOME_Q",
    "FIRMWARE_HOME_POSITION_M",
    "FIRMWARE_HOME_EULER_XYZ_RAD",
    "dh_transform",
    "link_transforms",
    "end_effector_transform",
    "grasp_transform",
    "geometric_jacobian_expr",
    "kinematics_functions",
    "forward_kinematics",
    "geometric_jacobian",
    "rotation_x",
    "rotation_y",
    "rotation_z",
    "euler_xyz_from_rotation",
    "rotation_from_euler_xyz",
    "check_joint_limits",
    "firmware_home_check",
]

# --- geometry (m), from kinova-ros j2n6 -------------------------------------------------------------------
D1 = 0.2755  # base to shoulder
D2 = 0.41  # upper arm
D3 = 0.2073  # forearm
D4 = 0.0741  # first wrist segment
D5 = 0.0741  # second wrist segment
D6 = 0.160  # wrist to end-effector frame (hand length)
E2 = 0.0098  # elbow offset
WRIST_ANGLE_RAD = np.deg2rad(60.0)
_AA = WRIST_ANGLE_RAD / 2.0  # "aa" of the driver: half the wrist angle
_K = np.sin(_AA) / np.sin(2.0 * _AA)

N_JOINTS = 6
DH_A = np.array([0.0, D2, 0.0, 0.0, 0.0, 0.0])
DH_D = np.array([D1, 0.0, -E2, -(D3 + _K * D4), -(_K * D4 + _K * D5), -(_K * D5 + D6)])
DH_ALPHA = np.array([np.pi / 2, np.pi, np.pi / 2, 2 * _AA, 2 * _AA, np.pi])
DH_THETA_SIGN = np.array([-1.0, 1.0, 1.0, 1.0, 1.0, 1.0])
DH_THETA_OFFSET = np.array([0.0, -np.pi / 2, np.pi / 2, 0.0, -np.pi, np.pi / 2])

#: Distance (m) from the end-effector frame to the closed fingertips, along the end-effector +z.
GRASP_OFFSET_M = 0.04

# --- limits -------------------------------------------------------------------------------------------------
# Continuous joints (1, 4, 5, 6) get infinite bounds; j2 47..313 deg, j3 19..341 deg.
JOINT_LOWER_RAD = np.array([-np.inf, np.deg2rad(47.0), np.deg2rad(19.0), -np.inf, -np.inf, -np.inf])
JOINT_UPPER_RAD = np.array([np.inf, np.deg2rad(313.0), np.deg2rad(341.0), np.inf, np.inf, np.inf])
VELOCITY_LIMITS_RAD_S = np.deg2rad([36.0, 36.0, 36.0, 48.0, 48.0, 48.0])
TORQUE_LIMITS_NM = np.array([40.0, 80.0, 40.0, 20.0, 20.0, 20.0])

#: "Home" of j2n6s300.srdf (rad), the driver's angles taken as they are.
HOME_Q = np.array([4.8046852, 2.92482, 1.002, 4.2031852, 1.4458, 1.3233])
FIRMWARE_HOME_POSITION_M = np.array([0.21232, -0.25720, 0.50965])
FIRMWARE_HOME_EULER_XYZ_RAD = np.array([1.6377, 1.1132, 0.1341])


def dh_transform(theta, d, a, alpha):
    """Classic DH homogeneous transform ``Rz(theta) Tz(d) Tx(a) Rx(alpha)``.

    Parameters
    ----------
    theta : float or casadi.SX or casadi.MX
        Joint angle of the DH row (rad).
    d, a, alpha : float
        DH offset (m), length (m) and twist (rad).

    Returns
    -------
    casadi.SX or casadi.MX or casadi.DM, shape (4, 4)
    """
    ct, st = ca.cos(theta), ca.sin(theta)
    ca_, sa = float(np.cos(alpha)), float(np.sin(alpha))
    # Exact zeros instead of 6e-17 keep the generated expressions short.
    ca_ = 0.0 if abs(ca_) < 1e-15 else ca_
    sa = 0.0 if abs(sa) < 1e-15 else sa
    return ca.vertcat(
        ca.horzcat(ct, -st * ca_, st * sa, a * ct),
        ca.horzcat(st, ct * ca_, -ct * sa, a * st),
        ca.horzcat(0, sa, ca_, d),
        ca.horzcat(0, 0, 0, 1),
    )


def link_transforms(q):
    """Base-to-frame transforms of the six DH frames.

    Parameters
    ----------
    q : casadi.SX or casadi.MX or array_like, shape (6,)
        Joint angles (rad), as the driver reports them.

    Returns
    -------
    list of 6 casadi matrices, each shape (4, 4)
        ``T_0i`` for i = 1..6; the last is the end-effector frame.
    """
    q = _as_casadi_vector(q)
    out = []
    T = None
    for i in range(N_JOINTS):
        theta = DH_THETA_SIGN[i] * q[i] + DH_THETA_OFFSET[i]
        Ti = dh_transform(theta, DH_D[i], DH_A[i], DH_ALPHA[i])
        T = Ti if T is None else ca.mtimes(T, Ti)
        out.append(T)
    return out


def end_effector_transform(q):
    """Base-to-end-effector transform ``T_06`` (4x4) for joint angles ``q`` (6,)."""
    return link_transforms(q)[-1]


def grasp_transform(q, grasp_offset=GRASP_OFFSET_M):
    """Base-to-grasp-point transform: the end-effector frame moved ``grasp_offset`` (m) along its +z.

    Parameters
    ----------
    q : casadi.SX or casadi.MX or array_like, shape (6,)
    grasp_offset : float

    Returns
    -------
    casadi matrix, shape (4, 4)
    """
    T = end_effector_transform(q)
    p = T[:3, 3] + grasp_offset * T[:3, 2]
    return ca.vertcat(ca.horzcat(T[:3, :3], p), ca.horzcat(0, 0, 0, 1))


def geometric_jacobian_expr(q, grasp_offset=GRASP_OFFSET_M):
    """Geometric Jacobian of the grasp frame, by CasADi differentiation.

    Rows 0-2: linear velocity of the grasp point, ``dp/dq``; rows 3-5: angular velocity in the base frame,
    column ``j`` being ``vee(dR/dq_j R^T)``. Both are obtained by differentiating the forward kinematics, so no
    joint-axis bookkeeping (signs, offsets) can go wrong.

    Parameters
    ----------
    q : casadi.SX or casadi.MX, shape (6,)
        Symbolic joint angles (must be a symbol, since it is differentiated).
    grasp_offset : float

    Returns
    -------
    casadi matrix, shape (6, 6)
    """
    T = grasp_transform(q, grasp_offset)
    p = T[:3, 3]
    R = T[:3, :3]
    Jv = ca.jacobian(p, q)
    cols = []
    for j in range(N_JOINTS):
        dR = ca.jacobian(ca.vec(R), q[j]).reshape((3, 3))
        S = ca.mtimes(dR, R.T)  # skew-symmetric
        cols.append(ca.vertcat(S[2, 1], S[0, 2], S[1, 0]))
    Jw = ca.horzcat(*cols)
    return ca.vertcat(Jv, Jw)


@functools.lru_cache(maxsize=None)
def kinematics_functions(grasp_offset=GRASP_OFFSET_M):
    """CasADi Functions of the kinematics, built once per process and grasp offset.

    Returns
    -------
    dict of casadi.Function
        ``"end_effector"``: q (6) -> T (4x4); ``"grasp"``: q -> T (4x4); ``"jacobian"``: q -> J (6x6) of the
        grasp frame.
    """
    q = ca.SX.sym("q", N_JOINTS)
    return {
        "end_effector": ca.Function("fk_end_effector", [q], [end_effector_transform(q)], ["q"], ["T"]),
        "grasp": ca.Function("fk_grasp", [q], [grasp_transform(q, grasp_offset)], ["q"], ["T"]),
        "jacobian": ca.Function("jacobian_grasp", [q], [geometric_jacobian_expr(q, grasp_offset)], ["q"], ["J"]),
    }


def forward_kinematics(q, frame="grasp", grasp_offset=GRASP_OFFSET_M):
    """Pose of the end-effector or grasp frame in the base frame.

    Parameters
    ----------
    q : array_like, shape (6,)
        Joint angles (rad).
    frame : {"grasp", "end_effector"}
    grasp_offset : float
        Fingertip distance beyond the end-effector frame (m), used for ``frame="grasp"``.

    Returns
    -------
    numpy.ndarray, shape (4, 4)
        Homogeneous transform (position in m).

    Examples
    --------
    >>> from tea_cosim.robot.kinematics import forward_kinematics, HOME_Q
    >>> forward_kinematics(HOME_Q, frame="end_effector")[:3, 3].round(3)
    array([ 0.213, -0.257,  0.507])
    """
    q = as_finite_array(q, "q", shape=(N_JOINTS,))
    if frame not in ("grasp", "end_effector"):
        raise InputError(f"Parameter `frame`: expected 'grasp' or 'end_effector', got {frame!r}")
    return np.asarray(kinematics_functions(float(grasp_offset))[frame](q))


def geometric_jacobian(q, grasp_offset=GRASP_OFFSET_M):
    """Geometric Jacobian (6x6) of the grasp frame: rows (vx, vy, vz, wx, wy, wz) in the base frame.

    Parameters
    ----------
    q : array_like, shape (6,)
        Joint angles (rad).
    grasp_offset : float

    Returns
    -------
    numpy.ndarray, shape (6, 6)

    Examples
    --------
    >>> from tea_cosim.robot.kinematics import geometric_jacobian, HOME_Q
    >>> geometric_jacobian(HOME_Q).shape
    (6, 6)
    """
    q = as_finite_array(q, "q", shape=(N_JOINTS,))
    return np.asarray(kinematics_functions(float(grasp_offset))["jacobian"](q))


def rotation_x(angle):
    """Rotation matrix (3x3) about X by ``angle`` (rad); numpy, or CasADi if ``angle`` is symbolic."""
    return _rot(angle, 0)


def rotation_y(angle):
    """Rotation matrix (3x3) about Y by ``angle`` (rad); numpy, or CasADi if ``angle`` is symbolic."""
    return _rot(angle, 1)


def rotation_z(angle):
    """Rotation matrix (3x3) about Z by ``angle`` (rad); numpy, or CasADi if ``angle`` is symbolic."""
    return _rot(angle, 2)


def _rot(angle, axis):
    symbolic = isinstance(angle, (ca.SX, ca.MX))
    c, s = (ca.cos(angle), ca.sin(angle)) if symbolic else (np.cos(angle), np.sin(angle))
    if axis == 0:
        rows = [[1, 0, 0], [0, c, -s], [0, s, c]]
    elif axis == 1:
        rows = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    else:
        rows = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    if symbolic:
        return ca.vertcat(*[ca.horzcat(*r) for r in rows])
    return np.array(rows, dtype=float)


def euler_xyz_from_rotation(R):
    """Angles (a, b, c) with ``R = Rx(a) Ry(b) Rz(c)`` (Kinova's "Euler XYZ").

    Read as rotations about the *fixed* axes, ``R`` applies Rz(c) first, then Ry(b), then Rx(a): for a relative
    rotation ``R_rel = R_hand R_grasp^T`` (base frame), ``a`` is the hand's rotation about the world X axis.

    Parameters
    ----------
    R : array_like or casadi matrix, shape (3, 3)

    Returns
    -------
    numpy.ndarray, shape (3,), or casadi column (3,) if ``R`` is symbolic
    """
    if isinstance(R, (ca.SX, ca.MX)):
        a = ca.atan2(-R[1, 2], R[2, 2])
        b = ca.asin(ca.fmin(ca.fmax(R[0, 2], -1.0), 1.0))
        c = ca.atan2(-R[0, 1], R[0, 0])
        return ca.vertcat(a, b, c)
    R = as_finite_array(R, "R", shape=(3, 3))
    return np.array(
        [np.arctan2(-R[1, 2], R[2, 2]), np.arcsin(np.clip(R[0, 2], -1.0, 1.0)), np.arctan2(-R[0, 1], R[0, 0])]
    )


def rotation_from_euler_xyz(angles):
    """Inverse of :func:`euler_xyz_from_rotation`: ``Rx(a) Ry(b) Rz(c)`` (3x3) for ``angles`` (3,)."""
    a, b, c = as_finite_array(angles, "angles", shape=(3,))
    return rotation_x(a) @ rotation_y(b) @ rotation_z(c)


def check_joint_limits(q, name="q"):
    """Raise :class:`InputError` if ``q`` (6,) violates the j2/j3 position limits; return it as an array.

    Parameters
    ----------
    q : array_like, shape (6,)
        Joint angles (rad), checked against :data:`JOINT_LOWER_RAD` and :data:`JOINT_UPPER_RAD` (to 1e-9 rad).
    name : str
        The parameter's name in the :class:`InputError` message.

    Returns
    -------
    numpy.ndarray, shape (6,)

    Raises
    ------
    InputError
        If ``q`` is not finite, not of shape (6,), or outside the limits (the first offending joint is named).
    """
    q = as_finite_array(q, name, shape=(N_JOINTS,))
    bad = np.flatnonzero((q < JOINT_LOWER_RAD - 1e-9) | (q > JOINT_UPPER_RAD + 1e-9))
    if bad.size:
        j = int(bad[0])
        raise InputError(
            f"Parameter `{name}`: joint {j + 1} = {np.rad2deg(q[j]):.2f} deg is outside "
            f"[{np.rad2deg(JOINT_LOWER_RAD[j]):.0f}, {np.rad2deg(JOINT_UPPER_RAD[j]):.0f}] deg"
        )
    return q


def firmware_home_check():
    """Compare the DH model at :data:`HOME_Q` with Kinova's firmware Cartesian home.

    Returns
    -------
    dict
        ``position`` (3,) and ``euler_xyz`` (3,) of the model, ``position_error_m`` (norm of the difference),
        ``rotation_error_rad`` (angle of the relative rotation).

    Examples
    --------
    >>> from tea_cosim.robot.kinematics import firmware_home_check
    >>> firmware_home_check()["position_error_m"] < 0.003
    True
    """
    T = forward_kinematics(HOME_Q, frame="end_effector")
    R_fw = rotation_from_euler_xyz(FIRMWARE_HOME_EULER_XYZ_RAD)
    dR = R_fw.T @ T[:3, :3]
    angle = float(np.arccos(np.clip((np.trace(dR) - 1.0) / 2.0, -1.0, 1.0)))
    return {
        "position": T[:3, 3].copy(),
        "euler_xyz": euler_xyz_from_rotation(T[:3, :3]),
        "position_error_m": float(np.linalg.norm(T[:3, 3] - FIRMWARE_HOME_POSITION_M)),
        "rotation_error_rad": angle,
    }


def _as_casadi_vector(q):
    if isinstance(q, (ca.SX, ca.MX, ca.DM)):
        if q.numel() != N_JOINTS:
            raise InputError(f"Parameter `q`: expected {N_JOINTS} joint angles, got {q.numel()}")
        return q
    return ca.DM(as_finite_array(q, "q", shape=(N_JOINTS,)))
