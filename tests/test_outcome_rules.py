"""Outcome rules as data: the leaf's rules reproduce the flag table, other rules read other outputs, and the
harvest-quality label (Oritsumi / Kakitsumi) is read at the break."""

import itertools

import numpy as np
import pytest

from tea_cosim import experiment as ex
from tea_cosim.cosim import CoSimulation, TrialRecord
from tea_cosim.errors import InputError
from tea_cosim.motion import Motion
from tea_cosim.outcome import (
    LEAF_RULES,
    ORITSUMI_BENDING_SHARE,
    EventRule,
    Outcome,
    OutcomeRules,
    QualityRule,
    classify,
    first_event,
)

N = 50
T = np.arange(N) * 0.01


def _flag(start):
    flag = np.zeros(N, dtype=bool)
    if start is not None:
        flag[start:] = True
    return flag


def _data(detached=None, torn=None, pulled_out=None, share=None):
    """A crafted leaf trace: each flag raised from its sample on; ``share`` a bending-share series."""
    data = {"time": T, "Fz": -np.linspace(0, 3, N), "pose_theta_x": np.linspace(0, 1, N),
            "detached": _flag(detached), "torn": _flag(torn), "pulledOut": _flag(pulled_out)}
    if share is not None:
        data["fractureBendingShare"] = np.asarray(share, dtype=float)
    return data


def _motion():
    return Motion(np.arange(5) / 10, np.zeros((5, 3)), 100.0, "probabilistic")


# ----------------------------------------------------------------------------- the leaf's rules, as before
@pytest.mark.parametrize("starts", list(itertools.product([None, 10], [None, 20], [None, 30])))
def test_leaf_rules_give_the_flag_tables_outcome(starts):
    d, t, p = starts
    data = _data(d, t, p)
    expected = classify(data["detached"][-1], data["torn"][-1], data["pulledOut"][-1])
    assert LEAF_RULES.outcome(data) == expected
    assert OutcomeRules().outcome(data) == expected
    assert TrialRecord(data=data, units={}, stop_reason="crafted").outcome == expected


@pytest.mark.parametrize("seed", range(5))
def test_leaf_rules_first_event_matches_the_flag_function(seed):
    rng = np.random.default_rng(seed)
    starts = rng.choice(np.arange(1, N), size=3, replace=False)  # distinct samples: no tie
    starts = [s if rng.random() < 0.7 else None for s in starts]
    data = _data(*starts)
    assert LEAF_RULES.first_event(data) == first_event(T, data["detached"], data["torn"], data["pulledOut"])


def test_peak_force_is_the_pull_for_the_leaf():
    assert LEAF_RULES.peak_force(_data()) == pytest.approx(3.0)
    assert np.isnan(LEAF_RULES.peak_force({"time": T}))


# -------------------------------------------------------------------------------------------- other rules
def test_a_threshold_event_on_a_real_output():
    x = np.sin(np.pi * T / T[-1])  # rises to 1 and falls back: the event still happened
    rules = OutcomeRules(events=(EventRule("x", "success", threshold=0.9),), force="x", force_sign=1.0,
                         quality=None)
    name, t_event = rules.first_event({"time": T, "x": x})
    assert name == "x" and t_event == pytest.approx(T[np.argmax(x >= 0.9)])
    assert rules.outcome({"time": T, "x": x}) == Outcome.SUCCESS
    assert rules.outcome({"time": T, "x": 0.5 * x}) == Outcome.FAILURE
    low = OutcomeRules(events=(EventRule("x", "partial", threshold=-0.5, below=True),), quality=None,
                       default="success")
    assert low.outcome({"time": T, "x": -x}) == Outcome.PARTIAL
    assert low.outcome({"time": T, "x": x}) == Outcome.SUCCESS  # no event: the default
    assert rules.peak_force({"x": x}) == pytest.approx(np.max(x))


def test_precedence_or_first_event_decides():
    data = _data(detached=10, torn=30)  # impossible on the leaf, which freezes at the first flag
    assert LEAF_RULES.outcome(data) == Outcome.PARTIAL  # a torn blade wins, whatever came first
    first = OutcomeRules(decide="first")
    assert first.outcome(data) == Outcome.SUCCESS
    assert first.first_event(data) == ("detached", pytest.approx(0.1))
    # ties go to the earlier rule in `events`
    tie = _data(detached=20, torn=20)
    assert LEAF_RULES.first_event(tie)[0] == "torn"
    swapped = OutcomeRules(events=(EventRule("detached", "success"), EventRule("torn", "partial"),
                                   EventRule("pulledOut", "failure")))
    assert swapped.first_event(tie)[0] == "detached" and swapped.outcome(tie) == Outcome.SUCCESS


# ---------------------------------------------------------------------------------------- harvest quality
def _share_trace(at_break, after=None, brk=25):
    """A bending share that drifts before the break, is ``at_break`` at it and ``after`` (default the same)
    after it."""
    share = np.linspace(0.0, 1.0, N)
    share[brk] = at_break
    share[brk + 1:] = at_break if after is None else after
    return share


@pytest.mark.parametrize("at_break, label", [(0.8, "Oritsumi"), (ORITSUMI_BENDING_SHARE, "Oritsumi"),
                                             (0.49, "Kakitsumi"), (0.0, "Kakitsumi"), (1.0, "Oritsumi")])
def test_a_success_is_labelled_by_the_bending_share_at_the_break(at_break, label):
    data = _data(detached=25, share=_share_trace(at_break))
    assert LEAF_RULES.quality_of(data) == label
    assert TrialRecord(data=data, units={}, stop_reason="crafted").quality == label


def test_the_share_is_read_where_detached_first_turns_true():
    # whatever the share does afterwards, the value at the break decides
    assert LEAF_RULES.quality_of(_data(detached=25, share=_share_trace(0.9, after=0.1))) == "Oritsumi"
    assert LEAF_RULES.quality_of(_data(detached=25, share=_share_trace(0.1, after=0.9))) == "Kakitsumi"


@pytest.mark.parametrize("flags", [dict(torn=10), dict(pulled_out=10), dict(), dict(detached=30, torn=20)])
def test_no_label_unless_the_trial_succeeded(flags):
    assert LEAF_RULES.quality_of(_data(**flags, share=np.ones(N))) is None


def test_no_label_when_the_fmu_lacks_the_output_or_it_is_not_finite():
    assert LEAF_RULES.quality_of(_data(detached=25)) is None
    assert LEAF_RULES.quality_of(_data(detached=25, share=np.full(N, np.nan))) is None
    assert OutcomeRules(quality=None).quality_of(_data(detached=25, share=np.ones(N))) is None


def test_a_custom_quality_rule():
    rules = OutcomeRules(quality=QualityRule(threshold=0.9, labels=("clean", "ragged")))
    data = _data(detached=25, share=_share_trace(0.8))
    assert rules.quality_of(data) == "ragged" and LEAF_RULES.quality_of(data) == "Oritsumi"


def test_the_trial_table_has_a_quality_column():
    def rec(**kw):
        return TrialRecord(data=_data(**kw), units={}, stop_reason="crafted")

    rows = [ex.trial_summary(rec(detached=20, share=_share_trace(0.7, brk=20)), _motion()),
            ex.trial_summary(rec(detached=20, share=_share_trace(0.2, brk=20)), _motion()),
            ex.trial_summary(rec(torn=20, share=np.ones(N)), _motion()),
            ex.trial_summary(rec(detached=20), _motion())]
    assert [r["quality"] for r in rows] == ["Oritsumi", "Kakitsumi", "", ""]
    assert [r["outcome"] for r in rows] == ["success", "success", "partial", "success"]
    assert list(rows[0]).index("quality") == list(rows[0]).index("outcome") + 1


def test_the_quality_column_survives_a_round_trip(tmp_path):
    import pandas as pd

    table = pd.DataFrame({"strategy": ["a", "b", "c"], "outcome": ["success", "success", "failure"],
                          "quality": ["Oritsumi", "Kakitsumi", ""]})
    ex.write_results(table, tmp_path / "t.csv", metadata={})
    back = ex.read_results(tmp_path / "t.csv")
    assert list(back["quality"]) == ["Oritsumi", "Kakitsumi", ""]


def test_the_leaf_damage_freezes_after_the_break(plant):
    # the share is a ratio of the petiole's accumulated damage: once the leaf is off, no load reaches the
    # petiole, its criterion is 0 and its damage (hence the share) stays as it was at the break
    length = plant.parameter_defaults["petioleLength"]
    t = np.arange(0, 4.0, 0.01)
    theta = 1.6 * np.clip(t / 3, 0, 1)
    res = plant.run(t, -length / 2 * theta, 0.008 * np.clip(t, 0, None), theta)
    off = np.argmax(res["detached"])
    assert res["detached"][-1] and off < t.size - 50
    assert np.all(res["petioleDamage"][off:] == res["petioleDamage"][off])
    assert np.all(res["fractureCriterion"][off + 1:] == 0.0)
    if "fractureBendingShare" in res:  # the newer leaf FMU
        assert np.all(res["fractureBendingShare"][off:] == res["fractureBendingShare"][off])


# ----------------------------------------------------------------------------------------- bad rules
@pytest.mark.parametrize("make, match", [
    (lambda: EventRule("x", "great"), r"^Parameter `outcome`: expected an Outcome or one of"),
    (lambda: EventRule("", "success"), r"^Parameter `output`: expected a non-empty output name"),
    (lambda: EventRule("x", "success", threshold=float("nan")), r"^Parameter `threshold`: expected a finite"),
    (lambda: EventRule("x", "success", threshold=True), r"^Parameter `threshold`"),
    (lambda: EventRule("x", "success", below="yes"), r"^Parameter `below`: expected a bool"),
    (lambda: OutcomeRules(events=()), r"^Parameter `events`: expected a non-empty tuple of EventRule"),
    (lambda: OutcomeRules(events=("detached",)), r"^Parameter `events`: expected a non-empty tuple"),
    (lambda: OutcomeRules(events=(EventRule("a", "success"), EventRule("a", "failure")), quality=None),
     r"^Parameter `events`: outputs \['a'\] appear more than once"),
    (lambda: OutcomeRules(decide="last"), r"^Parameter `decide`: expected 'precedence' or 'first'"),
    (lambda: OutcomeRules(default="fine"), r"^Parameter `default`"),
    (lambda: OutcomeRules(force=""), r"^Parameter `force`"),
    (lambda: OutcomeRules(force_sign=2), r"^Parameter `force_sign`: expected \+1 or -1"),
    (lambda: OutcomeRules(quality="Oritsumi"), r"^Parameter `quality`: expected a QualityRule or None"),
    (lambda: OutcomeRules(quality=QualityRule(at_event="broken")),
     r"^Parameter `quality`: its at_event 'broken' is not one of the events' outputs"),
    (lambda: QualityRule(labels=("Oritsumi",)), r"^Parameter `labels`: expected two different"),
    (lambda: QualityRule(labels=("a", "a")), r"^Parameter `labels`"),
    (lambda: QualityRule(threshold=float("inf")), r"^Parameter `threshold`: expected a finite number"),
    (lambda: QualityRule(applies_to=3), r"^Parameter `applies_to`"),
])
def test_bad_rules_are_refused(make, match):
    with pytest.raises(InputError, match=match):
        make()


def test_a_record_without_an_event_column_is_refused():
    data = _data()
    del data["torn"]
    with pytest.raises(InputError, match=r"^Parameter `data`: no column 'torn' \(named by the outcome rules\)"):
        LEAF_RULES.outcome(data)
    with pytest.raises(InputError, match=r"^Parameter `torn`: expected shape \(50,\)"):
        LEAF_RULES.outcome(dict(data, torn=np.zeros(3, dtype=bool)))


def test_rules_naming_outputs_the_plant_lacks_are_refused(plant):
    rules = OutcomeRules(events=(EventRule("broken", "success"),), quality=None)
    with pytest.raises(InputError, match=r"^Parameter `rules`: event outputs \['broken'\] are not among the "
                                         r"plant's outputs \(Fy, Fz, .*detached"):
        CoSimulation(plant=plant, rules=rules)
    with pytest.raises(InputError, match=r"^Parameter `rules`: expected an OutcomeRules, got dict"):
        CoSimulation(plant=plant, rules={"detached": "success"})


# ------------------------------------------------------------------------- end to end, with the output
def test_a_leaf_fmu_with_a_bending_share_gets_labelled(tmp_path):
    # The leaf's sources, built here; while they lack the output, with a stand-in `fractureBendingShare` =
    # 0.8 * min(petioleDamage, 1), so 0.8 at the break. The default map picks the output up, the co-simulation
    # records it and the trial is labelled from its value where `detached` first turns true.
    import shutil

    from tea_cosim.cosim import CoSimulation, TrajectoryReference
    from tea_cosim.modelica.build import build_fmu, default_source_dir
    from tea_cosim.plant import OUTPUTS, Plant

    src = tmp_path / "TeaPlucking"
    shutil.copytree(default_source_dir(), src)
    leaf = src / "LeafOnBranch.mo"
    text = leaf.read_text()
    stand_in = "fractureBendingShare" not in text
    if stand_in:
        text = text.replace('  output Boolean detached ', '  output TeaPlucking.SI.DimensionlessRatio '
                            'fractureBendingShare "Test stand-in: 0.8 times the petiole damage, capped at 1";\n'
                            '  output Boolean detached ', 1)
        text = text.replace('  detached = petiole.damage >= 1;',
                            '  detached = petiole.damage >= 1;\n  fractureBendingShare = 0.8*min(petiole.damage, 1);',
                            1)
        leaf.write_text(text)
    fmu = build_fmu(source_dir=src, out=tmp_path / "LeafOnBranch.fmu")
    t = np.linspace(0.0, 3.0, 301)
    s = t / 3.0
    shape = s**3 * (10 - 15 * s + 6 * s**2)
    brk = TrajectoryReference(t, np.column_stack([-0.0125 * 1.6 * shape, 0.02 * shape, 1.6 * shape]))
    with Plant(fmu) as plant:
        assert plant.signals.outputs[:len(OUTPUTS)] == OUTPUTS and "fractureBendingShare" in plant.signals.outputs
        rec = CoSimulation(plant=plant).run(brk, random_state=0)
        d = rec.data
        off = np.argmax(d["detached"])
        share = float(d["fractureBendingShare"][off])
        at = CoSimulation(plant=plant, rules=OutcomeRules(quality=QualityRule(threshold=share)))
        above = CoSimulation(plant=plant, rules=OutcomeRules(quality=QualityRule(threshold=np.nextafter(share, 2))))
        rec_at, rec_above = at.run(brk, random_state=0), above.run(brk, random_state=0)
    assert rec.outcome == Outcome.SUCCESS and d["detached"][-1]
    if stand_in:
        assert share == pytest.approx(0.8)
    assert np.all(d["fractureBendingShare"][off:] == share)  # frozen once the leaf is off
    expected = "Oritsumi" if share >= ORITSUMI_BENDING_SHARE else "Kakitsumi"
    assert rec.quality == expected and ex.trial_summary(rec, _motion())["quality"] == expected
    assert (rec_at.quality, rec_above.quality) == ("Oritsumi", "Kakitsumi")
