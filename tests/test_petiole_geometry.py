"""The large-rotation petiole of the plant FMU against an independent elastica, and the fracture's bending share.

The elastica is the planar inextensible Kirchhoff rod, clamped at the base and loaded at the tip, solved with
``scipy.integrate.solve_bvp`` in units of the petiole (lengths per L, moments per EI/L, forces per EI/L²):
``y' = -sin φ``, ``z' = cos φ``, ``φ' = m``, ``m' = Fz sin φ + Fy cos φ`` along s in [0, 1], with
``y = z = φ = 0`` at the base and either the tip moment or the tip rotation given.
"""

import numpy as np
import pytest
from scipy.integrate import solve_bvp

from large_angle_reference import arc_functions, no_shear_pose
from tea_cosim.modelica.build import large_angle_fmu_path
from tea_cosim.plant import Plant

#: Hold the petiole's base still and keep the petiole from breaking while its geometry is probed.
RIGID_BRANCH = dict(branchStiffness=5000.0, branchLateralStiffness=5000.0, petioleBendingStrength=10.0,
                    petioleTensileStrength=1000.0, bladeTearStrength=100.0, gripNormalForce=100.0)


@pytest.fixture(scope="module")
def plant():
    with Plant(large_angle_fmu_path()) as p:
        yield p


def elastica(theta, fy=0.0, tip_moment=None):
    """Solve the clamped elastica with a lateral tip force ``fy`` (no axial force).

    Parameters
    ----------
    theta : float
        Tip rotation (rad): held when ``tip_moment`` is None, else the initial guess's.
    fy : float
        Lateral tip force, per EI/L².
    tip_moment : float or None
        Tip moment per EI/L; when given, the tip rotation is free.

    Returns
    -------
    tip : numpy.ndarray, shape (3,)
        Tip position (y, z) per L and tip rotation φ (rad).
    base_moment : float
        Bending moment at the base, per EI/L (rotation sense).
    """
    def rhs(s, x):
        y, z, phi, m = x
        return np.vstack([-np.sin(phi), np.cos(phi), m, np.cos(phi) * fy])

    def bc(xa, xb):
        last = xb[3] - tip_moment if tip_moment is not None else xb[2] - theta
        return np.array([xa[0], xa[1], xa[2], last])

    s = np.linspace(0, 1, 101)
    guess = np.vstack([(np.cos(theta * s) - 1) / theta, np.sin(theta * s) / theta, theta * s, theta + 0 * s])
    sol = solve_bvp(rhs, bc, s, guess, tol=1e-10, bc_tol=1e-12, max_nodes=200000)
    assert sol.success, sol.message
    return sol.y[:3, -1], float(sol.y[3, 0])


def elastica_at_pose(theta, tip):
    """Solve the clamped elastica with the tip held at ``tip`` (y, z per L) and rotation ``theta``.

    Parameters
    ----------
    theta : float
        Tip rotation (rad).
    tip : array_like, shape (2,)
        Tip position per L.

    Returns
    -------
    force : numpy.ndarray, shape (2,)
        Tip force (Fy, Fz) per EI/L² that holds the tip there.
    base_moment : float
        Bending moment at the base per EI/L (rotation sense).
    """
    def rhs(s, x, p):
        y, z, phi, m = x
        return np.vstack([-np.sin(phi), np.cos(phi), m, np.sin(phi) * p[1] + np.cos(phi) * p[0]])

    def bc(xa, xb, p):
        return np.array([xa[0], xa[1], xa[2], xb[0] - tip[0], xb[1] - tip[1], xb[2] - theta])

    s = np.linspace(0, 1, 101)
    guess = np.vstack([(np.cos(theta * s) - 1) / theta, np.sin(theta * s) / theta, theta * s, theta + 0 * s])
    sol = solve_bvp(rhs, bc, s, guess, p=[0.0, 0.0], tol=1e-10, bc_tol=1e-12, max_nodes=200000)
    assert sol.success, sol.message
    return sol.p, float(sol.y[3, 0])


def probe(plant, y, z, theta):
    """The petiole's loads at one hand pose, from a still branch (one 0.1 ms step after the reset)."""
    plant.reset(**RIGID_BRANCH)
    plant.step(1e-4, y, z, theta)
    return plant.outputs()


@pytest.mark.parametrize("theta", [0.1, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0])
def test_pure_end_moment_is_exact(plant, theta):
    length, ei = (plant.parameter_defaults[n] for n in ("petioleLength", "petioleBendingStiffness"))
    tip, base = elastica(theta, tip_moment=theta)
    # the elastica under a pure moment is the model's arc ...
    y_arc, z_arc = no_shear_pose(theta, length)
    assert tip[2] == pytest.approx(theta, rel=1e-9)
    assert tip[0] * length == pytest.approx(y_arc, rel=1e-8)
    assert (tip[1] - 1) * length == pytest.approx(z_arc, rel=1e-8)
    # ... and the FMU, holding the hand on the elastica's tip, feels the moment EI θ / L and no force
    out = probe(plant, tip[0] * length, (tip[1] - 1) * length, theta)
    moment = ei * theta / length
    assert out["Mx"] == pytest.approx(-moment, rel=1e-6)
    assert out["petioleBaseMoment"] == pytest.approx(-base * ei / length, rel=1e-6)
    assert abs(out["Fy"]) < 1e-6 * moment / length and abs(out["Fz"]) < 1e-6 * moment / length
    assert out["petioleTension"] == pytest.approx(0.0, abs=1e-6 * moment / length)


@pytest.mark.parametrize("theta", [0.5, 1.5, 2.5])
@pytest.mark.parametrize("fy, tolerance", [(0.05, 0.01), (0.5, 0.10)])
def test_lateral_load_on_the_bent_petiole_follows_the_elastica(plant, theta, fy, tolerance):
    # the elastica under a lateral tip force at the held rotation; the FMU at the elastica's lateral tip position
    # and at the height where it carries no tension (the elastica's axial tip shift is ~ its lateral one and is
    # left out by the model, which is stiff along the base axis): the same lateral force and base moment
    length, ei = (plant.parameter_defaults[n] for n in ("petioleLength", "petioleBendingStiffness"))
    tip, base = elastica(theta, fy=fy)
    _, z_arc = no_shear_pose(theta, length)
    out = probe(plant, tip[0] * length, z_arc, theta)
    assert abs(out["petioleTension"]) < 1e-9
    assert -out["Fy"] == pytest.approx(fy * ei / length**2, rel=tolerance)
    assert out["petioleBaseMoment"] == pytest.approx(-base * ei / length, rel=tolerance)


@pytest.mark.parametrize("theta", [0.5, 1.0, 1.5])
def test_a_small_pull_on_the_bent_petiole_is_directed_as_the_elastica_says(plant, theta):
    # lift the hand slightly above the arc's tip: the elastica's tip force leans along the arc's chord, pulling
    # the hand sideways; the model's tension runs from the base to the tip (slope -tan(θ/2) on the arc). Its
    # magnitude is not compared: the model is stiff along the base axis where the inextensible elastica bends
    length = plant.parameter_defaults["petioleLength"]
    y_arc, z_arc = no_shear_pose(theta, length)
    lift = 1e-3
    force, _ = elastica_at_pose(theta, [y_arc / length, 1 + z_arc / length + lift])
    out = probe(plant, y_arc, z_arc + lift * length, theta)
    assert out["petioleTension"] > 0
    assert out["Fy"] / out["Fz"] == pytest.approx(force[0] / force[1], rel=0.10)


@pytest.mark.parametrize("k", [100.0, 900.0])
def test_turning_without_lowering_the_hand_pulls_the_foreshortening(plant, k):
    # turn to 1.5 rad on the arc's lateral path, but keep z = 0: the arc's tip lies L (1 - sin θ/θ) lower, so
    # the hand lifts the branch by that much, through the axial stiffness in series
    length, ka = (plant.parameter_defaults[n] for n in ("petioleLength", "petioleAxialStiffness"))
    theta_end = 1.5
    t = np.arange(0, 2.0, 0.005)
    theta = theta_end * np.clip(t, 0, 1)
    y = np.array([no_shear_pose(th, length)[0] for th in theta])
    res = plant.run(t, y, 0 * t, theta, **dict(RIGID_BRANCH, branchStiffness=k))
    assert not (res["detached"].any() or res["torn"].any() or res["pulledOut"].any())
    foreshortening = length * (1 - np.sin(theta_end) / theta_end)
    assert foreshortening == pytest.approx(8.38e-3, abs=1e-5)
    series = k * ka / (k + ka)
    assert -res["Fz"][-1] == pytest.approx(series * foreshortening, rel=1e-3)
    assert res["branchLift"][-1] == pytest.approx(series * foreshortening / k, rel=1e-3)
    # the tension runs on the line from the base to the tip, which pulls the hand sideways by the chord's slope;
    # the branch node gives way sideways (lateral stiffness k_b) against that pull and the petiole's bending
    # stiffness k_lat, which shortens the chord's lateral reach: V (1 + (k_lat + N / rho_z) / k_b) = N (-L A) / rho_z
    _, _, compliance, _ = arc_functions(theta_end)
    k_lat = plant.parameter_defaults["petioleBendingStiffness"] / (length**3 * compliance)
    k_b, tension = RIGID_BRANCH["branchLateralStiffness"], -res["Fz"][-1]
    rho_z = length - res["branchLift"][-1]
    lateral = tension * (-length * (1 - np.cos(theta_end)) / theta_end) / rho_z / (1 + (k_lat + tension / rho_z) / k_b)
    assert -res["Fy"][-1] == pytest.approx(lateral, rel=1e-3)


def test_bending_share_tells_a_bend_from_a_pull(plant):
    length = plant.parameter_defaults["petioleLength"]
    t = np.arange(0, 3.0, 0.005)
    # turning on the arc alone: the base moment EI θ / L passes the bending strength near 2 rad
    theta = 2.5 * np.clip(t / 2.5, 0, 1)
    y, z = np.array([no_shear_pose(th, length) for th in theta]).T
    bend = plant.run(t, y, z, theta)
    assert bend["detached"][-1] and not bend["torn"].any() and not bend["pulledOut"].any()
    assert bend["fractureBendingShare"][-1] > 0.99
    # a straight pull on a weak petiole held firmly: a break in tension
    pull = plant.run(t, 0 * t, 0.01 * t, 0 * t, petioleTensileStrength=2.0, gripNormalForce=60.0)
    assert pull["detached"][-1] and not pull["torn"].any() and not pull["pulledOut"].any()
    assert pull["fractureBendingShare"][-1] < 0.01
    # no damage, no share; the share is frozen once the leaf is off
    assert bend["fractureBendingShare"][0] == 0.0 and pull["fractureBendingShare"][0] == 0.0
    off = np.argmax(bend["detached"])
    assert np.all(bend["fractureBendingShare"][off:] == bend["fractureBendingShare"][-1])


def test_the_large_angle_fmu_is_current():
    from tea_cosim.modelica import check_fmu

    assert check_fmu(fmu=large_angle_fmu_path())["model"] == "TeaPlucking.LeafOnBranchLargeAngle"


def test_the_conflict_scan_on_the_large_angle_plant_shows_z_against_discards():
    """Teachers following the folding tip less raise the final Z and tear more (LARGE_ANGLE_CONFLICTS)."""
    from tea_cosim.calibration import conflict_scan
    from tea_cosim.cosim import CoSimulation
    from tea_cosim.world import get_world

    small = get_world("large_angle").with_parameters(n_low=3, n_high=4, n_mid=0)
    with Plant(large_angle_fmu_path()) as plant:
        scan = conflict_scan(small, values=(1.0, 0.5), seed=1, cosim=CoSimulation(plant=plant))
    full, half = scan.iloc[0], scan.iloc[1]
    assert full["final_z_high_cm"] < 0 and full["final_z_high_cm"] < full["final_z_low_cm"]  # Z shrinks with k
    assert half["discarded_share"] > full["discarded_share"]
