"""The plant's physics in a few standard experiments (used by ``notebooks/00_plant.ipynb``).

Each function drives the plant alone, with prescribed hand motions, and returns plain arrays; plotting is
left to the caller.
"""

import numpy as np

from ._validation import as_finite_array, check_positive
from .outcome import classify

__all__ = ["smooth_ramp", "lift_response", "pull_at_break", "outcome_map", "vertical_pull"]


def smooth_ramp(t, duration):
    """Minimum-jerk ramp from 0 to 1 over ``duration`` (s), then held at 1.

    Parameters
    ----------
    t : array_like, shape (n,)
    duration : float

    Returns
    -------
    numpy.ndarray, shape (n,)
    """
    s = np.clip(np.asarray(t, dtype=float) / check_positive(duration, "duration"), 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2)


def lift_response(plant, stiffnesses, lift=0.01, duration=2.0, dt=0.01, **leaf):
    """Lift the gripped leaf by ``lift`` (m) in ``duration`` (s) on branches of each stiffness.

    ``**leaf`` are further leaf parameters for :meth:`~tea_cosim.plant.Plant.reset` (a stiff branch lifted by
    1 cm pulls harder than the default grip holds, so a firmer grip shows the branch alone).

    Parameters
    ----------
    plant : tea_cosim.plant.Plant
        The plant FMU, reset for every stiffness.
    stiffnesses : array_like, shape (m,)
        Branch stiffnesses (``branchStiffness``, N/m), one run each.
    lift : float
        Final height of the hand (m), reached by a minimum-jerk ramp (:func:`smooth_ramp`).
    duration : float
        Duration of the ramp (s); the lift is then held for 0.5 s.
    dt : float
        Sample (and plant step) interval of the hand trajectory (s).
    **leaf
        Leaf parameters for :meth:`~tea_cosim.plant.Plant.reset` (``branchStiffness`` is set per run).

    Returns
    -------
    dict
        ``time`` (n,), ``z`` (n,) and ``Fz`` (len(stiffnesses), n): the upward pull on the leaf (N).
    """
    ks = as_finite_array(stiffnesses, "stiffnesses", ndim=1)
    t = np.arange(0.0, duration + 0.5 + dt / 2, dt)
    z = lift * smooth_ramp(t, duration)
    pulls = np.array([-plant.run(t, 0 * t, z, 0 * t, **dict(leaf, branchStiffness=k))["Fz"] for k in ks])
    return {"time": t, "z": z, "Fz": pulls}


def pull_at_break(plant, rotations, pull_rate=0.005, rotate_time=1.0, duration=8.0, dt=0.01, **leaf):
    """Turn the hand to each rotation (with the shear-free lateral motion y = -L theta / 2), then pull up.

    Parameters
    ----------
    plant : tea_cosim.plant.Plant
        The plant FMU, reset for every rotation.
    rotations : array_like, shape (m,)
        Rotation held during the pull (rad).
    pull_rate : float
        Lift speed after the rotation (m/s).
    rotate_time : float
        Duration of the minimum-jerk turn to the rotation (s); the pull starts when it ends.
    duration : float
        Length of each run, the turn included (s).
    dt : float
        Sample (and plant step) interval of the hand trajectory (s).
    **leaf
        Leaf parameters for :meth:`~tea_cosim.plant.Plant.reset`.

    Returns
    -------
    dict
        ``rotation`` (m,), ``pull`` (m,): the largest pull before the break (N, NaN if it did not break),
        and ``outcome`` (m,) codes of :class:`~tea_cosim.outcome.Outcome`.
    """
    rot = as_finite_array(rotations, "rotations", ndim=1)
    length = leaf.get("petioleLength", plant.parameter_defaults["petioleLength"])
    t = np.arange(0.0, duration, dt)
    pulls, codes = [], []
    for r in rot:
        theta = r * smooth_ramp(t, rotate_time)
        z = pull_rate * np.clip(t - rotate_time, 0.0, None)
        res = plant.run(t, -0.5 * length * theta, z, theta, **leaf)
        code = int(classify(res["detached"][-1], res["torn"][-1], res["pulledOut"][-1]))
        pulls.append(np.max(-res["Fz"]) if res["detached"][-1] else np.nan)
        codes.append(code)
    return {"rotation": rot, "pull": np.array(pulls), "outcome": np.array(codes)}


def outcome_map(plant, rotations, laterals, lift=0.01, duration=3.0, hold=1.0, dt=0.01, **leaf):
    """Outcome of smooth motions to every (rotation, lateral) amplitude pair, with a fixed lift.

    Parameters
    ----------
    plant : tea_cosim.plant.Plant
        The plant FMU, reset for every pair.
    rotations : array_like, shape (m,)
        Final rotations theta_x (rad).
    laterals : array_like, shape (p,)
        Final lateral displacements y (m).
    lift : float
        Final height z (m), the same for every pair.
    duration : float
        Duration of the minimum-jerk motion of y, z and theta_x together (s).
    hold : float
        Time the end pose is held afterwards (s).
    dt : float
        Sample (and plant step) interval of the hand trajectory (s).
    **leaf
        Leaf parameters for :meth:`~tea_cosim.plant.Plant.reset`.

    Returns
    -------
    numpy.ndarray of int, shape (len(rotations), len(laterals))
        :class:`~tea_cosim.outcome.Outcome` codes.
    """
    rot = as_finite_array(rotations, "rotations", ndim=1)
    lat = as_finite_array(laterals, "laterals", ndim=1)
    t = np.arange(0.0, duration + hold, dt)
    s = smooth_ramp(t, duration)
    grid = np.empty((rot.size, lat.size), dtype=int)
    for i, r in enumerate(rot):
        for j, a in enumerate(lat):
            res = plant.run(t, a * s, lift * s, r * s, **leaf)
            grid[i, j] = int(classify(res["detached"][-1], res["torn"][-1], res["pulledOut"][-1]))
    return grid


def vertical_pull(plant, lift=0.03, duration=3.0, dt=0.01, **leaf):
    """A pure vertical pull (no rotation, no lateral motion): the full recorded trace of :meth:`Plant.run`.

    Parameters
    ----------
    plant : tea_cosim.plant.Plant
        The plant FMU.
    lift : float
        Final height of the hand (m), reached by a minimum-jerk ramp (:func:`smooth_ramp`).
    duration : float
        Duration of the ramp (s); the lift is then held for 0.5 s.
    dt : float
        Sample (and plant step) interval of the hand trajectory (s).
    **leaf
        Leaf parameters for :meth:`~tea_cosim.plant.Plant.reset`.

    Returns
    -------
    dict of str to numpy.ndarray
        As :meth:`~tea_cosim.plant.Plant.run`: ``time`` and every output and flag, each of shape (n,).
    """
    t = np.arange(0.0, duration + 0.5, dt)
    return plant.run(t, 0 * t, lift * smooth_ramp(t, duration), 0 * t, **leaf)
