"""The calibration targets, their measurement, the fit, and the guard that no outcome enters it."""

import ast
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tea_cosim import calibration
from tea_cosim.calibration import (FREE_PARAMETERS, TARGETS, WorldEvidence, calibrate, check_world,
                                   check_world_seeds, designed_motions, gather_evidence, objective_terms)
from tea_cosim.demos import Demonstration
from tea_cosim.errors import InputError
from tea_cosim.teacher import DemonstrationSet
from tea_cosim.timing import PAPER_LAW
from tea_cosim.world import World, get_world

TARGET = {t.id: t for t in TARGETS}


def _demo(k, T, final=(-0.02, 0.01, 1.5)):
    """A taught-looking demonstration of T steps ending at ``final``."""
    s = np.linspace(0, 1, T) ** 1.5
    return Demonstration.from_positions(np.outer(s, final), stiffness=k)


def _evidence(low, high, mid, population_k=None):
    world = get_world("felt_force")
    pk = np.array([d.stiffness for d in low + high + mid]) if population_k is None else population_k
    return WorldEvidence(world=world, seed=0, demos=DemonstrationSet(low=low, high=high, heldout=mid), population_k=pk)


def _on_law(ks, scale=1.0, final=(-0.02, 0.01, 1.5)):
    return [_demo(k, max(3, int(round(scale * float(PAPER_LAW.predict(k))))), final) for k in ks]


# ------------------------------------------------------------------------------------------ the targets
def test_every_target_is_documented_and_unique():
    ids = [t.id for t in TARGETS]
    assert len(ids) == len(set(ids))
    for prefix in ("T1", "T2", "T3", "D1", "R1", "M1", "P1"):
        assert any(i.startswith(prefix) for i in ids), prefix
    for t in TARGETS:
        assert t.statement and t.source and t.quantity and t.target


def test_t1_t2_hold_on_the_law_and_fail_off_it():
    low, high = _on_law(np.geomspace(20, 60, 9)), _on_law(np.geomspace(200, 500, 14))
    ev = _evidence(low, high, [])
    for tid in ("T1-low", "T1-high", "T2"):
        r = TARGET[tid].measure(ev)
        assert r["holds"] and r["shortfall"] == 0.0, (tid, r)
    slow_soft = _evidence(_on_law(np.geomspace(20, 60, 9), scale=1.4), high, [])
    assert not TARGET["T1-low"].measure(slow_soft)["holds"]
    r = TARGET["T2"].measure(slow_soft)
    assert not r["holds"] and r["shortfall"] > 0 and r["value"] < 0.85


def test_t3_law_and_exponent_on_law_data_and_on_a_logarithm():
    rng = np.random.default_rng(0)
    ks = np.geomspace(20, 500, 40)
    demos = [_demo(k, max(3, int(round(float(PAPER_LAW.predict(k)) + rng.normal(0, 3))))) for k in ks]
    ev = _evidence(demos[:9], demos[-14:], demos[9:-14])
    assert TARGET["T3-law"].measure(ev)["holds"]
    b = TARGET["T3-exponent"].measure(ev)
    assert b["holds"] and 0.15 <= b["value"] <= 0.40
    flat = [_demo(k, int(round(8 * np.log(k) + 2))) for k in ks]  # a logarithmic teacher: not eq. (10)
    ev = _evidence(flat[:9], flat[-14:], flat[9:-14])
    assert not TARGET["T3-law"].measure(ev)["holds"]


def test_t3_span_sees_a_gap_and_missing_intermediates():
    low, high = _on_law(np.geomspace(20, 60, 9)), _on_law(np.geomspace(200, 500, 14))
    mid = _on_law(np.geomspace(65, 185, 8))
    assert TARGET["T3-span"].measure(_evidence(low, high, mid))["holds"]
    r = TARGET["T3-span"].measure(_evidence(low, high, []))  # 60 -> 200 N/m: ln gap 1.2
    assert not r["holds"] and r["value"] > 1.0


def test_d1_needs_growth_with_k_and_z_that_does_not_shrink():
    rng = np.random.default_rng(1)

    def group(ks, theta, y, z):
        return [_demo(k, 30, (y * (1 + 0.05 * rng.standard_normal()), z * (1 + 0.05 * rng.standard_normal()),
                              theta * (1 + 0.05 * rng.standard_normal()))) for k in ks]

    ks_low, ks_high, ks_mid = np.geomspace(20, 60, 9), np.geomspace(200, 500, 14), np.geomspace(65, 180, 8)
    good = _evidence(group(ks_low, 1.3, -0.012, 0.006), group(ks_high, 1.9, -0.02, 0.012),
                     group(ks_mid, 1.6, -0.016, 0.009))
    for tid in ("D1-theta", "D1-translation", "D1-z"):
        assert TARGET[tid].measure(good)["holds"], tid
    # the first session's world: the lift shrinks as force / k
    felt = _evidence(group(ks_low, 1.4, -0.018, 0.048), group(ks_high, 1.8, -0.023, 0.010),
                     group(ks_mid, 1.6, -0.02, 0.02))
    assert not TARGET["D1-z"].measure(felt)["holds"]
    assert not TARGET["D1-translation"].measure(felt)["holds"]
    assert TARGET["D1-theta"].measure(felt)["holds"]


def test_m1_counts_harm_cap_and_error():
    ev = _evidence(_on_law([30, 40]), _on_law([300, 400]), [])
    ev.measurements = pd.DataFrame({"true_k": [100.0] * 100, "measured_k": [103.0] * 99 + [np.nan],
                                    "failed": [""] * 99 + ["torn"], "force_limited": [False] * 94 + [True] * 6})
    assert TARGET["M1-safe"].measure(ev)["holds"]          # 1 of 100
    assert not TARGET["M1-cap"].measure(ev)["holds"]       # 6 %
    assert TARGET["M1-error"].measure(ev)["value"] == pytest.approx(0.03)
    ev.measurements.loc[0, "failed"] = "slip"
    assert not TARGET["M1-safe"].measure(ev)["holds"]


def test_unmeasured_evidence_is_reported_not_passed():
    ev = _evidence(_on_law([30, 40]), _on_law([300, 400]), [])
    for tid in ("M1-safe", "P1-taught", "R1-k1"):
        r = TARGET[tid].measure(ev)
        assert r["holds"] is None and r["shortfall"] == 0.0


def test_designed_motions():
    t = np.linspace(0, 2, 21)
    pos = np.column_stack([-0.01 * t, 0.005 * t, 0.7 * t])
    m = designed_motions(t, pos)
    assert set(m) == {"taught", "wide_y", "diagonal", "vertical", "half"}
    np.testing.assert_allclose(m["wide_y"][:, 0], 1.5 * pos[:, 0])
    assert not m["diagonal"][:, 2].any() and not m["vertical"][:, [0, 2]].any()
    half = m["half"]
    assert abs(half[-1, 2]) == pytest.approx(0.7, abs=0.08) and np.all(np.diff(half[:, 2]) >= 0)
    np.testing.assert_allclose(half[:10], pos[:10])
    with pytest.raises(InputError, match="Parameter `positions`"):
        designed_motions(t, pos[:, :2])


# -------------------------------------------------------------------------------------- on the world
@pytest.fixture(scope="module")
def calibrated_evidence(cosim):
    return gather_evidence("calibrated", seed=0, cosim=cosim, n_measure=60, n_mechanisms=24)


def test_the_calibrated_world_meets_its_targets(calibrated_evidence):
    table = check_world(evidence=calibrated_evidence)
    failed = set(table.loc[(table["holds"] != True) & ~table["gives_way"], "id"])  # noqa: E712 - None fails too
    assert not failed, table[table["id"].isin(failed)][["id", "ours", "detail"]].to_string()
    # what gives way is said, with its reason, and is not fitted
    for tid in table.loc[table["gives_way"], "id"]:
        assert calibration.GIVES_WAY[tid] and not calibration.TARGET_BY_ID[tid].calibrated


def test_the_first_world_fails_what_the_review_found(cosim):
    table = check_world("felt_force", seed=0, cosim=cosim, n_measure=10, n_mechanisms=0).set_index("id")
    assert not table.loc["D1-z", "holds"] and not table.loc["T2", "holds"] and not table.loc["M1-cap", "holds"]


@pytest.mark.slow
def test_targets_hold_on_teach_seeds_the_fit_did_not_see(cosim):
    # seeds 12 and 17 are outside the fit's seeds 0-9 (common random numbers there can flatter the fit)
    # as many leaves as the benchmark: a share of 12 leaves scatters by 0.14
    summary, long = check_world_seeds("calibrated", seeds=(12, 17), cosim=cosim, n_measure=30, n_mechanisms=30)
    assert set(long["seed"]) == {12, 17}
    # these hold on every held-out seed 10-19; the motion-time targets' pass counts (one teaching's law is a
    # noisy estimate) are in the README (benchmarks/check_world_seeds.py --held-out)
    # M1-error sits near 3-5 % (1 s of averaging on the softest branches): reported, not required per seed
    robust = {"D1-theta", "D1-translation", "D1-z", "R1-k1", "R1-k2", "M1-safe", "M1-cap", "P1-taught",
              "P1-diagonal", "P1-vertical", "P1-half"}
    bad = summary[(summary["passes"] < summary["seeds"]) & summary["id"].isin(robust)]
    assert bad.empty, long[long["id"].isin(bad["id"])][["seed", "id", "detail"]].to_string()


def test_objective_sees_only_taught_targets(cosim):
    small = replace(get_world("calibrated"), n_low=3, n_high=3, n_mid=2)
    terms = objective_terms(small, seeds=(0,), cosim=cosim, n_mechanisms=2)
    assert set(terms) == {t.id for t in TARGETS if t.calibrated and t.id[0] in "TDP"} | {"teaching"} | set(
        calibration.POOLED_TERMS)
    assert all(v >= 0 for v in terms.values())


def test_calibration_cannot_reach_outcomes(cosim, monkeypatch):
    """Table II, the strategies' experiment and the sweep raise while calibrating: the fit never calls them."""
    import tea_cosim.experiment as experiment
    import tea_cosim.motion as motion
    import tea_cosim.sweep as sweep

    def forbidden(*args, **kwargs):
        raise AssertionError("the calibration reached an outcome")

    for mod, names in ((experiment, ("run_trials", "run_trial", "outcome_counts")), (motion, ("final_displacement_rmse",
                       "generate", "regularizer_study")), (sweep, ("sensitivity_study",))):
        for name in names:
            if hasattr(mod, name):
                monkeypatch.setattr(mod, name, forbidden)
    for cls in (motion.Probabilistic, motion.NonProbabilistic, motion.WithoutRotation, motion.VerticalOnly):
        monkeypatch.setattr(cls, "positions", forbidden)
    small = replace(get_world("calibrated"), n_low=3, n_high=3, n_mid=2)
    res = calibrate(small, free=FREE_PARAMETERS[:2], seeds=(0,), max_evaluations=4, cosim=cosim)
    assert len(res.history) >= 4 and np.isfinite(res.objective)


def test_calibration_module_imports_no_outcome_code():
    tree = ast.parse(Path(calibration.__file__).read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            names.add((node.module or "").split(".")[-1])
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.Import):
            names.update(a.name.split(".")[-1] for a in node.names)
    assert not names & {"experiment", "claims", "sweep", "report"}


def test_calibration_is_reproducible_from_its_seed(cosim):
    small = replace(get_world("calibrated"), n_low=3, n_high=3, n_mid=2)
    a = calibrate(small, free=FREE_PARAMETERS[:2], seeds=(1,), max_evaluations=3, cosim=cosim, random_state=5)
    b = calibrate(small, free=FREE_PARAMETERS[:2], seeds=(1,), max_evaluations=3, cosim=cosim, random_state=5)
    assert a.values == b.values and a.objective == b.objective
    prov = a.world.provenance
    assert prov["seeds"] == [1] and prov["random_state"] == 5 and "residuals" in prov and "date" in prov


def test_calibrate_bad_input(cosim):
    with pytest.raises(InputError, match="Parameter `free`"):
        calibrate("calibrated", free=(), cosim=cosim)
    with pytest.raises(InputError, match="Parameter `max_evaluations`"):
        calibrate("calibrated", max_evaluations=0, cosim=cosim)
    with pytest.raises(InputError, match="Parameter `seeds`"):
        calibrate("calibrated", seeds=(-1,), cosim=cosim)
    with pytest.raises(InputError, match="Parameter `seed`"):
        gather_evidence("calibrated", seed=-2, cosim=cosim)


def test_the_stored_world_records_its_fit():
    w = get_world("calibrated")
    prov = w.provenance
    for key in ("calibration_version", "date", "seeds", "residuals", "free_parameters", "objective"):
        assert key in prov, key
    for name, fitted in prov["free_parameters"].items():
        value = w.get_parameter(name)
        assert fitted["bounds"][0] <= value <= fitted["bounds"][1]
        assert fitted["value"] == pytest.approx(value)
    assert w.procedure.max_force is None and w.procedure.lift == 0.01 and w.procedure.averaging_time == 1.0


# ------------------------------------------------------------------------------------------- the worlds
def test_world_round_trip_and_changes(tmp_path):
    w = get_world("calibrated")
    path = tmp_path / "w.json"
    w.write(path)
    again = get_world(str(path))
    assert again.to_dict() == w.to_dict()
    v = w.with_parameters(teacher__rotation_rate=0.3, population__k_max=400.0, n_mid=4,
                          population__ranges__gripFriction=(0.5, 0.8, 0.05))
    assert v.teacher.rotation_rate == 0.3 and v.population.k_max == 400.0 and v.n_mid == 4
    assert v.population.ranges["gripFriction"] == (0.5, 0.8, 0.05)
    assert w.population.ranges["gripFriction"] != (0.5, 0.8, 0.05)


@pytest.mark.parametrize("kwargs, match", [
    ({"teacher__nope": 1}, "TeacherModel has no such field"),
    ({"robot__x": 1}, "a world has no part"),
])
def test_world_bad_parameters(kwargs, match):
    with pytest.raises(InputError, match=match):
        get_world("felt_force").with_parameters(**kwargs)


@pytest.mark.parametrize("bands, match", [
    ({"low": (20, 60), "high": (180, 500)}, "expected the bands"),
    ({"low": (20, 60), "mid": (50, 180), "high": (180, 500)}, "ordered"),
    ({"low": (60, 20), "mid": (60, 180), "high": (180, 500)}, "0 < low < high"),
])
def test_world_bad_bands(bands, match):
    with pytest.raises(InputError, match=match):
        World(name="x", k_bands=bands)


def test_get_world_errors(tmp_path):
    with pytest.raises(InputError, match="Parameter `world`"):
        get_world("marsh")
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"name": "x"}))
    with pytest.raises(InputError, match="not a world"):
        get_world(str(bad))
    with pytest.raises(InputError, match="Parameter `world`"):
        get_world(3)


# ------------------------------------------------------------------------------------------- the command
def test_cli_teach_writes_the_groups_and_a_manifest(tmp_path, capsys):
    from tea_cosim.cli import main
    from tea_cosim.demos import read_csv

    out = tmp_path / "demos"
    small = replace(get_world("calibrated"), name="small", n_low=2, n_high=2, n_mid=2)
    world_file = tmp_path / "small.json"
    small.write(world_file)
    assert main(["teach", "--out", str(out), "--seed", "4", "--world", str(world_file)]) == 0
    names = sorted(p.name for p in out.glob("*.csv"))
    assert [n.split("_")[0] for n in names] == ["high"] * 2 + ["low"] * 2 + ["mid"] * 2
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["world"] == "small" and manifest["seed"] == 4 and len(manifest["files"]) == 6
    d = read_csv(out / manifest["files"][0]["file"])
    assert d.metadata["group"] == "low" and d.stiffness == pytest.approx(manifest["files"][0]["stiffness_N_per_m"], abs=1e-3)
    # never into a folder that holds something
    assert main(["teach", "--out", str(out), "--world", str(world_file)]) == 1
    assert "is not an empty folder" in capsys.readouterr().err


def test_cli_check_world_exit_codes(capsys):
    from tea_cosim.cli import main

    assert main(["check-world", "--world", "felt_force", "--measure", "4", "--mechanisms", "2"]) == 1
    err = capsys.readouterr()
    assert "FAIL" in err.out and "target(s) failed" in err.err
    with pytest.raises(SystemExit) as exc:
        main(["check-world", "--seed", "-1"])
    assert exc.value.code == 2
