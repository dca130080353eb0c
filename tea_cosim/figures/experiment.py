"""Figures of notebook 04: the plucking experiment (the paper's Figs. 8 to 11), its Monte Carlo and its
sensitivity study.

Each function takes a trial table (:func:`tea_cosim.experiment.run_trials`), a statistic of it
(:mod:`tea_cosim.statistics`), a replayed trial (:func:`tea_cosim.experiment.run_trial`) or the learned model,
and returns a :class:`matplotlib.figure.Figure`.
"""

import textwrap

import numpy as np

from ..errors import InputError
from ..statistics import OUTCOMES
from ._style import OUTCOME_COLORS, error_bars, label, new_figure, require_columns

__all__ = ["outcome_counts", "outcome_against_stiffness", "trial_trajectories", "arm_motion", "monte_carlo_rates",
           "rates_by_stiffness", "final_displacement_by_k", "sensitivity_success"]


def _strategies(table, strategies):
    names = list(dict.fromkeys(table["strategy"])) if strategies is None else list(strategies)
    unknown = sorted(set(names) - set(table["strategy"]))
    if unknown:
        raise InputError(f"Parameter `strategies`: not in the table: {unknown}")
    return names


def outcome_counts(counts, statements=None, strategies=None):
    """Stacked shares of each outcome per strategy with the counts written in, beside the paper's own words.

    Parameters
    ----------
    counts : pandas.DataFrame
        :func:`tea_cosim.statistics.outcome_table`'s result (index ``strategy``; ``success``, ``partial``,
        ``failure``, ``n``).
    statements : dict of str to str, optional
        What the paper says of each strategy; :data:`tea_cosim.paper.QUALITATIVE_FIG8` by default.
    strategies : sequence of str, optional
        Which strategies, in which order; all of ``counts`` by default.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from ..paper import QUALITATIVE_FIG8

    require_columns(counts, [*OUTCOMES, "n"], "counts")
    statements = QUALITATIVE_FIG8 if statements is None else statements
    strategies = list(counts.index) if strategies is None else list(strategies)
    percent = counts.loc[strategies, list(OUTCOMES)].div(counts.loc[strategies, "n"], axis=0) * 100
    fig = new_figure((12, 3.8))
    axes = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.3, 1]})
    ax = axes[0]
    bottom = np.zeros(len(strategies))
    for outcome in OUTCOMES:
        vals = percent[outcome].to_numpy()
        ax.bar([label(s) for s in strategies], vals, bottom=bottom, color=OUTCOME_COLORS[outcome], label=outcome)
        for x, (b, v) in enumerate(zip(bottom, vals)):
            if v > 0:
                ax.text(x, b + v / 2, f"{int(counts.loc[strategies[x], outcome])}", ha="center", va="center",
                        fontsize=9)
        bottom += vals
    n = int(counts["n"].max())
    ax.set(ylabel="share of trials [%]", ylim=(0, 100),
           title=f"Simulated: {n} leaves, each met by every motion (numbers = counts)")
    ax.legend(loc="upper right", fontsize=8)
    axes[1].axis("off")
    text = "The paper's Fig. 8, in its own words (its counts are not published):\n\n" + "\n\n".join(
        textwrap.fill(f"{label(s, short=True)}: {statements[s]}", 62) for s in strategies if s in statements)
    axes[1].text(0.0, 1.0, text, va="top", ha="left", fontsize=8.5, transform=axes[1].transAxes)
    return fig


def outcome_against_stiffness(trials, k1, k2, strategies=None):
    """Each trial's outcome at the stiffness the robot measured, and the measurement against the truth.

    Parameters
    ----------
    trials : pandas.DataFrame
        From :func:`tea_cosim.experiment.run_trials`.
    k1, k2 : float
        The two groups' mean stiffnesses (N/m), drawn dashed.
    strategies : sequence of str, optional
        Which strategies, top to bottom; the table's by default.

    Returns
    -------
    matplotlib.figure.Figure
    """
    require_columns(trials, ["leaf", "strategy", "outcome", "measured_k", "measured_k_se", "true_k"], "trials")
    strategies = _strategies(trials, strategies)
    fig = new_figure((12, 3.6))
    axes = fig.subplots(1, 2, gridspec_kw={"width_ratios": [2, 1]})
    ax = axes[0]
    for j, s in enumerate(strategies):
        sub = trials[trials["strategy"] == s]
        for outcome in OUTCOMES:
            o = sub[sub["outcome"] == outcome]
            ax.scatter(o["measured_k"], np.full(len(o), -j), c=OUTCOME_COLORS[outcome], s=28,
                       label=outcome if j == 0 else None, edgecolors="k", linewidths=0.3)
    for k in (k1, k2):
        ax.axvline(k, ls="--", c="gray", lw=1)
    ax.set_xscale("log")
    ax.set(yticks=-np.arange(len(strategies)), yticklabels=[label(s, short=True) for s in strategies],
           xlabel="measured stiffness k [N/m]", title="Outcome against measured k (simulated)")
    ax.legend(fontsize=8, loc="lower right")
    leaves = trials.drop_duplicates("leaf")
    axes[1].errorbar(leaves["true_k"], leaves["measured_k"], yerr=2 * leaves["measured_k_se"], fmt="o", ms=3)
    lim = [leaves["true_k"].min() * 0.8, leaves["true_k"].max() * 1.2]
    axes[1].plot(lim, lim, "k:", lw=1)
    axes[1].set(xscale="log", yscale="log", xlabel="true k [N/m]", ylabel="measured k ± 2 s.e. [N/m]",
                title="The robot's measurement")
    return fig


def trial_trajectories(model, result):
    """A replayed trial's reference and the hand's actual motion per DoF, with both primitives' means.

    Parameters
    ----------
    model : tea_cosim.motion.PluckingModel
        The model the trial's motion came from.
    result : tea_cosim.experiment.TrialResult
        One leaf replayed by :func:`tea_cosim.experiment.run_trial` with one strategy (records kept).

    Returns
    -------
    matplotlib.figure.Figure
    """
    if len(result.rows) != 1 or not result.records:
        raise InputError("Parameter `result`: expected one leaf replayed with one strategy, records kept")
    row = result.rows[0]
    strategy = row["strategy"]
    rec, motion = result.records[strategy].data, result.motions[strategy]
    fig = new_figure((13, 3.6))
    axes = fig.subplots(1, 3)
    for j, (name, unit) in enumerate((("y", "m"), ("z", "m"), ("theta_x", "rad"))):
        ax = axes[j]
        for prim, text, c, T in ((model.low, "low-k primitive mean", "tab:blue", model.T1),
                                 (model.high, "high-k primitive mean", "tab:red", model.T2)):
            steps = int(round(T))
            ax.plot(np.arange(steps) / 10, prim.mean_trajectory(steps)[:, j], c=c, lw=1, alpha=0.6, label=text)
        ax.plot(motion.time, motion.positions[:, j], "k--", label=f"reference ({strategy})")
        ax.plot(rec["time"], rec[f"pose_{name}"], "g", lw=2, label="hand (actual)")
        ax.axvline(row["event_time"], c="gray", lw=0.8, ls=":")
        ax.set(xlabel="time [s]", ylabel=f"{name} [{unit}]")
    axes[0].legend(fontsize=7)
    fig.suptitle(f"Simulated trial, leaf {int(row['leaf'])}: measured k = {row['measured_k']:.0f} N/m "
                 f"(true {row['true_k']:.0f}), T = {int(row['motion_steps'])} steps, {row['outcome']} at "
                 f"{row['event_time']:.2f} s (dotted)")
    return fig


def arm_motion(record, n_instants=5):
    """The Jaco2's stick figure at several instants of a trial, and the hand's path and turn seen along X.

    Parameters
    ----------
    record : dict
        A trial record's data (``time`` and the joint angles ``q1`` .. ``q6``, each of shape (n,)).
    n_instants : int
        Instants drawn, evenly spaced over the trial.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib import colormaps
    from mpl_toolkits.mplot3d import Axes3D  # noqa: F401  (registers the 3-D projection)

    from ..robot import forward_kinematics
    from ..robot.drawing import link_positions

    q = np.column_stack([record[f"q{i}"] for i in range(1, 7)])
    points = link_positions(q)                          # (n, 8, 3): base, DH frames 1-5, end effector, grasp point
    instants = np.unique(np.linspace(0, len(record["time"]) - 1, n_instants).round().astype(int))
    cmap = colormaps["viridis"]
    colors = [cmap(c / max(1, len(instants) - 1)) for c in range(len(instants))]
    fig = new_figure((13, 5))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    for c, i in zip(colors, instants):
        p = points[i]
        ax.plot(p[:, 0], p[:, 1], p[:, 2], "-o", ms=3, lw=2, c=c, label=f"t = {record['time'][i]:.1f} s")
    ax.plot(*points[:, -1].T, "r", lw=1.5, label="grasp point path")
    span = np.ptp(points.reshape(-1, 3), axis=0)
    ax.set_box_aspect(span / span.max())                # true proportions
    ax.view_init(elev=20, azim=-60)
    ax.set(xlabel="x [m]", ylabel="y [m]", zlabel="z [m]", title="Jaco2 stick figure during the motion (simulated)")
    ax.legend(fontsize=7, loc="upper left")
    # close up in the plane of the motion (world Y-Z): the grasp point's path, and the fingers' opening direction
    # (the hand's x axis) as a bar that turns with theta_x
    ax2 = fig.add_subplot(1, 2, 2)
    grasp = points[:, -1]
    ax2.plot(grasp[:, 1] * 100, grasp[:, 2] * 100, "r", lw=1.5, label="grasp point path")
    for c, i in zip(colors, instants):
        T = forward_kinematics(q[i])
        bar = np.outer([-1.0, 1.0], T[:3, 0]) * 0.004 + T[:3, 3]   # 8 mm across the fingers
        ax2.plot(bar[:, 1] * 100, bar[:, 2] * 100, lw=4, c=c, solid_capstyle="round",
                 label=f"fingers, t = {record['time'][i]:.1f} s")
    ax2.set_aspect("equal")
    ax2.set(xlabel="world y [cm]", ylabel="world z [cm]", title="The hand pulls and turns (seen along world X)")
    ax2.legend(fontsize=7)
    return fig


def monte_carlo_rates(rates, strategies=None):
    """Rates of each outcome per strategy with Wilson intervals.

    Parameters
    ----------
    rates : pandas.DataFrame
        :func:`tea_cosim.statistics.outcome_rates`'s result.
    strategies : sequence of str, optional
        Which strategies, in which order; the table's by default.

    Returns
    -------
    matplotlib.figure.Figure
    """
    require_columns(rates, ["strategy", "outcome", "rate", "ci_low", "ci_high", "n"], "rates")
    strategies = _strategies(rates, strategies)
    fig = new_figure((9, 3.6))
    ax = fig.add_subplot()
    width = 0.26
    for j, outcome in enumerate(OUTCOMES):
        r = rates[rates["outcome"] == outcome].set_index("strategy").loc[strategies]
        x = np.arange(len(strategies)) + (j - 1) * width
        ax.bar(x, r["rate"] * 100, width, color=OUTCOME_COLORS[outcome], label=outcome)
        ax.errorbar(x, r["rate"] * 100, yerr=error_bars(r["rate"], r["ci_low"], r["ci_high"]), fmt="none",
                    ecolor="k", capsize=3, lw=1)
    ax.set_xticks(np.arange(len(strategies)), [label(s) for s in strategies])
    ax.set(ylabel="rate [%] (Wilson 95 %)", ylim=(0, 100),
           title=f"Simulated Monte Carlo, {int(rates['n'].max())} leaves per motion")
    ax.legend(fontsize=8)
    return fig


def rates_by_stiffness(bands, k1, k2, strategies=None):
    """Success, partial and failure rates against the measured stiffness, per strategy, with Wilson intervals.

    Parameters
    ----------
    bands : pandas.DataFrame
        :func:`tea_cosim.statistics.stiffness_outcomes`'s result.
    k1, k2 : float
        The two groups' mean stiffnesses (N/m), drawn dashed.
    strategies : sequence of str, optional
        Which strategies; the table's by default.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    require_columns(bands, ["strategy", "outcome", "k_mid", "rate", "ci_low", "ci_high"], "bands")
    strategies = _strategies(bands, strategies)
    fig = new_figure((14, 3.6))
    axes = fig.subplots(1, 3, sharey=True)
    for ax, outcome in zip(axes, OUTCOMES):
        for s in strategies:
            b = bands[(bands["strategy"] == s) & (bands["outcome"] == outcome)]
            ax.errorbar(b["k_mid"], b["rate"] * 100, yerr=error_bars(b["rate"], b["ci_low"], b["ci_high"]),
                        marker="o", capsize=2, label=label(s, short=True))
        for k in (k1, k2):
            ax.axvline(k, ls="--", c="gray", lw=1)
        ax.set(xscale="log", xlabel="measured k [N/m] (band centre)", title=f"{outcome} rate by stiffness (simulated)")
        ax.xaxis.set_major_formatter(ScalarFormatter())
        ax.xaxis.set_minor_formatter(NullFormatter())
    axes[0].set_ylabel("rate [%]")
    axes[0].legend(fontsize=8)
    return fig


def final_displacement_by_k(model, k_grid, strategies=("probabilistic", "non_probabilistic", "y_z", "z")):
    """The end of each strategy's generated reference against the stiffness, beside the primitives' ends.

    Parameters
    ----------
    model : tea_cosim.motion.PluckingModel
        The learned model.
    k_grid : array_like, shape (n,)
        Stiffnesses (N/m) at which the motions are generated.
    strategies : sequence of str
        Strategies drawn, wide to narrow lines (Y + Z and Z share the proposal's y and z).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from ..motion import generate

    k_grid = np.asarray(k_grid, dtype=float)
    ends = {s: np.array([generate(model, k, s).final_displacement for k in k_grid]) for s in strategies}
    L = model.padded_length
    prim_end = {"low-k primitive": model.low.mean_trajectory(L)[-1],
                "high-k primitive": model.high.mean_trajectory(L)[-1]}
    fig = new_figure((13, 3.4))
    axes = fig.subplots(1, 3)
    widths = np.linspace(4, 1.2, len(strategies)) if len(strategies) > 1 else [2.0]
    for j, (text, unit) in enumerate((("final y", "m"), ("final z", "m"), ("final θX", "rad"))):
        for s, lw in zip(strategies, widths):
            axes[j].plot(k_grid, ends[s][:, j], lw=lw, label=label(s, short=True))
        for (pname, e), ls in zip(prim_end.items(), (":", "--")):
            axes[j].axhline(e[j], c="gray", ls=ls, lw=1, label=pname)
        for k in (model.k1, model.k2):
            axes[j].axvline(k, c="k", lw=0.5, alpha=0.4)
        axes[j].set(xscale="log", xlabel="measured k [N/m]", ylabel=f"{text} [{unit}]")
    axes[0].legend(fontsize=7)
    return fig


def sensitivity_success(rates, factor_labels=None, strategies=None):
    """Success rate against each factor's level, per strategy, with Wilson intervals (one panel per factor).

    Parameters
    ----------
    rates : pandas.DataFrame
        The ``rates`` of a :class:`tea_cosim.sweep.SensitivityResult` (``factor``, ``value``, ``strategy``,
        ``outcome``, ``rate``, ``ci_low``, ``ci_high``).
    factor_labels : dict of str to str, optional
        Axis label per factor; :data:`tea_cosim.sweep.FACTORS` by default.
    strategies : sequence of str, optional
        Which strategies; the table's by default.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from ..sweep import FACTORS

    require_columns(rates, ["factor", "value", "strategy", "outcome", "rate", "ci_low", "ci_high"], "rates")
    factor_labels = FACTORS if factor_labels is None else factor_labels
    strategies = _strategies(rates, strategies)
    succ = rates[rates["outcome"] == "success"]
    factors = [f for f in dict.fromkeys(succ["factor"]) if f != "baseline"]
    if not factors:
        raise InputError("Parameter `rates`: no factor besides the baseline")
    fig = new_figure((3.4 * len(factors), 3.3))
    axes = fig.subplots(1, len(factors), sharey=True, squeeze=False)[0]
    for ax, f in zip(axes, factors):
        for s in strategies:
            d = succ[(succ["factor"] == f) & (succ["strategy"] == s)].sort_values("value")
            ax.errorbar(d["value"], d["rate"] * 100, yerr=error_bars(d["rate"], d["ci_low"], d["ci_high"]),
                        marker="o", capsize=2, label=label(s, short=True))
        ax.set(xlabel=factor_labels.get(f, f), title=f)
        ax.xaxis.label.set_fontsize(7)
    axes[0].set_ylabel("success rate [%] (simulated)")
    axes[0].legend(fontsize=7)
    return fig
