"""The links' rigid-body dynamics: kinetic energy, mass matrix and inertial torques, checked independently."""

import casadi as ca
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tea_cosim.errors import InputError
from tea_cosim.robot import dynamics as dyn
from tea_cosim.robot.grasp import DEFAULT_GRASP_Q
from tea_cosim.robot.kinematics import DH_THETA_SIGN, HOME_Q

RNG = np.random.default_rng(20201)
POSES = [DEFAULT_GRASP_Q, HOME_Q, RNG.uniform(0.5, 5.5, 6)]


def _bodies_at(q):
    """The rigid bodies of rigid_bodies_expr evaluated at numeric q (geometry only, no derivatives)."""
    bodies = dyn.rigid_bodies_expr(ca.DM(q))
    return [{k: (np.array(ca.evalf(v)) if isinstance(v, (ca.DM, ca.SX)) else v) for k, v in b.items()}
            for b in bodies]


def _kinetic_energy_from_geometry(q, qd, eps=1e-6):
    """K from positions and rotations at q -/+ eps qd: velocities by central differences, no CasADi AD."""
    before, after = _bodies_at(q - eps * qd), _bodies_at(q + eps * qd)
    now = _bodies_at(q)
    energy = 0.0
    for b0, b1, b in zip(before, after, now):
        v = (b1["com"].ravel() - b0["com"].ravel()) / (2 * eps)
        # the rotation from q - eps qd to q + eps qd, as a rotation vector in the base frame, over 2 eps
        w = Rotation.from_matrix(b1["rotation"] @ b0["rotation"].T).as_rotvec() / (2 * eps)
        a = b["axis"].ravel()
        m, r, h = b["mass"], b["radius"], b["length"]
        inertia = m * (3 * r**2 + h**2) / 12 * (np.eye(3) - np.outer(a, a)) + 0.5 * m * r**2 * np.outer(a, a)
        energy += 0.5 * m * v @ v + 0.5 * w @ inertia @ w
    return energy


@pytest.mark.parametrize("q", POSES)
def test_kinetic_energy_matches_finite_differences_of_the_link_poses(q):
    qd = RNG.normal(size=6)
    expected = _kinetic_energy_from_geometry(q, qd)
    assert dyn.kinetic_energy(q, qd) == pytest.approx(expected, rel=1e-6)
    # and it is the quadratic form of the mass matrix
    assert 0.5 * qd @ dyn.mass_matrix(q) @ qd == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize("q", POSES)
def test_inertial_torque_is_lagranges_equation_on_the_kinetic_energy(q):
    # tau = d/dt dK/dqd - dK/dq, every derivative by central differences of K along q(t) = q + qd t + qdd t^2 / 2
    qd, qdd = RNG.normal(size=6) * 0.5, RNG.normal(size=6) * 2.0
    K, e, h, eye = dyn.kinetic_energy, 1e-5, 1e-4, np.eye(6)

    def momenta(q_, qd_):
        return np.array([(K(q_, qd_ + e * eye[i]) - K(q_, qd_ - e * eye[i])) / (2 * e) for i in range(6)])

    dp_dt = (momenta(q + h * qd + 0.5 * h * h * qdd, qd + h * qdd)
             - momenta(q - h * qd + 0.5 * h * h * qdd, qd - h * qdd)) / (2 * h)
    dK_dq = np.array([(K(q + e * eye[i], qd) - K(q - e * eye[i], qd)) / (2 * e) for i in range(6)])
    tau = dyn.inertial_torque(q, qd, qdd)
    np.testing.assert_allclose(tau, dp_dt - dK_dq, atol=1e-7 * max(1.0, np.abs(tau).max()))
    # M qdd is the part linear in the acceleration; the rest (Coriolis, centrifugal) does not depend on it
    np.testing.assert_allclose(tau - dyn.inertial_torque(q, qd, np.zeros(6)), dyn.mass_matrix(q) @ qdd,
                               atol=1e-12)


def test_single_link_by_hand_the_hand_spinning_about_its_own_axis():
    # Only joint 6 accelerates, from rest: it turns the hand (a cylinder whose centre of mass is on the joint's
    # axis) about that axis, so the torque is I_axial qdd_6 on joint 6, and joint j feels the same angular
    # momentum change projected on its own axis: tau_j = sign_j sign_6 (z_{j-1} . z_5) I_axial qdd_6.
    q, qdd6 = DEFAULT_GRASP_Q, 3.0
    m, (r, _) = dyn.LINK_MASSES_KG["hand"], dyn.LINK_CYLINDERS_M["hand"]
    i_axial = 0.5 * m * r**2
    assert i_axial == pytest.approx(0.5 * 1.02 * 0.04**2)
    tau = dyn.inertial_torque(q, np.zeros(6), [0, 0, 0, 0, 0, qdd6])
    assert tau[5] == pytest.approx(i_axial * qdd6, rel=1e-12)
    from tea_cosim.robot.kinematics import link_transforms

    T = [np.array(ca.evalf(Ti)) for Ti in link_transforms(ca.DM(q))]
    z = [np.array([0.0, 0.0, 1.0])] + [Ti[:3, 2] for Ti in T]
    expected = [DH_THETA_SIGN[j] * DH_THETA_SIGN[5] * z[j] @ z[5] * i_axial * qdd6 for j in range(6)]
    np.testing.assert_allclose(tau, expected, atol=1e-12)


def test_mass_matrix_is_symmetric_positive_definite_and_holds_the_point_masses():
    for q in POSES:
        M = dyn.mass_matrix(q)
        np.testing.assert_allclose(M, M.T, atol=1e-14)
        assert np.linalg.eigvalsh(M).min() > 0
        # the cylinders add rotational inertia to the point masses' diagonal (rotors excluded from M)
        point_masses = dyn.inertia_diagonal(q) - dyn.REFLECTED_ROTOR_INERTIA_KGM2
        assert np.all(np.diag(M) >= point_masses - 1e-12)
        assert np.diag(M)[5] > 0 == point_masses[5]


def test_no_motion_no_inertial_torque_and_coriolis_grows_with_speed_squared():
    q = DEFAULT_GRASP_Q
    assert np.abs(dyn.inertial_torque(q, np.zeros(6), np.zeros(6))).max() == 0.0
    qd = RNG.normal(size=6)
    np.testing.assert_allclose(dyn.inertial_torque(q, 2 * qd, np.zeros(6)),
                               4 * dyn.inertial_torque(q, qd, np.zeros(6)), rtol=1e-10, atol=1e-14)


def test_bad_input():
    with pytest.raises(InputError, match="Parameter `qdd`"):
        dyn.inertial_torque(HOME_Q, np.zeros(6), np.zeros(5))
    with pytest.raises(InputError, match="Parameter `qd`"):
        dyn.kinetic_energy(HOME_Q, [np.nan] * 6)
    with pytest.raises(InputError, match="Parameter `q`"):
        dyn.mass_matrix(np.zeros(7))
