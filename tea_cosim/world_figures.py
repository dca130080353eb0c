"""Figures of the calibration notebook: the targets' evidence, each a function of what the package computed.

Every function takes a :class:`~tea_cosim.calibration.WorldEvidence` (or the tables computed from one) and
returns a :class:`matplotlib.figure.Figure`; nothing here computes a result of its own beyond what it plots.
"""

import warnings

import matplotlib.pyplot as plt
import numpy as np

from .timing import FAMILIES, PAPER_LAW, ExtrapolationWarning, fit_timing

__all__ = ["motion_time_figure", "displacement_figure", "rendering_figure", "measurement_figure",
           "mechanisms_figure", "calibration_history_figure", "exponent_figure"]

_COLOURS = {"low": "tab:blue", "mid": "tab:green", "high": "tab:red"}


def _plain_log_x(ax):
    """Plain numbers on a logarithmic k axis (matplotlib's minor labels overlap there)."""
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.xaxis.set_minor_formatter(NullFormatter())


def _groups(evidence):
    return {"low": evidence.group("low"), "mid": evidence.group("mid"), "high": evidence.group("high")}


def motion_time_figure(evidence):
    """Fig. 5 again: T against k for the three taught groups, the five robust fits and eq. (10).

    Parameters
    ----------
    evidence : tea_cosim.calibration.WorldEvidence

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for g, demos in _groups(evidence).items():
        ax.scatter([d.stiffness for d in demos], [d.motion_time for d in demos], s=18, color=_COLOURS[g],
                   label=f"taught, {g} ({len(demos)})")
    demos = evidence.group("all")
    k = np.array([d.stiffness for d in demos])
    T = np.array([d.motion_time for d in demos], dtype=float)
    grid = np.geomspace(k.min(), k.max(), 200)
    for family in FAMILIES:
        try:
            law = fit_timing(k, T, family, n_bootstrap=0)
        except Exception:  # a family that does not converge is simply not drawn
            continue
        ax.plot(grid, law.predict(grid), lw=1, alpha=0.7, label=f"{family} (MSE {law.mse:.0f})")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExtrapolationWarning)
        ax.plot(grid, PAPER_LAW.predict(grid), "k--", lw=2, label="paper, eq. (10)")
    ax.set(xscale="log", xlabel="measured stiffness k (N/m)", ylabel="motion time T (10 Hz steps)",
           title="Motion time against stiffness (simulated teachers)")
    _plain_log_x(ax)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def displacement_figure(evidence):
    """Final theta_X, sqrt(Y^2 + Z^2) and Z of every taught demonstration against k (D1).

    Parameters
    ----------
    evidence : tea_cosim.calibration.WorldEvidence

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.4))
    for g, demos in _groups(evidence).items():
        k = [d.stiffness for d in demos]
        f = np.array([d.positions[-1] - d.positions[0] for d in demos]).reshape(-1, 3)
        axes[0].scatter(k, np.abs(f[:, 2]), s=14, color=_COLOURS[g], label=g)
        axes[1].scatter(k, 100 * np.hypot(f[:, 0], f[:, 1]), s=14, color=_COLOURS[g])
        axes[2].scatter(k, 100 * f[:, 1], s=14, color=_COLOURS[g])
    for ax, label in zip(axes, ("final |theta_X| (rad)", "final sqrt(Y^2+Z^2) (cm)", "final Z (cm)")):
        ax.set(xscale="log", xlabel="k (N/m)", ylabel=label)
        _plain_log_x(ax)
    axes[0].legend(fontsize=8)
    fig.suptitle("Taught final displacements against stiffness (simulated)")
    fig.tight_layout()
    return fig


def rendering_figure(model, evidence, strategy="probabilistic"):
    """theta_X of the generated motion at k1 and k2 in both renderings, beside the taught groups (R1).

    Parameters
    ----------
    model : tea_cosim.motion.PluckingModel
        Learned from ``evidence``'s groups.
    evidence : tea_cosim.calibration.WorldEvidence
    strategy : str
        Which strategy's motion to draw.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from .motion import PluckingModel, get_strategy

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.4), sharey=True)
    for ax, (group, k) in zip(axes, (("low", model.k1), ("high", model.k2))):
        for d in evidence.group(group):
            ax.plot(d.time, d.positions[:, 2] - d.positions[0, 2], color="0.75", lw=0.8)
        for rendering, style in (("taught_speed", "-"), ("stretch", ":")):
            m = PluckingModel(model.low, model.high, model.timing, model.k1, model.k2, model.padded_length,
                              rendering=rendering)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ExtrapolationWarning)
                motion = get_strategy(strategy)(m, k)
            ax.plot(motion.time, motion.positions[:, 2], style, lw=2, label=f"generated, {rendering}")
        ax.set(title=f"k = {k:.0f} N/m ({group} group in grey)", xlabel="time (s)")
    axes[0].set_ylabel("theta_X (rad)")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    return fig


def measurement_figure(measurements):
    """Measured against true k over the population, with the failed measurements marked (M1).

    Parameters
    ----------
    measurements : pandas.DataFrame
        ``WorldEvidence.measurements``.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    ok = measurements["failed"] == ""
    m = measurements[ok]
    axes[0].scatter(m["true_k"], m["measured_k"], s=12)
    lim = [measurements["true_k"].min() * 0.9, measurements["true_k"].max() * 1.1]
    axes[0].plot(lim, lim, "k--", lw=1)
    for k in measurements.loc[~ok, "true_k"]:
        axes[0].axvline(k, color="tab:red", lw=0.8)
    axes[0].set(xscale="log", yscale="log", xlabel="true k (N/m)", ylabel="measured k (N/m)",
                title=f"1 cm lift, 1 s averaging: {int((~ok).sum())} failed of {len(measurements)}")
    axes[1].hist(100 * (m["measured_k"] / m["true_k"] - 1), bins=20)
    axes[1].set(xlabel="error (%)", ylabel="leaves")
    fig.tight_layout()
    return fig


def mechanisms_figure(mechanisms):
    """How each designed motion ends over the population's leaves (P1).

    Parameters
    ----------
    mechanisms : pandas.DataFrame
        ``WorldEvidence.mechanisms``.

    Returns
    -------
    matplotlib.figure.Figure
    """
    counts = (mechanisms.assign(event=mechanisms["event"].replace("", "none"))
              .groupby(["motion", "event"]).size().unstack(fill_value=0))
    order = [m for m in ("taught", "wide_y", "diagonal", "vertical", "half") if m in counts.index]
    counts = counts.loc[order]
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    bottom = np.zeros(len(counts))
    colours = {"detached": "tab:green", "torn": "tab:orange", "pulledOut": "tab:purple", "none": "0.6"}
    for event in [e for e in colours if e in counts.columns]:
        ax.bar(counts.index, counts[event], bottom=bottom, color=colours[event], label=event)
        bottom += counts[event].to_numpy()
    ax.set(ylabel="leaves", title="First plant event of each designed motion (simulated leaves)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def calibration_history_figure(world):
    """The calibration's objective at each evaluation, from the world's provenance.

    Parameters
    ----------
    world : tea_cosim.world.World

    Returns
    -------
    matplotlib.figure.Figure
    """
    history = world.provenance.get("history", [])
    fig, ax = plt.subplots(figsize=(6.4, 3.2))
    if history:
        ax.semilogy(np.arange(1, len(history) + 1), np.maximum(history, 1e-6), ".-")
    ax.set(xlabel="evaluation", ylabel="objective (sum of squared shortfalls)",
           title=f"Calibration of world {world.name!r}")
    fig.tight_layout()
    return fig


def exponent_figure(identifiability, taught_b, band=None):
    """The binomial-power exponent of taught teachings beside what eq. (10) itself would give at their scatter.

    Parameters
    ----------
    identifiability : dict
        As :func:`tea_cosim.calibration.exponent_identifiability` returns it (its ``b``: synthetic exponents).
    taught_b : dict of int to float
        The exponent fitted to each teach seed's taught demonstrations.
    band : (float, float), optional
        The tolerance shaded; T3-exponent's (:data:`tea_cosim.calibration.EXPONENT_BAND`) by default.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from .calibration import EXPONENT_BAND

    band = EXPONENT_BAND if band is None else band
    paper_b = PAPER_LAW.coefficients["b"]
    fig, ax = plt.subplots(figsize=(8.6, 3.4))
    b = np.asarray(identifiability["b"], dtype=float)
    lo, hi = np.quantile(b, [0.01, 0.99]) if b.size else (0.0, 1.0)
    values = np.array(list(taught_b.values()), dtype=float)
    edges = np.linspace(min(lo, values.min(initial=lo)) - 0.05, max(hi, values.max(initial=hi)) + 0.05, 40)
    ax.hist(np.clip(b, edges[0], edges[-1]), bins=edges, color="0.7",
            label=f"eq. (10) exactly, at this scatter ({b.size} synthetic teachings)")
    ax.axvspan(*band, color="tab:green", alpha=0.15, label=f"T3-exponent band {band[0]}-{band[1]}")
    ax.axvline(paper_b, color="k", ls="--", lw=1.5, label=f"paper: b = {paper_b}")
    for seed, value in taught_b.items():
        ax.axvline(value, color="tab:red", lw=1.2)
        ax.text(value, ax.get_ylim()[1] * 0.92, f" {seed}", color="tab:red", fontsize=7)
    ax.plot([], [], color="tab:red", label="our teachings (seed)")
    ax.set(xlabel="fitted exponent b of T = a k^b + c", ylabel="synthetic teachings",
           title=f"{100 * identifiability['share_in_band']:.0f} % of exact-law teachings fall in the band")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    return fig
