"""Figures of notebook 00: the plant on its own (force against lift, pull at break, outcome maps, a pure pull).

Each function takes what :mod:`tea_cosim.plant_study` computes and returns a :class:`matplotlib.figure.Figure`.
"""

import numpy as np

from ..outcome import Outcome, first_event
from ._style import new_figure, require_keys

__all__ = ["force_against_lift", "pull_at_break", "outcome_maps", "vertical_pull"]


def force_against_lift(lift, stiffnesses):
    """Pull on the leaf against the lift, one curve per branch stiffness.

    Parameters
    ----------
    lift : dict
        :func:`tea_cosim.plant_study.lift_response`'s result: ``z`` (n,) in m and ``Fz`` (n_k, n) in N.
    stiffnesses : sequence of float, length n_k
        The branch stiffnesses (N/m), for the legend.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> z = np.linspace(0, 0.004, 5)
    >>> force_against_lift({"z": z, "Fz": np.outer([50.0, 500.0], z)}, [50.0, 500.0]).axes[0].get_title()
    'Force against lift'
    """
    require_keys(lift, ("z", "Fz"), "lift")
    fig = new_figure((5, 3.5))
    ax = fig.add_subplot()
    for k, fz in zip(stiffnesses, lift["Fz"]):
        ax.plot(np.asarray(lift["z"]) * 1e3, fz, label=f"k = {k:g} N/m")
    ax.set(xlabel="lift z [mm]", ylabel="pull on the leaf [N]", title="Force against lift")
    ax.legend()
    return fig


def pull_at_break(brk):
    """The pull at which the petiole breaks against the rotation held while pulling.

    Parameters
    ----------
    brk : dict
        :func:`tea_cosim.plant_study.pull_at_break`'s result: ``rotation`` (n,) in rad and ``pull`` (n,) in N.

    Returns
    -------
    matplotlib.figure.Figure
    """
    require_keys(brk, ("rotation", "pull"), "brk")
    fig = new_figure((5, 3.5))
    ax = fig.add_subplot()
    ax.plot(brk["rotation"], brk["pull"], "o-")
    ax.set(xlabel="rotation held while pulling [rad]", ylabel="pull at break [N]",
           title="Pull needed to break the petiole")
    return fig


def outcome_maps(maps, rotations, laterals):
    """Outcome of smooth motions over rotation and lateral amplitude, one map per branch stiffness.

    Parameters
    ----------
    maps : dict of float to numpy.ndarray
        Branch stiffness (N/m) to :func:`tea_cosim.plant_study.outcome_map`'s grid of outcome codes,
        shape (n_rotations, n_laterals).
    rotations : array_like, shape (n_rotations,)
        Rotation amplitudes (rad), the grids' rows.
    laterals : array_like, shape (n_laterals,)
        Lateral amplitudes (m), the grids' columns.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Rectangle

    rot, lat = np.asarray(rotations, dtype=float), np.asarray(laterals, dtype=float)
    cmap = ListedColormap(["tab:green", "tab:orange", "tab:red"])
    fig = new_figure((10, 4), layout=None)
    axes = fig.subplots(1, len(maps), sharey=True, squeeze=False)[0]
    for ax, (k, grid) in zip(axes, maps.items()):
        ax.imshow(grid, origin="lower", cmap=cmap, vmin=0, vmax=2, aspect="auto",
                  extent=[lat[0] * 1e3, lat[-1] * 1e3, rot[0], rot[-1]])
        ax.set(title=f"k = {k:g} N/m", xlabel="lateral amplitude y [mm]")
    axes[0].set_ylabel("rotation amplitude θX [rad]")
    handles = [Rectangle((0, 0), 1, 1, color=cmap(i)) for i in range(3)]
    fig.legend(handles, [o.label for o in Outcome], loc="upper center", ncol=3)
    return fig


def vertical_pull(vp, grip_length):
    """Pull and slip of a pure vertical pull, titled with the plant's first event.

    Parameters
    ----------
    vp : dict
        :func:`tea_cosim.plant_study.vertical_pull`'s result (``time``, ``Fz``, ``slip`` and the flags
        ``detached``, ``torn``, ``pulledOut``, each of shape (n,)).
    grip_length : float
        Slip (m) at which the leaf leaves the fingers, drawn dashed.

    Returns
    -------
    matplotlib.figure.Figure
    """
    require_keys(vp, ("time", "Fz", "slip", "detached", "torn", "pulledOut"), "vp")
    event, t_event = first_event(vp["time"], vp["detached"], vp["torn"], vp["pulledOut"])
    fig = new_figure((6, 5))
    ax = fig.subplots(2, 1, sharex=True)
    ax[0].plot(vp["time"], -np.asarray(vp["Fz"]))
    ax[0].set_ylabel("pull [N]")
    ax[1].plot(vp["time"], np.asarray(vp["slip"]) * 1e3)
    ax[1].set(ylabel="slip [mm]", xlabel="time [s]")
    ax[1].axhline(grip_length * 1e3, ls="--", c="k", lw=0.8)
    when = "no event" if event is None else f"{event} at t = {t_event:.2f} s"
    fig.suptitle(f"vertical pull: {when}")
    return fig
