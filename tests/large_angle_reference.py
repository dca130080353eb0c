"""Closed forms of the large-rotation petiole (its rest arc and no-shear pose), for the elastica tests."""

import numpy as np


def arc_functions(theta):
    """The pure-bending arc's functions of the tip rotation, in closed form.

    Parameters
    ----------
    theta : float
        Rotation of the tip relative to the base (rad).

    Returns
    -------
    tuple of 4 float
        ``A = (1 - cos θ)/θ``, ``B = sin θ/θ`` (the arc tip at ``L (-A, B)``), ``P`` (lateral compliance at fixed
        tip rotation, in units of L³/EI) and ``b`` (its moment coupling, in units of L; also dA/dθ).
    """
    t = float(theta)
    if abs(t) < 1e-3:  # the closed forms cancel catastrophically: leading Taylor terms
        t2 = t * t
        return t / 2 - t * t2 / 24, 1 - t2 / 6, 1 / 12 - t2 / 40, 0.5 - t2 / 8
    s, c = np.sin(t), np.cos(t)
    a = (1 - c) / t
    b = (t * s - (1 - c)) / t**2
    cyy = (t * s**2 - 2 * s * (1 - c) + t / 2 - np.sin(2 * t) / 4) / t**3
    return a, s / t, cyy - b**2, b


def no_shear_pose(theta, length):
    """Hand displacement (y, z) from the grasp pose that keeps the petiole on its pure-bending arc.

    Parameters
    ----------
    theta : float
        Hand rotation about X (rad).
    length : float
        Free petiole length (m).

    Returns
    -------
    tuple of 2 float
        ``y = -L (1 - cos θ)/θ`` and ``z = -L (1 - sin θ/θ)`` (m).
    """
    a, b_, _, _ = arc_functions(theta)
    return -length * a, -length * (1 - b_)


