"""The stiffness measurement of section III-A through the co-simulation: accuracy, force limit, failures, input."""

import numpy as np
import pytest

from tea_cosim.cosim import CoSimulation, CoSimulationError
from tea_cosim.errors import InputError
from tea_cosim.plant import Plant
from tea_cosim.robot import ForceSensing, Jaco2
from tea_cosim.stiffness import (
    MIN_LIFT_M,
    ForceLimitedLift,
    StiffnessMeasurementError,
    StiffnessProcedure,
    averaging_error_study,
    leaf_stiffness,
    log_uniform_stiffnesses,
    measure_branches,
    measure_stiffness,
    population_study,
    series_stiffness,
    stiffness_from_samples,
)


@pytest.fixture(scope="module")
def cosim(plant):
    return CoSimulation(plant=plant)


@pytest.fixture(scope="module")
def ideal(plant):
    """The same arm with a perfect force sensor (no bias, no noise)."""
    return CoSimulation(plant=plant, arm=Jaco2(sensing=ForceSensing(noise_std=0.0, bias_std=0.0, model_mass_ratio=1.0)))


# ---------------------------------------------------------------------------------------------- accuracy
def test_recovers_true_stiffness_over_the_range_at_default_noise(cosim):
    ks = np.geomspace(30.0, 1000.0, 15)
    res = measure_branches(cosim, ks, random_state=2020)
    err = res["relative_error"]
    median_abs, bias = np.median(np.abs(err)), np.median(err)
    print(f"median |error| {median_abs:.2%}, median error (bias) {bias:+.2%}, mean {np.mean(err):+.2%}, "
          f"worst {err[np.argmax(np.abs(err))]:+.2%} at k = {ks[np.argmax(np.abs(err))]:.0f} N/m")
    assert not res["failed"].any()
    assert median_abs < 0.05
    assert abs(bias) < 0.03
    # the error shrinks with k (a force change larger than the noise), so the stiff half is better
    assert np.median(np.abs(err[ks > 200])) < np.median(np.abs(err[ks < 100]))
    # the standard errors describe the scatter: z-scores of the order of 1
    z = (res["stiffness"] - res["true_stiffness"]) / res["standard_error"]
    assert 0.4 < np.sqrt(np.mean(z**2)) < 2.0
    assert np.mean(np.abs(z) < 3.0) >= 0.9


@pytest.mark.parametrize("k", [30.0, 1000.0])
def test_ideal_sensor_measures_branch_and_petiole_in_series_exactly(ideal, k):
    m = measure_stiffness(ideal, {"branchStiffness": k}, random_state=0)
    assert m.true_stiffness == pytest.approx(series_stiffness(k, 3e4))
    assert abs(m.relative_error) < 1e-4
    assert m.standard_error < 1e-3 * k


def test_compliance_correction_against_the_true_displacement(cosim, ideal):
    k_hand = ideal.arm.compliance.stiffness_z
    # with a perfect sensor, ignoring the hand's compliance measures leaf and hand in series
    naive = measure_stiffness(ideal, {"branchStiffness": 1000.0}, random_state=0, hand_stiffness=np.inf)
    assert naive.stiffness == pytest.approx(series_stiffness(naive.true_stiffness, k_hand), rel=1e-3)
    assert naive.relative_error < -0.15
    # with noise, the corrected joint-encoder lift agrees with the true grasp-point lift to 0.5 %
    for k in (50.0, 1000.0):
        m = measure_stiffness(cosim, {"branchStiffness": k}, random_state=5)
        assert m.lift == pytest.approx(m.true_lift, rel=5e-3)
        assert m.stiffness == pytest.approx(m.stiffness_from_true_lift, rel=5e-3)
    # a miscalibrated compliance (twice too stiff) leaves half the deflection uncorrected
    wrong = measure_stiffness(ideal, {"branchStiffness": 1000.0}, random_state=0, hand_stiffness=2 * k_hand)
    assert wrong.stiffness == pytest.approx(series_stiffness(wrong.true_stiffness, 2 * k_hand), rel=1e-3)


def test_samples_are_taken_at_10_hz_in_both_windows(cosim):
    m = measure_stiffness(cosim, {"branchStiffness": 100.0}, random_state=1)
    np.testing.assert_allclose(m.sample_times_before, np.arange(1, 11) * 0.1, atol=1e-9)
    np.testing.assert_allclose(m.sample_times_after, 2.0 + np.arange(1, 11) * 0.1, atol=1e-9)
    assert m.samples_before.shape == m.samples_after.shape == (10,)
    assert m.force_before == pytest.approx(m.samples_before.mean())
    assert m.force_change == pytest.approx(m.force_before - m.force_after)
    rows = np.searchsorted(m.record.data["time"], m.sample_times_after - 1e-9)
    np.testing.assert_array_equal(m.samples_after, m.record.data["measured_Fz"][rows])
    assert m.record.data["time"][-1] >= 3.0 and m.record.stop_reason == "end of motion"


# ------------------------------------------------------------------------------------------- force limit
def test_force_limit_engages_on_a_stiff_branch_without_slip_or_break(cosim, plant):
    m = measure_stiffness(cosim, {"branchStiffness": 1000.0}, random_state=3)
    d = m.record.data
    grip = plant.parameter_defaults["gripFriction"] * plant.parameter_defaults["gripNormalForce"]
    assert m.force_limited and 1.0 < m.limit_time < 1.5
    assert 0.002 < m.lift < 0.005                     # stopped at a few mm instead of 1 cm
    assert np.max(-d["Fz"]) < grip                    # the grip held (measured peak 4.7 N < 5 N)
    assert np.max(-d["Fz"]) < plant.parameter_defaults["petioleTensileStrength"]
    assert np.max(d["slip"]) == 0.0 and np.max(d["petioleDamage"]) == 0.0
    assert not any(d[f].any() for f in m.record.flags)
    # the reference rose no further once the limit tripped
    after = d["time"] > m.limit_time + 1e-9
    assert np.ptp(d["ref_z"][after]) == 0.0 and d["ref_z"][-1] < 0.5 * m.procedure.lift
    assert abs(m.relative_error) < 0.03


def test_soft_branch_is_lifted_the_full_centimetre(cosim):
    m = measure_stiffness(cosim, {"branchStiffness": 50.0}, random_state=3)
    assert not m.force_limited and m.limit_time is None
    assert m.lift == pytest.approx(0.01, rel=0.02)   # less the deflection under 0.5 N


def test_reference_holds_before_and_after_the_lift():
    ref = ForceLimitedLift(StiffnessProcedure())

    class State:
        measured_wrench = np.array([0.0, -0.3, 0.0])
        joint_pose = np.zeros(6)

    z = [ref.at(t, State)[0][1] for t in np.arange(0, 301) * 0.01]
    assert max(z[:101]) == 0.0 and z[125] == pytest.approx(0.005) and min(z[150:]) == 0.01
    assert ref.taken == 20 and ref.force_before == pytest.approx(-0.3) and ref.limit_time is None


def test_reference_trips_on_the_measured_force_and_holds_the_joint_height():
    ref = ForceLimitedLift(StiffnessProcedure(max_force=2.5))

    class State:
        measured_wrench = np.array([0.0, -0.3, 0.0])
        joint_pose = np.zeros(6)

    for t in np.arange(0, 120) * 0.01:
        ref.at(t, State)
    State.measured_wrench = np.array([0.0, -2.7, 0.0])   # 2.4 N more: below the limit
    State.joint_pose = np.array([0.0, 0.0, 0.003, 0.0, 0.0, 0.0])
    z, v = ref.at(1.2, State)
    assert ref.limit_time is None and v[1] > 0
    State.measured_wrench = np.array([0.0, -2.9, 0.0])   # 2.6 N more: trips
    z, v = ref.at(1.21, State)
    assert ref.limit_time == pytest.approx(1.21) and z[1] == 0.003 and v[1] == 0.0
    State.measured_wrench = np.array([0.0, -0.3, 0.0])   # and stays held even if the force falls back
    assert [ref.at(t, State)[0][1] for t in (1.3, 2.0, 3.0)] == [0.003] * 3


# ---------------------------------------------------------------------------------------------- failures
def test_beyond_the_force_limits_range_the_leaf_slips_and_the_measurement_says_so(cosim):
    with pytest.raises(StiffnessMeasurementError, match="slipped .* mm in the fingers") as info:
        measure_stiffness(cosim, {"branchStiffness": 3000.0}, random_state=1)
    assert info.value.reason == "slip" and info.value.record.data["slip"].max() > 1e-4


def test_a_weak_petiole_breaking_during_the_measurement_is_an_error(cosim):
    with pytest.raises(StiffnessMeasurementError, match=r"came off .*\(detached at t = 1\.\d+ s\)") as info:
        measure_stiffness(cosim, {"branchStiffness": 1000.0, "petioleTensileStrength": 1.0}, random_state=1)
    assert info.value.reason == "detached"


def test_weak_grip_slipping_is_an_error(cosim):
    with pytest.raises(StiffnessMeasurementError, match="slipped") as info:
        measure_stiffness(cosim, {"branchStiffness": 1000.0, "gripNormalForce": 2.0}, random_state=1)
    assert info.value.reason == "slip"


def test_a_lift_stopped_at_once_is_too_small_to_divide_by(cosim):
    # a limit inside the force noise trips at the first period of the lift
    with pytest.raises(StiffnessMeasurementError, match="too small to divide by") as info:
        measure_stiffness(cosim, {"branchStiffness": 300.0}, StiffnessProcedure(max_force=0.01), random_state=1)
    assert info.value.reason == "lift too small"


def test_a_branch_too_soft_for_the_noise_gives_no_force_change(cosim):
    with pytest.raises(StiffnessMeasurementError, match="force change -0.118 N .* is not positive") as info:
        measure_stiffness(cosim, {"branchStiffness": 0.001}, random_state=0)
    assert info.value.reason == "no force change"


def test_measure_branches_can_record_failures_as_nan(cosim):
    res = measure_branches(cosim, [100.0, 3000.0], random_state=1, on_failure="nan")
    assert res["failed"].tolist() == [False, True]
    assert np.isfinite(res["stiffness"][0]) and np.isnan(res["stiffness"][1])
    with pytest.raises(StiffnessMeasurementError):
        measure_branches(cosim, [100.0, 3000.0], random_state=1)


# ------------------------------------------------------------------------------------------------ seeds
def test_same_seed_same_result_other_seed_other_noise(cosim):
    leaf = {"branchStiffness": 200.0}
    a = measure_stiffness(cosim, leaf, random_state=11)
    b = measure_stiffness(cosim, leaf, random_state=np.random.default_rng(11))
    c = measure_stiffness(cosim, leaf, random_state=12)
    assert a.stiffness == b.stiffness and a.standard_error == b.standard_error
    np.testing.assert_array_equal(a.samples_after, b.samples_after)
    assert a.stiffness != c.stiffness
    assert not np.array_equal(a.samples_before, c.samples_before)
    p1, p2, p3 = (population_study(cosim, 3, s) for s in (7, 7, 8))
    np.testing.assert_array_equal(p1["stiffness"], p2["stiffness"])
    assert not np.array_equal(p1["branch_stiffness"], p3["branch_stiffness"])


# ------------------------------------------------------------------------------------------ study helpers
def test_population_study_summaries(cosim):
    p = population_study(cosim, 6, np.random.default_rng(3))
    assert np.all((p["branch_stiffness"] >= 30.0) & (p["branch_stiffness"] <= 1000.0))
    assert p["bias"] == pytest.approx(np.mean(p["relative_error"]))
    assert p["median_abs_error"] == pytest.approx(np.median(np.abs(p["relative_error"])))
    assert 0.0 <= p["coverage"] <= 1.0
    np.testing.assert_allclose(p["true_stiffness"], series_stiffness(p["branch_stiffness"], 3e4))


def test_log_uniform_stiffnesses_fills_the_log_range():
    k = log_uniform_stiffnesses(4000, np.random.default_rng(0), 30.0, 1000.0)
    u = np.log(k / 30.0) / np.log(1000.0 / 30.0)
    assert u.min() >= 0.0 and u.max() <= 1.0
    assert np.histogram(u, bins=4, range=(0, 1))[0].min() > 900   # ~1000 in each quarter of the log range
    with pytest.raises(InputError, match="^Parameter `high`"):
        log_uniform_stiffnesses(3, 0, 100.0, 30.0)
    with pytest.raises(InputError, match="^Parameter `n`"):
        log_uniform_stiffnesses(0, 0)
    with pytest.raises(InputError, match="^Parameter `random_state`"):
        log_uniform_stiffnesses(3, None)


def test_averaging_error_study_error_falls_with_time_and_rises_with_noise(cosim):
    s = averaging_error_study(cosim, np.geomspace(40, 400, 6), [0.2, 1.0], [0.0, 1.0, 2.0], random_state=4,
                              repeats=2)
    assert s["relative_error"].shape == (2, 3, 6, 2) and s["rms_error"].shape == (2, 3)
    assert not s["failed"][1].any()          # a 1 s window always measures; 0.2 s may not (2 samples per window)
    np.testing.assert_allclose(s["failure_rate"], s["failed"].reshape(2, 3, -1).mean(axis=2))
    np.testing.assert_allclose(s["rms_error_by_branch"][1, 1], np.sqrt(np.mean(s["relative_error"][1, 1] ** 2, axis=1)))
    np.testing.assert_allclose(s["procedure_time"], [1.4, 3.0])
    rms = s["rms_error"]
    print("rms relative error [T=0.2, T=1] x [noise 0, 1, 2]:", np.round(rms, 4).tolist())
    assert rms[0, 1] > 1.5 * rms[1, 1]              # 5 times fewer samples: about sqrt(5) more error
    assert rms[1, 0] < rms[1, 1] < rms[1, 2]
    assert rms[1, 0] < 0.6 * rms[1, 1]              # without noise only the bias's pose dependence is left
    assert s["force_noise"][0] < 1e-3 and 0.08 < s["force_noise"][1] < 0.15
    assert s["force_noise"][2] == pytest.approx(2 * s["force_noise"][1], rel=0.15)


# ------------------------------------------------------------------------------------ propagation of errors
def test_standard_error_matches_monte_carlo():
    rng = np.random.default_rng(0)
    n, k_true, dz, sigma, k_hand = 10, 300.0, 0.008, 0.1, 5000.0
    f_before, f_after = -0.3, -0.3 - k_true * dz
    z_joint_after = dz - (f_after - f_before) / k_hand   # the joints rise more than the fingertips
    ks, ses = [], []
    for _ in range(4000):
        fb = f_before + sigma * rng.standard_normal(n)
        fa = f_after + sigma * rng.standard_normal(n)
        # the height estimate shares the force noise through the compliance correction
        r = stiffness_from_samples(fb, fa, 0.0 + fb / k_hand, z_joint_after + fa / k_hand)
        ks.append(r["stiffness"])
        ses.append(r["standard_error"])
    ks = np.array(ks)
    assert np.mean(ks) == pytest.approx(k_true, rel=0.01)
    assert np.median(ses) == pytest.approx(np.std(ks), rel=0.05)


def test_stiffness_from_samples_simple_cases():
    r = stiffness_from_samples([0.1, -0.1], [-1.1, -0.9], [0.0, 0.0], [0.005, 0.005])
    assert r["stiffness"] == pytest.approx(200.0) and r["force_change"] == pytest.approx(1.0)
    assert r["force_change_se"] == pytest.approx(np.sqrt(0.02 / 2 + 0.02 / 2))
    assert r["standard_error"] == pytest.approx(r["force_change_se"] / 0.005)
    with pytest.raises(InputError, match="^Parameter `height_after`"):
        stiffness_from_samples([0, 0], [0, 0], [0, 0], [0, 0, 0])
    with pytest.raises(InputError, match="^Parameter `force_before`"):
        stiffness_from_samples([0], [0], [0], [0])


def test_series_and_leaf_stiffness(plant):
    assert series_stiffness(1000.0, 30000.0) == pytest.approx(967.7419, rel=1e-6)
    assert leaf_stiffness(plant) == pytest.approx(series_stiffness(300.0, 30000.0))
    assert leaf_stiffness(plant, {"petioleAxialStiffness": 1e3}) == pytest.approx(series_stiffness(300.0, 1e3))
    with pytest.raises(InputError, match="^Parameter `stiffnesses`"):
        series_stiffness(100.0, -1.0)


# ------------------------------------------------------------------------------------------------ bad input
def test_negative_branch_stiffness_is_refused_at_the_plant_boundary(cosim):
    with pytest.raises(InputError, match=r"^Parameter `branchStiffness`: must be finite and within \[0.001"):
        measure_stiffness(cosim, {"branchStiffness": -1.0}, random_state=0)
    with pytest.raises(InputError, match="^Parameter `branchStiffness`"):
        measure_stiffness(cosim, {"branchStiffness": float("nan")}, random_state=0)


@pytest.mark.parametrize("name, value", [
    ("averaging_time", 0.0), ("averaging_time", -1.0), ("averaging_time", float("nan")),
    ("averaging_time", 0.15),  # one sample at 10 Hz
    ("lift_time", 0.0), ("lift_time", -0.5), ("settle_time", -0.1), ("settle_time", float("nan")),
    ("sample_rate", 0.0), ("sample_rate", float("inf")), ("lift", 0.0), ("lift", MIN_LIFT_M / 2),
    ("max_force", 0.0), ("max_force", float("nan")), ("lift", "1 cm"),
])
def test_procedure_rejects_bad_values(name, value):
    with pytest.raises(InputError, match=f"^Parameter `{name}`"):
        StiffnessProcedure(**{name: value})


def test_procedure_defaults_and_timing():
    p = StiffnessProcedure()
    assert (p.averaging_time, p.sample_rate, p.lift, p.lift_time, p.settle_time, p.max_force) == (
        1.0, 10.0, 0.01, 0.5, 0.5, 2.5)
    assert p.samples_per_window == 10 and p.duration == 3.0 and p.second_window_start == 2.0
    assert StiffnessProcedure(settle_time=0.0).duration == 2.5
    assert StiffnessProcedure(averaging_time=0.25).samples_per_window == 2
    with pytest.raises(Exception):
        p.lift = 0.02  # frozen


def test_measure_stiffness_rejects_bad_arguments(cosim, plant):
    with pytest.raises(InputError, match="^Parameter `cosim`"):
        measure_stiffness(plant)
    with pytest.raises(InputError, match="^Parameter `procedure`"):
        measure_stiffness(cosim, procedure={"lift": 0.01})
    with pytest.raises(InputError, match="^Parameter `leaf`"):
        measure_stiffness(cosim, leaf=[("branchStiffness", 100.0)])
    with pytest.raises(InputError, match="^Parameter `hand_stiffness`"):
        measure_stiffness(cosim, hand_stiffness=-5.0)
    with pytest.raises(InputError, match="^Parameter `random_state`"):
        measure_stiffness(cosim, random_state="x")
    coarse = CoSimulation(plant=plant, arm=cosim.arm, step=0.02)
    with pytest.raises(InputError, match="^Parameter `procedure`: sample_rate 100 Hz is faster"):
        measure_stiffness(coarse, procedure=StiffnessProcedure(sample_rate=100.0))
    with pytest.raises(InputError, match="^Parameter `noise_scales`"):
        averaging_error_study(cosim, [100.0], [1.0], [-1.0], random_state=0)
    with pytest.raises(InputError, match="^Parameter `averaging_time`"):
        averaging_error_study(cosim, [100.0], [0.0], [1.0], random_state=0)
    with pytest.raises(InputError, match="^Parameter `on_failure`"):
        measure_branches(cosim, [100.0], 0, on_failure="skip")


def test_coarse_communication_step_still_measures(plant, cosim):
    coarse = CoSimulation(plant=plant, arm=cosim.arm, step=0.02)
    m = measure_stiffness(coarse, {"branchStiffness": 300.0}, random_state=2)
    assert abs(m.relative_error) < 0.05


class NaNPosePlant(Plant):
    """Fault injection: the FMU is handed a NaN pose from 1.5 s on, in the middle of the lift."""

    def step(self, dt, y, z, theta_x, vy=0.0, vz=0.0, wx=0.0):
        super().step(dt, float("nan") if self.time >= 1.5 - 1e-9 else y, z, theta_x, vy, vz, wx)


def test_cosimulation_failure_propagates(cosim):
    with NaNPosePlant() as faulty:
        with pytest.raises(CoSimulationError, match=r"t = 1.5 s in the plant FMU: fmi2SetReal"):
            measure_stiffness(CoSimulation(plant=faulty, arm=cosim.arm), random_state=0)
