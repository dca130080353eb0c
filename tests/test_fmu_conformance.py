"""The FMU against the FMI 2.0 standard, its build stamp, and the Plant's resources and call path.

Everything here runs on an FMU built from the repository's sources into a temporary folder once per session,
so that it does not depend on the committed binary. The FMU is driven through a bare ctypes importer (`Raw`)
that returns every status instead of raising, to see what the FMU itself answers outside the state machine.
"""

import ctypes
import gc
import os
import shutil
import subprocess
import tempfile
import zipfile

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CoSimulation, fmi2ModelExchange
from fmpy.fmi2 import defaultCallbacks

from tea_cosim.errors import FMICallError, FMUError, InputError
from tea_cosim.modelica import build as fmu_build
from tea_cosim.modelica import build_fmu, check_fmu
from tea_cosim.plant import Plant

OK, ERROR = 0, 3


@pytest.fixture(scope="session")
def fmu(tmp_path_factory):
    """A fresh FMU built from the repository's Modelica sources and build code."""
    return build_fmu(out=tmp_path_factory.mktemp("fmu") / "LeafOnBranch.fmu")


@pytest.fixture(scope="session")
def unzipped(fmu, tmp_path_factory):
    folder = tmp_path_factory.mktemp("unzipped")
    extract(str(fmu), str(folder))
    return folder


@pytest.fixture(scope="session")
def md(fmu):
    return read_model_description(str(fmu))


class Raw:
    """A minimal FMI 2.0 importer over ctypes: each call returns the FMU's status, messages are collected."""

    def __init__(self, unzipped, md, kind=fmi2CoSimulation, guid=None):
        self.dll = ctypes.CDLL(str(unzipped / "binaries" / "linux64" / "LeafOnBranch.so"))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.messages = messages = []

        def logger(env, name, status, category, message):
            messages.append(message.decode())

        self._logger = fmi2CallbackLoggerTYPE(logger)
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = self._logger
        self._callbacks.allocateMemory = defaultCallbacks.allocateMemory
        self._callbacks.freeMemory = defaultCallbacks.freeMemory
        inst = self.dll.fmi2Instantiate
        inst.restype = ctypes.c_void_p
        inst.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                         ctypes.POINTER(fmi2CallbackFunctions), ctypes.c_int, ctypes.c_int]
        self.c = inst(b"raw", kind, (guid or md.guid).encode(), b"", ctypes.byref(self._callbacks), 0, 0)

    def __call__(self, name, *args):
        fn = getattr(self.dll, name)
        fn.restype = ctypes.c_int
        return fn(ctypes.c_void_p(self.c), *args)

    def last(self):
        return self.messages[-1] if self.messages else ""

    def init(self):
        assert self("fmi2SetupExperiment", 0, ctypes.c_double(0.0), ctypes.c_double(0.0), 0, ctypes.c_double(0.0)) == OK
        assert self("fmi2EnterInitializationMode") == OK
        assert self("fmi2ExitInitializationMode") == OK
        return self

    def set_real(self, names, values):
        n = len(names)
        return self("fmi2SetReal", (ctypes.c_uint * n)(*[self.vr[k] if isinstance(k, str) else k for k in names]),
                    ctypes.c_size_t(n), (ctypes.c_double * n)(*values))

    def get_real(self, refs):
        n = len(refs)
        out = (ctypes.c_double * n)()
        status = self("fmi2GetReal", (ctypes.c_uint * n)(*refs), ctypes.c_size_t(n), out)
        return status, list(out)

    def get_bool(self, names):
        n = len(names)
        out = (ctypes.c_int * n)()
        status = self("fmi2GetBoolean", (ctypes.c_uint * n)(*[self.vr[k] for k in names]), ctypes.c_size_t(n), out)
        return status, [bool(v) for v in out]

    def do_step(self, t, h):
        return self("fmi2DoStep", ctypes.c_double(t), ctypes.c_double(h), 1)

    def free(self):
        self.dll.fmi2FreeInstance.restype = None
        self.dll.fmi2FreeInstance(ctypes.c_void_p(self.c))


@pytest.fixture
def cs(unzipped, md):
    raw = Raw(unzipped, md)
    yield raw
    raw.free()


@pytest.fixture
def me(unzipped, md):
    raw = Raw(unzipped, md, kind=fmi2ModelExchange)
    yield raw
    raw.free()


# ------------------------------------------------------------------------------------ the state machine
def test_calls_after_terminate_are_errors(cs):
    cs.init()
    assert cs.do_step(0.0, 0.01) == OK
    assert cs("fmi2Terminate") == OK
    assert cs.do_step(0.01, 0.01) == ERROR
    assert "fmi2DoStep: not allowed in state 'terminated'" in cs.last()
    assert cs.set_real(["z"], [0.001]) == ERROR
    assert "fmi2SetReal: not allowed in state 'terminated'" in cs.last()
    assert cs("fmi2Terminate") == ERROR
    assert "fmi2Terminate: not allowed in state 'terminated'" in cs.last()
    # outputs stay readable, and a reset starts over
    assert cs.get_real([cs.vr["Fz"]])[0] == OK
    assert cs("fmi2Reset") == OK
    cs.init()
    assert cs.do_step(0.0, 0.01) == OK


def test_calls_out_of_order_are_errors(cs):
    assert cs.do_step(0.0, 0.01) == ERROR
    assert "fmi2DoStep: not allowed in state 'instantiated'" in cs.last()
    assert cs("fmi2ExitInitializationMode") == ERROR
    assert cs.get_real([cs.vr["Fz"]])[0] == ERROR
    cs.init()
    assert cs("fmi2EnterInitializationMode") == ERROR
    assert cs("fmi2SetupExperiment", 0, ctypes.c_double(0.0), ctypes.c_double(1.0), 0, ctypes.c_double(0.0)) == ERROR


def test_set_time_is_refused_by_a_co_simulation_instance(cs):
    cs.init()
    assert cs("fmi2SetTime", ctypes.c_double(5.0)) == ERROR
    assert "fmi2SetTime: a Model Exchange function, not allowed for a Co-Simulation instance" in cs.last()
    # its clock did not move: the next step starts where the last ended
    assert cs.do_step(0.0, 0.01) == OK
    assert cs.do_step(0.01, 0.01) == OK


def test_model_exchange_refuses_co_simulation_calls(me):
    me.init()
    assert me.do_step(0.0, 0.01) == ERROR
    assert "fmi2DoStep: a Co-Simulation function, called on a Model Exchange instance" in me.last()


@pytest.mark.parametrize("kind", ["cs", "me"])
def test_states_and_parameters_are_fixed_after_initialisation(kind, request):
    raw = request.getfixturevalue(kind)
    assert raw.set_real(["petiole.damage"], [0.5]) == OK  # allowed before initialisation (initial = exact)
    assert raw.set_real(["branchStiffness"], [400.0]) == OK
    raw.init()
    assert raw.set_real(["petiole.damage"], [0.9]) == ERROR
    assert "fmi2SetReal: state petiole.damage can only be set before the end of initialization" in raw.last()
    assert raw.set_real(["branchStiffness"], [500.0]) == ERROR
    assert "fmi2SetReal: parameter branchStiffness is fixed after initialization" in raw.last()
    assert raw.set_real(["z"], [0.001]) == OK  # inputs stay settable
    assert raw.get_real([raw.vr["petiole.damage"], raw.vr["branchStiffness"]]) == (OK, [0.5, 400.0])


def test_a_refused_set_real_changes_nothing(cs):
    cs.init()
    assert cs.set_real(["z", "branchStiffness"], [0.002, 500.0]) == ERROR
    assert cs.get_real([cs.vr["z"]]) == (OK, [0.0])


def test_computed_variables_cannot_be_set(cs):
    assert cs.set_real(["Fz"], [1.0]) == ERROR
    assert "fmi2SetReal: value reference %d is computed by the model" % cs.vr["Fz"] in cs.last()


def test_get_real_on_boolean_references_is_an_error(cs, md):
    reals = {v.valueReference for v in md.modelVariables if v.type == "Real"}
    booleans = {v.name: v.valueReference for v in md.modelVariables if v.type == "Boolean"}
    assert set(booleans) == {"detached", "torn", "pulledOut"}
    assert not reals & set(booleans.values())  # value references are unique across types
    cs.init()
    for name, vr in booleans.items():
        assert cs.get_real([vr])[0] == ERROR
        assert f"fmi2GetReal: value reference {vr} is the Boolean {name}, not a Real" in cs.last()
    assert cs.get_bool(list(booleans)) == (OK, [False, False, False])


def test_instantiate_logs_real_text(unzipped, md):
    raw = Raw(unzipped, md, guid="{not-the-guid}")
    assert raw.c is None
    assert raw.messages == [f"fmi2Instantiate: GUID {{not-the-guid}} does not match the binary's {md.guid}"]
    assert "%s" not in raw.messages[0]


# ------------------------------------------------------------------------------------ the internal step
@pytest.mark.parametrize("step", [0.01, 1e-12, 0.0, -1e-3, np.nan, np.inf])
def test_internal_step_outside_its_declared_bounds_is_refused(cs, md, step):
    var = next(v for v in md.modelVariables if v.name == "internalStepSize")
    assert (float(var.min), float(var.max)) == (1e-6, 5e-4)
    assert cs.set_real(["internalStepSize"], [step]) == ERROR
    assert "internalStepSize" in cs.last() and ("outside [1e-06, 0.0005] s" in cs.last() or "not finite" in cs.last())
    cs.init()  # the default step stays
    assert cs.get_real([cs.vr["internalStepSize"]]) == (OK, [5e-4])


def test_internal_step_within_bounds_is_taken_and_then_fixed(cs):
    assert cs.set_real(["internalStepSize"], [1e-4]) == OK
    cs.init()
    assert cs.set_real(["internalStepSize"], [2e-4]) == ERROR
    assert "internalStepSize is fixed after initialization" in cs.last()
    assert cs.set_real(["internalStepSize"], [0.0]) == ERROR
    assert cs.get_real([cs.vr["internalStepSize"]]) == (OK, [1e-4])


@pytest.mark.parametrize("h", [1e4, 1e9, 1e300])
def test_an_absurd_communication_step_is_refused_without_overflow(cs, h):
    cs.init()
    assert cs.do_step(0.0, h) == ERROR
    assert "fmi2DoStep: communication step" in cs.last() and "internal steps" in cs.last()
    assert cs.do_step(0.0, 0.01) == OK  # nothing moved


@pytest.mark.parametrize("step", [1e-12, 0.01, 0.0, -1e-3, np.nan, True, "1e-4"])
def test_plant_refuses_an_internal_step_outside_the_bounds(fmu, step):
    with pytest.raises(InputError, match=r"Parameter `internal_step`: must be a number within \[1e-06, 0.0005\] s"):
        Plant(fmu, internal_step=step)


def test_plant_takes_an_internal_step_within_the_bounds(fmu):
    with Plant(fmu, internal_step=2.5e-4) as p:
        p.reset()
        p.step(0.01, 0.0, 0.001, 0.0, 0.0, 0.1, 0.0)
        assert np.isfinite(p.outputs()["Fz"])


# ------------------------------------------------------------------------------------ Model Exchange
def test_flags_change_only_at_events(me, md):
    # states in value-reference order are the continuous-state vector
    states = sorted((v.valueReference, v.name) for v in md.modelVariables
                    if v.causality == "local" and v.variability == "continuous" and v.initial == "exact")
    names = [n for _, n in states]
    assert md.numberOfEventIndicators >= 3
    me.init()
    assert me("fmi2EnterContinuousTimeMode") == OK
    n, nz = len(names), md.numberOfEventIndicators
    x = (ctypes.c_double * n)()
    assert me("fmi2GetContinuousStates", x, ctypes.c_size_t(n)) == OK
    z0 = (ctypes.c_double * nz)()
    assert me("fmi2GetEventIndicators", z0, ctypes.c_size_t(nz)) == OK
    x[names.index("petiole.damage")] = 1.5  # past the break, as an integrator's trial point could be
    assert me("fmi2SetContinuousStates", x, ctypes.c_size_t(n)) == OK
    z1 = (ctypes.c_double * nz)()
    assert me("fmi2GetEventIndicators", z1, ctypes.c_size_t(nz)) == OK
    assert any(a * b < 0 for a, b in zip(z0, z1))  # an indicator changed sign ...
    assert me.get_bool(["detached"]) == (OK, [False])  # ... but the flag holds until the event
    assert me("fmi2EnterEventMode") == OK

    class EventInfo(ctypes.Structure):
        _fields_ = [("newDiscreteStatesNeeded", ctypes.c_int), ("terminateSimulation", ctypes.c_int),
                    ("nominalsOfContinuousStatesChanged", ctypes.c_int),
                    ("valuesOfContinuousStatesChanged", ctypes.c_int), ("nextEventTimeDefined", ctypes.c_int),
                    ("nextEventTime", ctypes.c_double)]

    event = EventInfo()
    assert me("fmi2NewDiscreteStates", ctypes.byref(event)) == OK
    assert event.newDiscreteStatesNeeded == 0
    assert me.get_bool(["detached"]) == (OK, [True])


def _continuous_inputs(monkeypatch):
    """Make fmpy's CVode wrapper set the inputs at every right-hand-side evaluation.

    fmpy 0.3.32 sets Model Exchange inputs in its root function only (and at output points), so between two
    of its checks the inputs stand still; with event indicators that is once per CVode step, which on this
    stiff plant drives CVode to microsecond steps. Setting them in the right-hand side too is what an
    importer is meant to do with continuous inputs.
    """
    import fmpy.sundials

    rhs = fmpy.sundials.CVodeSolver.f

    def f(self, t, y, ydot, user_data):
        self.input.apply(t)
        return rhs(self, t, y, ydot, user_data)

    monkeypatch.setattr(fmpy.sundials.CVodeSolver, "f", f)


#: Output interval (s) at which the README states the Model Exchange and Co-Simulation forces agree.
ME_INTERVAL = 0.01
#: Agreement of Fy, Fz, Mx (N, N m) at that interval: measured at most 6.2e-4 over the three scenarios.
ME_FORCE_TOL = 2e-3

SCENARIOS = {
    "oritsumi": dict(y_rate=-0.01, z_rate=0.008, theta_rate=0.8, params={}, flag="detached"),
    "diagonal": dict(y_rate=0.012, z_rate=0.006, theta_rate=0.0, params={}, flag="torn"),
    "vertical": dict(y_rate=0.0, z_rate=0.02, theta_rate=0.0, flag="pulledOut",
                     params=dict(branchStiffness=900.0, petioleTensileStrength=12.0, bladeTearEnergy=1.0)),
}


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_model_exchange_forces_agree_with_co_simulation(fmu, monkeypatch, name):
    import fmpy

    sc, t_end, dt = SCENARIOS[name], 3.0, 1e-3
    t = np.arange(0.0, t_end + dt / 2, dt)
    with Plant(fmu) as plant:
        cs = plant.run(t, sc["y_rate"] * t, sc["z_rate"] * t, sc["theta_rate"] * t, **sc["params"])
    tt = np.arange(0.0, t_end + ME_INTERVAL / 2, ME_INTERVAL)
    sig = np.zeros(tt.size, dtype=[("time", float), ("y", float), ("z", float), ("thetaX", float), ("dz", float)])
    sig["time"], sig["y"], sig["z"] = tt, sc["y_rate"] * tt, sc["z_rate"] * tt
    sig["thetaX"], sig["dz"] = sc["theta_rate"] * tt, sc["z_rate"]
    _continuous_inputs(monkeypatch)
    me = fmpy.simulate_fmu(str(fmu), fmi_type="ModelExchange", stop_time=t_end, output_interval=ME_INTERVAL,
                           input=sig, start_values=sc["params"], relative_tolerance=1e-6, validate=False,
                           output=["Fy", "Fz", "Mx", "detached", "torn", "pulledOut"])
    # the event itself, located by CVode's root finder, within 2 ms of the Co-Simulation step that shows it
    flag = sc["flag"]
    assert abs(me["time"][np.argmax(me[flag])] - t[np.argmax(cs[flag])]) <= 2e-3
    # the regular output points only (fmpy also records the events), after t = 0 (where the Co-Simulation
    # record precedes the first inputs)
    k = np.round(me["time"] / ME_INTERVAL)
    me = me[(np.abs(me["time"] - k * ME_INTERVAL) < 1e-9) & (me["time"] > 0)]
    _, first = np.unique(np.round(me["time"] / ME_INTERVAL), return_index=True)
    me = me[first]
    assert me.size == tt.size - 1
    at = np.round(me["time"] / dt).astype(int)
    for out in ("Fy", "Fz", "Mx"):
        assert np.max(np.abs(me[out] - cs[out][at])) <= ME_FORCE_TOL, out
    for flag in ("detached", "torn", "pulledOut"):
        np.testing.assert_array_equal(me[flag], cs[flag][at])
    assert me[sc["flag"]].any()


# ------------------------------------------------------------------------------------ the stamp and build
def _rewrite(src, dst, replace=None, add=None):
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if replace and item.filename in replace:
                data = replace[item.filename]
            zout.writestr(item, data)
        for name, data in (add or {}).items():
            zout.writestr(name, data)
    return dst


def test_check_passes_on_a_fresh_build(fmu):
    stamp = check_fmu(fmu)
    assert stamp["members_sha256"]["binaries/linux64/LeafOnBranch.so"]
    assert set(stamp["build"]) >= {"c_layer_sha256", "build_code_sha256", "casadi", "pymoca", "cc"}


@pytest.mark.parametrize("member", ["binaries/linux64/LeafOnBranch.so", "modelDescription.xml",
                                    "sources/fmi2_cosim.c"])
def test_a_modified_member_fails_the_check(fmu, tmp_path, member):
    bad = _rewrite(fmu, tmp_path / "LeafOnBranch.fmu", replace={member: b"\x7fELF garbage"})
    with pytest.raises(FMUError, match=rf"FMU invalid: .*{member} has sha256 .* its build stamp records"):
        check_fmu(bad, validate=False)


def test_an_added_member_fails_the_check(fmu, tmp_path):
    bad = _rewrite(fmu, tmp_path / "LeafOnBranch.fmu", add={"binaries/linux64/extra.so": b"x"})
    with pytest.raises(FMUError, match="holds binaries/linux64/extra.so, which its build stamp does not list"):
        check_fmu(bad, validate=False)


def test_a_stamp_without_member_hashes_is_stale(fmu, tmp_path):
    old = b'{"model": "TeaPlucking.LeafOnBranch", "modelica_sha256": "x", "layer_sha256": "y"}'
    bad = _rewrite(fmu, tmp_path / "LeafOnBranch.fmu", replace={"resources/build.json": old})
    with pytest.raises(FMUError, match="FMU stale: .*older format"):
        check_fmu(bad, validate=False)


def test_a_change_to_the_build_code_makes_the_fmu_stale(fmu, tmp_path, monkeypatch):
    src = fmu_build.default_source_dir()
    here = tmp_path / "modelica"
    shutil.copytree(fmu_build._HERE, here)
    monkeypatch.setattr(fmu_build, "_HERE", here)
    explicit = here / "explicit.py"
    text = explicit.read_text()
    # documentation does not count ...
    explicit.write_text(text.replace('"""Solve a flat Modelica DAE', '"""Solve, explicitly, a flat Modelica DAE', 1)
                        + "\n# a comment\n")
    check_fmu(fmu, source_dir=src, validate=False)
    # ... code does
    assert 'opts = {"cse": True}' in text
    explicit.write_text(text.replace('opts = {"cse": True}', 'opts = {"cse": False}', 1))
    with pytest.raises(FMUError, match="FMU stale: .*build_code_sha256"):
        check_fmu(fmu, source_dir=src, validate=False)


@pytest.mark.parametrize("tool", ["casadi", "pymoca", "cc"])
def test_another_toolchain_makes_the_fmu_stale(fmu, monkeypatch, tool):
    inputs = fmu_build.build_inputs()
    monkeypatch.setattr(fmu_build, "build_inputs", lambda: dict(inputs, **{tool: "9.9.9"}))
    with pytest.raises(FMUError, match=f"FMU stale: .*{tool} .* -> 9.9.9"):
        check_fmu(fmu, validate=False)
    check_fmu(fmu, validate=False, toolchain=False)  # an intact FMU built elsewhere still runs


def test_two_builds_give_the_same_bytes(fmu, tmp_path):
    again = build_fmu(out=tmp_path / "LeafOnBranch.fmu")
    assert again.read_bytes() == fmu.read_bytes()


def test_only_the_fmi_functions_are_exported(unzipped):
    so = unzipped / "binaries" / "linux64" / "LeafOnBranch.so"
    dll = ctypes.CDLL(str(so))
    assert hasattr(dll, "fmi2DoStep") and hasattr(dll, "fmi2GetEventIndicators")
    for private in ("tea_rhs", "tea_algebraics", "tea_events", "model_fmax", "eval_rhs"):
        assert not hasattr(dll, private), private
    if shutil.which("nm"):
        out = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True, check=True)
        names = [line.split()[-1] for line in out.stdout.splitlines() if line.strip()]
        assert names and all(n.startswith("fmi2") for n in names), [n for n in names if not n.startswith("fmi2")]


# ------------------------------------------------------------------------------------ the Plant
def _mappings(name):
    with open("/proc/self/maps") as f:
        return sum(name in line for line in f)


def test_unclosed_plants_free_their_instance_and_library(fmu, tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # private: other programs share the usual one
    gc.collect()
    before = _mappings("LeafOnBranch.so")
    for _ in range(200):
        p = Plant(fmu)
        p.reset()
        p.step(0.01, 0.0, 0.001, 0.0, 0.0, 0.1, 0.0)
        del p  # never closed
    gc.collect()
    assert _mappings("LeafOnBranch.so") - before <= 10
    assert os.listdir(tmp_path) == []


def test_run_gives_what_stepping_gives(fmu):
    rng = np.random.default_rng(3)
    t = np.cumsum(np.r_[0.0, rng.uniform(0.004, 0.016, 300)])
    th, z = 0.5 * t, 0.005 * t
    y = -0.01 * th
    with Plant(fmu) as p:
        res = p.run(t, y, z, th)
        p.reset()
        rows, flags = [p.read_outputs().copy()], [p.read_flags()]
        dt = np.diff(t)
        rates = [np.diff(a) / dt for a in (y, z, th)]
        for i in range(dt.size):
            p.step(dt[i], y[i], z[i], th[i], rates[0][i], rates[1][i], rates[2][i])
            rows.append(p.read_outputs().copy())
            flags.append(p.read_flags())
        assert p.time == pytest.approx(t[-1], abs=1e-12)
    rows, flags = np.array(rows), np.array(flags)
    for k, name in enumerate(p.signals.outputs):
        np.testing.assert_array_equal(res[name], rows[:, k])
    for k, name in enumerate(p.signals.flags):
        np.testing.assert_array_equal(res[name], flags[:, k])


def test_run_reports_the_failing_step(fmu):
    t = np.linspace(0.0, 1.0, 11)
    with Plant(fmu) as p:
        p.reset()
        p.step(0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        with pytest.raises(FMICallError, match="fmi2DoStep failed with status 3.*communication step 1e\\+09"):
            p.step(1e9, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        assert p.time == pytest.approx(0.1)  # the clock stays at the failing step's start
        assert p.run(t, 0 * t, 0.001 * t, 0 * t)["Fz"].shape == (11,)
