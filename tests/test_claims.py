"""The paper's claims: each verdict from evidence with a known answer, the rule across teachings, and the run."""

import ast
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tea_cosim import claims as cl
from tea_cosim.claims import (CLAIMS, ClaimOptions, Teaching, across_teachings, evaluate, gather_evidence, run_claims,
                              several_readings, settings_flips, verdict_table)
from tea_cosim.errors import InputError
from tea_cosim.settings_selection import DEFAULT_SETTINGS, MethodSettings


def _trials(outcomes, n=20, quality=None):
    """A trial table: strategy -> list of n outcomes (or one outcome for all)."""
    rows = []
    for s, o in outcomes.items():
        o = [o] * n if isinstance(o, str) else list(o)
        for i, x in enumerate(o):
            row = {"leaf": i, "strategy": s, "outcome": x, "measured_k": 100.0 * (1 + 0.01 * (i % 3)),
                   "true_k": 100.0, "theta_x_at_event": 0.0}
            if quality is not None:
                row["quality"] = quality.get(s, "Oritsumi")
            rows.append(row)
    return pd.DataFrame(rows)


def _evidence(paper_like=True, seed=0):
    """Evidence built by hand: the paper's world (every claim holds) or its opposite."""
    rng = np.random.default_rng(seed)
    sign = 1.0 if paper_like else -1.0
    n = 10
    T = np.r_[rng.normal(30, 2, n), rng.normal(30 + sign * 20, 2, n)]
    final_low = np.c_[rng.normal(-0.01, 1e-3, n), rng.normal(0.02, 1e-3, n), rng.normal(1.0, 0.05, n)]
    final_high = final_low * (1 + sign * 0.5) + rng.normal(0, 1e-4, (n, 3))
    taught = np.c_[rng.normal(-0.012, 1e-3, 8), rng.normal(0.025, 1e-3, 8), rng.normal(1.2, 0.05, 8)]
    good = taught + rng.normal(0, 1e-4, (8, 3)) * np.array([1, 1, 10])
    bad = taught + np.array([0.005, 0.005, 0.3]) + rng.normal(0, 1e-4, (8, 3))
    low_end, high_end = final_low.mean(axis=0), final_high.mean(axis=0)
    s = np.linspace(0, 1, 9)[:, None]
    grid = low_end + s * (high_end - low_end) if paper_like else low_end + (s ** 0.5) * 1.5 * (high_end - low_end)
    mse = {"binomial_power": 1.0, "logarithmic": 2.0, "linear": 3.0} if paper_like else \
        {"binomial_power": 2.0, "logarithmic": 1.0, "linear": 3.0}
    prob = ["partial"] + ["success"] * 19 if paper_like else ["failure"] * 10 + ["success"] * 10
    mean = ["success"] * 8 + ["partial"] * 6 + ["failure"] * 6 if paper_like else ["success"] * 20
    trials = _trials({"probabilistic": prob, "non_probabilistic": mean,
                      "y_z": ["partial"] * 12 + ["failure"] * 8 if paper_like else ["success"] * 20,
                      "z": ["failure"] * 19 + ["success"] if paper_like else ["success"] * 20},
                     quality={"z": "Kakitsumi" if paper_like else "Oritsumi"})
    if not paper_like:
        trials["measured_k"] = 100.0 * (1 + 0.3 * (1 + trials["leaf"] % 2))
    return {"seed": seed, "label": "hand-made", "settings": {}, "learn_k": np.r_[np.full(n, 50.0), np.full(n, 500.0)],
            "learn_T": T, "learn_group": np.r_[np.zeros(n, int), np.ones(n, int)],
            "learn_final": np.r_[final_low, final_high], "heldout_k": np.full(8, 200.0), "heldout_T": np.full(8, 40.0),
            "heldout_final": taught, "generated_final": {"probabilistic": good if paper_like else bad,
                                                         "non_probabilistic": bad if paper_like else good},
            "generated_T": np.full(8, 40.0), "timing_mse": mse, "timing_failed": [], "k1": 50.0, "k2": 500.0,
            "T1": 30.0, "T2": 50.0, "grid_k": np.geomspace(50, 500, 9), "grid_final": grid, "grid_T": np.full(9, 40.0),
            "low_end": low_end, "high_end": high_end, "trials": trials}


def test_every_claim_holds_on_the_papers_world_and_is_contradicted_on_its_opposite():
    holds = {v.claim: v for v in evaluate(_evidence(True))}
    against = {v.claim: v for v in evaluate(_evidence(False))}
    assert list(holds) == [c.id for c in CLAIMS]
    for c in CLAIMS:
        assert holds[c.id].verdict == "holds", (c.id, holds[c.id])
        if c.id in ("fig8_yz_several_partial", "fig8_z_several_failures"):
            # none in 20 cannot exclude 3 in 20 (Wilson upper bound 16 %): only the point reading contradicts
            assert against[c.id].verdict == "undecided" and against[c.id].effect == 0
            point = {v.claim: v for v in evaluate(_evidence(False), ClaimOptions(reading="point"))}
            assert point[c.id].verdict == "contradicted"
        else:
            assert against[c.id].verdict == "contradicted", (c.id, against[c.id])


def test_a_claim_within_its_interval_is_undecided():
    ev = _evidence(True)
    ev["learn_T"] = np.r_[ev["learn_T"][:10], ev["learn_T"][:10] + np.r_[[3.0, -3.0] * 5]]  # no difference
    (v,) = [v for v in evaluate(ev) if v.claim == "stiff_take_longer"]
    assert v.verdict == "undecided" and v.low < 0 < v.high
    # read by the point effect, as the paper read its one experiment
    (p,) = [v for v in evaluate(ev, ClaimOptions(reading="point")) if v.claim == "stiff_take_longer"]
    assert p.verdict in ("holds", "contradicted", "undecided") and p.effect == v.effect


def test_several_is_a_named_reading():
    ev = _evidence(True)
    ev["trials"] = _trials({"probabilistic": "success", "non_probabilistic": "success",
                            "y_z": ["partial"] * 3 + ["success"] * 17, "z": "failure"})
    point = lambda k: {v.claim: v for v in evaluate(ev, ClaimOptions(several=k, reading="point"))}  # noqa: E731
    assert point(3)["fig8_yz_several_partial"].verdict == "holds"
    assert point(4)["fig8_yz_several_partial"].verdict == "contradicted"
    table = several_readings([ev], values=(3, 4))
    yz = table[table["claim"] == "fig8_yz_several_partial"].set_index("several")["holds_fraction"]
    assert yz[3] >= yz[4]
    with pytest.raises(InputError, match="Parameter `several`"):
        ClaimOptions(several=30)


def test_kakitsumi_is_undecided_without_a_quality_column_and_says_why():
    ev = _evidence(True)
    ev["trials"] = ev["trials"].drop(columns="quality")
    (v,) = [v for v in evaluate(ev) if v.claim == "fig8_z_kakitsumi"]
    assert v.verdict == "undecided" and "quality" in v.detail
    ev["trials"] = _trials({"probabilistic": "success", "non_probabilistic": "success", "y_z": "partial",
                            "z": "failure"}, quality={"z": "Kakitsumi"})
    (v,) = [v for v in evaluate(ev) if v.claim == "fig8_z_kakitsumi"]
    assert v.verdict == "undecided" and "no success" in v.detail


def test_measurement_tolerance_is_an_option():
    ev = _evidence(False)  # errors of 30 % and 60 %
    by = lambda tol: {v.claim: v for v in evaluate(ev, ClaimOptions(measurement_tolerance=tol))}  # noqa: E731
    assert by(0.05)["measurement_1s"].verdict == "contradicted"
    assert by(1.0)["measurement_1s"].verdict == "holds"


def test_the_rule_across_teachings():
    rows = []
    for claim, verdicts in (("a", ["holds"] * 20), ("b", ["holds"] * 10 + ["contradicted"] * 10),
                            ("c", ["contradicted"] * 19 + ["undecided"])):
        rows += [{"seed": i, "setting": "s", "claim": claim, "verdict": v, "effect": float(i), "low": np.nan,
                  "high": np.nan, "detail": ""} for i, v in enumerate(verdicts)]
    out = across_teachings(pd.DataFrame(rows)).set_index("claim")
    assert out.loc["a", "verdict"] == "holds" and out.loc["a", "holds_fraction"] == 1.0
    assert out.loc["b", "verdict"] == "undecided" and out.loc["b", "holds_low"] < 0.5 < out.loc["b", "holds_high"]
    assert out.loc["c", "verdict"] == "contradicted"
    assert out.loc["a", "effect_median"] == pytest.approx(9.5)


def test_settings_flips_name_the_settings_that_change_a_verdict():
    a = [_evidence(True, seed) for seed in range(8)]
    b = [dict(_evidence(False, seed), label="other") for seed in range(8)]
    flips = settings_flips(across_teachings(verdict_table(a + b)), "hand-made")
    assert flips.loc["table2_y", "flipped_by"] == "other"
    with pytest.raises(InputError, match="Parameter `reference`"):
        settings_flips(across_teachings(verdict_table(a)), "missing")


def test_bad_input():
    with pytest.raises(InputError, match="Parameter `reading`"):
        ClaimOptions(reading="vibes")
    with pytest.raises(InputError, match="Parameter `evidence`"):
        evaluate({"seed": 0})
    with pytest.raises(InputError, match="Parameter `seeds`"):
        run_claims([1, 1])
    with pytest.raises(InputError, match="Parameter `teach`"):
        gather_evidence(0, teach="teachers")
    with pytest.raises(InputError, match="Parameter `n_low`"):
        Teaching(n_low=1)


def test_claims_never_import_the_calibration_of_the_world():
    root = Path(cl.__file__).resolve().parent
    for name in ("claims.py", "settings_selection.py", "report.py"):
        tree = ast.parse((root / name).read_text())
        imported = [getattr(n, "module", None) or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
        imported += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
        assert not [m for m in imported if "calibration" in m], name


# ------------------------------------------------------------------------------------- through the co-simulation
TINY = Teaching(n_low=3, n_high=3, n_heldout=2)


@pytest.fixture(scope="module")
def tiny_run():
    return run_claims([0, 1], TINY, [DEFAULT_SETTINGS, MethodSettings(product="per_step")], n_leaves=2)


def test_a_tiny_run_gives_a_verdict_for_every_claim_teaching_and_setting(tiny_run):
    table = tiny_run.verdicts()
    assert len(table) == 2 * 2 * len(CLAIMS)
    assert set(table["verdict"]) <= set(cl.VERDICTS)
    assert (tiny_run.summary()["n"] == 2).all()
    ev = tiny_run.evidence[0]
    assert ev["trials"]["strategy"].value_counts().to_dict() == {s: 2 for s in
                                                                 ("probabilistic", "non_probabilistic", "y_z", "z")}
    # the two settings share the teaching and the leaves; only the motions differ
    a, b = tiny_run.evidence[0], tiny_run.evidence[1]
    np.testing.assert_array_equal(a["learn_T"], b["learn_T"])
    assert list(a["trials"]["measured_k"]) == list(b["trials"]["measured_k"])


def test_the_teaching_is_injected(tiny_run):
    calls = []

    def teach(seed):
        calls.append(seed)
        return TINY(seed)

    (ev,) = gather_evidence(1, teach, n_leaves=0)
    assert calls == [1]
    np.testing.assert_array_equal(ev["learn_T"], tiny_run.evidence[2]["learn_T"])
    assert {v.claim: v.verdict for v in evaluate(ev)}["fig8_proposal_best"] == "undecided"


def test_same_seeds_same_verdicts_serial_or_distributed(tiny_run):
    from tea_cosim.experiment import make_client

    with make_client(n_workers=2) as client:
        distributed = run_claims([1, 0][::-1], TINY, tiny_run.settings, n_leaves=2, client=client)
    assert distributed.n_workers == 2
    pd.testing.assert_frame_equal(distributed.verdicts(), tiny_run.verdicts())
    opts = replace(ClaimOptions(), several=1)
    pd.testing.assert_frame_equal(distributed.summary(opts), tiny_run.summary(opts))
