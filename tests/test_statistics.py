"""Statistics of a trial table: Wilson intervals, the paired McNemar test, rankings, rates by k, the paper's words."""

import doctest

import numpy as np
import pandas as pd
import pytest
from scipy.stats import binomtest

from tea_cosim import experiment, statistics as st
from tea_cosim.errors import InputError


def crafted(outcomes, k=None):
    """A table from ``{strategy: [outcome of leaf 0, leaf 1, ...]}``; leaf i measured at ``k[i]`` N/m."""
    n = len(next(iter(outcomes.values())))
    k = 50.0 * (1 + np.arange(n)) if k is None else k
    return pd.DataFrame([{"leaf": i, "strategy": s, "outcome": o[i], "measured_k": float(k[i])}
                         for i in range(n) for s, o in outcomes.items()])


def test_the_examples_in_the_docstrings_hold():
    result = doctest.testmod(st)
    assert result.attempted >= 10 and result.failed == 0


def test_the_experiment_module_still_exports_the_statistics():
    for name in ("OUTCOMES", "wilson_interval", "outcome_rates", "outcome_table", "mcnemar_test", "ranking",
                 "ranking_text", "stiffness_outcomes"):
        assert getattr(experiment, name) is getattr(st, name)
        assert name in experiment.__all__


class TestWilson:
    def test_vectorised_matches_scipy_elementwise(self):
        x, n = np.array([0, 3, 10, 7]), np.array([10, 10, 10, 40])
        lo, hi = st.wilson_interval(x, n, confidence=0.9)
        assert lo.shape == hi.shape == (4,)
        for xi, ni, l, h in zip(x, n, lo, hi):
            ci = binomtest(int(xi), int(ni)).proportion_ci(confidence_level=0.9, method="wilson")
            assert (l, h) == pytest.approx((ci.low, ci.high), abs=1e-12)

    def test_wider_with_more_confidence(self):
        lo90, hi90 = st.wilson_interval(7, 20, 0.9)
        lo99, hi99 = st.wilson_interval(7, 20, 0.99)
        assert lo99 < lo90 < 7 / 20 < hi90 < hi99

    @pytest.mark.parametrize("x, n, confidence, match", [
        (2.5, 10, 0.95, "Parameter `successes`"), (-1, 10, 0.95, "Parameter `successes`"),
        (0, 0, 0.95, "Parameter `successes`"), (3, 10, 1.0, "Parameter `confidence`"),
        (3, 10, 0.0, "Parameter `confidence`"),
    ])
    def test_bad_input(self, x, n, confidence, match):
        with pytest.raises(InputError, match=match):
            st.wilson_interval(x, n, confidence)


class TestMcNemar:
    def test_is_scipys_binomial_test_of_the_discordant_leaves(self):
        table = crafted({"A": ["success"] * 9 + ["failure"] * 3, "B": ["partial"] * 6 + ["success"] * 6})
        t = st.mcnemar_test(table, "A", "B")
        # A only on leaves 0-5, B only on 9-11, both on 6-8
        assert (t["a_only"], t["b_only"], t["both"], t["neither"], t["n_pairs"]) == (6, 3, 3, 0, 12)
        assert t["p_value"] == pytest.approx(binomtest(6, 9, 0.5).pvalue)
        assert st.mcnemar_test(table, "B", "A")["p_value"] == pytest.approx(t["p_value"])

    def test_other_outcomes(self):
        table = crafted({"A": ["failure", "failure", "success"], "B": ["success", "success", "failure"]})
        t = st.mcnemar_test(table, "A", "B", outcome="failure")
        assert (t["a_only"], t["b_only"], t["outcome"]) == (2, 1, "failure")
        with pytest.raises(InputError, match="Parameter `outcome`"):
            st.mcnemar_test(table, "A", "B", outcome="plucked")


class TestRanking:
    def test_ties_share_a_rank_and_failures_break_ties(self):
        table = crafted({"A": ["success", "failure"], "B": ["success", "partial"], "C": ["success", "partial"],
                         "D": ["failure", "failure"]})
        r = st.ranking(table)
        assert r["rank"].to_dict() == {"B": 1, "C": 1, "A": 2, "D": 3}
        assert st.ranking_text(r) == "B = C > A > D"

    def test_ranking_text_needs_ranks(self):
        with pytest.raises(InputError, match="Parameter `ranks`"):
            st.ranking_text(pd.DataFrame({"strategy": ["a"]}))

    def test_outcome_table_keeps_the_tables_order(self):
        table = crafted({"Z": ["success", "partial"], "A": ["failure", "failure"]})
        wide = st.outcome_table(table)
        assert list(wide.index) == ["Z", "A"] and wide.loc["A"].tolist() == [0, 0, 2, 2]

    def test_a_table_is_required(self):
        with pytest.raises(InputError, match="Parameter `table`: expected a pandas DataFrame"):
            st.outcome_rates([{"strategy": "a", "outcome": "success"}])
        with pytest.raises(InputError, match="no rows"):
            st.outcome_rates(pd.DataFrame(columns=["strategy", "outcome"]))


class TestStiffnessBands:
    def test_default_bands_hold_every_trial(self):
        k = np.geomspace(30, 1000, 25)
        table = crafted({"A": ["success"] * 25, "B": ["failure"] * 25}, k=k)
        bands = st.stiffness_outcomes(table)
        assert bands.groupby("strategy")["count"].sum().to_dict() == {"A": 25, "B": 25}
        edges = np.unique(np.r_[bands["k_low"], bands["k_high"]])
        assert edges.size == 6 and edges[0] == pytest.approx(30) and np.allclose(np.diff(np.log(edges)),
                                                                                 np.log(edges[1] / edges[0]))

    def test_trials_outside_the_bins_are_left_out(self):
        table = crafted({"A": ["success"] * 4})  # k = 50, 100, 150, 200
        bands = st.stiffness_outcomes(table, bins=[90, 160])
        assert bands["n"].unique().tolist() == [2]

    @pytest.mark.parametrize("bins", [[100], [100, 50], [1, np.inf]])
    def test_bad_bins(self, bins):
        with pytest.raises(InputError, match="Parameter `bins`"):
            st.stiffness_outcomes(crafted({"A": ["success"]}), bins=bins)


class TestPaperStatements:
    def test_each_statement_follows_the_rates(self):
        table = crafted({"probabilistic": ["success"] * 4 + ["failure"] * 6,
                         "non_probabilistic": ["success"] * 5 + ["partial"] * 5,
                         "y_z": ["partial"] + ["failure"] * 9, "z": ["success"] * 10})
        s = st.paper_fig8_statements(table)
        assert list(s.values()) == [False, False, True, False, False, False]
        # 1 in 10 is 2 in 20: not "several" (3) by default, enough when two count as several
        assert st.paper_fig8_statements(table, several=2)["Y + Z has several (>= 2 in 20) partial successes"]

    def test_needs_the_papers_strategies(self):
        with pytest.raises(InputError, match="needs the strategies"):
            st.paper_fig8_statements(crafted({"probabilistic": ["success"]}))


class TestRepresentativeTrial:
    def test_closest_in_log_k_among_the_wanted_outcome(self):
        table = crafted({"probabilistic": ["success", "failure", "success", "success"],
                         "z": ["failure"] * 4}, k=[10.0, 95.0, 200.0, 1000.0])
        assert int(st.representative_trial(table, 100.0)["leaf"]) == 2  # 95 N/m failed; log(200/100) < log(100/10)

    def test_falls_back_to_any_strategy_then_any_trial(self):
        table = crafted({"probabilistic": ["failure", "failure"], "z": ["failure", "success"]})
        assert st.representative_trial(table, 50.0)["strategy"] == "z"
        none = crafted({"probabilistic": ["failure", "failure"]})
        assert int(st.representative_trial(none, 90.0)["leaf"]) == 1

    def test_bad_k(self):
        with pytest.raises(InputError, match="Parameter `k`"):
            st.representative_trial(crafted({"A": ["success"]}), -1.0)


class TestSentences:
    def test_comparison_sentence_follows_the_test(self):
        table = crafted({"A": ["success"] * 12, "B": ["failure"] * 12})
        more = st.mcnemar_test(table, "A", "B")
        assert st.comparison_sentence(more).startswith("A plucks significantly more leaves than B (100.0% vs 0.0%; "
                                                       "12 leaves A only, 0 B only; exact p = 0.000488)")
        assert st.comparison_sentence(st.mcnemar_test(table, "B", "A")).startswith("B plucks significantly fewer")
        fail = st.mcnemar_test(table, "B", "A", outcome="failure")
        assert st.comparison_sentence(fail).startswith("B has significantly more failure outcomes than A")
        assert "do not differ" in st.comparison_sentence(more, alpha=1e-4)
        with pytest.raises(InputError, match="Parameter `alpha`"):
            st.comparison_sentence(more, alpha=1.5)
        with pytest.raises(InputError, match="Parameter `test`"):
            st.comparison_sentence({"a": "A"})

    def test_statements_text(self):
        assert st.statements_text({"x": True, "y": False}).splitlines() == ["         holds: x", " does NOT hold: y"]


PAPER = ("probabilistic", "non_probabilistic", "y_z", "z")


def test_experiment_summary_is_the_statistics_of_the_two_tables():
    small = crafted(dict(zip(PAPER, (["success", "failure"], ["partial", "success"], ["partial"] * 2, ["failure"] * 2))))
    outcomes = (["success"] * 7 + ["failure"], ["success"] * 4 + ["partial"] * 4, ["partial"] * 8, ["failure"] * 8)
    mc = crafted(dict(zip(PAPER, outcomes)))
    s = st.experiment_summary(small, mc)
    assert (s["n_trials"], s["n_monte_carlo"]) == (2, 8)
    assert s["counts_20"]["non_probabilistic"] == {"success": 1, "partial": 1, "failure": 0}
    assert s["rates_mc"]["probabilistic"] == {"success": 7 / 8, "partial": 0.0, "failure": 1 / 8}
    assert s["ranking_mc"] == list(PAPER)
    assert s["mcnemar_mc"]["z"] == {k: st.mcnemar_test(mc, "probabilistic", "z")[k] for k in ("difference", "p_value")}
    assert s["paper_statements_holding_mc"] == st.paper_fig8_statements(mc)
    with pytest.raises(InputError, match="Parameter `monte_carlo`"):
        st.experiment_summary(small, mc.drop(columns="leaf"))


class TestSensitivityTables:
    def test_rankings_by_condition_keep_the_studys_order(self):
        ranks = pd.DataFrame({"condition": ["z = 1"] * 2 + ["baseline"] * 2, "strategy": ["a", "b"] * 2,
                              "rank": [2, 1, 1, 2]})
        order = st.rankings_by_condition(ranks)
        assert list(order.index) == ["z = 1", "baseline"] and order["z = 1"] == "b > a"
        with pytest.raises(InputError, match="Parameter `ranks`"):
            st.rankings_by_condition(ranks.drop(columns="condition"))

    def test_verdict_table(self):
        c = pd.DataFrame({"condition": ["x = 2", "x = 2", "baseline", "baseline"], "opponent": ["b", "c"] * 2,
                          "verdict": ["wins", "ties", "ties", "loses"], "rate_reference": [0.62, 0.5, 0.5, 0.1],
                          "rate_opponent": [0.48, 0.5, 0.5, 0.3], "p_value": [0.003, 1.0, 1.0, 0.04]})
        table = st.verdict_table(c)
        assert list(table.index) == ["x = 2", "baseline"] and list(table.columns) == ["b", "c"]
        assert table.loc["x = 2", "b"] == "wins (62% vs 48%, p = 0.003)"
        with pytest.raises(InputError, match="Parameter `comparisons`"):
            st.verdict_table(c.drop(columns="verdict"))
