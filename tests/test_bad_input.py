"""A user's mistakes at every boundary: each ends in a clear error naming the value and what was expected.

One table of cases per layer; each case is (what is done, the exception type, a pattern of its message).
None of them may surface as a bare traceback from deep inside NumPy, SciPy, CasADi or ctypes.
"""

import numpy as np
import pytest

from tea_cosim.cosim import CoSimulation, Reference, TrajectoryReference
from tea_cosim.demos import Demonstration, load_folder, read_csv
from tea_cosim.errors import FMICallError, FMUError, InputError, UnreachablePoseError
from tea_cosim.modelica import check_fmu
from tea_cosim.motion import generate
from tea_cosim.plant import Plant
from tea_cosim.population import LeafPopulation
from tea_cosim.promp import ProMP, combine
from tea_cosim.timing import PAPER_LAW, fit_timing

T10 = np.arange(10) / 10.0
RAMP = np.linspace(0, 1, 10)


def _csv(tmp_path, text):
    p = tmp_path / "demo.csv"
    p.write_text(text)
    return p


GOOD_CSV = "# stiffness_N_per_m: 300\ntime_s,y_m,z_m,theta_x_rad\n0.0,0,0,0\n0.1,0,0.001,0.01\n0.2,0,0.002,0.02\n"

DEMO_CASES = {
    "nan in y": (lambda tmp: Demonstration(T10, RAMP * np.nan, RAMP, RAMP, 300.0), "Parameter `y`: values must be finite"),
    "unequal lengths": (lambda tmp: Demonstration(T10, RAMP[:5], RAMP, RAMP, 300.0), "Parameter `y`: expected 10 samples"),
    "k <= 0": (lambda tmp: Demonstration(T10, RAMP, RAMP, RAMP, 0.0), "Parameter `stiffness`: must be finite and > 0, got 0.0"),
    "wrong rate": (lambda tmp: Demonstration(T10 * 2, RAMP, RAMP, RAMP, 300.0), "Parameter `time`:"),
    "one sample": (lambda tmp: Demonstration(T10[:1], RAMP[:1], RAMP[:1], RAMP[:1], 300.0), "Parameter `time`: need at least 2 samples"),
    "csv without stiffness": (lambda tmp: read_csv(_csv(tmp, GOOD_CSV.split("\n", 1)[1])), "missing the '# stiffness_N_per_m"),
    "csv wrong header": (lambda tmp: read_csv(_csv(tmp, GOOD_CSV.replace("z_m", "z_mm"))), "expected the header"),
    "csv not a number": (lambda tmp: read_csv(_csv(tmp, GOOD_CSV.replace("0.001", "one"))), "not a number"),
    "csv nan": (lambda tmp: read_csv(_csv(tmp, GOOD_CSV.replace("0.001", "nan"))), "values must be finite"),
    "missing file": (lambda tmp: read_csv(tmp / "none.csv"), "does not exist"),
    "empty folder": (lambda tmp: load_folder(tmp), "Parameter `directory`"),
}


@pytest.mark.parametrize("case", sorted(DEMO_CASES))
def test_demonstrations(case, tmp_path):
    action, match = DEMO_CASES[case]
    with pytest.raises(InputError, match=match):
        action(tmp_path)


def _trajs(n=3, T=20, D=3):
    return np.random.default_rng(0).normal(size=(n, T, D)).cumsum(axis=1)


PROMP = ProMP.fit(_trajs(), n_basis=5)
PROMP_OTHER_BASIS = ProMP.fit(_trajs(), n_basis=6)

PROMP_CASES = {
    "one demonstration": (lambda: ProMP.fit(_trajs(n=1)), "Parameter `trajectories`: need at least 2 demonstrations"),
    "nan trajectory": (lambda: ProMP.fit(np.full((3, 20, 3), np.nan)), "Parameter `trajectories`: values must be finite"),
    "ragged demonstrations": (lambda: ProMP.fit([np.zeros((20, 3)), np.zeros((15, 3))]), "Parameter `trajectories`"),
    "activations not summing to 1": (lambda: combine([PROMP, PROMP], [0.5, 0.6]), "Parameter `activations`: must sum to 1"),
    "activation outside [0, 1]": (lambda: combine([PROMP, PROMP], [1.5, -0.5]), r"Parameter `activations`: each must be in \[0, 1\]"),
    "activations count": (lambda: combine([PROMP, PROMP], [1.0]), "Parameter `activations`: expected 2 activation"),
    "different bases": (lambda: combine([PROMP, PROMP_OTHER_BASIS], [0.5, 0.5]), "Parameter `primitives`"),
    "via-point outside the phase": (lambda: PROMP.condition(1.5, [0, 0, 0], 1e-6), r"phase must be in \[0, 1\]"),
}


@pytest.mark.parametrize("case", sorted(PROMP_CASES))
def test_promps(case):
    action, match = PROMP_CASES[case]
    with pytest.raises(InputError, match=match):
        action()


TIMING_CASES = {
    "k <= 0 in a fit": (lambda: fit_timing([-1.0, 100, 200], [10, 20, 30], "linear", n_bootstrap=0), "Parameter `k`"),
    "k <= 0 in a prediction": (lambda: PAPER_LAW.predict(0.0), "Parameter `k`"),
    "nan motion time": (lambda: fit_timing([50.0, 100, 200], [10, np.nan, 30], "linear", n_bootstrap=0), "Parameter `T`"),
    "mismatched lengths": (lambda: fit_timing([50.0, 100, 200], [10, 20], "linear", n_bootstrap=0), "Parameter `T`"),
    "unknown family": (lambda: fit_timing([50.0, 100, 200], [10, 20, 30], "cubic", n_bootstrap=0), "Parameter `family`"),
}


@pytest.mark.parametrize("case", sorted(TIMING_CASES))
def test_timing(case):
    action, match = TIMING_CASES[case]
    with pytest.raises(InputError, match=match):
        action()


def test_fmu_missing_corrupt_and_stale(tmp_path):
    with pytest.raises(FMUError, match="FMU missing"):
        Plant(tmp_path / "LeafOnBranch.fmu")
    bad = tmp_path / "bad.fmu"
    bad.write_bytes(b"\x00" * 64)
    with pytest.raises(FMUError, match="not a readable FMU"):
        check_fmu(bad)


PLANT_CASES = {
    "unknown parameter": (lambda p: p.reset(leafColour=1.0), InputError, "Parameter `leafColour`: not a parameter"),
    "negative stiffness": (lambda p: p.reset(branchStiffness=-1.0), InputError, "Parameter `branchStiffness`: must be finite"),
    "nan parameter": (lambda p: p.reset(gripFriction=np.nan), InputError, "Parameter `gripFriction`: must be finite"),
    "text parameter": (lambda p: p.reset(gripFriction="high"), InputError, "Parameter `gripFriction`: expected a number"),
    "nan input": (lambda p: (p.reset(), p.step(0.01, np.nan, 0.0, 0.0)), FMICallError, "input y = nan is not finite"),
    "infinite rate": (lambda p: (p.reset(), p.step(0.01, 0.0, 0.0, 0.0, vz=np.inf)), FMICallError, "input dz = inf"),
}


@pytest.mark.parametrize("case", sorted(PLANT_CASES))
def test_plant(case, plant):
    action, exc, match = PLANT_CASES[case]
    with pytest.raises(exc, match=match):
        action(plant)


COSIM_CASES = {
    "nan reference": (lambda c: TrajectoryReference([0, 1], [[0, 0, 0], [0, np.nan, 0]]), "Parameter `positions`: values must be finite"),
    "reference of 2 DoFs": (lambda c: TrajectoryReference([0, 1], [[0, 0], [0, 1]]), r"Parameter `positions`: expected shape \(2, 3\)"),
    "time not from 0": (lambda c: TrajectoryReference([1, 2], [[0, 0, 0], [0, 0, 0]]), "Parameter `time`"),
    "not a reference": (lambda c: c.run([[0, 0, 0]]), "Parameter `reference`: expected a Reference"),
    "step not dividing the control period": (lambda c: CoSimulation(plant=c.plant, arm=c.arm, step=0.003), "Parameter `step`"),
    "negative leaf stiffness": (lambda c: c.run(TrajectoryReference([0, 1], np.zeros((2, 3))), leaf={"branchStiffness": -2.0}),
                                "Parameter `branchStiffness`"),
}


@pytest.mark.parametrize("case", sorted(COSIM_CASES))
def test_cosim(case, cosim):
    action, match = COSIM_CASES[case]
    with pytest.raises(InputError, match=match):
        action(cosim)


def test_unreachable_grasp_pose():
    from tea_cosim.robot import solve_ik

    with pytest.raises(UnreachablePoseError, match="unreachable|out of reach"):
        solve_ik(np.array([2.0, 0.0, 0.3]), np.eye(3))


MOTION_CASES = {
    "unknown strategy": (lambda m: generate(m, 300.0, "twist"), "Parameter `strategy`: unknown strategy 'twist'"),
    "k <= 0": (lambda m: generate(m, -1.0), "Parameter `k`: must be finite and > 0"),
    "nan k": (lambda m: generate(m, np.nan), "Parameter `k`: must be finite and > 0"),
}


@pytest.mark.parametrize("case", sorted(MOTION_CASES))
def test_motions(case, model):
    action, match = MOTION_CASES[case]
    with pytest.raises(InputError, match=match):
        action(model)


def test_population_with_k_below_zero():
    with pytest.raises(InputError, match="Parameter `k_min`: need 0 < k_min < k_max"):
        LeafPopulation(k_min=-5.0)
