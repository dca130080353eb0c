"""The Jaco2 stepping API: tracking, saturation, limits, closed loop with a spring, backends, bad input, speed."""

import time

import numpy as np
import pytest

from tea_cosim.errors import InputError, TeaCosimError
from tea_cosim.robot import ArmState, ForceSensing, Jaco2
from tea_cosim.robot.codegen import CompiledFunction, find_c_compiler
from tea_cosim.robot.kinematics import JOINT_LOWER_RAD, JOINT_UPPER_RAD, TORQUE_LIMITS_NM, VELOCITY_LIMITS_RAD_S

DT = 0.01
QUIET = ForceSensing(noise_std=0.0, bias_std=0.0, cutoff_hz=None, model_mass_ratio=1.0)


def pull_and_rotate(duration=4.0, total=6.0, amplitude=(0.03, 0.05, 1.2)):
    """Minimum-jerk reference (y, z, theta_x) and its rate: 3 cm, 5 cm, 1.2 rad over 4 s, then hold."""
    t = np.arange(0.0, total, DT)
    s = np.clip(t / duration, 0.0, 1.0)
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5
    rate = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration * (t < duration)
    amp = np.asarray(amplitude)
    return shape[:, None] * amp, rate[:, None] * amp


@pytest.fixture(scope="module")
def tracked():
    ref, vel = pull_and_rotate()
    arm = Jaco2(sensing=QUIET, random_state=0)
    return ref, vel, arm.track(ref, vel)


class TestTracking:
    def test_follows_pull_and_rotate(self, tracked):
        ref, _, out = tracked
        # The state after step k is at t_{k+1}: compare with the reference there, after a 0.2 s transient.
        err = out["displacement"][20:-1] - ref[21:]
        rms = np.sqrt(np.mean(err**2, axis=0))
        assert rms[0] < 2e-4 and rms[1] < 2e-4  # m; the study needs < 2 mm
        assert rms[2] < 5e-3  # rad; the study needs < 0.02 rad
        assert np.abs(err[:, :2]).max() < 5e-4 and np.abs(err[:, 2]).max() < 0.01

    def test_holds_the_other_coordinates(self, tracked):
        _, _, out = tracked
        assert np.abs(out["hold_error"][:, 0]).max() < 1e-4  # x (m)
        assert np.abs(out["hold_error"][:, 1:]).max() < 2e-3  # rotations about Y and Z (rad)

    def test_velocity_is_the_rate_of_the_displacement(self, tracked):
        _, _, out = tracked
        fd = np.gradient(out["displacement"], DT, axis=0)
        np.testing.assert_allclose(out["velocity"][5:-5], fd[5:-5], atol=2e-3)

    def test_settles_on_the_final_reference(self, tracked):
        ref, _, out = tracked
        np.testing.assert_allclose(out["displacement"][-1], ref[-1], atol=1e-6)
        assert np.abs(out["qd"][-1]).max() < 1e-4

    def test_within_limits(self, tracked):
        _, _, out = tracked
        assert not out["velocity_saturated"].any() and not out["torque_saturated"].any()
        assert np.all(np.abs(out["qd"]) <= VELOCITY_LIMITS_RAD_S)


class TestSaturation:
    def test_step_reference_saturates_gracefully(self):
        arm = Jaco2(sensing=QUIET, random_state=0)
        out = arm.track(np.tile([0.03, 0.05, 1.2], (400, 1)))
        assert np.all(np.isfinite(out["q"])) and np.all(np.isfinite(out["displacement"]))
        assert out["velocity_saturated"][:20].all()  # the step asks for far more than the joints can give
        assert np.all(np.abs(out["qd"]) <= VELOCITY_LIMITS_RAD_S * (1 + 1e-12))
        assert np.all(np.abs(out["command"]) <= VELOCITY_LIMITS_RAD_S * (1 + 1e-12))
        np.testing.assert_allclose(out["displacement"][-1], [0.03, 0.05, 1.2], atol=1e-5)  # and gets there
        # Scaling the whole command keeps the hand on its way: the held coordinates stay small.
        assert np.abs(out["hold_error"][:, 0]).max() < 0.01

    def test_fast_reference_respects_speed_and_joint_limits(self):
        # 20 cm up and down at 2 Hz: beyond what the arm can follow.
        t = np.arange(0, 2.0, DT)
        ref = np.column_stack([0.05 * np.sin(4 * np.pi * t), 0.1 * np.sin(4 * np.pi * t), 1.0 * np.sin(4 * np.pi * t)])
        vel = np.gradient(ref, DT, axis=0)
        arm = Jaco2(sensing=QUIET, random_state=0)
        out = arm.track(ref, vel)
        assert out["velocity_saturated"].any()
        assert np.all(np.abs(out["qd"]) <= VELOCITY_LIMITS_RAD_S * (1 + 1e-12))
        assert np.all(out["q"] >= JOINT_LOWER_RAD) and np.all(out["q"] <= JOINT_UPPER_RAD)
        assert np.all(np.isfinite(out["displacement"]))

    def test_overload_saturates_torque(self):
        arm = Jaco2(sensing=QUIET, random_state=0)
        out = arm.track(np.zeros((50, 3)), wrench=[0.0, -400.0, 0.0])  # 40 kg hanging from the fingers
        assert out["torque_saturated"].any()
        assert np.all(np.abs(out["torque"]) <= TORQUE_LIMITS_NM * (1 + 1e-9))
        assert np.all(np.isfinite(out["q"]))
        assert out["displacement"][-1, 1] < -0.01  # the arm sags


class TestClosedLoop:
    def test_spring_plant_is_stable_and_compliance_closes_the_loop(self):
        # A stiff leaf-like spring on every axis, coupled explicitly as the co-simulation master will.
        k_leaf = np.array([800.0, 1500.0, 2.0])
        arm = Jaco2(sensing=QUIET, random_state=0)
        ref = np.array([0.01, 0.02, 0.2])
        disp = np.zeros(3)
        for _ in range(300):
            state = arm.step(ref, np.zeros(3), -k_leaf * disp, DT)
            disp = state.displacement
        # Joints track the reference; the hand gives way: disp = ref - k_leaf disp / k_hand.
        expected = ref / (1 + k_leaf / np.array([5000.0, 5000.0, 20.0]))
        np.testing.assert_allclose(disp, expected, rtol=1e-6)
        np.testing.assert_allclose(state.joint_pose[[1, 2, 3]], ref, atol=1e-7)
        np.testing.assert_allclose(state.measured_wrench, -k_leaf * expected, rtol=1e-6)


class TestApi:
    def test_state_fields(self):
        arm = Jaco2(random_state=0)
        s0 = arm.state
        assert isinstance(s0, ArmState) and s0.time == 0.0
        np.testing.assert_allclose(s0.displacement, 0.0, atol=1e-9)
        s = arm.step([0.0, 0.001, 0.0], [0.0, 0.0, 0.0], [0.0, -0.5, 0.0], 0.01)
        assert s.time == pytest.approx(0.01)
        for name, shape in [("q", (6,)), ("qd", (6,)), ("displacement", (3,)), ("velocity", (3,)),
                            ("measured_wrench", (3,)), ("joint_pose", (6,)), ("hold_error", (3,)),
                            ("command", (6,)), ("torque", (6,))]:
            assert getattr(s, name).shape == shape
        assert isinstance(s.velocity_saturated, bool)
        with pytest.raises(ValueError, match="read-only"):
            s.q[0] = 1.0
        assert set(s.as_dict()) >= {"time", "q", "displacement", "measured_wrench"}
        assert "ArmState(time=0.010" in repr(s)

    def test_states_are_snapshots(self):
        arm = Jaco2(sensing=QUIET, random_state=0)
        s1 = arm.step([0.0, 0.01, 0.0])
        q1 = s1.q.copy()
        arm.step([0.0, 0.01, 0.0])
        np.testing.assert_array_equal(s1.q, q1)

    def test_multi_period_step_equals_single_periods(self):
        a, b = Jaco2(random_state=9), Jaco2(random_state=9)
        ref, vel, w = [0.005, 0.01, 0.1], [0.01, 0.02, 0.2], [0.1, -0.3, 0.01]
        sa = a.step(ref, vel, w, dt=0.05)
        for _ in range(5):
            sb = b.step(ref, vel, w, dt=0.01)
        np.testing.assert_array_equal(sa.q, sb.q)
        np.testing.assert_array_equal(sa.measured_wrench, sb.measured_wrench)
        assert sa.time == pytest.approx(sb.time)

    def test_reset_restarts(self):
        arm = Jaco2(sensing=QUIET, random_state=0)
        arm.track(np.tile([0.01, 0.01, 0.1], (20, 1)))
        s = arm.reset(0)
        assert s.time == 0.0 and arm.time == 0.0
        np.testing.assert_allclose(s.q, arm.grasp_pose.q)

    @pytest.mark.skipif(find_c_compiler() is None, reason="no C compiler")
    def test_backends_agree(self):
        ref, vel = pull_and_rotate(duration=1.0, total=1.0)
        a = Jaco2(backend="compiled", random_state=3).track(ref, vel, wrench=[0.2, -1.0, 0.01])
        b = Jaco2(backend="casadi", random_state=3).track(ref, vel, wrench=[0.2, -1.0, 0.01])
        for key in ("q", "displacement", "velocity", "measured_wrench"):
            np.testing.assert_allclose(a[key], b[key], rtol=0, atol=1e-12)

    def test_pickled_arm_continues_identically(self):
        import pickle

        arm = Jaco2(random_state=21)
        ref, vel, w = np.array([0.002, 0.004, 0.05]), np.zeros(3), np.array([0.1, -0.5, 0.0])
        for _ in range(10):
            arm.step(ref, vel, w)
        twin = pickle.loads(pickle.dumps(arm))
        for _ in range(300):  # past a noise block, so the generator's state travelled too
            a, b = arm.step(ref, vel, w), twin.step(ref, vel, w)
        np.testing.assert_array_equal(a.q, b.q)
        np.testing.assert_array_equal(a.measured_wrench, b.measured_wrench)
        assert twin.backend == arm.backend

    def test_design_report_attached(self):
        arm = Jaco2()
        assert arm.design_report["phase_margin_deg"] > 45
        assert arm.gains.kp_translation == arm.design_report["kp"]


class TestBadInput:
    @pytest.fixture()
    def arm(self):
        return Jaco2(random_state=0)

    def test_nan_reference(self, arm):
        with pytest.raises(InputError, match="`reference`: values must be finite"):
            arm.step([0.0, np.nan, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])

    def test_infinite_wrench(self, arm):
        with pytest.raises(InputError, match="`wrench`: values must be finite"):
            arm.step(np.zeros(3), np.zeros(3), np.array([0.0, np.inf, 0.0]))

    @pytest.mark.parametrize("bad", [np.zeros(4), np.zeros((3, 1)), 0.0, [1.0, 2.0]])
    def test_wrong_shapes(self, arm, bad):
        with pytest.raises(InputError, match="`reference`: expected shape \\(3,\\)"):
            arm.step(bad)

    def test_not_numbers(self, arm):
        with pytest.raises(InputError, match="`reference_velocity`: expected 3 numbers"):
            arm.step(np.zeros(3), ["a", "b", "c"])

    @pytest.mark.parametrize("dt", [0.015, -0.01, 0.0, float("nan"), "x"])
    def test_bad_dt(self, arm, dt):
        with pytest.raises(InputError, match="`dt`"):
            arm.step(np.zeros(3), dt=dt)

    def test_step_before_reset(self):
        with pytest.raises(TeaCosimError, match="call reset\\(random_state\\) first"):
            Jaco2().step(np.zeros(3))

    def test_bad_constructor_arguments(self):
        with pytest.raises(InputError, match="`backend`"):
            Jaco2(backend="gpu")
        with pytest.raises(InputError, match="`grasp_pose`: expected a GraspPose"):
            Jaco2(grasp_pose=np.zeros(3))
        with pytest.raises(InputError, match="`dt_control`"):
            Jaco2(dt_control=-0.01)

    def test_bad_track_arguments(self, arm):
        with pytest.raises(InputError, match="`wrench`: expected shape \\(3,\\) or \\(5, 3\\)"):
            arm.track(np.zeros((5, 3)), wrench=np.zeros((4, 3)))


@pytest.mark.skipif(find_c_compiler() is None, reason="no C compiler")
class TestSpeed:
    def test_a_trial_costs_well_under_20_ms(self):
        ref, vel = pull_and_rotate()
        arm = Jaco2(random_state=0)
        arm.track(ref[:50], vel[:50])  # warm-up
        best = np.inf
        for _ in range(3):
            arm.reset(0)
            t0 = time.perf_counter()
            for k in range(600):
                arm.step(ref[k], vel[k], None, DT)
            best = min(best, time.perf_counter() - t0)
        assert best < 0.02  # typically 4-5 ms; generous for a loaded 2-core machine

    def test_compiled_function_cache(self, tmp_path, monkeypatch):
        import casadi as ca

        monkeypatch.setenv("TEA_COSIM_CACHE_DIR", str(tmp_path))
        x = ca.SX.sym("x", 3)
        f = ca.Function("tea_cosim_test_square", [x], [x * x, ca.sum1(x)])
        cf = CompiledFunction(f)
        assert list(tmp_path.glob("tea_cosim_test_square-*.so"))
        cf.inputs[0][:] = [1.0, 2.0, 3.0]
        cf.call()
        np.testing.assert_array_equal(cf.outputs[0], [1.0, 4.0, 9.0])
        assert cf.outputs[1][0] == 6.0
