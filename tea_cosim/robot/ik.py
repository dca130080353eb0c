"""Inverse kinematics of a 6-D grasp pose by IPOPT, within the joint limits, from a seed.

The problem is a nonlinear least squares on the grasp frame (position scaled by :data:`POSITION_SCALE_M`,
rotation by the Frobenius distance of the rotation matrices) with a tiny pull towards the seed, which picks the
solution branch nearest to it. IPOPT is built once per process and grasp offset (about 3 ms a solve).

A target is *unreachable* when the best pose IPOPT finds is still further than the tolerances from it (the
workspace boundary or a joint limit is in the way); a failure of the solver itself (iteration limit, invalid
numbers, restoration failure) is a :class:`~tea_cosim.errors.SolverError`.
"""

import functools

import casadi as ca
import numpy as np

from .._validation import as_finite_array, check_positive
from ..errors import InputError, SolverError, UnreachablePoseError
from .kinematics import (
    GRASP_OFFSET_M,
    HOME_Q,
    JOINT_LOWER_RAD,
    JOINT_UPPER_RAD,
    N_JOINTS,
    forward_kinematics,
    grasp_transform,
)

__all__ = [
    "POSITION_SCALE_M",
    "POSITION_TOLERANCE_M",
    "ROTATION_TOLERANCE_RAD",
    "solve_ik",
    "pose_error",
    "check_rotation_matrix",
]

#: Length that makes a position error comparable to a rotation error (1 rad ~ 0.1 m at the hand).
POSITION_SCALE_M = 0.1
POSITION_TOLERANCE_M = 1e-4
ROTATION_TOLERANCE_RAD = 1e-3
_SEED_WEIGHT = 1e-9  # small enough to leave the pose error at ~1e-9 m, large enough to choose a branch
_REACHED_STATUSES = {
    "Solve_Succeeded",
    "Solved_To_Acceptable_Level",
    "Search_Direction_Becomes_Too_Small",
    "Infeasible_Problem_Detected",
    "Feasible_Point_Found",
}


@functools.lru_cache(maxsize=None)
def _ik_solver(grasp_offset):
    q = ca.SX.sym("q", N_JOINTS)
    p_target = ca.SX.sym("p_target", 3)
    R_target = ca.SX.sym("R_target", 3, 3)
    seed = ca.SX.sym("seed", N_JOINTS)
    T = grasp_transform(q, grasp_offset)
    r = ca.vertcat((T[:3, 3] - p_target) / POSITION_SCALE_M, ca.vec(T[:3, :3] - R_target) / np.sqrt(2.0))
    f = 0.5 * ca.sumsqr(r) + 0.5 * _SEED_WEIGHT * ca.sumsqr(q - seed)
    nlp = {"x": q, "p": ca.vertcat(p_target, ca.vec(R_target), seed), "f": f}
    opts = {
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "print_time": False,
        "ipopt.tol": 1e-12,
        "ipopt.acceptable_tol": 1e-9,
        "ipopt.max_iter": 200,
    }
    return ca.nlpsol("jaco2_ik", "ipopt", nlp, opts)


def check_rotation_matrix(R, name="rotation"):
    """Return ``R`` as a (3, 3) array after checking it is a proper rotation (orthonormal, det +1, to 1e-6).

    Parameters
    ----------
    R : array_like, shape (3, 3)
        The matrix to check.
    name : str
        The parameter's name in the :class:`InputError` message.

    Returns
    -------
    numpy.ndarray, shape (3, 3)

    Raises
    ------
    InputError
        If ``R`` is not finite, not (3, 3), or not a proper rotation.
    """
    R = as_finite_array(R, name, shape=(3, 3))
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0:
        raise InputError(f"Parameter `{name}`: not a rotation matrix (R^T R != I or det R < 0)")
    return R


def pose_error(q, position, rotation, grasp_offset=GRASP_OFFSET_M):
    """Distance (m) and rotation angle (rad) between the grasp frame at ``q`` (6,) and a target pose.

    Parameters
    ----------
    q : array_like, shape (6,)
    position : array_like, shape (3,)
    rotation : array_like, shape (3, 3)
    grasp_offset : float

    Returns
    -------
    tuple of float
        ``(position_error_m, rotation_error_rad)``.
    """
    T = forward_kinematics(q, grasp_offset=grasp_offset)
    dR = np.asarray(rotation, dtype=float).T @ T[:3, :3]
    angle = float(np.arccos(np.clip((np.trace(dR) - 1.0) / 2.0, -1.0, 1.0)))
    return float(np.linalg.norm(T[:3, 3] - np.asarray(position, dtype=float))), angle


def solve_ik(
    position,
    rotation,
    seed=None,
    grasp_offset=GRASP_OFFSET_M,
    position_tolerance=POSITION_TOLERANCE_M,
    rotation_tolerance=ROTATION_TOLERANCE_RAD,
):
    """Joint angles that put the grasp frame at a target pose.

    Parameters
    ----------
    position : array_like, shape (3,)
        Target grasp-point position in the base frame (m).
    rotation : array_like, shape (3, 3)
        Target grasp-frame orientation (columns: hand x, y, z axes in the base frame).
    seed : array_like, shape (6,), optional
        Starting joint angles (rad); the solution nearest to it is preferred. Default :data:`HOME_Q`.
    grasp_offset : float
        Fingertip distance beyond the end-effector frame (m).
    position_tolerance, rotation_tolerance : float
        Largest residual (m, rad) accepted as "reached".

    Returns
    -------
    numpy.ndarray, shape (6,)
        Joint angles (rad) within the joint limits.

    Raises
    ------
    UnreachablePoseError
        If the best pose found is further than the tolerances from the target.
    SolverError
        If IPOPT fails for another reason.
    InputError
        If an argument is malformed (NaN, wrong shape, not a rotation matrix).

    Examples
    --------
    >>> import numpy as np
    >>> from tea_cosim.robot.ik import solve_ik
    >>> from tea_cosim.robot.kinematics import forward_kinematics, HOME_Q
    >>> T = forward_kinematics(HOME_Q + 0.1)
    >>> q = solve_ik(T[:3, 3], T[:3, :3], seed=HOME_Q)
    >>> bool(np.allclose(forward_kinematics(q), T, atol=1e-6))
    True
    """
    p = as_finite_array(position, "position", shape=(3,))
    R = check_rotation_matrix(rotation)
    q0 = HOME_Q if seed is None else as_finite_array(seed, "seed", shape=(N_JOINTS,))
    position_tolerance = check_positive(position_tolerance, "position_tolerance")
    rotation_tolerance = check_positive(rotation_tolerance, "rotation_tolerance")
    # Start strictly inside the limits so that IPOPT's interior point has room.
    margin = 1e-3
    x0 = np.clip(q0, JOINT_LOWER_RAD + margin, JOINT_UPPER_RAD - margin)
    solver = _ik_solver(float(grasp_offset))
    try:
        sol = solver(
            x0=x0,
            p=np.concatenate([p, R.ravel(order="F"), q0]),
            lbx=JOINT_LOWER_RAD,
            ubx=JOINT_UPPER_RAD,
        )
    except RuntimeError as exc:  # CasADi raises on evaluation errors inside IPOPT
        raise SolverError(f"IPOPT failed on the inverse kinematics of {_describe(p, R)}: {exc}") from exc
    status = solver.stats()["return_status"]
    q = np.asarray(sol["x"]).ravel()
    if not np.all(np.isfinite(q)):
        raise SolverError(f"IPOPT returned non-finite joint angles for {_describe(p, R)} (status {status})")
    q = np.clip(q, JOINT_LOWER_RAD, JOINT_UPPER_RAD)
    # Continuous joints: the pose is 2 pi periodic in them, so take the turn nearest to the seed.
    cont = ~np.isfinite(JOINT_LOWER_RAD)
    q[cont] = q0[cont] + (q[cont] - q0[cont] + np.pi) % (2.0 * np.pi) - np.pi
    dp, dth = pose_error(q, p, R, grasp_offset)
    if dp <= position_tolerance and dth <= rotation_tolerance:
        return q
    if status in _REACHED_STATUSES:
        raise UnreachablePoseError(
            f"Grasp pose {_describe(p, R)} is out of reach: the closest pose found is {dp * 1e3:.2f} mm and "
            f"{np.rad2deg(dth):.2f} deg away (tolerances {position_tolerance * 1e3:g} mm, "
            f"{np.rad2deg(rotation_tolerance):g} deg); IPOPT status {status}"
        )
    raise SolverError(
        f"IPOPT failed on the inverse kinematics of {_describe(p, R)}: status {status}, residual "
        f"{dp * 1e3:.2f} mm, {np.rad2deg(dth):.2f} deg"
    )


def _describe(p, R):
    return f"position {np.array2string(p, precision=4)} m, rotation {np.array2string(R.ravel(), precision=3)}"
