"""Kinematics of the Jaco2: DH forward kinematics, grasp point, Jacobian, limits, rotation helpers."""

import numpy as np
import pytest

from tea_cosim.errors import InputError
from tea_cosim.robot import kinematics as kin

# --- an independent plain-numpy DH model, written from REFERENCE.md -------------------------------------------
_D1, _D2, _D3, _D4, _D5, _D6, _E2 = 0.2755, 0.41, 0.2073, 0.0741, 0.0741, 0.160, 0.0098
_AA = np.pi / 6
_K = np.sin(_AA) / np.sin(2 * _AA)
_A = [0, _D2, 0, 0, 0, 0]
_D = [_D1, 0, -_E2, -(_D3 + _K * _D4), -(_K * _D4 + _K * _D5), -(_K * _D5 + _D6)]
_ALPHA = [np.pi / 2, np.pi, np.pi / 2, 2 * _AA, 2 * _AA, np.pi]
_SIGN = [-1, 1, 1, 1, 1, 1]
_OFFSET = [0, -np.pi / 2, np.pi / 2, 0, -np.pi, np.pi / 2]


def _dh(theta, d, a, alpha):
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d], [0, 0, 0, 1]])


def _fk(q):
    T = np.eye(4)
    for i in range(6):
        T = T @ _dh(_SIGN[i] * q[i] + _OFFSET[i], _D[i], _A[i], _ALPHA[i])
    return T


class TestForwardKinematics:
    def test_zero_configuration_matches_plain_dh(self):
        T = kin.forward_kinematics(np.zeros(6), frame="end_effector")
        np.testing.assert_allclose(T, _fk(np.zeros(6)), atol=1e-12)

    def test_zero_configuration_by_hand(self):
        # At q = 0 the thetas are the offsets (0, -pi/2, pi/2, 0, -pi, pi/2). The two 60 deg wrist twists cancel
        # through theta_5 = -pi (Rx(60) Rz(-pi) Rx(60) = Rz(-pi)), leaving quarter turns: R = Rz(-pi/2), the hand
        # axis vertical. All joint offsets lie in the y-z plane, so x = 0.
        T = kin.forward_kinematics(np.zeros(6), frame="end_effector")
        assert T[0, 3] == pytest.approx(0.0, abs=1e-12)
        np.testing.assert_allclose(T[:3, :3], [[0, 1, 0], [-1, 0, 0], [0, 0, 1]], atol=1e-12)

    def test_home_matches_plain_dh(self):
        T = kin.forward_kinematics(kin.HOME_Q, frame="end_effector")
        np.testing.assert_allclose(T, _fk(kin.HOME_Q), atol=1e-12)

    @pytest.mark.parametrize("seed", [0, 1, 2])
    def test_random_configurations_match_plain_dh(self, seed):
        q = np.random.default_rng(seed).uniform(0, 2 * np.pi, 6)
        np.testing.assert_allclose(kin.forward_kinematics(q, frame="end_effector"), _fk(q), atol=1e-12)

    def test_grasp_point_is_offset_along_hand_axis(self):
        q = kin.HOME_Q + 0.2
        Te = kin.forward_kinematics(q, frame="end_effector")
        Tg = kin.forward_kinematics(q)
        np.testing.assert_allclose(Tg[:3, 3], Te[:3, 3] + kin.GRASP_OFFSET_M * Te[:3, 2], atol=1e-12)
        np.testing.assert_allclose(Tg[:3, :3], Te[:3, :3], atol=1e-12)
        assert kin.GRASP_OFFSET_M == 0.04

    def test_home_is_near_firmware_cartesian_home(self):
        check = kin.firmware_home_check()
        np.testing.assert_allclose(check["position"], [0.21278, -0.25665, 0.50692], atol=2e-5)
        assert check["position_error_m"] < 0.003
        assert check["rotation_error_rad"] < np.deg2rad(0.5)
        np.testing.assert_allclose(check["euler_xyz"], kin.FIRMWARE_HOME_EULER_XYZ_RAD, atol=0.016)

    def test_symbolic_and_numeric_agree(self):
        import casadi as ca

        q = ca.SX.sym("q", 6)
        f = ca.Function("f", [q], [kin.end_effector_transform(q)])
        np.testing.assert_allclose(np.asarray(f(kin.HOME_Q)), _fk(kin.HOME_Q), atol=1e-12)

    def test_bad_inputs(self):
        with pytest.raises(InputError, match="`q`: expected shape"):
            kin.forward_kinematics(np.zeros(5))
        with pytest.raises(InputError, match="`q`: values must be finite"):
            kin.forward_kinematics([0, 0, np.nan, 0, 0, 0])
        with pytest.raises(InputError, match="`frame`"):
            kin.forward_kinematics(np.zeros(6), frame="wrist")


class TestJacobian:
    @pytest.mark.parametrize("q", [kin.HOME_Q, kin.HOME_Q + np.array([0.3, -0.2, 0.4, 1.0, -0.5, 2.0])])
    def test_against_finite_differences(self, q):
        J = kin.geometric_jacobian(q)
        h = 1e-6
        T0 = kin.forward_kinematics(q)
        for j in range(6):
            dq = np.zeros(6)
            dq[j] = h
            Tp, Tm = kin.forward_kinematics(q + dq), kin.forward_kinematics(q - dq)
            np.testing.assert_allclose(J[:3, j], (Tp[:3, 3] - Tm[:3, 3]) / (2 * h), atol=1e-7)
            S = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ T0[:3, :3].T
            np.testing.assert_allclose(J[3:, j], [S[2, 1], S[0, 2], S[1, 0]], atol=1e-7)

    def test_angular_columns_are_signed_joint_axes(self):
        # Joint i turns about z_{i-1} with rate sign_i * qd_i: an independent check of the differentiated rows.
        q = kin.HOME_Q
        frames = [np.eye(4)]
        for i in range(6):
            frames.append(frames[-1] @ _dh(_SIGN[i] * q[i] + _OFFSET[i], _D[i], _A[i], _ALPHA[i]))
        J = kin.geometric_jacobian(q)
        for j in range(6):
            np.testing.assert_allclose(J[3:, j], _SIGN[j] * frames[j][:3, 2], atol=1e-12)

    def test_full_rank_at_home(self):
        assert np.linalg.svd(kin.geometric_jacobian(kin.HOME_Q))[1].min() > 0.05


class TestLimitsAndHelpers:
    def test_limit_values(self):
        np.testing.assert_allclose(np.rad2deg(kin.JOINT_LOWER_RAD[1:3]), [47, 19])
        np.testing.assert_allclose(np.rad2deg(kin.JOINT_UPPER_RAD[1:3]), [313, 341])
        assert np.all(np.isinf(kin.JOINT_LOWER_RAD[[0, 3, 4, 5]]))
        np.testing.assert_allclose(np.rad2deg(kin.VELOCITY_LIMITS_RAD_S), [36, 36, 36, 48, 48, 48])
        np.testing.assert_allclose(kin.TORQUE_LIMITS_NM, [40, 80, 40, 20, 20, 20])

    def test_check_joint_limits(self):
        kin.check_joint_limits(kin.HOME_Q)
        q = kin.HOME_Q.copy()
        q[2] = np.deg2rad(10)
        with pytest.raises(InputError, match="joint 3 = 10.00 deg is outside"):
            kin.check_joint_limits(q)

    def test_euler_round_trip(self):
        angles = np.array([0.4, -0.3, 1.1])
        R = kin.rotation_from_euler_xyz(angles)
        np.testing.assert_allclose(R, kin.rotation_x(0.4) @ kin.rotation_y(-0.3) @ kin.rotation_z(1.1))
        np.testing.assert_allclose(kin.euler_xyz_from_rotation(R), angles, atol=1e-12)

    def test_pure_x_rotation_gives_theta_x_only(self):
        np.testing.assert_allclose(kin.euler_xyz_from_rotation(kin.rotation_x(1.2)), [1.2, 0, 0], atol=1e-12)
