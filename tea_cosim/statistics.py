"""Statistics of a trial table: outcome rates with Wilson intervals, the paired McNemar test, rankings, rates by k.

Every function takes the tidy table of :func:`tea_cosim.experiment.run_trials` (one row per leaf and strategy,
with at least ``strategy`` and ``outcome``; ``leaf`` for the paired test, ``measured_k`` for the stiffness bands)
and returns plain numbers or a pandas DataFrame. Strategies keep the order in which the table first names them.

The exact McNemar test is SciPy's binomial test on the discordant pairs (:func:`scipy.stats.binomtest`); the
Wilson interval is the closed form, vectorised, and equal to SciPy's ``proportion_ci(method="wilson")``.
"""

import numpy as np

from .errors import InputError
from .outcome import Outcome

__all__ = [
    "OUTCOMES",
    "wilson_interval",
    "outcome_rates",
    "outcome_table",
    "mcnemar_test",
    "ranking",
    "ranking_text",
    "stiffness_outcomes",
    "paper_fig8_statements",
    "statements_text",
    "comparison_sentence",
    "experiment_summary",
    "rankings_by_condition",
    "verdict_table",
    "representative_trial",
]

#: Outcome labels from best to worst.
OUTCOMES = tuple(o.label for o in Outcome)


def wilson_interval(successes, n, confidence=0.95):
    """Wilson score interval of a binomial proportion.

    Parameters
    ----------
    successes : int or array_like of int
        Successes, ``0 <= successes <= n``.
    n : int or array_like of int
        Trials (>= 1), broadcast with ``successes``.
    confidence : float
        In (0, 1).

    Returns
    -------
    (float, float) or (numpy.ndarray, numpy.ndarray)
        Lower and upper bounds, floats for scalar input, else arrays of the broadcast shape.

    Raises
    ------
    InputError
        Counts that are not whole numbers with ``0 <= successes <= n`` and ``n >= 1``, or a confidence outside
        (0, 1).

    Examples
    --------
    >>> [round(v, 4) for v in wilson_interval(18, 20)]
    [0.699, 0.9721]
    >>> lo, hi = wilson_interval([0, 20], [20, 20])
    >>> lo.tolist()[0], hi.tolist()[1]
    (0.0, 1.0)
    """
    from scipy.stats import norm

    x, n = np.asarray(successes, dtype=float), np.asarray(n, dtype=float)
    if np.any(n < 1) or np.any(x < 0) or np.any(x > n) or np.any(x != np.round(x)) or np.any(n != np.round(n)):
        raise InputError(f"Parameter `successes`: need whole numbers 0 <= successes <= n, n >= 1; got {x}, {n}")
    if not 0 < confidence < 1:
        raise InputError(f"Parameter `confidence`: must lie in (0, 1), got {confidence!r}")
    z = norm.ppf(0.5 + confidence / 2)
    p = x / n
    denom = 1 + z**2 / n
    centre = (p + z**2 / (2 * n)) / denom
    half = z * np.sqrt(p * (1 - p) / n + z**2 / (4 * n**2)) / denom
    lo, hi = np.clip(centre - half, 0, 1), np.clip(centre + half, 0, 1)
    # exact ends: no success gives a lower bound of 0, all successes an upper bound of 1
    lo, hi = np.where(x == 0, 0.0, lo), np.where(x == n, 1.0, hi)
    if lo.ndim == 0:
        return float(lo), float(hi)
    return lo, hi


def _check_table(table, columns=("strategy", "outcome")):
    import pandas as pd

    if not isinstance(table, pd.DataFrame):
        raise InputError(f"Parameter `table`: expected a pandas DataFrame, got {type(table).__name__}")
    missing = [c for c in columns if c not in table]
    if missing:
        raise InputError(f"Parameter `table`: missing columns {missing}")
    if table.empty:
        raise InputError("Parameter `table`: it has no rows")
    bad = set(table["outcome"]) - set(OUTCOMES) if "outcome" in columns else set()
    if bad:
        raise InputError(f"Parameter `table`: unknown outcome labels {sorted(bad)}; expected {list(OUTCOMES)}")


def _strategy_order(table):
    return list(dict.fromkeys(table["strategy"]))


def _example_table():
    """Four leaves met by strategies A and B (for the examples)."""
    import pandas as pd

    outcomes = {"A": ["success", "success", "success", "partial"], "B": ["success", "failure", "partial", "failure"]}
    return pd.DataFrame([{"leaf": i, "strategy": s, "outcome": o, "measured_k": 50.0 * (i + 1)}
                         for i in range(4) for s, o in ((s, outcomes[s][i]) for s in "AB")])


def outcome_rates(table, confidence=0.95, by=("strategy",)):
    """Counts, percentages and Wilson intervals of each outcome (the paper's Fig. 8), tidy.

    Parameters
    ----------
    table : pandas.DataFrame
        From :func:`~tea_cosim.experiment.run_trials`.
    confidence : float
        Of the Wilson intervals, in (0, 1).
    by : sequence of str
        Grouping columns (``strategy`` first, more for a sweep).

    Returns
    -------
    pandas.DataFrame
        One row per group and outcome: the ``by`` columns, ``outcome``, ``count``, ``n``, ``rate`` (fraction),
        ``percent``, ``ci_low``, ``ci_high`` (fractions).

    Examples
    --------
    >>> rates = outcome_rates(_example_table())
    >>> rates.loc[rates["strategy"] == "A", ["outcome", "count", "percent"]].to_dict("list")
    {'outcome': ['success', 'partial', 'failure'], 'count': [3, 1, 0], 'percent': [75.0, 25.0, 0.0]}
    """
    import pandas as pd

    by = list(by)
    _check_table(table, by + ["outcome"])
    rows = []
    for keys, group in table.groupby(by, sort=False):
        keys = keys if isinstance(keys, tuple) else (keys,)
        n = len(group)
        counts = group["outcome"].value_counts()
        for label in OUTCOMES:
            c = int(counts.get(label, 0))
            lo, hi = wilson_interval(c, n, confidence)
            rows.append(dict(zip(by, keys), outcome=label, count=c, n=n, rate=c / n, percent=100.0 * c / n,
                             ci_low=lo, ci_high=hi))
    return pd.DataFrame(rows)


def outcome_table(table):
    """Counts of each outcome per strategy, wide, with ``n``.

    Parameters
    ----------
    table : pandas.DataFrame
        From :func:`~tea_cosim.experiment.run_trials`.

    Returns
    -------
    pandas.DataFrame
        Index ``strategy`` (in the table's order); columns ``success``, ``partial``, ``failure``, ``n``.

    Examples
    --------
    >>> outcome_table(_example_table()).loc["B"].tolist()
    [1, 1, 2, 4]
    """
    rates = outcome_rates(table)
    wide = rates.pivot(index="strategy", columns="outcome", values="count").reindex(
        index=_strategy_order(table), columns=list(OUTCOMES))
    wide.columns.name = None
    wide["n"] = wide.sum(axis=1)
    return wide


def _paired(table, a, b, outcome):
    _check_table(table, ("leaf", "strategy", "outcome"))
    names = _strategy_order(table)
    for s in (a, b):
        if s not in names:
            raise InputError(f"Parameter `a`/`b`: strategy {s!r} is not in the table ({names})")
    if outcome not in OUTCOMES:
        raise InputError(f"Parameter `outcome`: expected one of {list(OUTCOMES)}, got {outcome!r}")
    wide = table.pivot(index="leaf", columns="strategy", values="outcome")
    if wide[[a, b]].isna().any().any():
        raise InputError("Parameter `table`: the two strategies did not meet the same leaves")
    return wide[a].to_numpy() == outcome, wide[b].to_numpy() == outcome


def mcnemar_test(table, a="probabilistic", b="non_probabilistic", outcome="success"):
    """Paired exact McNemar test of two strategies on the same leaves.

    Only discordant leaves carry information: with ``n_ab`` leaves where only ``a`` reached ``outcome`` and
    ``n_ba`` where only ``b`` did, under the null hypothesis each discordant leaf goes either way with
    probability 1/2, and the two-sided p-value is the exact binomial test of ``n_ab`` in ``n_ab + n_ba``
    (:func:`scipy.stats.binomtest`).

    Parameters
    ----------
    table : pandas.DataFrame
        From :func:`~tea_cosim.experiment.run_trials`; both strategies must have met the same leaves.
    a, b : str
        Strategy names.
    outcome : str
        The outcome compared (``success`` by default).

    Returns
    -------
    dict
        ``a``, ``b``, ``outcome``, ``n_pairs``, ``both``, ``a_only``, ``b_only``, ``neither``, ``rate_a``,
        ``rate_b``, ``difference`` (``rate_a - rate_b``), ``p_value`` (1.0 with no discordant leaf).

    Raises
    ------
    InputError
        A strategy not in the table, an unknown outcome, or strategies that did not meet the same leaves.

    Examples
    --------
    >>> t = mcnemar_test(_example_table(), "A", "B")
    >>> t["a_only"], t["b_only"], t["p_value"]
    (2, 0, 0.5)
    """
    from scipy.stats import binomtest

    xa, xb = _paired(table, a, b, outcome)
    a_only, b_only = int(np.sum(xa & ~xb)), int(np.sum(~xa & xb))
    discordant = a_only + b_only
    p = 1.0 if discordant == 0 else float(binomtest(a_only, discordant, 0.5).pvalue)
    n = len(xa)
    return {"a": a, "b": b, "outcome": outcome, "n_pairs": n, "both": int(np.sum(xa & xb)), "a_only": a_only,
            "b_only": b_only, "neither": int(np.sum(~xa & ~xb)), "rate_a": float(xa.mean()),
            "rate_b": float(xb.mean()), "difference": float(xa.mean() - xb.mean()), "p_value": p}


def ranking(table):
    """Strategies ranked by success rate, then by failure rate (fewer is better), then by partial rate.

    Parameters
    ----------
    table : pandas.DataFrame
        From :func:`~tea_cosim.experiment.run_trials`.

    Returns
    -------
    pandas.DataFrame
        Index ``strategy``; columns ``success``, ``partial``, ``failure`` (rates), ``n`` and ``rank`` (1 best;
        strategies with identical rates share a rank).

    Examples
    --------
    >>> ranking(_example_table())["rank"].to_dict()
    {'A': 1, 'B': 2}
    """
    rates = outcome_rates(table).pivot(index="strategy", columns="outcome", values="rate")
    rates = rates.reindex(index=_strategy_order(table), columns=list(OUTCOMES))
    rates.columns.name = None
    rates["n"] = table.groupby("strategy").size().reindex(rates.index)
    keys = list(zip(-rates["success"], rates["failure"], rates["partial"]))
    distinct = sorted(set(keys))
    rates["rank"] = [distinct.index(k) + 1 for k in keys]
    return rates.sort_values("rank", kind="stable")


def ranking_text(ranks):
    """A ranking as text, best first, ``>`` between ranks and ``=`` within one: ``"a > b = c > d"``.

    Parameters
    ----------
    ranks : pandas.DataFrame
        :func:`ranking`'s output, or any frame with ``rank`` and the strategy as index or in a ``strategy``
        column.

    Returns
    -------
    str

    Examples
    --------
    >>> import pandas as pd
    >>> ranking_text(pd.DataFrame({"strategy": ["a", "b", "c"], "rank": [2, 1, 2]}))
    'b > a = c'
    """
    frame = ranks.reset_index() if "strategy" not in ranks.columns else ranks
    if not {"strategy", "rank"} <= set(frame.columns):
        raise InputError("Parameter `ranks`: expected columns `strategy` and `rank` (the output of ranking)")
    frame = frame.sort_values("rank", kind="stable")
    groups = [" = ".join(g["strategy"]) for _, g in frame.groupby("rank", sort=True)]
    return " > ".join(groups)


def stiffness_outcomes(table, bins=None):
    """Measured stiffness against outcome (the paper's Fig. 9), per strategy and stiffness band.

    Parameters
    ----------
    table : pandas.DataFrame
        From :func:`~tea_cosim.experiment.run_trials` (it needs ``measured_k``).
    bins : array_like, optional
        Edges of the measured-k bands (N/m), increasing; by default 5 bands equally spaced in log k over the
        measured range.

    Returns
    -------
    pandas.DataFrame
        One row per strategy, band and outcome: ``strategy``, ``k_low``, ``k_high`` (N/m), ``k_mid`` (geometric
        mean), ``outcome``, ``count``, ``n``, ``rate``, ``ci_low``, ``ci_high``.

    Examples
    --------
    >>> bands = stiffness_outcomes(_example_table(), bins=[40, 120, 250])
    >>> bands[(bands["strategy"] == "B") & (bands["outcome"] == "failure")][["k_low", "count", "n"]].values.tolist()
    [[40.0, 1.0, 2.0], [120.0, 1.0, 2.0]]
    """
    import pandas as pd

    _check_table(table, ("strategy", "outcome", "measured_k"))
    k = table["measured_k"].to_numpy(dtype=float)
    if bins is None:
        edges = np.geomspace(k.min(), k.max() * (1 + 1e-9), 6)
    else:
        edges = np.asarray(bins, dtype=float)
        if edges.ndim != 1 or edges.size < 2 or np.any(np.diff(edges) <= 0) or not np.all(np.isfinite(edges)):
            raise InputError(f"Parameter `bins`: expected at least 2 finite increasing edges, got {bins!r}")
    band = np.searchsorted(edges, k, side="right") - 1
    inside = (band >= 0) & (band < edges.size - 1)
    sub = table.loc[inside].assign(_band=band[inside])
    rows = []
    for (name, b), group in sub.groupby(["strategy", "_band"], sort=False):
        n = len(group)
        counts = group["outcome"].value_counts()
        for label in OUTCOMES:
            c = int(counts.get(label, 0))
            lo, hi = wilson_interval(c, n)
            rows.append({"strategy": name, "k_low": edges[b], "k_high": edges[b + 1],
                         "k_mid": float(np.sqrt(edges[b] * edges[b + 1])), "outcome": label, "count": c, "n": n,
                         "rate": c / n, "ci_low": lo, "ci_high": hi})
    out = pd.DataFrame(rows)
    order = {s: j for j, s in enumerate(_strategy_order(table))}
    return out.sort_values(["strategy", "k_low"], key=lambda c: c.map(order) if c.name == "strategy" else c,
                           kind="stable").reset_index(drop=True)


def paper_fig8_statements(table, paper_trials=20, several=3):
    """Whether each of the paper's statements about Fig. 8 holds in a trial table.

    The paper gives its experiment's result in words only: the proposal had the highest success and the lowest
    failure rate, the mean combination more partial successes and fewer successes, Y + Z several partial
    successes and Z several failures. "Several" is read as at least ``several`` in ``paper_trials`` trials,
    applied to the rates (so a larger table is scaled to the paper's size).

    Parameters
    ----------
    table : pandas.DataFrame
        From :func:`~tea_cosim.experiment.run_trials` with the four strategies of
        :data:`~tea_cosim.experiment.PAPER_STRATEGIES`.
    paper_trials : int
        Trials per strategy in the paper (20).
    several : int
        How many of ``paper_trials`` count as "several".

    Returns
    -------
    dict of str to bool
        Each statement, in words, and whether it holds (strict inequalities: a tie does not hold).

    Raises
    ------
    InputError
        A table without the four strategies of the paper.

    Examples
    --------
    >>> import pandas as pd
    >>> outcomes = {"probabilistic": ["success"] * 3, "non_probabilistic": ["partial", "partial", "failure"],
    ...             "y_z": ["partial", "partial", "failure"], "z": ["failure"] * 3}
    >>> table = pd.DataFrame([{"leaf": i, "strategy": s, "outcome": o[i]} for s, o in outcomes.items()
    ...                       for i in range(3)])
    >>> all(paper_fig8_statements(table).values())
    True
    """
    _check_table(table)
    needed = {"probabilistic", "non_probabilistic", "y_z", "z"}
    if not needed <= set(table["strategy"]):
        raise InputError(f"Parameter `table`: needs the strategies {sorted(needed)}, got {_strategy_order(table)}")
    r = ranking(table)
    s, f, p = r["success"], r["failure"], r["partial"]
    others = [x for x in r.index if x != "probabilistic"]
    return {
        "probabilistic has the highest success rate": bool(s["probabilistic"] > s[others].max()),
        "probabilistic has the lowest failure rate": bool(f["probabilistic"] < f[others].min()),
        "non-probabilistic has more partial successes than probabilistic":
            bool(p["non_probabilistic"] > p["probabilistic"]),
        "non-probabilistic has fewer successes than probabilistic": bool(s["non_probabilistic"] < s["probabilistic"]),
        f"Y + Z has several (>= {several} in {paper_trials}) partial successes": bool(p["y_z"] * paper_trials >= several),
        f"Z has several (>= {several} in {paper_trials}) failures": bool(f["z"] * paper_trials >= several),
    }


def statements_text(statements):
    """Statements and whether they hold, one a line: ``"         holds: ..."`` or ``"does NOT hold: ..."``.

    Parameters
    ----------
    statements : dict of str to bool
        For example :func:`paper_fig8_statements`'s result.

    Returns
    -------
    str

    Examples
    --------
    >>> print(statements_text({"a": True, "b": False}))
             holds: a
     does NOT hold: b
    """
    return "\n".join(f"{'holds' if holds else 'does NOT hold':>14}: {claim}" for claim, holds in statements.items())


def comparison_sentence(test, alpha=0.05):
    """One sentence saying what a paired test found: significantly more, fewer, or no significant difference,
    with the two rates, the discordant leaves and the p-value.

    Parameters
    ----------
    test : dict
        :func:`mcnemar_test`'s result.
    alpha : float
        Significance level, in (0, 1).

    Returns
    -------
    str

    Examples
    --------
    >>> comparison_sentence(mcnemar_test(_example_table(), "A", "B"))
    'A and B do not differ significantly on success (75.0% vs 25.0%; 2 leaves A only, 0 B only; exact p = 0.5)'
    """
    missing = [k for k in ("a", "b", "outcome", "rate_a", "rate_b", "a_only", "b_only", "difference", "p_value")
               if k not in test]
    if missing:
        raise InputError(f"Parameter `test`: missing {missing} (expected the result of mcnemar_test)")
    if not 0 < alpha < 1:
        raise InputError(f"Parameter `alpha`: must lie in (0, 1), got {alpha!r}")
    numbers = (f"({test['rate_a']:.1%} vs {test['rate_b']:.1%}; {test['a_only']} leaves {test['a']} only, "
               f"{test['b_only']} {test['b']} only; exact p = {test['p_value']:.3g})")
    if test["p_value"] >= alpha or test["difference"] == 0:
        return f"{test['a']} and {test['b']} do not differ significantly on {test['outcome']} {numbers}"
    word = "more" if test["difference"] > 0 else "fewer"
    if test["outcome"] == "success":
        return f"{test['a']} plucks significantly {word} leaves than {test['b']} {numbers}"
    return f"{test['a']} has significantly {word} {test['outcome']} outcomes than {test['b']} {numbers}"


def experiment_summary(trials, monte_carlo, strategies=None, reference="probabilistic"):
    """The headline numbers of the experiment: a paper-sized run's counts and a Monte Carlo's rates, tests,
    ranking and the paper's statements, as plain values (what notebook 04 reports to ``summary.json``).

    Parameters
    ----------
    trials : pandas.DataFrame
        The paper-sized run (from :func:`~tea_cosim.experiment.run_trials`).
    monte_carlo : pandas.DataFrame
        The Monte Carlo run, with the four strategies of the paper.
    strategies : sequence of str, optional
        Which strategies, in which order; those of ``monte_carlo`` by default.
    reference : str
        The strategy the paired tests compare every other one with.

    Returns
    -------
    dict
        ``n_trials`` and ``n_monte_carlo`` (leaves), ``counts_20`` (strategy to outcome counts of ``trials``),
        ``rates_mc`` (strategy to outcome rates of ``monte_carlo``), ``mcnemar_mc`` (opponent to ``difference``
        and ``p_value`` of :func:`mcnemar_test` on success), ``ranking_mc`` (best first) and
        ``paper_statements_holding_mc`` (:func:`paper_fig8_statements`).
    """
    for name, table in (("trials", trials), ("monte_carlo", monte_carlo)):
        try:
            _check_table(table, ("leaf", "strategy", "outcome"))
        except InputError as exc:
            raise InputError(str(exc).replace("Parameter `table`", f"Parameter `{name}`")) from None
    strategies = _strategy_order(monte_carlo) if strategies is None else list(strategies)
    counts, ranks = outcome_table(trials), ranking(monte_carlo)
    tests = [mcnemar_test(monte_carlo, reference, s) for s in strategies if s != reference]
    return {
        "n_trials": int(trials["leaf"].nunique()),
        "counts_20": {s: {o: int(counts.loc[s, o]) for o in OUTCOMES} for s in strategies},
        "n_monte_carlo": int(monte_carlo["leaf"].nunique()),
        "rates_mc": {s: {o: float(ranks.loc[s, o]) for o in OUTCOMES} for s in strategies},
        "mcnemar_mc": {t["b"]: {"difference": t["difference"], "p_value": t["p_value"]} for t in tests},
        "ranking_mc": list(ranks.index),
        "paper_statements_holding_mc": paper_fig8_statements(monte_carlo),
    }


def rankings_by_condition(ranks):
    """The ranking of every condition of a sensitivity study, as text (:func:`ranking_text`).

    Parameters
    ----------
    ranks : pandas.DataFrame
        :attr:`tea_cosim.sweep.SensitivityResult.ranks` (``condition``, ``strategy``, ``rank``).

    Returns
    -------
    pandas.Series
        Index ``condition`` (in the study's order), named ``"ranking (best first; = a tie)"``.

    Examples
    --------
    >>> import pandas as pd
    >>> ranks = pd.DataFrame({"condition": ["baseline", "baseline", "x = 1", "x = 1"],
    ...                       "strategy": ["a", "b", "a", "b"], "rank": [1, 2, 1, 1]})
    >>> rankings_by_condition(ranks).to_dict()
    {'baseline': 'a > b', 'x = 1': 'a = b'}
    """
    import pandas as pd

    if not isinstance(ranks, pd.DataFrame) or not {"condition", "strategy", "rank"} <= set(ranks.columns):
        raise InputError("Parameter `ranks`: expected a DataFrame with columns `condition`, `strategy` and `rank`")
    order = {c: ranking_text(g) for c, g in ranks.groupby("condition", sort=False)}
    return pd.Series(order, name="ranking (best first; = a tie)").rename_axis("condition")


def verdict_table(comparisons):
    """A sensitivity study's verdicts as a table: one row per condition, one column per opponent, each cell
    ``"wins (62% vs 48%, p = 0.003)"``.

    Parameters
    ----------
    comparisons : pandas.DataFrame
        :attr:`tea_cosim.sweep.SensitivityResult.comparisons` (``condition``, ``opponent``, ``verdict``,
        ``rate_reference``, ``rate_opponent``, ``p_value``).

    Returns
    -------
    pandas.DataFrame
        Index ``condition`` (in the study's order), columns the opponents.
    """
    import pandas as pd

    need = {"condition", "opponent", "verdict", "rate_reference", "rate_opponent", "p_value"}
    if not isinstance(comparisons, pd.DataFrame) or not need <= set(comparisons.columns):
        raise InputError(f"Parameter `comparisons`: expected a DataFrame with columns {sorted(need)}")
    c = comparisons
    cells = c.assign(cell=[f"{v} ({a:.0%} vs {b:.0%}, p = {p:.2g})" for v, a, b, p in
                           zip(c["verdict"], c["rate_reference"], c["rate_opponent"], c["p_value"])])
    return cells.pivot(index="condition", columns="opponent", values="cell").reindex(
        index=list(dict.fromkeys(c["condition"])))


def representative_trial(table, k, strategy="probabilistic", outcome="success"):
    """The trial of ``strategy`` with ``outcome`` whose measured k lies closest to ``k`` in log scale.

    If ``strategy`` has no trial with ``outcome``, any strategy's trial with ``outcome`` is taken, and if there is
    none, any trial: a figure of "a typical trial" always has one to show.

    Parameters
    ----------
    table : pandas.DataFrame
        From :func:`~tea_cosim.experiment.run_trials` (it needs ``measured_k``).
    k : float
        Stiffness (N/m, > 0) the trial should have been measured at, e.g. ``sqrt(k1 * k2)``.
    strategy : str
        The strategy looked for first.
    outcome : str
        The outcome looked for.

    Returns
    -------
    pandas.Series
        The chosen row (the first of equally close ones).

    Examples
    --------
    >>> int(representative_trial(_example_table(), 140.0, strategy="A")["leaf"])
    2
    """
    _check_table(table, ("strategy", "outcome", "measured_k"))
    if not (np.isfinite(k) and k > 0):
        raise InputError(f"Parameter `k`: must be finite and > 0, got {k!r}")
    ok = table[(table["strategy"] == strategy) & (table["outcome"] == outcome)]
    if ok.empty:
        ok = table[table["outcome"] == outcome] if (table["outcome"] == outcome).any() else table
    return ok.iloc[int(np.argmin(np.abs(np.log(ok["measured_k"] / k))))]
