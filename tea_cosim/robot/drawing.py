"""Points to draw the Jaco2 as a stick figure: the base, the six DH frame origins and the grasp point.

The DH frame origins are not all at the physical joints (a classic DH frame sits where the common normal of two
joint axes meets the next axis), but the polyline through them follows the arm's links closely enough to show its
motion, and its last two points are exactly the end-effector frame and the grasp point the controller tracks.
"""

import functools

import casadi as ca
import numpy as np

from .._validation import as_finite_array
from ..errors import InputError
from .kinematics import GRASP_OFFSET_M, N_JOINTS, link_transforms

__all__ = ["link_positions", "POINT_NAMES"]

#: Names of the points :func:`link_positions` returns, in order.
POINT_NAMES = ("base", "frame1", "frame2", "frame3", "frame4", "frame5", "end_effector", "grasp")


@functools.lru_cache(maxsize=None)
def _points_function(grasp_offset):
    q = ca.SX.sym("q", N_JOINTS)
    frames = link_transforms(q)
    T = frames[-1]
    points = [ca.DM.zeros(3, 1)] + [F[:3, 3] for F in frames] + [T[:3, 3] + grasp_offset * T[:3, 2]]
    return ca.Function("link_positions", [q], [ca.horzcat(*points)], ["q"], ["points"])


def link_positions(q, grasp_offset=GRASP_OFFSET_M):
    """Base-frame positions of the points of the arm's stick figure.

    Parameters
    ----------
    q : array_like, shape (6,) or (n, 6)
        Joint angles (rad), one configuration or one per row (e.g. a record's ``q1``..``q6``).
    grasp_offset : float
        Fingertip distance beyond the end-effector frame (m).

    Returns
    -------
    numpy.ndarray, shape (8, 3) or (n, 8, 3)
        Positions (m) of :data:`POINT_NAMES`: the base origin, the DH frames 1 to 5, the end-effector frame
        (frame 6) and the grasp point.

    Examples
    --------
    >>> from tea_cosim.robot.kinematics import HOME_Q
    >>> link_positions(HOME_Q).shape
    (8, 3)
    """
    arr = as_finite_array(q, "q")
    shape, single = arr.shape, arr.ndim == 1
    arr = np.atleast_2d(arr)
    if arr.ndim != 2 or arr.shape[1] != N_JOINTS or arr.shape[0] < 1:
        raise InputError(f"Parameter `q`: expected shape (6,) or (n, 6), got {shape}")
    f = _points_function(float(grasp_offset)).map(arr.shape[0])
    out = np.asarray(f(arr.T)).reshape(3, len(POINT_NAMES), arr.shape[0], order="F").transpose(2, 1, 0)
    return out[0] if single else out
