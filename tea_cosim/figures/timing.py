"""Figure of notebook 02: the taught motion times against stiffness with the fitted laws (the paper's Fig. 5)."""

import warnings

import numpy as np

from ..errors import InputError
from ._style import new_figure

__all__ = ["motion_time_fits"]


def motion_time_fits(demos, fits, paper_law=None):
    """The taught motion times against the measured stiffness, with every fitted law and the paper's.

    Parameters
    ----------
    demos : tea_cosim.teacher.DemonstrationSet
        The taught demonstrations (its ``low`` and ``high`` groups are drawn, each demonstration by its
        ``stiffness`` in N/m and ``motion_time`` in steps).
    fits : sequence of tea_cosim.timing.TimingModel
        Fitted laws, best first (:func:`tea_cosim.timing.fit_all`); the first is drawn thicker.
    paper_law : tea_cosim.timing.TimingModel, optional
        The paper's eq. (10), dashed; :data:`tea_cosim.paper.PAPER_LAW` by default.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from ..paper import PAPER_LAW
    from ..timing import ExtrapolationWarning

    paper_law = PAPER_LAW if paper_law is None else paper_law
    if not fits:
        raise InputError("Parameter `fits`: expected at least one fitted law")
    k = np.array([d.stiffness for d in (*demos.low, *demos.high)], dtype=float)
    kk = np.geomspace(k.min() * 0.8, k.max() * 1.2, 200)
    fig = new_figure((6.5, 4.5), layout=None)
    ax = fig.add_subplot()
    for group, marker in (("low", "o"), ("high", "s")):
        g = getattr(demos, group)
        ax.plot([d.stiffness for d in g], [d.motion_time for d in g], marker, ls="none",
                label=f"taught ({group} k, simulated)")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExtrapolationWarning)  # the curves run a little past the data on purpose
        for m in fits:
            ax.plot(kk, m.predict(kk), lw=2 if m is fits[0] else 1, label=f"{m.family} (MSE {m.mse:.1f})")
    ax.plot(kk, paper_law.predict(kk), "k--", label="paper: " + paper_law.formula)
    ax.set(xscale="log", xlabel="measured stiffness k [N/m]", ylabel="motion time T [steps of 0.1 s]",
           title="Motion time against stiffness (cf. paper Fig. 5)")
    ax.legend(fontsize=8)
    return fig
