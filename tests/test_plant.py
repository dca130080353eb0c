"""The plant FMU against an independent integration, its physics, its build and its bad inputs."""

import gc
import os
import resource
import shutil
import tempfile
import zipfile

import numpy as np
import pytest

from plant_reference import reference_run
from tea_cosim.errors import FMICallError, FMUError, InputError
from tea_cosim.modelica import build_fmu, check_fmu, default_fmu_path, default_source_dir
from tea_cosim.plant import FLAGS, OUTPUTS, Plant

DT = 1e-3


def drive(plant, t_end, y_rate, z_rate, theta_rate, dt=DT, **params):
    plant.reset(**params)
    n = int(round(t_end / dt))
    t = np.arange(n + 1) * dt
    forces = np.zeros((n + 1, 3))
    event, t_event = None, None
    for i in range(n):
        plant.step(dt, y_rate * t[i], z_rate * t[i], theta_rate * t[i], y_rate, z_rate, theta_rate)
        out = plant.read_outputs()
        forces[i + 1] = out[:3]
        flags = plant.read_flags()
        if event is None and any(flags):
            event, t_event = FLAGS[flags.index(True)], t[i + 1]
    return t, forces, event, t_event


SCENARIOS = {
    # pull while rotating, with the lateral motion that keeps the grip free of shear: a clean break
    "oritsumi": dict(t_end=3.0, y_rate=-0.0125 * 0.8, z_rate=0.008, theta_rate=0.8, params={}),
    # pull diagonally without rotation: the blade tears at the fingers
    "diagonal": dict(t_end=3.0, y_rate=0.012, z_rate=0.006, theta_rate=0.0, params={}),
    # pull straight up on a stiff branch with a strong petiole: the leaf slides out
    "vertical": dict(t_end=3.0, y_rate=0.0, z_rate=0.02, theta_rate=0.0,
                     params=dict(branchStiffness=900.0, petioleTensileStrength=12.0, bladeTearEnergy=1.0)),
}


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_fmu_matches_independent_integration(plant, name):
    sc = SCENARIOS[name]
    params = dict(plant.parameter_defaults, **sc["params"])
    _, ref_forces, ref_event, ref_t = reference_run(params, sc["t_end"], sc["y_rate"], sc["z_rate"], sc["theta_rate"])
    t, forces, event, t_event = drive(plant, sc["t_end"], sc["y_rate"], sc["z_rate"], sc["theta_rate"], **sc["params"])
    assert event == ref_event and event is not None
    assert abs(t_event - ref_t) <= 2e-3
    # compare forces up to shortly before the event (after it both are exactly zero)
    keep = (t > 0) & (t < ref_t - 5e-3)  # at t = 0 the FMU has not yet seen the ramp's rate
    expected = np.array([ref_forces(ti) for ti in t[keep]])
    scale = np.max(np.abs(expected), axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    err = np.max(np.abs(forces[keep] - expected), axis=0) / scale
    assert np.all(err[scale > 1e-9] < 5e-3), f"relative force errors {err}"


def peak_pull_at_break(plant, rotation):
    """Turn the hand to ``rotation`` (with the shear-free lateral motion) in 1 s, then pull up at 1 cm/s;
    the largest pull force before the petiole breaks. A firm grip keeps the leaf from slipping, and a short
    fracture time makes the break follow the strength envelope rather than the damage's lag."""
    length = plant.parameter_defaults["petioleLength"]
    t = np.arange(0, 4.0, 0.005)
    theta = rotation * np.clip(t, 0, 1)
    z = 0.01 * np.clip(t - 1, 0, None)
    res = plant.run(t, -length / 2 * theta, z, theta, gripNormalForce=60.0, petioleFractureTime=0.01)
    assert res["detached"][-1] and not res["torn"][-1]
    return np.max(-res["Fz"])


def test_rotation_lowers_the_pull_needed_to_break(plant):
    pull_alone = peak_pull_at_break(plant, 0.0)
    pull_rotating = peak_pull_at_break(plant, 1.4)
    assert pull_rotating < 0.8 * pull_alone


def test_lateral_motion_tears_the_blade(plant):
    *_, event, _ = drive(plant, 3.0, 0.015, 0.0, 0.0, dt=0.01)
    assert event == "torn"


def test_pure_pull_on_a_stiff_branch_slips_out(plant):
    *_, event, _ = drive(plant, 3.0, 0.0, 0.02, 0.0, dt=0.01, branchStiffness=900.0,
                         petioleTensileStrength=12.0, bladeTearEnergy=1.0)
    assert event == "pulledOut"


def test_no_motion_no_change(plant):
    plant.reset()
    for _ in range(200):
        plant.step(0.01, 0.0, 0.0, 0.0)
    out = plant.outputs()
    assert all(out[n] == 0.0 for n in OUTPUTS)
    assert not any(out[f] for f in FLAGS)


def test_force_follows_lift_with_branch_stiffness(plant):
    for k in (50.0, 300.0, 1000.0):
        plant.reset(branchStiffness=k)
        for i in range(100):
            plant.step(0.01, 0.0, 0.005 * min(i / 50, 1.0), 0.0, 0.0, 0.005 / 0.5 if i < 50 else 0.0)
        series = 1 / (1 / k + 1 / plant.parameter_defaults["petioleAxialStiffness"])
        assert -plant.outputs()["Fz"] == pytest.approx(series * 0.005, rel=0.01)


def test_rebuilt_fmu_gives_the_committed_outputs(plant, tmp_path):
    out = build_fmu(out=tmp_path / "LeafOnBranch.fmu")
    check_fmu(out)
    sc = SCENARIOS["oritsumi"]
    _, ref, *_ = drive(plant, 1.0, sc["y_rate"], sc["z_rate"], sc["theta_rate"], dt=0.01)
    with Plant(out) as rebuilt:
        _, new, *_ = drive(rebuilt, 1.0, sc["y_rate"], sc["z_rate"], sc["theta_rate"], dt=0.01)
    np.testing.assert_array_equal(ref, new)


def test_committed_fmu_is_current():
    stamp = check_fmu()
    assert len(stamp["modelica_sha256"]) == 64


def test_stale_check_fails_when_a_modelica_file_changes(tmp_path):
    src = tmp_path / "TeaPlucking"
    shutil.copytree(default_source_dir(), src)
    check_fmu(source_dir=src, validate=False)
    grip = src / "Components" / "Grip.mo"
    grip.write_text(grip.read_text().replace("= 0.5 \"Friction", "= 0.6 \"Friction"))
    with pytest.raises(FMUError, match="FMU stale"):
        check_fmu(source_dir=src, validate=False)


def test_missing_fmu(tmp_path):
    with pytest.raises(FMUError, match="FMU missing"):
        Plant(tmp_path / "nothing.fmu")
    with pytest.raises(FMUError, match="FMU missing"):
        check_fmu(tmp_path / "nothing.fmu")


def test_corrupt_archive(tmp_path):
    bad = tmp_path / "LeafOnBranch.fmu"
    bad.write_bytes(b"this is not a zip archive")
    with pytest.raises(FMUError, match="not a readable FMU"):
        check_fmu(bad)
    with pytest.raises(FMUError, match="not a readable FMU"):
        Plant(bad, check=False)


def test_archive_without_binary(tmp_path):
    bad = tmp_path / "LeafOnBranch.fmu"
    with zipfile.ZipFile(default_fmu_path()) as src, zipfile.ZipFile(bad, "w") as dst:
        for item in src.infolist():
            if not item.filename.startswith("binaries/"):
                dst.writestr(item, src.read(item))
    with pytest.raises(FMUError, match="lacks binaries/linux64"):
        check_fmu(bad)


def test_unknown_parameter(plant):
    with pytest.raises(InputError, match="Parameter `stemStiffness`: not a parameter"):
        plant.reset(stemStiffness=3.0)


def test_negative_stiffness(plant):
    with pytest.raises(InputError, match=r"Parameter `branchStiffness`: must be finite and within \[0.001, 5000\] N/m, got -5"):
        plant.reset(branchStiffness=-5.0)


def test_the_fmu_itself_refuses_bad_parameters_without_our_checks(plant):
    # bypass the Python boundary: the FMU's own bound check names the parameter
    plant.reset()
    plant._call("fmi2Reset")
    plant._initialized = False
    plant._set_real(["branchStiffness"], [-5.0])
    plant._call("fmi2EnterInitializationMode")
    with pytest.raises(FMICallError, match=r"fmi2ExitInitializationMode failed with status 3 .*branchStiffness = -5"):
        plant._call("fmi2ExitInitializationMode")
    plant.reset()


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_input(plant, bad):
    plant.reset()
    with pytest.raises(FMICallError, match=r"fmi2SetReal failed with status 3 .*input z = (nan|inf|-inf) is not finite"):
        plant.step(0.01, 0.0, bad, 0.0)


def test_step_before_reset_and_bad_step():
    with Plant() as p:
        with pytest.raises(FMUError, match="before Plant.reset"):
            p.step(0.01, 0.0, 0.0, 0.0)
        p.reset()
        with pytest.raises(FMICallError, match="fmi2DoStep failed with status 3.*communication step"):
            p.step(-0.01, 0.0, 0.0, 0.0)


def test_run_validates_its_arrays(plant):
    with pytest.raises(InputError, match=r"Parameter `z`: expected shape \(3\)"):
        plant.run([0.0, 0.1, 0.2], [0, 0, 0], [0, 0], [0, 0, 0])
    with pytest.raises(InputError, match="Parameter `time`: expected at least 2 strictly increasing"):
        plant.run([0.0, 0.0, 0.2], [0, 0, 0], [0, 0, 0], [0, 0, 0])


def _rss_mb():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def test_thousand_reset_and_run_cycles_do_not_grow(plant, tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # private: other programs share the usual one
    t = np.linspace(0, 0.5, 51)
    for _ in range(50):  # warm up allocators
        plant.run(t, 0 * t, 0.01 * t, 0.3 * t)
    gc.collect()
    before = _rss_mb()
    for _ in range(1000):
        plant.run(t, 0 * t, 0.01 * t, 0.3 * t)
    gc.collect()
    assert _rss_mb() - before < 5.0
    assert os.listdir(tmp_path) == []


def test_plants_clean_up_their_extracted_files(tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    for _ in range(20):
        with Plant() as p:
            p.reset()
            p.step(0.01, 0.0, 0.0, 0.0)
    p2 = Plant()
    assert len(os.listdir(tmp_path)) == 1  # the extracted FMU
    del p2
    gc.collect()
    assert os.listdir(tmp_path) == []


def test_signal_map_with_an_unknown_variable_is_refused():
    from tea_cosim.plant import SignalMap

    with pytest.raises(FMUError, match="has no output named 'Fw'"):
        Plant(signals=SignalMap(outputs=("Fy", "Fz", "Mx", "Fw")))
    with pytest.raises(FMUError, match="has no input named 'lift'"):
        Plant(signals=SignalMap(pose=("y", "lift", "thetaX")))
    with pytest.raises(InputError, match="wrench outputs \\['Mx'\\] are not among"):
        SignalMap(outputs=("Fy", "Fz"))


def test_leaf_parameters_are_the_fmu_parameters(plant):
    from tea_cosim.plant import LEAF_PARAMETERS

    assert set(plant.parameter_defaults) == set(LEAF_PARAMETERS)


@pytest.mark.parametrize("corner", range(32))
def test_every_corner_of_the_parameter_bounds_is_stable(plant, corner):
    # the bounds keep every mode inside the RK4 step's stability region: at rest nothing happens, and a slow
    # pull-and-turn stays finite and bounded
    bounds = {"branchStiffness": (1e-3, 5000.0), "branchMass": (0.01, 1.0), "petioleAxialStiffness": (1.0, 5e4),
              "petioleAxialDamping": (0.0, 50.0), "gripSlipViscosity": (10.0, 1000.0)}
    leaf = {name: pair[(corner >> i) & 1] for i, (name, pair) in enumerate(bounds.items())}
    leaf["branchLateralStiffness"] = leaf["branchStiffness"]
    t = np.arange(0, 1.0, 0.01)
    rest = plant.run(t, 0 * t, 0 * t, 0 * t, **leaf)
    assert not (rest["detached"].any() or rest["torn"].any() or rest["pulledOut"].any())
    pull = plant.run(t, -0.0005 * t, 0.001 * t, 0.05 * t, gripNormalForce=5.0, **leaf)
    assert np.all(np.isfinite(pull["Fz"])) and np.max(np.abs(pull["Fz"])) < 10.0


def test_internal_step_beyond_the_stable_default_is_refused():
    with pytest.raises(InputError, match=r"Parameter `internal_step`: must be a number within \[1e-06, 0.0005\] s .*got 0.05"):
        Plant(internal_step=0.05)
