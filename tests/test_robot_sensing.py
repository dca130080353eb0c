"""Force estimate from the joint torques, its noise model, and the hand's compliance."""

import numpy as np
import pytest

from tea_cosim.errors import InputError
from tea_cosim.robot import Jaco2
from tea_cosim.robot.compliance import HandCompliance
from tea_cosim.robot.grasp import DEFAULT_GRASP_Q
from tea_cosim.robot.sensing import ForceSensing, as_generator, estimate_wrench

WRENCH = np.array([0.8, -2.0, 0.03])


class TestEstimate:
    def test_exact_without_sensor_error(self):
        np.testing.assert_allclose(estimate_wrench(DEFAULT_GRASP_Q, WRENCH), WRENCH, atol=1e-12)

    def test_bias_maps_through_inverse_transpose_jacobian(self):
        from tea_cosim.robot.kinematics import geometric_jacobian

        bias = np.array([0.1, -0.1, 0.05, 0.0, 0.02, 0.0])
        expected = WRENCH + np.linalg.solve(geometric_jacobian(DEFAULT_GRASP_Q).T, bias)[[1, 2, 3]]
        np.testing.assert_allclose(estimate_wrench(DEFAULT_GRASP_Q, WRENCH, bias), expected, atol=1e-12)

    def test_noise_only_is_unbiased_on_average(self):
        sensing = ForceSensing(noise_std=0.05, bias_std=0.0, cutoff_hz=None, model_mass_ratio=1.0)
        arm = Jaco2(sensing=sensing, random_state=3)
        out = arm.track(np.zeros((3000, 3)), wrench=WRENCH)
        m = out["measured_wrench"][1:]
        sem = m.std(axis=0) / np.sqrt(len(m))
        assert np.all(np.abs(m.mean(axis=0) - WRENCH) < 4 * sem)
        assert np.all(m.std(axis=0) > 0.01)  # and it is noisy

    def test_filtered_estimate_is_unbiased_and_smoother(self):
        raw = Jaco2(sensing=ForceSensing(bias_std=0.0, cutoff_hz=None, model_mass_ratio=1.0), random_state=4)
        filt = Jaco2(sensing=ForceSensing(bias_std=0.0, cutoff_hz=5.0, model_mass_ratio=1.0), random_state=4)
        a = raw.track(np.zeros((2000, 3)), wrench=WRENCH)["measured_wrench"][100:]
        b = filt.track(np.zeros((2000, 3)), wrench=WRENCH)["measured_wrench"][100:]
        assert np.all(b.std(axis=0) < 0.7 * a.std(axis=0))
        # Filtered samples are correlated (about 4 times fewer independent ones): a wider band than 4 sigma.
        assert np.all(np.abs(b.mean(axis=0) - WRENCH) < 8 * a.std(axis=0) / np.sqrt(len(a)))

    def test_bias_is_constant_within_a_trial(self):
        arm = Jaco2(sensing=ForceSensing(noise_std=0.0, bias_std=0.1, cutoff_hz=None), random_state=5)
        m = arm.track(np.zeros((20, 3)), wrench=WRENCH)["measured_wrench"]
        assert np.ptp(m[2:], axis=0).max() < 1e-6  # constant once settled (the arm barely moves)
        assert np.abs(m[-1] - WRENCH).max() > 1e-3  # and not zero

    def test_filter_coefficient(self):
        assert ForceSensing(cutoff_hz=None).filter_coefficient(0.01) == 1.0
        assert ForceSensing(cutoff_hz=10.0).filter_coefficient(0.01) == pytest.approx(1 - np.exp(-0.2 * np.pi))


class TestRandomState:
    def test_same_seed_same_trial(self):
        a, b = Jaco2(random_state=11), Jaco2(random_state=11)
        ra = a.track(np.zeros((50, 3)), wrench=WRENCH)["measured_wrench"]
        rb = b.track(np.zeros((50, 3)), wrench=WRENCH)["measured_wrench"]
        np.testing.assert_array_equal(ra, rb)

    def test_reset_with_same_generator_state_repeats(self):
        arm = Jaco2()
        arm.reset(np.random.default_rng(12))
        first = arm.track(np.zeros((30, 3)))["measured_wrench"]
        arm.reset(np.random.default_rng(12))
        np.testing.assert_array_equal(arm.track(np.zeros((30, 3)))["measured_wrench"], first)

    def test_different_seeds_differ(self):
        a, b = Jaco2(random_state=1), Jaco2(random_state=2)
        assert not np.allclose(a.track(np.zeros((10, 3)))["measured_wrench"],
                               b.track(np.zeros((10, 3)))["measured_wrench"])

    def test_generator_is_used_as_given(self):
        rng = np.random.default_rng(0)
        assert as_generator(rng) is rng

    @pytest.mark.parametrize("bad", [None, "seed", 1.5, True])
    def test_bad_random_state(self, bad):
        with pytest.raises(InputError, match="`random_state`: expected a numpy Generator or an int seed"):
            as_generator(bad)

    def test_bad_noise_model(self):
        with pytest.raises(InputError, match="`noise_std`: must be >= 0"):
            ForceSensing(noise_std=-0.1)
        with pytest.raises(InputError, match="`cutoff_hz`"):
            ForceSensing(cutoff_hz=0.0)


class TestCompliance:
    def test_deflection_is_wrench_over_stiffness(self):
        c = HandCompliance(stiffness_y=4000.0, stiffness_z=5000.0, stiffness_theta_x=20.0)
        np.testing.assert_allclose(c.deflection(WRENCH), WRENCH / [4000.0, 5000.0, 20.0])

    def test_hand_yields_in_the_direction_of_the_wrench(self):
        arm = Jaco2(sensing=ForceSensing(noise_std=0.0, bias_std=0.0), random_state=0)
        state = None
        for _ in range(5):
            state = arm.step(np.zeros(3), np.zeros(3), WRENCH)
        np.testing.assert_allclose(state.displacement - state.joint_pose[[1, 2, 3]], WRENCH / [5000, 5000, 20],
                                   atol=1e-12)
        assert np.abs(state.joint_pose).max() < 1e-6  # the joints hold still: only the hand gives way

    def test_bad_stiffness(self):
        with pytest.raises(InputError, match="`stiffness_z`: must be finite and > 0"):
            HandCompliance(stiffness_z=0.0)
        with pytest.raises(InputError, match="`wrench`: expected shape"):
            HandCompliance().deflection([1.0, 2.0])


# ---------------------------------------------------------------------------------- the links' own torques
def _lift(n=120, start=0.2, lift=0.01, duration=0.5, dt=0.01):
    """The stiffness measurement's minimum-jerk lift as (reference, velocity), shapes (n, 3)."""
    t = np.arange(n) * dt
    s = np.clip((t - start) / duration, 0.0, 1.0)
    z = lift * s**3 * (10 - 15 * s + 6 * s * s)
    v = np.where((s > 0) & (s < 1), lift / duration * 30 * s * s * (1 - s) ** 2, 0.0)
    zeros = np.zeros(n)
    return np.c_[zeros, z, zeros], np.c_[zeros, v, zeros]


EXACT = dict(noise_std=0.0, bias_std=0.0, cutoff_hz=None)


class TestLinkTorques:
    def test_the_estimate_reads_the_inertial_torques_of_the_servos_acceleration(self):
        # Independent of the step Function: rebuild the servo's acceleration at the start of each period from the
        # state (first-order lag towards the delayed command) and map M qdd + C qd through J^-T by hand.
        from tea_cosim.robot.dynamics import inertial_torque
        from tea_cosim.robot.kinematics import VELOCITY_LIMITS_RAD_S

        arm = Jaco2(sensing=ForceSensing(**EXACT, model_mass_ratio=1.0, compensate_inertia=False), random_state=0)
        ref, vel = _lift()
        h = arm.dt_control / arm.servo.substeps
        decay = np.exp(-h / arm.servo.time_constant)
        state, worst, largest = arm.state, 0.0, 0.0
        for k in range(len(ref)):
            u = np.clip(state.command, -VELOCITY_LIMITS_RAD_S, VELOCITY_LIMITS_RAD_S)
            qdd = (u + (state.qd - u) * decay - state.qd) / h
            expected = estimate_wrench(state.q, WRENCH, -inertial_torque(state.q, state.qd, qdd))
            state = arm.step(ref[k], vel[k], WRENCH)
            assert not state.torque_saturated
            worst = max(worst, np.abs(state.measured_wrench - expected).max())
            largest = max(largest, np.abs(expected - WRENCH)[1])
        assert worst < 1e-9
        assert 0.8 < largest < 1.2  # the size the module states: up to about 1 N in Fz during the lift

    def test_compensation_removes_the_models_share_of_the_inertial_torques(self):
        ref, vel = _lift()

        def error(**options):
            arm = Jaco2(sensing=ForceSensing(**EXACT, **options), random_state=0)
            return arm.track(ref, vel, wrench=WRENCH)["measured_wrench"] - WRENCH

        raw = error(model_mass_ratio=1.0, compensate_inertia=False)
        assert np.abs(raw[:, 1]).max() > 0.8
        np.testing.assert_allclose(error(model_mass_ratio=1.0, compensate_inertia=True), 0.0, atol=1e-9)
        # with a model 10 % light, 10 % of the inertial torques and 10 % of gravity are left
        light = error(model_mass_ratio=0.9, compensate_inertia=True)
        still = error(model_mass_ratio=0.9, compensate_inertia=False) - raw  # the gravity part alone
        np.testing.assert_allclose(light - still, 0.1 * raw, atol=1e-9)

    def test_the_gravity_models_error_is_an_offset_at_rest(self):
        from tea_cosim.robot.dynamics import gravity_torque
        from tea_cosim.robot.sensing import MODEL_MASS_RATIO

        arm = Jaco2(sensing=ForceSensing(**EXACT), random_state=0)
        q = arm.grasp_pose.q
        expected = estimate_wrench(q, WRENCH, -(1 - MODEL_MASS_RATIO) * gravity_torque(q))
        m = arm.track(np.zeros((30, 3)), wrench=WRENCH)["measured_wrench"]
        np.testing.assert_allclose(m[-1], expected, atol=1e-6)
        assert -0.9 < expected[1] - WRENCH[1] < -0.6  # -0.76 N in Fz at the default grasp, as documented

    def test_bad_model_options(self):
        with pytest.raises(InputError, match="Parameter `model_mass_ratio`: must be finite and > 0"):
            ForceSensing(model_mass_ratio=0.0)
        with pytest.raises(InputError, match="Parameter `compensate_inertia`: expected True or False"):
            ForceSensing(compensate_inertia="no")
        with pytest.raises(InputError, match="Parameter `gravity`"):
            ForceSensing().unmodelled_torque(np.zeros(5), np.zeros(6))


class TestStiffnessWithInertia:
    """measure_stiffness with the links' inertial torques uncompensated in the estimate."""

    def test_an_exact_sensor_still_measures_k_after_settling(self, plant):
        from tea_cosim.cosim import CoSimulation
        from tea_cosim.stiffness import measure_stiffness

        sensing = ForceSensing(**EXACT, model_mass_ratio=1.0, compensate_inertia=False)
        cosim = CoSimulation(plant=plant, arm=Jaco2(sensing=sensing))
        for k in (30.0, 300.0):
            m = measure_stiffness(cosim, {"branchStiffness": k}, random_state=0)
            assert abs(m.relative_error) < 1e-3
            # and the inertial force was there during the lift
            d = m.record.data
            lifting = (d["time"] > m.procedure.lift_start) & (d["time"] < m.procedure.lift_start + m.procedure.lift_time)
            assert np.abs(d["measured_Fz"][lifting] - d["Fz"][lifting]).max() > 0.3

    def test_default_noise_within_the_measurements_tested_tolerance(self, plant):
        from tea_cosim.cosim import CoSimulation
        from tea_cosim.stiffness import measure_branches

        cosim = CoSimulation(plant=plant, arm=Jaco2(sensing=ForceSensing(compensate_inertia=False)))
        res = measure_branches(cosim, np.geomspace(30.0, 1000.0, 15), random_state=2020)
        err = res["relative_error"]
        assert not res["failed"].any()
        assert np.median(np.abs(err)) < 0.05 and abs(np.median(err)) < 0.03
