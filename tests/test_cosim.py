"""The co-simulation master, by feature: tracking, closed loop, step size, seeds, stop conditions, records, errors."""

import math

import numpy as np
import pytest

from tea_cosim.cosim import (
    POSE_NAMES,
    CoSimulation,
    CoSimulationError,
    Reference,
    StopCondition,
    TrajectoryReference,
    step_size_study,
)
from tea_cosim.errors import FMUError, InputError
from tea_cosim.plant import Plant, SignalMap
from tea_cosim.robot import HandCompliance, Jaco2
from tea_cosim.robot.kinematics import forward_kinematics
from tea_cosim.stiffness import series_stiffness

K_HAND = HandCompliance().stiffness_z


@pytest.fixture(scope="module")
def cosim(plant):
    return CoSimulation(plant=plant)


def smooth(y, z, theta, duration):
    """Minimum-jerk motion from the grasp pose to (y, z, theta) over ``duration``, sampled at 100 Hz."""
    t = np.linspace(0.0, duration, int(round(duration / 0.01)) + 1)
    s = t / duration
    shape = s**3 * (10 - 15 * s + 6 * s**2)
    return TrajectoryReference(t, np.column_stack([y * shape, z * shape, theta * shape]))


# The default leaf (k = 300 N/m, grip 5 N, petiole 6 N, tear 0.12 N): one motion for each way a trial ends,
# checked with tea_cosim's default plant.
BREAK = smooth(-0.0125 * 1.6, 0.02, 1.6, 3.0)   # Oritsumi-like: rotate while lifting -> the petiole breaks
TEAR = smooth(-0.01, 0.005, 0.0, 3.0)          # sideways without rotation -> the blade tears at the fingers
SLIP = smooth(0.0, 0.04, 0.0, 3.0)             # straight pull on a stiff branch -> slides out of the grip
HOLD = smooth(0.0, 0.02, 0.0, 3.0)             # straight, short pull on a soft branch -> nothing happens
CASES = {
    "detached": (BREAK, {}, "success"),
    "torn": (TEAR, {}, "partial"),
    "pulledOut": (SLIP, {"branchStiffness": 1000.0}, "failure"),
    "end of motion": (HOLD, {"branchStiffness": 100.0}, "failure"),
}


def joint_pose_z(record, arm):
    """z of the joint pose (no deflection) from the recorded joint angles, relative to the grasp pose (m)."""
    q = np.column_stack([record.data[f"q{i}"] for i in range(1, 7)])
    return np.array([forward_kinematics(qi)[2, 3] for qi in q]) - arm.grasp_pose.position[2]


# ------------------------------------------------------------------------------------------------ tracking
def test_smooth_pull_and_rotate_is_tracked_through_the_loop(cosim):
    rec = cosim.run(smooth(-0.0125 * 0.8, 0.005, 0.8, 2.0), leaf={"branchStiffness": 300.0}, random_state=1)
    d = rec.data
    assert rec.stop_reason == "end of motion"
    err = {n: np.abs(d[f"pose_{n}"] - d[f"ref_{n}"]).max() for n in POSE_NAMES}
    # measured 0.05 mm, 0.28 mm (of which the hand's 0.28 mm deflection under 1.4 N) and 3.7 mrad
    assert err["y"] < 1e-4
    assert err["z"] < 4e-4
    assert err["theta_x"] < 6e-3
    # at the end of the hold the pose has settled on the reference, less the deflection under the pull
    assert abs(d["pose_z"][-1] - d["ref_z"][-1] - d["Fz"][-1] / K_HAND) < 2e-5
    assert abs(d["pose_theta_x"][-1] - 0.8) < 2e-3


def test_online_reference_gets_the_arm_state_at_its_time(cosim):
    class Logger(Reference):
        duration = 0.5

        def __init__(self):
            self.seen = []

        def at(self, t, state):
            self.seen.append((t, state.time, state.displacement[1]))
            return np.array([0.0, 0.01 * t, 0.0]), np.array([0.0, 0.01, 0.0])

    ref = Logger()
    rec = cosim.run(ref, random_state=0, stop=StopCondition(hold=0.0))
    seen = np.array(ref.seen)
    assert len(seen) == len(rec) - 1 == 50
    np.testing.assert_allclose(seen[:, 0], seen[:, 1], atol=1e-12)   # the state is the one at t
    np.testing.assert_array_equal(seen[:, 2], rec.data["pose_z"][:-1])
    np.testing.assert_allclose(rec.data["ref_z"][:-1], 0.01 * rec.data["time"][:-1], atol=1e-15)


# ------------------------------------------------------------------------------------------- closed loop
def test_plant_wrench_deflects_the_hand(cosim):
    rec = cosim.run(smooth(0.0, 0.004, 0.0, 1.0), leaf={"branchStiffness": 1000.0}, random_state=1)
    d = rec.data
    deflection = d["pose_z"] - joint_pose_z(rec, cosim.arm)
    # the hand sent to the plant at t_{k+1} yields under the wrench the plant returned at t_k
    np.testing.assert_allclose(deflection[1:], d["Fz"][:-1] / K_HAND, atol=1e-12)
    assert deflection.min() < -5e-4  # 0.65 mm under 3.2 N: far above the check's tolerance


def test_compliant_hand_lowers_the_pull_as_springs_in_series(cosim, plant):
    leaf = {"branchStiffness": 1000.0}
    ref = smooth(0.0, 0.004, 0.0, 1.0)
    leaf_k = series_stiffness(1000.0, plant.parameter_defaults["petioleAxialStiffness"])
    soft = cosim.run(ref, leaf=leaf, random_state=1)
    rigid = CoSimulation(plant=plant, arm=Jaco2(compliance=HandCompliance(stiffness_z=1e9))).run(
        ref, leaf=leaf, random_state=1)
    # the joints reach 4 mm in both runs; only the compliant hand gives way to the leaf
    assert -soft.data["Fz"][-1] == pytest.approx(0.004 * series_stiffness(leaf_k, K_HAND), rel=1e-3)
    assert -rigid.data["Fz"][-1] == pytest.approx(0.004 * leaf_k, rel=1e-3)
    assert -rigid.data["Fz"][-1] > 1.15 * -soft.data["Fz"][-1]


# ---------------------------------------------------------------------------------- outcomes and step size
@pytest.mark.parametrize("reason", list(CASES))
def test_each_outcome_is_reached_and_step_size_converges(reason, plant, cosim):
    ref, leaf, outcome = CASES[reason]
    rec = cosim.run(ref, leaf=leaf, random_state=0)
    assert rec.stop_reason == reason
    assert rec.outcome.label == outcome
    rows = step_size_study(ref, leaf=leaf, steps=(0.001, 0.002, 0.005, 0.01, 0.02), random_state=0,
                           plant=plant, arm=cosim.arm)
    base = rows[0]
    for row in rows:
        assert row["outcome"] == outcome and row["stop_reason"] == reason, row
        assert row["peak_pull"] == pytest.approx(base["peak_pull"], rel=0.01), row
        if base["event_time"] is None:
            assert row["event_time"] is None
        else:  # within one robot period of the 1 ms result (20 ms for the 20 ms step)
            assert abs(row["event_time"] - base["event_time"]) <= max(0.01, row["step"]) + 1e-9, row


# ---------------------------------------------------------------------------------------------- seeds
def test_seed_reproduces_the_record_and_only_the_measured_wrench_depends_on_it(cosim):
    ref, leaf, _ = CASES["detached"]
    a = cosim.run(ref, leaf=leaf, random_state=3)
    b = cosim.run(ref, leaf=leaf, random_state=3)
    c = cosim.run(ref, leaf=leaf, random_state=np.random.default_rng(4))
    assert a.data.keys() == b.data.keys() == c.data.keys()
    for name in a.data:
        np.testing.assert_array_equal(a.data[name], b.data[name], err_msg=name)
        if name.startswith("measured_"):
            assert not np.array_equal(a.data[name], c.data[name]), name
        else:  # the controller does not use the force estimate: the physics is the same
            np.testing.assert_array_equal(a.data[name], c.data[name], err_msg=name)


# ----------------------------------------------------------------------------------------- stop conditions
def test_flag_stops_the_run_after_event(cosim):
    ref, leaf, _ = CASES["detached"]
    for after in (0.0, 0.1, 0.35):
        rec = cosim.run(ref, leaf=leaf, random_state=0, stop=StopCondition(after_event=after))
        t, flag = rec.data["time"], rec.data["detached"]
        t_event = t[np.argmax(flag)]
        assert rec.stop_reason == "detached"
        assert t[-1] == pytest.approx(t_event + after, abs=1e-9)
        assert not flag[:np.argmax(flag)].any() and flag[np.argmax(flag):].all()


def test_without_stop_flags_the_motion_and_hold_run_out(cosim):
    ref, leaf, _ = CASES["detached"]
    rec = cosim.run(ref, leaf=leaf, random_state=0, stop=StopCondition(on_flags=(), hold=0.5))
    assert rec.stop_reason == "end of motion"
    assert rec.data["detached"][-1]                       # broke during the motion, but did not stop it
    assert len(rec) == int(round((ref.duration + 0.5) / 0.01)) + 1
    assert rec.data["time"][-1] == pytest.approx(3.5)


def test_end_of_motion_holds_the_last_reference(cosim):
    ref, leaf, _ = CASES["end of motion"]
    hold = 0.73  # not a whole number of periods: rounded up
    rec = cosim.run(ref, leaf=leaf, random_state=0, stop=StopCondition(hold=hold))
    n = math.ceil((ref.duration + hold) / 0.01)
    assert len(rec) == n + 1
    assert rec.data["time"][-1] == pytest.approx(n * 0.01)
    after = rec.data["time"] >= ref.duration
    np.testing.assert_array_equal(rec.data["ref_z"][after], 0.02)
    assert not any(rec.data[f].any() for f in rec.flags)


def test_stop_condition_checks_its_times():
    with pytest.raises(InputError, match="^Parameter `after_event`"):
        StopCondition(after_event=-0.1)
    with pytest.raises(InputError, match="^Parameter `hold`"):
        StopCondition(hold=float("nan"))


# ---------------------------------------------------------------------------------------------- records
def test_record_has_units_for_every_column_and_a_frame(cosim):
    rec = cosim.run(CASES["torn"][0], random_state=0)
    assert set(rec.units) == set(rec.data)
    assert all(isinstance(u, str) and u for u in rec.units.values())
    assert rec.units["time"] == "s" and rec.units["pose_z"] == "m" and rec.units["pose_theta_x"] == "rad"
    assert rec.units["Fz"] == rec.units["measured_Fz"] == "N" and rec.units["Mx"] == "N.m"
    assert all(rec.data[f].dtype == bool for f in rec.flags)
    assert len({v.shape for v in rec.data.values()}) == 1
    frame = rec.to_frame()
    assert list(frame.columns) == list(rec.data) and len(frame) == len(rec)
    assert frame.attrs["units"] == rec.units
    np.testing.assert_array_equal(frame["Fz"].to_numpy(), rec.data["Fz"])
    assert rec.parameters == {}


# ------------------------------------------------------------------------------------------------ bad input
def test_trajectory_reference_rejects_bad_samples():
    with pytest.raises(InputError, match="^Parameter `positions`.*finite"):
        TrajectoryReference([0.0, 1.0], [[0, 0, 0], [0, np.nan, 0]])
    with pytest.raises(InputError, match=r"^Parameter `positions`: expected shape \(2, 3\)"):
        TrajectoryReference([0.0, 1.0], [[0, 0], [0, 0]])
    with pytest.raises(InputError, match="^Parameter `time`"):
        TrajectoryReference([0.0, 1.0, 1.0], np.zeros((3, 3)))
    with pytest.raises(InputError, match="^Parameter `time`"):
        TrajectoryReference([0.5, 1.0], np.zeros((2, 3)))
    with pytest.raises(InputError, match="^Parameter `time`"):
        TrajectoryReference([[0.0, 1.0]], np.zeros((2, 3)))


def test_run_rejects_a_non_reference(cosim):
    with pytest.raises(InputError, match="^Parameter `reference`: expected a Reference, got ndarray"):
        cosim.run(np.zeros((10, 3)))


def test_run_rejects_an_unknown_leaf_parameter_or_seed(cosim):
    with pytest.raises(InputError, match="^Parameter `branchStifness`: not a parameter"):
        cosim.run(HOLD, leaf={"branchStifness": 100.0})
    with pytest.raises(InputError, match="^Parameter `branchStiffness`: must be finite"):
        cosim.run(HOLD, leaf={"branchStiffness": -1.0})
    with pytest.raises(InputError, match="^Parameter `random_state`"):
        cosim.run(HOLD, random_state="seed")


@pytest.mark.parametrize("step", [0.003, 0.015, 0.0, -0.01, float("nan")])
def test_step_must_divide_or_multiply_the_control_period(plant, step):
    with pytest.raises(InputError, match="^Parameter `step`"):
        CoSimulation(plant=plant, step=step)


# ------------------------------------------------------------------------------------------ mid-run failures
class NaNAfter(Reference):
    """A smooth lift whose reference turns NaN from ``t_bad`` on."""

    duration = 2.0

    def __init__(self, t_bad):
        self.t_bad = t_bad

    def at(self, t, state):
        z = np.nan if t >= self.t_bad - 1e-12 else 0.002 * t
        return np.array([0.0, z, 0.0]), np.array([0.0, 0.002, 0.0])


def test_nan_reference_mid_run_is_caught_by_the_arm_and_named(cosim):
    with pytest.raises(CoSimulationError,
                       match=r"t = 1 s in the arm \(Jaco2.step\): Parameter `reference`: values must be finite") as info:
        cosim.run(NaNAfter(1.0), random_state=0)
    rec = info.value.record
    assert rec.stop_reason == "error" and len(rec) == 101 and rec.data["time"][-1] == pytest.approx(1.0)
    # the plant is usable again afterwards
    assert cosim.run(HOLD, leaf={"branchStiffness": 100.0}, random_state=0).stop_reason == "end of motion"


def test_reference_of_the_wrong_shape_mid_run_is_named(cosim):
    class Short(Reference):
        duration = 1.0

        def at(self, t, state):
            return (np.zeros(3), np.zeros(3)) if t < 0.5 else (np.zeros(2), np.zeros(3))

    with pytest.raises(CoSimulationError, match=r"t = 0.5 s in the arm .*`reference`: expected shape \(3,\), got \(2,\)"):
        cosim.run(Short(), random_state=0)


def test_reference_raising_a_package_error_is_named(cosim):
    class Refuses(Reference):
        duration = 1.0

        def at(self, t, state):
            if t > 0.25:
                raise InputError("Parameter `t`: out of the planned range")
            return np.zeros(3), np.zeros(3)

    with pytest.raises(CoSimulationError, match=r"t = 0.26 s in Reference.at: Parameter `t`: out of"):
        cosim.run(Refuses(), random_state=0)


class FaultyPlant(Plant):
    """Fault injection: the real FMU is handed a NaN pose from ``t_bad`` on (the arm never sends one)."""

    t_bad = 1.0

    def step(self, dt, y, z, theta_x, vy=0.0, vz=0.0, wx=0.0):
        if self.time >= self.t_bad - 1e-9:
            y = float("nan")
        super().step(dt, y, z, theta_x, vy, vz, wx)


def test_fmu_refusing_an_input_mid_run_names_the_call_and_time():
    with FaultyPlant() as plant:
        cosim = CoSimulation(plant=plant)
        with pytest.raises(CoSimulationError, match=r"at t = 1 s in the plant FMU: fmi2SetReal failed .*input y = nan") as info:
            cosim.run(HOLD, random_state=0)
    assert info.value.record.stop_reason == "error"
    assert info.value.__cause__.call == "fmi2SetReal"


def test_fmu_refusing_a_step_names_fmi2DoStep(cosim):
    # a master whose clock slips: the FMU refuses a step that does not start at its own time
    class SkewedPlant(Plant):
        def step(self, dt, *args, **kwargs):
            if abs(self.time - 1.0) < 1e-9:
                self.time += 1e-3
            return super().step(dt, *args, **kwargs)

    with SkewedPlant() as skewed:
        with pytest.raises(CoSimulationError,
                           match=r"at t = 1 s in the plant FMU: fmi2DoStep failed with status 3 .*currentCommunicationPoint") as info:
            CoSimulation(plant=skewed, arm=cosim.arm).run(HOLD, random_state=0)
    assert info.value.__cause__.call == "fmi2DoStep"
    assert len(info.value.record) >= 1


# ------------------------------------------------------------------------------------------- signal names
def test_signal_map_with_unknown_fmu_names_is_refused():
    with pytest.raises(FMUError, match="has no input named 'height'"):
        Plant(signals=SignalMap(pose=("y", "height", "thetaX")))
    with pytest.raises(FMUError, match="has no output named 'Fz_hand'"):
        Plant(signals=SignalMap(outputs=("Fy", "Fz_hand", "Mx"), wrench=("Fy", "Fz_hand", "Mx")))
    with pytest.raises(InputError, match="^Parameter `signals`: wrench outputs"):
        SignalMap(wrench=("Fy", "Fz", "torque"))
