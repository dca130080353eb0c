"""Figures of notebook 03: the two primitives and the motions combined from them (the paper's Figs. 10 and 6),
and the sensitivity of Table II to the covariance regulariser.

Each function takes a learned :class:`~tea_cosim.motion.PluckingModel` (and demonstrations) or a table the
package computes, and returns a :class:`matplotlib.figure.Figure`.
"""

import numpy as np

from ._style import new_figure, require_columns

__all__ = ["DOF_LABELS", "primitives_and_motions", "final_displacement_against_time", "regularizer_sensitivity"]

#: The three task DoFs with their units.
DOF_LABELS = ("Y [m]", "Z [m]", "θX [rad]")


def primitives_and_motions(model, k, strategies=("probabilistic", "non_probabilistic", "contextual")):
    """The learned primitives (mean ± 2 standard deviations over the padded length) and the motions generated
    for one stiffness.

    Parameters
    ----------
    model : tea_cosim.motion.PluckingModel
        The learned model.
    k : float
        Stiffness (N/m) of the generated motions.
    strategies : sequence of str
        Strategies whose motions are drawn (solid, dashed, dotted, ...).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from ..motion import generate

    L = model.padded_length
    t_pad = np.arange(L) / 10
    fig = new_figure((13, 3.8), layout=None)
    axes = fig.subplots(1, 3)
    motions = {s: generate(model, k, s) for s in strategies}
    for j, ax in enumerate(axes):
        for prim, name, c in ((model.low, "low-k primitive", "tab:blue"), (model.high, "high-k primitive", "tab:red")):
            mu, sd = prim.mean_trajectory(L)[:, j], prim.std_trajectory(L)[:, j]
            ax.plot(t_pad, mu, c=c, label=name)
            ax.fill_between(t_pad, mu - 2 * sd, mu + 2 * sd, color=c, alpha=0.15)
        for (s, m), ls in zip(motions.items(), ("-", "--", ":", "-.")):
            ax.plot(m.time, m.positions[:, j], "k", ls=ls, label=f"{s} (k = {k:.0f})")
        ax.set(xlabel="time [s]", ylabel=DOF_LABELS[j])
    axes[0].legend(fontsize=7)
    fig.suptitle("Learned primitives (±2σ) and generated motions")
    return fig


def final_displacement_against_time(model, heldout, strategies=("probabilistic", "non_probabilistic", "contextual")):
    """Final displacement against motion time of held-out taught motions and of the motions each strategy
    generates for their measured stiffness (cf. the paper's Fig. 6).

    Parameters
    ----------
    model : tea_cosim.motion.PluckingModel
        The learned model.
    heldout : sequence of tea_cosim.demos.Demonstration
        Held-out taught motions (``stiffness``, ``motion_time``, ``positions`` (T, 3)).
    strategies : sequence of str
        The strategies compared.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from ..motion import generate
    from ..promp import shift_to_origin

    taught_T = np.array([d.motion_time for d in heldout])
    taught_end = np.array([shift_to_origin(d.positions)[-1] for d in heldout])
    generated = {s: [generate(model, d.stiffness, s) for d in heldout] for s in strategies}
    fig = new_figure((13, 3.8), layout=None)
    axes = fig.subplots(1, 3)
    for j, ax in enumerate(axes):
        ax.plot(taught_T, taught_end[:, j], "ko", label="held-out taught (simulated)")
        for (s, motions), marker in zip(generated.items(), ("^", "v", "x", "+")):
            ax.plot([m.motion_time for m in motions], [m.final_displacement[j] for m in motions], marker,
                    ls="none", label=s)
        ax.set(xlabel="motion time T [steps]", ylabel="final " + DOF_LABELS[j])
    axes[0].legend(fontsize=7)
    return fig


def regularizer_sensitivity(study):
    """Table II's RMSE per DoF against the relative covariance regulariser, one line per method.

    Parameters
    ----------
    study : pandas.DataFrame
        Columns ``method``, ``cov_regularizer`` and the RMSEs ``RY [m]``, ``RZ [m]``, ``RθX [rad]`` (from
        :func:`tea_cosim.motion.regularizer_study`).

    Returns
    -------
    matplotlib.figure.Figure
    """
    columns = ["RY [m]", "RZ [m]", "RθX [rad]"]
    require_columns(study, ["method", "cov_regularizer", *columns], "study")
    fig = new_figure((13, 3.5), layout=None)
    axes = fig.subplots(1, 3)
    for ax, col in zip(axes, columns):
        for s, g in study.groupby("method"):
            ax.plot(g["cov_regularizer"], g[col], "o-", label=s)
        ax.set(xscale="log", xlabel="relative covariance regulariser", ylabel=col)
    axes[0].legend(fontsize=8)
    return fig
