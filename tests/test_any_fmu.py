"""The plant layer takes any FMU: one built here from another Modelica model through the project's own build,
and three written in C against the FMI 2.0 headers (shapes of the Reference FMUs Dahlquist, Feedthrough and
BouncingBall: no inputs and one state, many inputs and outputs, events), each checked against its analytic or
scipy solution through :class:`Plant`, :class:`SignalMap` and :class:`OutcomeRules`."""

import shutil
import subprocess
import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid, solve_ivp

from tea_cosim.cosim import CoSimulation, StopCondition, TrajectoryReference, step_size_study
from tea_cosim.errors import FMUError, InputError
from tea_cosim.outcome import EventRule, Outcome, OutcomeRules
from tea_cosim.plant import Plant, SignalMap, SignalMapError

# ------------------------------------------------------------------------------- a Modelica model, our build
SPRINGS_MO = """within ;
package Springs "A second plant for tea_cosim's tests: a mass on a spring whose base the hand moves"
  model MassSpringDamper "A mass on a spring and damper; the spring's base follows a position input"
    parameter Real m(unit="kg", min=1e-3) = 0.5 "Mass";
    parameter Real k(unit="N/m", min=0) = 200 "Spring stiffness";
    parameter Real c(unit="N.s/m", min=0) = 2 "Damping to the ground";
    parameter Real limit(unit="m") = 0.012 "Displacement of the mass that raises the flag";
    input Real u(unit="m", start=0) "Position of the spring's base";
    output Real position(unit="m") "Position of the mass";
    output Real F(unit="N") "Force of the spring on its base";
    output Boolean over "The mass is beyond the limit";
    Real x(unit="m", start=0, fixed=true) "Position of the mass (state)";
    Real v(unit="m/s", start=0, fixed=true) "Velocity of the mass";
  equation
    der(x) = v;
    m*der(v) = k*(u - x) - c*v;
    position = x;
    F = k*(x - u);
    over = x >= limit;
  end MassSpringDamper;
end Springs;
"""
MSD = dict(m=0.5, k=200.0, c=2.0, limit=0.012)


@pytest.fixture(scope="session")
def msd_fmu(tmp_path_factory):
    """The mass-spring-damper FMU, built once per session by tea_cosim.modelica.build_fmu (about 1 s)."""
    from tea_cosim.modelica.build import build_fmu

    root = tmp_path_factory.mktemp("springs")
    (root / "Springs").mkdir()
    (root / "Springs" / "package.mo").write_text(SPRINGS_MO)
    return build_fmu(source_dir=root / "Springs", out=root / "MassSpringDamper.fmu",
                     model_name="Springs.MassSpringDamper")


def msd_solution(t, u_of_t, m=0.5, k=200.0, c=2.0):
    """x(t) of m x'' = k (u - x) - c x' from rest, by scipy at tight tolerances."""
    sol = solve_ivp(lambda s, y: [y[1], (k * (u_of_t(s) - y[0]) - c * y[1]) / m], (t[0], t[-1]), [0.0, 0.0],
                    t_eval=t, rtol=1e-11, atol=1e-13, max_step=1e-3)
    return sol.y[0]


def test_built_fmu_opens_with_every_signal_by_name(msd_fmu):
    with Plant(msd_fmu) as plant:
        assert plant.signals == SignalMap.generic(inputs=("u",), outputs=("position", "F"), flags=("over",))
        assert {n: plant.parameter_defaults[n] for n in MSD} == MSD
        assert plant.model_description_unit("F") == "N"


def test_built_fmu_follows_a_driven_base_like_scipy(msd_fmu):
    t = np.arange(0, 1.5, 0.01)
    u = 0.01 * np.clip(t / 0.05, 0, 1)  # a quick ramp to 1 cm, then held
    with Plant(msd_fmu) as plant:
        res = plant.run_inputs(t, {"u": u}, k=150.0)
    x = msd_solution(t, lambda s: np.interp(s, t, u), k=150.0)
    print("max |x - scipy| (m):", np.max(np.abs(res["position"] - x)))
    assert np.max(np.abs(res["position"] - x)) < 1e-8  # the FMU's 0.5 ms RK4 against scipy at 1e-11
    np.testing.assert_allclose(res["F"], 150.0 * (x - u), atol=2e-5)
    np.testing.assert_array_equal(res["over"], res["position"] >= MSD["limit"])
    assert res["over"].any() and not res["over"][0]  # the overshoot passes the 12 mm limit


def test_built_fmu_in_the_co_simulation_with_its_own_rules(msd_fmu):
    # the robot lifts the spring's base: its vertical pose drives u, the spring's force is the arm's Fz
    signals = SignalMap(pose=(None, "u", None), pose_rate=(None, None, None), outputs=("position", "F"),
                        wrench=(None, "F", None), flags=("over",))
    rules = OutcomeRules(events=(EventRule("over", "success"),), force="F", force_sign=1.0, quality=None)
    ref = TrajectoryReference([0.0, 0.3], [[0.0, 0.0, 0.0], [0.0, 0.015, 0.0]])
    with Plant(msd_fmu, signals=signals) as plant:
        cosim = CoSimulation(plant=plant, rules=rules)
        rec = cosim.run(ref, random_state=0, stop=StopCondition(on_flags=("over",), after_event=0.2, hold=1.0))
        rows = step_size_study(ref, steps=(0.005, 0.01), plant=plant, arm=cosim.arm, rules=rules)
    d = rec.data
    assert rec.rules is rules and rec.stop_reason == "over" and rec.outcome == Outcome.SUCCESS
    assert rec.quality is None
    assert set(d) >= {"position", "F", "over", "measured_Fy", "measured_F", "measured_Mx"}
    assert rec.units["F"] == "N" and rec.units["measured_F"] == "N"
    # the plant saw the arm's vertical pose, linear between the recorded samples
    x = msd_solution(d["time"], lambda s: np.interp(s, d["time"], d["pose_z"]))
    print("co-simulation: max |x - scipy| (m):", np.max(np.abs(d["position"] - x)))
    assert np.max(np.abs(d["position"] - x)) < 1e-8
    name, t_event = rec.first_event
    assert name == "over" and t_event == pytest.approx(d["time"][np.argmax(x >= MSD["limit"])])
    assert d["time"][-1] == pytest.approx(t_event + 0.2)
    assert [r["outcome"] for r in rows] == ["success", "success"]
    assert rows[1]["peak_pull"] == pytest.approx(np.max(d["F"]))
    assert abs(rows[0]["event_time"] - rows[1]["event_time"]) <= 0.011


def test_built_fmu_refuses_names_it_lacks(msd_fmu):
    with pytest.raises(SignalMapError, match=r"^Parameter `signals`: MassSpringDamper.fmu has no input named "
                                             r"'z' \(SignalMap names it\); its Real inputs are u$"):
        Plant(msd_fmu, signals=SignalMap(pose=(None, "z", None), pose_rate=(None,) * 3, outputs=("F",),
                                         wrench=(None, "F", None), flags=()))
    with pytest.raises(InputError, match=r"^Parameter `rules`: event outputs \['torn', 'detached', 'pulledOut'\] "
                                         r"are not among the plant's outputs \(position, F, over\)"):
        with Plant(msd_fmu) as plant:
            CoSimulation(plant=plant)  # the leaf's rules do not fit this FMU


# ---------------------------------------------------------------------------------- FMUs written in C
C_SOURCE = r"""/* Three small FMI 2.0 Co-Simulation FMUs, one per MODEL_* macro, for tea_cosim's plant-layer tests:
 * shapes of the Modelica Association's Reference FMUs, written here since those cannot be downloaded. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

#if defined(MODEL_DAHLQUIST)
/* der(x) = -k x: no inputs, one state; advanced exactly, x(t) = x0 exp(-k t) */
enum { X, K, X0, NR };
enum { NB = 0 };
static const double START[NR] = {1.0, 1.0, 1.0};
static int is_param(unsigned vr) { return vr == K || vr == X0; }
static int is_input(unsigned vr) { (void)vr; return 0; }
#elif defined(MODEL_FEEDTHROUGH)
/* three inputs passed through a gain, the integral of the first, and a Boolean of its sign */
enum { U1, U2, U3, Y1, Y2, Y3, INT1, GAIN, NR };
enum { POSITIVE, NB };
static const double START[NR] = {0, 0, 0, 0, 0, 0, 0, 2.0};
static int is_param(unsigned vr) { return vr == GAIN; }
static int is_input(unsigned vr) { return vr <= U3; }
#elif defined(MODEL_BOUNCINGBALL)
/* a ball falling from h0 and bouncing with restitution e: events located exactly inside fmi2DoStep */
enum { H, V, G, E, H0, BOUNCES, NR };
enum { BOUNCED, NB };
static const double START[NR] = {1.0, 0.0, 9.81, 0.7, 1.0, 0.0};
static int is_param(unsigned vr) { return vr == G || vr == E || vr == H0; }
static int is_input(unsigned vr) { (void)vr; return 0; }
#else
#error "define one of MODEL_DAHLQUIST, MODEL_FEEDTHROUGH, MODEL_BOUNCINGBALL"
#endif

enum { INSTANTIATED, INITIALIZING, RUNNING, TERMINATED };

typedef struct {
    fmi2CallbackFunctions cb;
    char name[64];
    double r[NR], dr[NR];
    int b[NB + 1];
    double time;
    int state;
} Inst;

static fmi2Status fail(Inst *m, const char *msg) {
    if (m->cb.logger) m->cb.logger(m->cb.componentEnvironment, m->name, fmi2Error, "error", msg);
    return fmi2Error;
}

static void update(Inst *m) {
#if defined(MODEL_FEEDTHROUGH)
    m->r[Y1] = m->r[GAIN] * m->r[U1];
    m->r[Y2] = m->r[GAIN] * m->r[U2];
    m->r[Y3] = m->r[GAIN] * m->r[U3];
    m->b[POSITIVE] = m->r[U1] > 0;
#elif defined(MODEL_BOUNCINGBALL)
    m->b[BOUNCED] = m->r[BOUNCES] >= 1;
#else
    (void)m;
#endif
}

static void advance(Inst *m, double h) {
#if defined(MODEL_DAHLQUIST)
    m->r[X] *= exp(-m->r[K] * h);
#elif defined(MODEL_FEEDTHROUGH)
    /* the inputs ramp with their derivatives over the step: the integral is exact for a linear input */
    m->r[INT1] += m->r[U1] * h + 0.5 * m->dr[U1] * h * h;
    m->r[U1] += m->dr[U1] * h; m->r[U2] += m->dr[U2] * h; m->r[U3] += m->dr[U3] * h;
#elif defined(MODEL_BOUNCINGBALL)
    double left = h, g = m->r[G];
    while (left > 0) {
        double hh = m->r[H], v = m->r[V];
        /* time to reach h = 0: the positive root of hh + v t - g t^2 / 2 */
        double t_hit = (v + sqrt(v * v + 2 * g * hh)) / g;
        if (hh <= 0 && v < 1e-6) { m->r[H] = 0; m->r[V] = 0; break; }  /* at rest: no more bounces */
        if (t_hit > left) {
            m->r[H] = hh + v * left - 0.5 * g * left * left;
            m->r[V] = v - g * left;
            break;
        }
        m->r[H] = 0;
        m->r[V] = -m->r[E] * (v - g * t_hit);
        m->r[BOUNCES] += 1;
        left -= t_hit;
    }
#endif
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)c; (void)on; (void)n; (void)cats; return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    (void)location; (void)visible; (void)logging;
    if (type != fmi2CoSimulation || strcmp(guid, GUID) != 0) return NULL;
    Inst *m = calloc(1, sizeof(Inst));
    if (!m) return NULL;
    m->cb = *cb;
    snprintf(m->name, sizeof m->name, "%s", name ? name : "");
    memcpy(m->r, START, sizeof m->r);
    m->state = INSTANTIATED;
    return m;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDefined, fmi2Real stop) {
    Inst *m = c; (void)tolDefined; (void)tol; (void)stopDefined; (void)stop;
    if (m->state != INSTANTIATED) return fail(m, "fmi2SetupExperiment: only after instantiation or reset");
    m->time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Inst *m = c;
    if (m->state != INSTANTIATED) return fail(m, "fmi2EnterInitializationMode: not instantiated");
    m->state = INITIALIZING;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Inst *m = c;
    if (m->state != INITIALIZING) return fail(m, "fmi2ExitInitializationMode: not initializing");
#if defined(MODEL_DAHLQUIST)
    m->r[X] = m->r[X0];
#elif defined(MODEL_BOUNCINGBALL)
    m->r[H] = m->r[H0]; m->r[V] = 0; m->r[BOUNCES] = 0;
#endif
    update(m);
    m->state = RUNNING;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Inst *m = c;
    if (m->state != RUNNING) return fail(m, "fmi2Terminate: not running");
    m->state = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Inst *m = c;
    memcpy(m->r, START, sizeof m->r);
    memset(m->dr, 0, sizeof m->dr);
    memset(m->b, 0, sizeof m->b);
    m->time = 0;
    m->state = INSTANTIATED;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Inst *m = c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= NR) return fail(m, "fmi2GetReal: unknown value reference");
        value[i] = m->r[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    Inst *m = c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= NB) return fail(m, "fmi2GetBoolean: unknown value reference");
        value[i] = m->b[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Inst *m = c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= NR) return fail(m, "fmi2SetReal: unknown value reference");
        if (is_param(vr[i]) && m->state != INSTANTIATED && m->state != INITIALIZING)
            return fail(m, "fmi2SetReal: parameters are fixed after initialization");
        if (!is_param(vr[i]) && !is_input(vr[i])) return fail(m, "fmi2SetReal: not a parameter or input");
        m->r[vr[i]] = value[i];
    }
    if (m->state == RUNNING) update(m);
    return fmi2OK;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    Inst *m = c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= NR || !is_input(vr[i]) || order[i] != 1) return fail(m, "fmi2SetRealInputDerivatives: bad call");
        m->dr[vr[i]] = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Inst *m = c; (void)noSetPrior;
    if (m->state != RUNNING) return fail(m, "fmi2DoStep: not initialized");
    if (!(h > 0) || fabs(t - m->time) > 1e-9 * (1 + fabs(t))) return fail(m, "fmi2DoStep: bad time or step");
    advance(m, h);
    memset(m->dr, 0, sizeof m->dr);  /* input derivatives hold for one step */
    m->time = t + h;
    update(m);
    return fmi2OK;
}

/* the rest of the FMI 2.0 interface: not used by these models */
/* (-Wall leaves unused parameters alone) */
#define UNSUPPORTED(c) return fail((Inst *)(c), "unsupported")
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) { UNSUPPORTED(c); }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) { UNSUPPORTED(c); }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) { UNSUPPORTED(c); }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) { UNSUPPORTED(c); }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) { UNSUPPORTED(c); }
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { UNSUPPORTED(c); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { UNSUPPORTED(c); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { UNSUPPORTED(c); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) { UNSUPPORTED(c); }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) { UNSUPPORTED(c); }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) { UNSUPPORTED(c); }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[],
                                        fmi2Real df[]) { UNSUPPORTED(c); }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer o[], fmi2Real v[]) { UNSUPPORTED(c); }
fmi2Status fmi2CancelStep(fmi2Component c) { UNSUPPORTED(c); }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) { UNSUPPORTED(c); }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) { UNSUPPORTED(c); }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) { UNSUPPORTED(c); }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) { UNSUPPORTED(c); }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) { UNSUPPORTED(c); }
"""

# name, value reference, type, causality, start, description
C_MODELS = {
    "Dahlquist": [("x", 0, "Real", "output", None, "the state"), ("k", 1, "Real", "parameter", 1.0, "rate"),
                  ("x0", 2, "Real", "parameter", 1.0, "initial state")],
    "Feedthrough": [("u1", 0, "Real", "input", 0.0, ""), ("u2", 1, "Real", "input", 0.0, ""),
                    ("u3", 2, "Real", "input", 0.0, ""), ("y1", 3, "Real", "output", None, "gain u1"),
                    ("y2", 4, "Real", "output", None, "gain u2"), ("y3", 5, "Real", "output", None, "gain u3"),
                    ("int1", 6, "Real", "output", None, "integral of u1"),
                    ("gain", 7, "Real", "parameter", 2.0, ""), ("positive", 0, "Boolean", "output", None, "u1 > 0")],
    "BouncingBall": [("h", 0, "Real", "output", None, "height"), ("v", 1, "Real", "output", None, "velocity"),
                     ("g", 2, "Real", "parameter", 9.81, ""), ("e", 3, "Real", "parameter", 0.7, "restitution"),
                     ("h0", 4, "Real", "parameter", 1.0, "initial height"),
                     ("bounces", 5, "Real", "output", None, "bounces so far"),
                     ("bounced", 0, "Boolean", "output", None, "at least one bounce")],
}


def _model_description(name, guid, variables):
    rows, outputs = [], []
    for i, (var, vr, kind, causality, start, description) in enumerate(variables, start=1):
        variability = {"parameter": "fixed"}.get(causality, "discrete" if kind == "Boolean" else "continuous")
        attrs = f"name={quoteattr(var)} valueReference=\"{vr}\" description={quoteattr(description)} " \
                f"causality=\"{causality}\" variability=\"{variability}\""
        if causality == "parameter":
            attrs += " initial=\"exact\""
        if causality == "output":
            outputs.append(i)
        value = f"<{kind}" + (f" start=\"{start!r}\"" if start is not None else "") + "/>"
        rows.append(f"    <ScalarVariable {attrs}>{value}</ScalarVariable>\n")
    unknowns = "".join(f"      <Unknown index=\"{i}\"/>\n" for i in outputs)
    return (
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
        f"<fmiModelDescription fmiVersion=\"2.0\" modelName=\"{name}\" guid=\"{guid}\" "
        "numberOfEventIndicators=\"0\">\n"
        f"  <CoSimulation modelIdentifier=\"{name}\" canHandleVariableCommunicationStepSize=\"true\" "
        "canInterpolateInputs=\"true\"/>\n"
        "  <ModelVariables>\n" + "".join(rows) + "  </ModelVariables>\n"
        "  <ModelStructure>\n    <Outputs>\n" + unknowns + "    </Outputs>\n"
        "    <InitialUnknowns>\n" + unknowns + "    </InitialUnknowns>\n  </ModelStructure>\n"
        "</fmiModelDescription>\n"
    )


@pytest.fixture(scope="session")
def c_fmus(tmp_path_factory):
    """Dahlquist, Feedthrough and BouncingBall FMUs: compiled with gcc against fmpy's FMI 2.0 headers."""
    import fmpy

    if shutil.which("gcc") is None:
        pytest.fail("gcc is needed to build the test FMUs")
    root = tmp_path_factory.mktemp("c_fmus")
    (root / "small.c").write_text(C_SOURCE)
    headers = Path(fmpy.__file__).parent / "c-code"
    fmus = {}
    for name, variables in C_MODELS.items():
        guid = "{tea-cosim-test-" + name.lower() + "}"
        folder = root / name
        (folder / "binaries" / "linux64").mkdir(parents=True)
        cmd = ["gcc", "-shared", "-fPIC", "-O2", "-std=c99", "-Wall", "-Werror", "-Wno-type-limits",
               "-I", str(headers), f"-DMODEL_{name.upper()}", f"-DGUID=\"{guid}\"", str(root / "small.c"),
               "-o", str(folder / "binaries" / "linux64" / f"{name}.so"), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        (folder / "modelDescription.xml").write_text(_model_description(name, guid, variables))
        fmus[name] = root / f"{name}.fmu"
        with zipfile.ZipFile(fmus[name], "w") as zf:
            for path in sorted(p for p in folder.rglob("*") if p.is_file()):
                zf.write(path, path.relative_to(folder).as_posix())
    return fmus


def test_dahlquist_no_inputs_one_state(c_fmus):
    with Plant(c_fmus["Dahlquist"]) as plant:
        assert plant.signals.inputs == () and plant.signals.outputs == ("x",) and plant.signals.flags == ()
        t = np.arange(0, 2.0, 0.01)
        res = plant.run_inputs(t, k=2.0, x0=1.5)
        np.testing.assert_allclose(res["x"], 1.5 * np.exp(-2.0 * t), rtol=1e-12)
        # the hand's step drives nothing here, and a reset starts the same trial again
        plant.reset(k=0.5)
        for _ in range(100):
            plant.step(0.01, 0.01, 0.02, 0.3)
        assert plant.outputs() == {"x": pytest.approx(np.exp(-0.5))}
        assert plant.read_flags() == ()


def test_feedthrough_many_inputs_by_name(c_fmus):
    signals = SignalMap.generic(inputs=("u3", "u1", "u2"), outputs=("int1", "y1", "y2", "y3"), flags=("positive",))
    t = np.arange(0, 1.0, 0.01)
    u1, u2, u3 = np.sin(2 * np.pi * t), 0.5 * t, -np.ones_like(t)
    with Plant(c_fmus["Feedthrough"], signals=signals) as plant:
        res = plant.run_inputs(t, {"u1": u1, "u2": u2, "u3": u3}, gain=3.0)
        # each step ramps the inputs to the next sample: the outputs are the gain times that sample
        for y, u in (("y1", u1), ("y2", u2), ("y3", u3)):
            np.testing.assert_allclose(res[y][1:], 3.0 * u[1:], atol=1e-12)
        np.testing.assert_allclose(res["int1"], cumulative_trapezoid(u1, t, initial=0.0), atol=1e-12)
        np.testing.assert_array_equal(res["positive"], res["y1"] > 0)
        # values in the map's order (u3, u1, u2), an input left out keeps its value, no rates: inputs held
        # over the step; reset() is back at the default gain 2
        plant.reset()
        plant.step_inputs(0.5, [1.0, 2.0, 3.0])
        plant.step_inputs(0.5, {"u1": 4.0})
        out = plant.outputs()
        assert (out["y1"], out["y2"], out["y3"]) == (8.0, 6.0, 2.0) and out["positive"]
        assert out["int1"] == pytest.approx(0.5 * 2.0 + 0.5 * 4.0)


def _bouncing_ball(t, g=9.81, e=0.7, h0=1.0):
    """Height and bounce count of the ball at times ``t``, from the bounce times in closed form."""
    impacts, speeds = [np.sqrt(2 * h0 / g)], [np.sqrt(2 * g * h0)]
    while impacts[-1] < t[-1]:
        speeds.append(e * speeds[-1])
        impacts.append(impacts[-1] + 2 * speeds[-1] / g)
    h, n = np.empty_like(t), np.zeros(t.size)
    for i, s in enumerate(t):
        k = int(np.searchsorted(impacts, s, side="right"))  # bounces before s
        n[i] = k
        h[i] = h0 - 0.5 * g * s**2 if k == 0 else speeds[k] * (s - impacts[k - 1]) - 0.5 * g * (s - impacts[k - 1])**2
    return h, n, impacts


def test_bouncing_ball_events_inside_the_fmu(c_fmus):
    rules = OutcomeRules(events=(EventRule("bounces", "failure", threshold=3), EventRule("bounced", "success")),
                         force="v", force_sign=1.0, quality=None)
    t = np.arange(0, 2.0, 0.01)
    with Plant(c_fmus["BouncingBall"]) as plant:
        assert plant.signals.flags == ("bounced",) and plant.signals.inputs == ()
        res = plant.run_inputs(t, e=0.7)
    h, n, impacts = _bouncing_ball(t, e=0.7)
    np.testing.assert_allclose(res["h"], h, atol=1e-9)
    np.testing.assert_array_equal(res["bounces"], n)
    assert rules.first_event(res) == ("bounced", pytest.approx(t[np.argmax(t >= impacts[0])]))
    assert rules.outcome(res) == Outcome.FAILURE  # the third bounce outranks the first
    assert rules.event_times(res)["bounces"] == pytest.approx(t[np.argmax(t >= impacts[2])])
    assert rules.peak_force(res) == pytest.approx(np.max(res["v"]))
    assert np.max(res["h"][t > impacts[0]]) == pytest.approx(0.7**2 * 1.0, rel=1e-3)  # bounce height e^2 h0


# --------------------------------------------------------------------------------------- the map, checked
@pytest.mark.parametrize("signals, match", [
    (SignalMap.generic(inputs=("u4",)), r"has no input named 'u4' \(SignalMap names it\); its Real inputs are "
                                        r"u1, u2, u3$"),
    (SignalMap.generic(inputs=("y1",)), r"has no input named 'y1' \('y1' is an output\)"),
    (SignalMap.generic(inputs=("gain",)), r"has no input named 'gain' \('gain' is a parameter\)"),
    (SignalMap.generic(outputs=("u1",)), r"has no output named 'u1' \('u1' is an input\); its Real outputs are "
                                         r"y1, y2, y3, int1$"),
    (SignalMap.generic(outputs=("positive",)), r"has no output named 'positive' \('positive' is a Boolean output\)"),
    (SignalMap.generic(flags=("y1",)), r"has no Boolean output named 'y1' \('y1' is a Real output\); its Boolean "
                                       r"outputs are positive$"),
])
def test_a_map_that_does_not_fit_the_fmu_is_refused(c_fmus, signals, match):
    with pytest.raises(SignalMapError, match=r"^Parameter `signals`: Feedthrough.fmu " + match):
        Plant(c_fmus["Feedthrough"], signals=signals)
    # a SignalMapError is both a bad parameter and an FMU without the variable
    assert issubclass(SignalMapError, InputError) and issubclass(SignalMapError, FMUError)


@pytest.mark.parametrize("make, match", [
    (lambda: SignalMap.generic(inputs=("u1", "u2", "u1")), r"inputs name \['u1'\] more than once"),
    (lambda: SignalMap.generic(outputs=("y1", "y1")), r"outputs and flags name \['y1'\] more than once"),
    (lambda: SignalMap.generic(outputs=("y1",), flags=("y1",)), r"outputs and flags name \['y1'\] more than once"),
    (lambda: SignalMap(pose=("y", "y", "thetaX")), r"pose and pose_rate name \['y'\] more than once"),
    (lambda: SignalMap(pose_rate=("y", None, None)), r"pose and pose_rate name \['y'\] more than once"),
    (lambda: SignalMap(wrench=("Fz", "Fz", None)), r"wrench name \['Fz'\] more than once"),
    (lambda: SignalMap(pose=("y", "z")), r"pose, pose_rate and wrench each need 3 entries"),
    (lambda: SignalMap(pose=("y", "z", "thetaX"), inputs=("y", "z")), r"pose inputs \['thetaX', 'dz'\] are not "
                                                                      r"among `inputs`"),
    (lambda: SignalMap.generic(inputs="u1"), r"inputs must be a tuple of names, got 'u1'"),
    (lambda: SignalMap.generic(inputs=("u1", None)), r"inputs must hold non-empty variable names, got None"),
    (lambda: SignalMap.generic(outputs=("",)), r"outputs must hold non-empty variable names"),
    (lambda: SignalMap(pose=("y", 3, "thetaX")), r"pose must hold non-empty variable names or None, got 3"),
])
def test_a_malformed_map_is_refused(make, match):
    with pytest.raises(InputError, match=r"^Parameter `signals`: " + match):
        make()


def test_generic_stepping_refuses_bad_values(c_fmus):
    with Plant(c_fmus["Feedthrough"], signals=SignalMap.generic(inputs=("u1", "u2"))) as plant:
        with pytest.raises(FMUError, match="before Plant.reset"):
            plant.step_inputs(0.1, {"u1": 1.0})
        plant.reset()
        with pytest.raises(InputError, match=r"^Parameter `values`: \['u3'\] are not inputs of the signal map; "
                                             r"its inputs are u1, u2$"):
            plant.step_inputs(0.1, {"u3": 1.0})
        with pytest.raises(InputError, match=r"^Parameter `values`: expected shape \(2,\) in the order"):
            plant.step_inputs(0.1, [1.0, 2.0, 3.0])
        with pytest.raises(InputError, match=r"^Parameter `values`: input 'u1' must be finite, got nan"):
            plant.step_inputs(0.1, {"u1": float("nan")})
        with pytest.raises(InputError, match=r"^Parameter `rates`: input 'u2' expects a number, got 'fast'"):
            plant.step_inputs(0.1, rates={"u2": "fast"})
        for dt in (0.0, -0.1, float("inf"), True):
            with pytest.raises(InputError, match=r"^Parameter `dt`: must be a finite number > 0"):
                plant.step_inputs(dt)
        with pytest.raises(InputError, match=r"^Parameter `inputs`: \['u9'\] are not inputs"):
            plant.run_inputs([0.0, 0.1], {"u9": [0.0, 1.0]})
        with pytest.raises(InputError, match=r"^Parameter `u1`"):
            plant.run_inputs([0.0, 0.1, 0.2], {"u1": [0.0, 1.0]})
        with pytest.raises(InputError, match=r"^Parameter `inputs`: expected a dict"):
            plant.run_inputs([0.0, 0.1], [[0.0, 1.0]])
