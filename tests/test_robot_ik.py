"""Inverse kinematics by IPOPT and the study's grasp pose."""

import numpy as np
import pytest

from tea_cosim.errors import InputError, SolverError, UnreachablePoseError
from tea_cosim.robot import ik
from tea_cosim.robot import kinematics as kin
from tea_cosim.robot.grasp import (
    DEFAULT_GRASP_POSITION_M,
    DEFAULT_GRASP_Q,
    DEFAULT_GRASP_ROTATION,
    GraspPose,
    default_grasp_pose,
)


class TestRoundTrip:
    @pytest.mark.parametrize("seed", [0, 1, 2, 3])
    def test_fk_ik_fk(self, seed):
        rng = np.random.default_rng(seed)
        q_true = kin.HOME_Q + rng.uniform(-0.4, 0.4, 6)
        T = kin.forward_kinematics(q_true)
        q = ik.solve_ik(T[:3, 3], T[:3, :3], seed=q_true + rng.uniform(-0.1, 0.1, 6))
        np.testing.assert_allclose(kin.forward_kinematics(q), T, atol=1e-7)
        assert np.all(q >= kin.JOINT_LOWER_RAD) and np.all(q <= kin.JOINT_UPPER_RAD)

    def test_continuous_joints_stay_near_the_seed(self):
        T = kin.forward_kinematics(kin.HOME_Q)
        seed = kin.HOME_Q + np.array([0, 0, 0, 0, 0, 2 * np.pi])
        q = ik.solve_ik(T[:3, 3], T[:3, :3], seed=seed)
        assert abs(q[5] - seed[5]) < np.pi

    def test_respects_joint_limits(self):
        # A pose whose exact solution needs joint 3 below its 19 deg stop: the answer stays on the stop.
        q_out = kin.HOME_Q.copy()
        q_out[2] = np.deg2rad(10.0)
        T = kin.forward_kinematics(q_out)
        with pytest.raises(UnreachablePoseError, match="out of reach"):
            ik.solve_ik(T[:3, 3], T[:3, :3], seed=kin.HOME_Q)


class TestErrors:
    def test_unreachable_pose_names_the_target(self):
        with pytest.raises(UnreachablePoseError, match=r"Grasp pose position \[2\.  0\.  0\.5\] m, .* is out of reach"):
            ik.solve_ik([2.0, 0.0, 0.5], np.eye(3))

    def test_solver_failure(self, monkeypatch):
        class FakeSolver:
            def __call__(self, **kwargs):
                return {"x": np.full(6, 1.0)}

            def stats(self):
                return {"return_status": "Maximum_Iterations_Exceeded"}

        monkeypatch.setattr(ik, "_ik_solver", lambda offset: FakeSolver())
        with pytest.raises(SolverError, match="status Maximum_Iterations_Exceeded"):
            ik.solve_ik(DEFAULT_GRASP_POSITION_M, DEFAULT_GRASP_ROTATION)

    def test_not_a_rotation(self):
        with pytest.raises(InputError, match="`rotation`: not a rotation matrix"):
            ik.solve_ik([0.3, -0.3, 0.4], 2 * np.eye(3))
        with pytest.raises(InputError, match="`rotation`: not a rotation matrix"):
            ik.solve_ik([0.3, -0.3, 0.4], np.diag([1.0, 1.0, -1.0]))

    def test_bad_shapes_and_values(self):
        with pytest.raises(InputError, match="`position`: expected shape"):
            ik.solve_ik([0.3, -0.3], np.eye(3))
        with pytest.raises(InputError, match="`position`: values must be finite"):
            ik.solve_ik([0.3, np.nan, 0.4], np.eye(3))
        with pytest.raises(InputError, match="`seed`: expected shape"):
            ik.solve_ik([0.3, -0.3, 0.4], np.eye(3), seed=np.zeros(3))


class TestGraspPose:
    def test_default_solution_reaches_the_pose(self):
        g = default_grasp_pose()
        np.testing.assert_allclose(g.q, DEFAULT_GRASP_Q)
        dp, dth = ik.pose_error(g.q, g.position, g.rotation)
        assert dp < 1e-9 and dth < 1e-8

    def test_default_is_ipopt_solution_from_home(self):
        q = ik.solve_ik(DEFAULT_GRASP_POSITION_M, DEFAULT_GRASP_ROTATION, seed=kin.HOME_Q)
        np.testing.assert_allclose(q, DEFAULT_GRASP_Q, atol=1e-6)

    def test_hand_approaches_along_world_x(self):
        g = default_grasp_pose()
        np.testing.assert_allclose(g.rotation[:, 2], [1, 0, 0])  # hand axis
        np.testing.assert_allclose(g.rotation[:, 1], [0, 0, 1])  # hand y up

    def test_plucking_range_is_reachable_and_well_conditioned(self):
        g = default_grasp_pose()
        for y, z, th in [(0.03, 0.05, 1.2), (-0.03, 0.0, -0.2), (0.0, 0.06, 1.4)]:
            q = ik.solve_ik(g.position + [0, y, z], kin.rotation_x(th) @ g.rotation, seed=g.q)
            assert np.linalg.svd(kin.geometric_jacobian(q))[1].min() > 0.15
            assert np.deg2rad(150) < q[1] < np.deg2rad(250) and np.deg2rad(40) < q[2] < np.deg2rad(120)

    def test_custom_pose_is_solved(self):
        g = GraspPose([0.30, -0.35, 0.42], DEFAULT_GRASP_ROTATION, seed=DEFAULT_GRASP_Q)
        assert ik.pose_error(g.q, g.position, g.rotation)[0] < 1e-7

    def test_inconsistent_joint_solution_rejected(self):
        with pytest.raises(InputError, match="`q`: it puts the grasp frame"):
            GraspPose(DEFAULT_GRASP_POSITION_M, DEFAULT_GRASP_ROTATION, q=kin.HOME_Q)

    def test_unreachable_grasp(self):
        with pytest.raises(UnreachablePoseError, match="out of reach"):
            GraspPose([1.5, 0.0, 0.3], DEFAULT_GRASP_ROTATION)
