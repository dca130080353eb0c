"""Joint servo model (lag, speed, torque and position saturation) and the point-mass loads."""

import casadi as ca
import numpy as np
import pytest

from tea_cosim.errors import InputError
from tea_cosim.robot import dynamics
from tea_cosim.robot.kinematics import (
    HOME_Q,
    JOINT_LOWER_RAD,
    TORQUE_LIMITS_NM,
    VELOCITY_LIMITS_RAD_S,
)
from tea_cosim.robot.servo import ServoModel, servo_period_expr

DT = 0.01


@pytest.fixture(scope="module")
def period():
    q, qd, u, load, inertia = (ca.SX.sym(n, 6) for n in ("q", "qd", "u", "load", "inertia"))
    tau = ca.SX.sym("tau")
    out = servo_period_expr(q, qd, u, DT, tau, load, inertia, 10)
    f = ca.Function("period", [q, qd, u, tau, load, inertia],
                    [out["q"], out["qd"], out["torque"], out["torque_saturated"]])

    def run(q0, u, n=1, tau_s=0.03, load=np.zeros(6), inertia=np.full(6, 0.3)):
        q, qd = np.asarray(q0, float), np.zeros(6)
        for _ in range(n):
            q, qd, torque, sat = (np.asarray(v).ravel() for v in f(q, qd, u, tau_s, load, inertia))
        return q, qd, torque, bool(sat[0])

    return run


class TestServo:
    def test_first_order_lag(self, period):
        u = np.full(6, 0.1)
        _, qd, _, sat = period(HOME_Q, u, n=3)  # 30 ms = one time constant
        np.testing.assert_allclose(qd, 0.1 * (1 - np.exp(-1.0)), rtol=1e-9)
        assert not sat

    def test_position_integrates_speed(self, period):
        u = np.full(6, 0.1)
        q, _, _, _ = period(HOME_Q, u, n=100)  # 1 s
        expected = 0.1 * (1.0 - 0.03 * (1 - np.exp(-1.0 / 0.03)))  # exact lag response integrated
        np.testing.assert_allclose(q - HOME_Q, expected, rtol=1e-4)

    def test_speed_saturation(self, period):
        # The command is clipped to the limit, which the lag then approaches from below.
        _, qd, _, _ = period(HOME_Q, np.full(6, 10.0), n=50)
        np.testing.assert_allclose(qd, VELOCITY_LIMITS_RAD_S, rtol=1e-6)
        assert np.all(qd <= VELOCITY_LIMITS_RAD_S)
        _, qd, _, _ = period(HOME_Q, np.full(6, -10.0), n=50)
        assert np.all(qd >= -VELOCITY_LIMITS_RAD_S - 1e-12)

    def test_torque_saturation_limits_acceleration(self, period):
        # A heavy joint (100 kg m^2) cannot reach 0.6 rad/s in 10 ms within 20-80 N m.
        _, qd, torque, sat = period(HOME_Q, np.full(6, 0.6), tau_s=0.001, inertia=np.full(6, 100.0))
        assert sat
        np.testing.assert_allclose(torque, TORQUE_LIMITS_NM, rtol=1e-9)
        np.testing.assert_allclose(qd, TORQUE_LIMITS_NM / 100.0 * DT, rtol=1e-9)

    def test_overload_backdrives_without_nan(self, period):
        load = np.array([0, 500.0, 0, 0, 0, 0])  # far beyond joint 2's 80 N m
        q, qd, torque, sat = period(HOME_Q, np.zeros(6), n=30, load=load)
        assert sat and np.all(np.isfinite(q))
        assert qd[1] == pytest.approx(-VELOCITY_LIMITS_RAD_S[1])  # sags at the speed limit
        assert abs(torque[1]) <= TORQUE_LIMITS_NM[1] + 1e-9

    def test_joint_stops(self, period):
        q0 = HOME_Q.copy()
        q0[2] = JOINT_LOWER_RAD[2] + 0.001
        q, qd, _, _ = period(q0, -np.full(6, 0.5), n=20)
        assert q[2] == pytest.approx(JOINT_LOWER_RAD[2])
        assert qd[2] == 0.0
        assert q[0] < q0[0] - 0.05  # the continuous joints are not stopped

    def test_model_validation(self):
        with pytest.raises(InputError, match="`time_constant`"):
            ServoModel(time_constant=-0.1)
        with pytest.raises(InputError, match="`substeps`"):
            ServoModel(substeps=0)


class TestLoads:
    def test_gravity_is_gradient_of_potential(self):
        q = HOME_Q + 0.3
        g = dynamics.gravity_torque(q)
        qs = ca.SX.sym("q", 6)
        V = ca.Function("V", [qs], [sum(9.81 * m * p[2] for m, p in dynamics.mass_points_expr(qs))])
        h = 1e-6
        fd = [(float(V(q + h * e)) - float(V(q - h * e))) / (2 * h) for e in np.eye(6)]
        np.testing.assert_allclose(g, fd, atol=1e-6)

    def test_vertical_axis_carries_no_gravity(self):
        for seed in range(3):
            q = np.random.default_rng(seed).uniform(0, 2 * np.pi, 6)
            assert dynamics.gravity_torque(q)[0] == pytest.approx(0.0, abs=1e-12)

    def test_gravity_within_torque_limits_at_home(self):
        g = dynamics.gravity_torque(HOME_Q)
        assert np.all(np.abs(g) < 0.5 * TORQUE_LIMITS_NM)
        assert np.abs(g[1]) > 1.0  # the shoulder does carry the arm

    def test_inertia_at_least_rotor(self):
        I = dynamics.inertia_diagonal(HOME_Q)
        assert np.all(I >= dynamics.REFLECTED_ROTOR_INERTIA_KGM2)
        assert I[1] > I[4]
