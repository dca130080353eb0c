"""The plucking experiment: outcomes from the plant's flags, the paired design, seeds, Dask, statistics, files."""

import json
import os
import socket
import time

import numpy as np
import pandas as pd
import pytest
from scipy.stats import binomtest

from tea_cosim import experiment as ex
from tea_cosim.cosim import TrialRecord
from tea_cosim.errors import InputError, TeaCosimError
from tea_cosim.motion import STRATEGIES, Motion, Probabilistic, Strategy
from tea_cosim.population import LeafPopulation
from tea_cosim.robot.drawing import POINT_NAMES, link_positions
from tea_cosim.robot.kinematics import HOME_Q, forward_kinematics
from tea_cosim.sweep import sensitivity_study, verdict_sentences

LEAF_COLUMNS = ["maturity", "branch_k", "true_k", "measured_k", "measured_k_se", "measurement_attempts"]


@pytest.fixture(scope="module")
def table(model):
    """A small serial run of the paper's four strategies."""
    return ex.run_trials(model, 6, seed=11)


# ------------------------------------------------------------------------------------- outcome classification
def _record(detached=(), torn=(), pulled_out=(), n=50):
    """A crafted trace: flags raised from the given sample on, a pull that grows, a hand that turns."""
    t = np.arange(n) * 0.01
    data = {"time": t, "Fz": -np.linspace(0, 3, n), "pose_theta_x": np.linspace(0, 1, n),
            "petioleDamage": np.linspace(0, 1, n), "tearDamage": np.zeros(n), "slip": np.zeros(n),
            "gripLateralForce": np.linspace(0, -0.2, n)}
    for name, start in (("detached", detached), ("torn", torn), ("pulledOut", pulled_out)):
        flag = np.zeros(n, dtype=bool)
        if start != ():
            flag[start:] = True
        data[name] = flag
    return TrialRecord(data=data, units={}, stop_reason="crafted")


def _motion(name):
    return Motion(np.arange(5) / 10, np.zeros((5, 3)), 100.0, name)


@pytest.mark.parametrize("flags, label, event", [
    ({"detached": 20}, "success", "detached"),
    ({"torn": 30}, "partial", "torn"),
    ({"pulled_out": 10}, "failure", "pulledOut"),
    ({}, "failure", "none"),
])
def test_outcome_comes_from_the_plant_flags(flags, label, event):
    rec = _record(**flags)
    for name in ("probabilistic", "z"):  # the strategy's name must not matter
        row = ex.trial_summary(rec, _motion(name))
        assert row["outcome"] == label and row["first_event"] == event
    if event == "none":
        assert np.isnan(row["event_time"]) and row["theta_x_at_event"] == pytest.approx(1.0)
    else:
        start = next(iter(flags.values()))
        assert row["event_time"] == pytest.approx(start * 0.01)
        assert row["theta_x_at_event"] == pytest.approx(start / 49)
    assert row["peak_pull"] == pytest.approx(3.0)
    assert row["peak_lateral_grip_force"] == pytest.approx(0.2)


def test_first_of_two_flags_is_the_event_and_a_tear_is_partial():
    row = ex.trial_summary(_record(detached=40, torn=25), _motion("probabilistic"))
    assert row["first_event"] == "torn" and row["outcome"] == "partial"


def test_table_outcomes_match_the_records(model):
    res = ex.run_trial(model, 2, seed=11)
    for row in res.rows:
        rec = res.records[row["strategy"]]
        d = rec.data
        assert row["outcome"] == rec.outcome.label
        assert row["outcome"] == ("partial" if d["torn"][-1] else "success" if d["detached"][-1] else "failure")


# --------------------------------------------------------------------------------------------- paired design
def test_every_strategy_meets_the_same_leaves_and_measured_k(table):
    assert len(table) == 6 * len(ex.PAPER_STRATEGIES)
    assert list(table["strategy"].iloc[:4]) == list(ex.PAPER_STRATEGIES)
    per_leaf = table.groupby("leaf")[LEAF_COLUMNS].nunique()
    assert (per_leaf == 1).all().all()
    assert table["leaf"].nunique() == 6 and table["measured_k"].nunique() == 6


class _Copy(Strategy):
    """A user's strategy: the proposal's motion under another name."""

    def __init__(self, name):
        self.name = name

    def positions(self, model, k, T):
        return Probabilistic().positions(model, k, T)


def test_strategies_share_the_sensor_seed_so_equal_motions_give_equal_trials(model):
    t = ex.run_trials(model, 3, strategies=[_Copy("copy_a"), "probabilistic", _Copy("copy_b")], seed=4)
    cols = [c for c in t.columns if c != "strategy"]
    for _, group in t.groupby("leaf"):
        rows = group[cols].reset_index(drop=True)
        pd.testing.assert_frame_equal(rows.iloc[[0]].reset_index(drop=True), rows.iloc[[1]].reset_index(drop=True))
        pd.testing.assert_frame_equal(rows.iloc[[0]].reset_index(drop=True), rows.iloc[[2]].reset_index(drop=True))


def test_motions_use_the_measured_not_the_true_stiffness(model):
    res = ex.run_trial(model, 0, strategies=["probabilistic"], seed=3)
    assert res.motions["probabilistic"].stiffness == res.measurement.stiffness != res.rows[0]["true_k"]


# ------------------------------------------------------------------------------------------------------ seeds
def test_a_leaf_depends_on_seed_and_index_only(model, table):
    res = ex.run_trial(model, 4, seed=11)
    pd.testing.assert_frame_equal(pd.DataFrame(res.rows), table[table["leaf"] == 4].reset_index(drop=True))
    shorter = ex.run_trials(model, 3, seed=11, strategies=["z"])
    pd.testing.assert_frame_equal(shorter, table[(table["leaf"] < 3) & (table["strategy"] == "z")]
                                  .reset_index(drop=True), check_like=False)
    other = ex.run_trials(model, 3, seed=12, strategies=["z"])
    assert not np.allclose(other["branch_k"], shorter["branch_k"])


def test_leaf_streams_are_distinct_and_reproducible():
    a, b = ex.leaf_streams(7, 0), ex.leaf_streams(7, 1)
    first = [np.random.default_rng(s).random() for s in a + b]
    assert len(set(first)) == 6
    assert [np.random.default_rng(s).random() for s in ex.leaf_streams(7, 0)] == first[:3]


def test_serial_and_two_dask_workers_give_identical_tables(model):
    serial = ex.run_trials(model, 8, seed=21)
    with socket.socket() as busy:
        # another cluster's dashboard on the default port 8787 must not disturb ours (no warning either)
        try:
            busy.bind(("0.0.0.0", 8787))
            busy.listen()
        except OSError:
            pass  # already held by someone else: the same situation
        with ex.make_client(n_workers=2) as client:
            parallel = ex.run_trials(model, 8, seed=21, client=client, chunk_size=1)
            opened = client.run(ex._opened_counts)
    pd.testing.assert_frame_equal(serial, parallel, check_exact=True)
    assert parallel.attrs["config"]["n_workers"] == 2
    # the FMU and the arm are opened once per worker, not once per trial or per task (8 tasks here)
    assert len(opened) == 2 and all(v == {"plants": 1, "arms": 1} for v in opened.values())


# ------------------------------------------------------------------------------------------------------ smoke
def test_smoke_every_registered_strategy(model, capsys):
    names = list(STRATEGIES)
    t = ex.run_trials(model, 8, strategies=names, seed=2, progress=True)
    assert "8/8" in capsys.readouterr().err  # the progress bar ran
    assert len(t) == 8 * len(names) and set(t["outcome"]) <= set(ex.OUTCOMES)
    assert t[["measured_k", "peak_pull", "motion_steps", "trial_duration"]].notna().all().all()
    counts = ex.outcome_table(t)
    assert list(counts.index) == names and (counts["n"] == 8).all()
    assert (counts[list(ex.OUTCOMES)].sum(axis=1) == 8).all()
    # a straight vertical pull never turns the hand
    assert np.allclose(t.loc[t["strategy"] == "z", "final_ref_theta_x"], 0.0)


# -------------------------------------------------------------------------------------------------- bad input
def test_unknown_strategy_names_the_known_ones(model):
    with pytest.raises(InputError, match=r"Parameter `strategies`.*'nope'.*probabilistic.*y_z"):
        ex.run_trials(model, 2, strategies=["probabilistic", "nope"])
    with pytest.raises(InputError, match="at least one"):
        ex.run_trials(model, 2, strategies=[])
    with pytest.raises(InputError, match="once"):
        ex.run_trials(model, 2, strategies=["z", "z"])


@pytest.mark.parametrize("n", [0, -3, 2.5, True])
def test_bad_number_of_leaves(model, n):
    with pytest.raises(InputError, match="Parameter `n_leaves`"):
        ex.run_trials(model, n)


def test_other_bad_arguments(model):
    with pytest.raises(InputError, match="Parameter `model`"):
        ex.run_trials("model", 2)
    with pytest.raises(InputError, match="Parameter `population`"):
        ex.run_trials(model, 2, population={"k_min": 1})
    with pytest.raises(InputError, match="Parameter `seed`"):
        ex.run_trials(model, 2, seed=-1)
    with pytest.raises(InputError, match="Parameter `step`"):
        ex.run_trials(model, 2, step=0.0)
    with pytest.raises(InputError, match="Parameter `setup`"):
        ex.run_trials(model, 2, setup=ex.TrialSetup(), step=0.01)


def test_population_with_non_positive_stiffness_is_refused():
    with pytest.raises(InputError, match="Parameter `k_min`"):
        LeafPopulation(k_min=-1)
    with pytest.raises(InputError, match="Parameter `k_min`"):
        LeafPopulation(k_min=0.0)


def test_scheduler_that_does_not_answer_fails_clearly_and_quickly():
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    start = time.perf_counter()
    message = rf"Parameter `address`: no Dask scheduler answered at tcp://127.0.0.1:{port} within 2 s"
    with pytest.raises(TeaCosimError, match=message):
        ex.make_client(f"tcp://127.0.0.1:{port}", timeout=2)
    assert time.perf_counter() - start < 6
    with pytest.raises(InputError, match="Parameter `address`"):
        ex.make_client("localhost")
    with pytest.raises(InputError, match="Parameter `n_workers`"):
        ex.make_client(n_workers=0)


# ------------------------------------------------------------------------------------------------------ files
def test_results_round_trip_with_their_configuration(table, tmp_path):
    csv, sidecar = ex.write_results(table, tmp_path / "trials.csv")
    back = ex.read_results(csv)
    pd.testing.assert_frame_equal(back, table, check_exact=True)
    meta = json.loads(sidecar.read_text())
    assert meta["seed"] == 11 and meta["n_leaves"] == 6 and meta["simulated"] is True
    assert [s["name"] for s in meta["strategies"]] == list(ex.PAPER_STRATEGIES)
    assert back.attrs["config"]["population"]["grip_normal_force"] == LeafPopulation().grip_normal_force


def test_failed_write_leaves_the_previous_file(table, tmp_path, monkeypatch):
    path = tmp_path / "trials.csv"
    ex.write_results(table, path)
    before = path.read_bytes(), path.with_suffix(".json").read_bytes()

    def broken_fsync(fd):
        raise OSError("disk full")

    import tea_cosim._atomic as atomic

    monkeypatch.setattr(atomic.os, "fsync", broken_fsync)  # fails after the data went to the temporary file
    with pytest.raises(OSError, match="disk full"):
        ex.write_results(table.head(4), path)
    assert (path.read_bytes(), path.with_suffix(".json").read_bytes()) == before
    assert sorted(os.listdir(tmp_path)) == ["trials.csv", "trials.json"]  # no temporary file left behind


def test_write_refuses_a_missing_folder(table, tmp_path):
    with pytest.raises(InputError, match="Parameter `path`"):
        ex.write_results(table, tmp_path / "nowhere" / "t.csv")


# ------------------------------------------------------------------------------------------------- statistics
@pytest.mark.parametrize("x, n", [(0, 20), (1, 20), (13, 20), (20, 20), (517, 1000)])
def test_wilson_interval_matches_scipy(x, n):
    lo, hi = ex.wilson_interval(x, n)
    ci = binomtest(x, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert (lo, hi) == pytest.approx((ci.low, ci.high), abs=1e-12)
    with pytest.raises(InputError):
        ex.wilson_interval(n + 1, n)


def _crafted(pairs):
    """A table of leaves with outcomes (a, b) for strategies A and B."""
    rows = []
    for i, (a, b) in enumerate(pairs):
        rows += [{"leaf": i, "strategy": "A", "outcome": a, "measured_k": 50.0 + 10 * i},
                 {"leaf": i, "strategy": "B", "outcome": b, "measured_k": 50.0 + 10 * i}]
    return pd.DataFrame(rows)


def test_mcnemar_uses_the_discordant_pairs_only():
    pairs = [("success", "success")] * 5 + [("success", "partial")] * 7 + [("failure", "success")] * 1 \
        + [("failure", "failure")] * 3
    t = ex.mcnemar_test(_crafted(pairs), "A", "B")
    assert (t["both"], t["a_only"], t["b_only"], t["neither"]) == (5, 7, 1, 3)
    assert t["p_value"] == pytest.approx(binomtest(7, 8, 0.5).pvalue)
    assert t["difference"] == pytest.approx((12 - 6) / 16)
    same = ex.mcnemar_test(_crafted([("success", "success"), ("failure", "failure")]), "A", "B")
    assert same["p_value"] == 1.0
    with pytest.raises(InputError, match="same leaves"):
        ex.mcnemar_test(_crafted(pairs).iloc[:-1], "A", "B")
    with pytest.raises(InputError, match="not in the table"):
        ex.mcnemar_test(_crafted(pairs), "A", "C")


def test_rates_ranking_and_stiffness_bands():
    pairs = [("success", "partial")] * 6 + [("failure", "failure")] * 4
    t = _crafted(pairs)
    rates = ex.outcome_rates(t)
    assert np.allclose(rates.groupby("strategy")["rate"].sum(), 1.0)
    a = rates[(rates["strategy"] == "A") & (rates["outcome"] == "success")].iloc[0]
    assert (a["count"], a["percent"]) == (6, 60.0) and a["ci_low"] < 0.6 < a["ci_high"]
    rank = ex.ranking(t)
    assert list(rank.index) == ["A", "B"] and list(rank["rank"]) == [1, 2]
    bands = ex.stiffness_outcomes(t, bins=[40, 100, 200])
    assert set(bands["k_low"]) == {40.0, 100.0}
    assert bands.groupby(["strategy", "k_low"])["count"].sum().tolist() == [5, 5, 5, 5]  # k = 50..90, 100..140
    a_high = bands[(bands["strategy"] == "A") & (bands["k_low"] == 100.0)].set_index("outcome")["count"]
    assert (a_high["success"], a_high["partial"], a_high["failure"]) == (1, 0, 4)
    with pytest.raises(InputError, match="unknown outcome"):
        ex.outcome_rates(t.assign(outcome="plucked"))


# ------------------------------------------------------------------------------------------------ sensitivity
def test_sensitivity_verdicts_follow_the_paired_test(model):
    factors = {"grip_force": (6.0, 10.0), "sensor_noise": (2.0,), "teacher_variability": (1.5,), "step": (0.02,)}
    res = sensitivity_study(model, 3, factors=factors, strategies=["probabilistic", "z"], seed=1)
    assert set(res.trials["factor"]) == {"baseline"} | set(factors)
    labels = ["factor", "value", "condition"]
    base = res.trials[res.trials["factor"] == "baseline"].drop(columns=labels)
    same = res.trials[(res.trials["factor"] == "grip_force") & (res.trials["value"] == 10.0)]
    pd.testing.assert_frame_equal(same.drop(columns=labels).reset_index(drop=True),
                                  base.reset_index(drop=True))
    for _, c in res.comparisons.iterrows():
        expected = "ties" if c["p_value"] >= res.alpha or c["difference"] == 0 else (
            "wins" if c["difference"] > 0 else "loses")
        assert c["verdict"] == expected
    assert len(res.ranks) == 6 * 2
    # the same leaves in every condition (common random numbers): only the grip force changes a leaf
    leaves = res.trials.groupby(["factor", "value"], dropna=False)["maturity"].apply(tuple)
    assert leaves.nunique() == 1
    text = verdict_sentences(res.comparisons)
    assert len(text) == 1 and text[0].startswith("probabilistic against z:")
    with pytest.raises(InputError, match="unknown factor 'wind'"):
        sensitivity_study(model, 2, factors={"wind": (1.0,)})


def test_sensor_noise_factor_reaches_half_a_newton_metre_per_joint(model):
    from tea_cosim.robot.sensing import TORQUE_NOISE_STD_NM, ForceSensing
    from tea_cosim.sweep import DEFAULT_LEVELS, _scaled_sensing

    top = max(DEFAULT_LEVELS["sensor_noise"])
    assert top * TORQUE_NOISE_STD_NM == pytest.approx(0.5)
    base = ex.TrialSetup(sensing=ForceSensing(model_mass_ratio=0.9, compensate_inertia=False))
    noisy = _scaled_sensing(base, top).sensing
    np.testing.assert_allclose(noisy.noise_std, 0.5)
    np.testing.assert_allclose(noisy.bias_std, 10 * base.sensing.bias_std)
    assert (noisy.model_mass_ratio, noisy.compensate_inertia) == (0.9, False)  # the rest of the model is kept
    res = sensitivity_study(model, 2, factors={"sensor_noise": (top,)}, strategies=["probabilistic", "z"], seed=1)
    at_top = res.trials[res.trials["factor"] == "sensor_noise"]
    assert len(at_top) == 4 and set(at_top["outcome"]) <= {"success", "partial", "failure"}
    assert np.isfinite(at_top["measured_k"]).all()
    base_rows = res.trials[res.trials["factor"] == "baseline"]
    assert not np.allclose(at_top["measured_k"].to_numpy(), base_rows["measured_k"].to_numpy())


# ---------------------------------------------------------------------------------------------------- drawing
def test_link_positions_end_at_the_end_effector_and_grasp_point():
    p = link_positions(HOME_Q)
    assert p.shape == (len(POINT_NAMES), 3) and np.allclose(p[0], 0.0)
    assert np.allclose(p[-2], forward_kinematics(HOME_Q, frame="end_effector")[:3, 3], atol=1e-12)
    assert np.allclose(p[-1], forward_kinematics(HOME_Q)[:3, 3], atol=1e-12)
    many = link_positions(np.stack([HOME_Q, HOME_Q + 0.1]))
    assert many.shape == (2, 8, 3) and np.allclose(many[1], link_positions(HOME_Q + 0.1))
    with pytest.raises(InputError, match="Parameter `q`"):
        link_positions(np.zeros(5))


def test_the_teachers_pull_scaling_is_a_factor_that_may_be_negative(model):
    from tea_cosim.sweep import sensitivity_study

    res = sensitivity_study(model, 2, factors={"teacher_pull_exponent": (-0.05, 0.3)},
                            strategies=["probabilistic", "non_probabilistic"], seed=1)
    labels = set(res.trials["condition"])
    assert {"teacher_pull_exponent = -0.05", "teacher_pull_exponent = 0.3"} <= labels
    with pytest.raises(InputError, match="levels of 'grip_force' must be finite and positive"):
        sensitivity_study(model, 2, factors={"grip_force": (-1.0,)})


def test_a_measured_k_the_law_cannot_serve_is_a_recorded_failure_not_a_crash(model, monkeypatch):
    """When the law has no motion for the measured k (T beyond its bounds), the leaf is not plucked; no crash."""
    import tea_cosim.experiment as experiment
    from tea_cosim.errors import InputError
    from tea_cosim.motion import PluckingModel

    def refuse(self, k):
        raise InputError(f"Parameter `k`: the law gives T = 1e+09 steps at k = {k:g} N/m")

    monkeypatch.setattr(PluckingModel, "motion_time", refuse)
    table = experiment.run_trials(model, 1, strategies=("probabilistic",), seed=0)
    row = table.iloc[0]
    assert row["outcome"] == "failure" and row["stop_reason"].startswith("no motion: Parameter `k`")
