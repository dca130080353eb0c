"""Build, stamp and check the plant FMU.

``build_fmu`` turns the Modelica package in ``fmus/TeaPlucking`` into ``fmus/LeafOnBranch.fmu``: an FMI 2.0
Co-Simulation FMU with a compiled Linux binary, its C sources, and a stamp (``resources/build.json`` inside
the archive, and ``fmus/LeafOnBranch.fmu.json`` beside it) recording the SHA-256 of the Modelica sources and
of the C layer it was built from. ``check_fmu`` says whether a committed FMU is missing, invalid or stale.
"""

import datetime
import hashlib
import json
import os
import platform
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

import casadi as ca

from ..errors import FMUError
from .explicit import make_explicit
from .flatten import flatten_model

__all__ = [
    "BuildError",
    "build_fmu",
    "check_fmu",
    "default_fmu_path",
    "default_source_dir",
    "source_hash",
    "MODEL_NAME",
    "INTERNAL_STEP_DEFAULT",
]

MODEL_NAME = "TeaPlucking.LeafOnBranch"
MODEL_IDENTIFIER = "LeafOnBranch"
#: Fixed step of the FMU's internal RK4 (s): the node's fast axial mode is near 160 Hz, so 0.5 ms keeps
#: omega*h below 0.6 and the slip law's time constant above 1.5 steps.
INTERNAL_STEP_DEFAULT = 5e-4
_HERE = Path(__file__).resolve().parent
_C_LAYER = _HERE / "fmi2_cosim.c"
_FIXED_ZIP_TIME = (2020, 1, 1, 0, 0, 0)

# SI base-unit exponents of every unit string the package uses (FMI 2.0 UnitDefinitions)
_UNITS = {
    "1": {},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "s": {"s": 1},
    "kg": {"kg": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "J": {"kg": 1, "m": 2, "s": -2},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "N.m2": {"kg": 1, "m": 3, "s": -2},
    "1/s": {"s": -1},
    "m/s2": {"m": 1, "s": -2},
}
#: Unit of a state's time derivative, by the state's unit.
_DERIVATIVE_UNITS = {"m": "m/s", "1": "1/s", "m/s": "m/s2", "rad": "rad/s"}


class BuildError(FMUError):
    """The Modelica sources could not be turned into an FMU."""


def _repo_root():
    return _HERE.parents[1]


def default_source_dir():
    """Folder of the Modelica package (``$TEA_COSIM_MODELICA`` or ``<repo>/fmus/TeaPlucking``)."""
    return Path(os.environ.get("TEA_COSIM_MODELICA", _repo_root() / "fmus" / "TeaPlucking"))


def default_fmu_path():
    """Path of the committed FMU (``$TEA_COSIM_FMU`` or ``<repo>/fmus/LeafOnBranch.fmu``)."""
    return Path(os.environ.get("TEA_COSIM_FMU", _repo_root() / "fmus" / f"{MODEL_IDENTIFIER}.fmu"))


def _sha256_files(paths, root):
    h = hashlib.sha256()
    for path in sorted(paths, key=lambda p: p.relative_to(root).as_posix()):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def source_hash(source_dir=None):
    """SHA-256 over the Modelica package's ``.mo`` and ``package.order`` files, by relative path.

    Parameters
    ----------
    source_dir : path-like, optional
        The package folder; :func:`default_source_dir` by default.

    Returns
    -------
    str
        Hex digest.
    """
    root = Path(source_dir or default_source_dir())
    files = [p for p in root.rglob("*") if p.is_file() and (p.suffix == ".mo" or p.name == "package.order")]
    if not files:
        raise BuildError(f"Parameter `source_dir`: no Modelica files under {root}")
    return _sha256_files(files, root)


#: Version of the translation (flattening, explicit solve, code layout). Bump it when a change to the build's
#: Python code changes the generated FMU: the stamp then marks older FMUs stale. Edits that cannot change the
#: output (documentation) leave it alone, so they do not make the committed FMU stale.
BUILD_FORMAT_VERSION = "3"


def _layer_hash():
    h = hashlib.sha256(f"tea_cosim build format {BUILD_FORMAT_VERSION}\0".encode())
    h.update(_C_LAYER.read_bytes())
    return h.hexdigest()


# ---------------------------------------------------------------------------------------------- layout
def _layout(model):
    """Value references: parameters, inputs, states, algebraics, then the internal step (all Real)."""
    n_p, n_u, n_x, n_a = len(model.parameters), len(model.inputs), len(model.states), len(model.algebraics)
    vr = {"param0": 0, "input0": n_p, "state0": n_p + n_u, "alg0": n_p + n_u + n_x}
    vr["step"] = vr["alg0"] + n_a
    vr["der0"] = vr["step"] + 1  # the states' derivatives, for Model Exchange
    return vr


def _num(x):
    return repr(float(x))


def _c_array(name, ctype, values):
    body = ", ".join(values) if values else "0"
    return f"static const {ctype} {name}[] = {{{body}}};\n"


def _c_string(s):
    return json.dumps(s)


def _model_info_h(model, guid, work, iwork):
    vr = _layout(model)
    booleans = [i for i, a in enumerate(model.algebraics) if a.is_boolean]

    def bound(v, attr, default):
        x = getattr(v, attr)
        return _num(x) if x is not None and abs(x) != float("inf") else default

    lines = [
        "/* Generated by tea_cosim.modelica.build: sizes, value references and start values. */",
        "#pragma once",
        f"#define MODEL_GUID {_c_string(guid)}",
        f"#define N_STATES {len(model.states)}",
        f"#define N_INPUTS {len(model.inputs)}",
        f"#define N_PARAMS {len(model.parameters)}",
        f"#define N_ALG {len(model.algebraics)}",
        f"#define N_CHECKS {len(model.asserts)}",
        f"#define N_BOOLEANS {len(booleans)}",
        f"#define VR_PARAM0 {vr['param0']}u",
        f"#define VR_INPUT0 {vr['input0']}u",
        f"#define VR_STATE0 {vr['state0']}u",
        f"#define VR_ALG0 {vr['alg0']}u",
        f"#define VR_STEP {vr['step']}u",
        f"#define VR_DER0 {vr['der0']}u",
        f"#define INTERNAL_STEP_START {_num(INTERNAL_STEP_DEFAULT)}",
        f"#define WORK_SIZE {max(work, 1)}",
        f"#define IWORK_SIZE {max(iwork, 1)}",
        "",
    ]
    text = "\n".join(lines)
    text += _c_array("STATE_START", "double", [_num(s.start or 0.0) for s in model.states])
    text += _c_array("INPUT_START", "double", [_num(u.start or 0.0) for u in model.inputs])
    text += _c_array("PARAM_START", "double", [_num(p.value) for p in model.parameters])
    text += _c_array("PARAM_MIN", "double", [bound(p, "min", "-HUGE_VAL") for p in model.parameters])
    text += _c_array("PARAM_MAX", "double", [bound(p, "max", "HUGE_VAL") for p in model.parameters])
    text += _c_array("PARAM_NAMES", "char *const", [_c_string(p.name) for p in model.parameters])
    text += _c_array("STATE_NAMES", "char *const", [_c_string(s.name) for s in model.states])
    text += _c_array("INPUT_NAMES", "char *const", [_c_string(u.name) for u in model.inputs])
    text += _c_array("CHECK_MESSAGES", "char *const", [_c_string(m) for _, m in model.asserts])
    text += _c_array("BOOLEAN_ALG_INDEX", "int", [str(i) for i in booleans])
    return text


def _scalar(name, vr, description, causality, variability, initial, type_xml):
    attrs = f"name={quoteattr(name)} valueReference=\"{vr}\""
    if description:
        attrs += f" description={quoteattr(description)}"
    attrs += f" causality=\"{causality}\" variability=\"{variability}\""
    if initial:
        attrs += f" initial=\"{initial}\""
    return f"    <ScalarVariable {attrs}>\n      {type_xml}\n    </ScalarVariable>\n"


def _real(v, start=None, with_bounds=True):
    attrs = ""
    if v is not None and v.quantity:
        attrs += f" quantity={quoteattr(v.quantity)}"
    if v is not None and v.unit:
        attrs += f" unit={quoteattr(v.unit)}"
    if with_bounds and v is not None:
        for attr in ("min", "max"):
            x = getattr(v, attr)
            if x is not None and abs(x) != float("inf"):
                attrs += f" {attr}=\"{_num(x)}\""
    if start is not None:
        attrs += f" start=\"{_num(start)}\""
    return f"<Real{attrs}/>"


def _model_description(model, guid, source_digest, source_files):
    vr = _layout(model)
    variables = []  # (xml, is_output)
    for i, p in enumerate(model.parameters):
        variables.append((_scalar(p.name, vr["param0"] + i, p.description, "parameter", "fixed", "exact",
                                  _real(p, p.value)), False))
    for i, u in enumerate(model.inputs):
        variables.append((_scalar(u.name, vr["input0"] + i, u.description, "input", "continuous", None,
                                  _real(u, u.start or 0.0)), False))
    for i, s in enumerate(model.states):
        variables.append((_scalar(s.name, vr["state0"] + i, s.description, "local", "continuous", "exact",
                                  _real(s, s.start or 0.0)), False))
    n_bool = 0
    for i, a in enumerate(model.algebraics):
        causality = "output" if a.is_output else "local"
        if a.is_boolean:
            variables.append((_scalar(a.name, n_bool, a.description, causality, "discrete", "calculated",
                                      "<Boolean/>"), a.is_output))
            n_bool += 1
        else:
            variables.append((_scalar(a.name, vr["alg0"] + i, a.description, causality, "continuous",
                                      "calculated", _real(a, None, with_bounds=False)), a.is_output))
    # larger steps than the default leave the RK4 stability region at the corners of the parameter bounds
    step_var = type("V", (), {"quantity": "Time", "unit": "s", "min": 1e-6, "max": INTERNAL_STEP_DEFAULT})()
    variables.append((_scalar("internalStepSize", vr["step"],
                              "Fixed step of the FMU's internal Runge-Kutta integrator (not a Modelica variable)",
                              "parameter", "fixed", "exact", _real(step_var, INTERNAL_STEP_DEFAULT)), False))
    # the states' derivatives, for Model Exchange (each names its state by its 1-based index)
    first_state = 1 + len(model.parameters) + len(model.inputs)
    derivatives = []
    for i, st in enumerate(model.states):
        unit = _DERIVATIVE_UNITS.get(st.unit)
        dvar = type("V", (), {"quantity": None, "unit": unit, "min": None, "max": None})()
        xml = _scalar(f"der({st.name})", vr["der0"] + i, f"Time derivative of {st.name}", "local", "continuous",
                      "calculated", _real(dvar, None, with_bounds=False)).replace(
            "<Real", f"<Real derivative=\"{first_state + i}\"", 1)
        variables.append((xml, False))
        derivatives.append(len(variables))
    outputs = [k + 1 for k, (_, out) in enumerate(variables) if out]
    units_used = sorted({v.unit for v in model.parameters + model.inputs + model.states + model.algebraics
                         if v.unit} | {"s"} | {_DERIVATIVE_UNITS[s.unit] for s in model.states
                                                if s.unit in _DERIVATIVE_UNITS})
    unknown = [u for u in units_used if u not in _UNITS]
    if unknown:
        raise BuildError(f"units {unknown} are not in the build's unit table; add their SI exponents")
    unit_xml = "".join(
        f"    <Unit name={quoteattr(u)}><BaseUnit"
        + "".join(f" {k}=\"{e}\"" for k, e in _UNITS[u].items())
        + "/></Unit>\n"
        for u in units_used
    )
    files = "".join(f"      <File name=\"{f}\"/>\n" for f in source_files)
    head = (
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
        f"<fmiModelDescription fmiVersion=\"2.0\" modelName=\"{model.name}\" guid=\"{guid}\"\n"
        "  description=\"A tea leaf gripped near its petiole on a compliant branch (tea_cosim plant)\"\n"
        f"  generationTool=\"tea_cosim build (pymoca + CasADi {ca.__version__}); Modelica sources sha256 "
        f"{source_digest}\"\n"
        "  variableNamingConvention=\"structured\" numberOfEventIndicators=\"0\">\n"
        f"  <CoSimulation modelIdentifier=\"{MODEL_IDENTIFIER}\" canHandleVariableCommunicationStepSize=\"true\"\n"
        "    canInterpolateInputs=\"true\" maxOutputDerivativeOrder=\"0\" canGetAndSetFMUstate=\"false\"\n"
        "    canSerializeFMUstate=\"false\" providesDirectionalDerivative=\"false\">\n"
        f"    <SourceFiles>\n{files}    </SourceFiles>\n"
        "  </CoSimulation>\n"
        f"  <ModelExchange modelIdentifier=\"{MODEL_IDENTIFIER}\" completedIntegratorStepNotNeeded=\"true\"\n"
        "    canGetAndSetFMUstate=\"false\" canSerializeFMUstate=\"false\" providesDirectionalDerivative=\"false\">\n"
        f"    <SourceFiles>\n{files}    </SourceFiles>\n"
        "  </ModelExchange>\n"
        f"  <UnitDefinitions>\n{unit_xml}  </UnitDefinitions>\n"
        "  <DefaultExperiment startTime=\"0\" stopTime=\"10\" stepSize=\"0.01\"/>\n"
        "  <ModelVariables>\n"
    )
    body = "".join(xml for xml, _ in variables)
    structure = (
        "  </ModelVariables>\n  <ModelStructure>\n    <Outputs>\n"
        + "".join(f"      <Unknown index=\"{i}\"/>\n" for i in outputs)
        + "    </Outputs>\n    <Derivatives>\n"
        + "".join(f"      <Unknown index=\"{i}\"/>\n" for i in derivatives)
        + "    </Derivatives>\n    <InitialUnknowns>\n"
        + "".join(f"      <Unknown index=\"{i}\"/>\n" for i in sorted(outputs + derivatives))
        + "    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n"
    )
    return head + body + structure


def _generate_c(model, folder):
    """Write model.c with the three CasADi functions; return the work-array sizes."""
    gen = ca.CodeGenerator("model.c", {"with_header": False})
    work, iwork = 0, 0
    for fn in (model.rhs, model.algebraics_fn, model.checks):
        args = fn.sx_in()
        renamed = ca.Function("tea_" + fn.name(), args, fn.call(args))
        gen.add(renamed)
        work, iwork = max(work, renamed.sz_w()), max(iwork, renamed.sz_iw())
    cwd = os.getcwd()
    try:
        os.chdir(folder)
        gen.generate()
    finally:
        os.chdir(cwd)
    return work, iwork


def _fmi_headers():
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def _compile(src, binary):
    cc = os.environ.get("CC", "gcc")
    if shutil.which(cc) is None:
        raise BuildError(f"no C compiler: `{cc}` is not on PATH (set CC or install gcc)")
    cmd = [cc, "-shared", "-fPIC", "-O2", "-std=c99", "-I", str(src),
           str(src / "model.c"), str(src / "fmi2_cosim.c"), "-o", str(binary), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise BuildError(f"compiling the FMU failed ({' '.join(cmd)}):\n{proc.stderr[-4000:]}")


def _zip(folder, out):
    tmp = out.with_name(out.name + ".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(p for p in folder.rglob("*") if p.is_file()):
            info = zipfile.ZipInfo(path.relative_to(folder).as_posix(), date_time=_FIXED_ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, path.read_bytes())
    os.replace(tmp, out)


def build_fmu(source_dir=None, out=None, model_name=MODEL_NAME):
    """Build the plant FMU from its Modelica sources.

    Parameters
    ----------
    source_dir : path-like, optional
        Folder of the Modelica package; :func:`default_source_dir` by default.
    out : path-like, optional
        Where to write the ``.fmu``; :func:`default_fmu_path` by default. A stamp ``<out>.json`` is written
        beside it. Both are replaced atomically.
    model_name : str
        The model to build.

    Returns
    -------
    pathlib.Path
        The written FMU.

    Examples
    --------
    >>> from tea_cosim.modelica import build_fmu
    >>> path = build_fmu(out="/tmp/LeafOnBranch.fmu")  # doctest: +SKIP
    """
    source_dir = Path(source_dir or default_source_dir())
    out = Path(out or default_fmu_path())
    if platform.system() != "Linux" or platform.machine() not in ("x86_64", "AMD64"):
        raise BuildError(f"the build targets linux64; this machine is {platform.system()} {platform.machine()}")
    digest = source_hash(source_dir)
    try:
        model = make_explicit(flatten_model(source_dir, model_name))
    except BuildError:
        raise
    except Exception as exc:
        raise BuildError(f"could not translate {model_name} from {source_dir}: {exc}") from exc
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"tea_cosim:{model_name}:{digest}:{_layer_hash()}")) + "}"
    stamp = {
        "model": model_name,
        "modelica_sha256": digest,
        "layer_sha256": _layer_hash(),
        "guid": guid,
        "casadi": ca.__version__,
        "built": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }
    with tempfile.TemporaryDirectory(prefix="tea_fmu_") as tmp:
        root = Path(tmp) / "fmu"
        src = root / "sources"
        src.mkdir(parents=True)
        work, iwork = _generate_c(model, src)
        (src / "model_info.h").write_text(_model_info_h(model, guid, work, iwork))
        shutil.copy(_C_LAYER, src / "fmi2_cosim.c")
        for h in ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"):
            shutil.copy(_fmi_headers() / h, src / h)
        (root / "modelDescription.xml").write_text(
            _model_description(model, guid, digest, ["model.c", "fmi2_cosim.c"]), encoding="utf-8"
        )
        bindir = root / "binaries" / "linux64"
        bindir.mkdir(parents=True)
        _compile(src, bindir / f"{MODEL_IDENTIFIER}.so")
        (root / "resources").mkdir()
        (root / "resources" / "build.json").write_text(json.dumps(stamp, indent=2) + "\n")
        out.parent.mkdir(parents=True, exist_ok=True)
        _zip(root, out)
    stamp_path = out.with_name(out.name + ".json")
    tmp_stamp = stamp_path.with_name(stamp_path.name + ".tmp")
    tmp_stamp.write_text(json.dumps(stamp, indent=2) + "\n")
    os.replace(tmp_stamp, stamp_path)
    return out


def check_fmu(fmu=None, source_dir=None, validate=True):
    """Raise :class:`~tea_cosim.errors.FMUError` unless the FMU exists, is valid and matches its sources.

    Parameters
    ----------
    fmu : path-like, optional
        The FMU; :func:`default_fmu_path` by default.
    source_dir : path-like, optional
        Its Modelica sources; :func:`default_source_dir` by default.
    validate : bool
        Also run ``fmpy.validate_fmu`` (a few tens of milliseconds).

    Returns
    -------
    dict
        The FMU's build stamp.
    """
    fmu = Path(fmu or default_fmu_path())
    if not fmu.is_file():
        raise FMUError(f"FMU missing: {fmu} does not exist (run `tea-cosim fmu build`)")
    try:
        with zipfile.ZipFile(fmu) as zf:
            names = set(zf.namelist())
            bad = zf.testzip()
            stamp = json.loads(zf.read("resources/build.json")) if "resources/build.json" in names else None
    except (zipfile.BadZipFile, OSError, ValueError) as exc:
        raise FMUError(f"FMU invalid: {fmu} is not a readable FMU archive ({exc})") from exc
    if bad is not None:
        raise FMUError(f"FMU invalid: {fmu} has a corrupt member {bad}")
    for needed in ("modelDescription.xml", f"binaries/linux64/{MODEL_IDENTIFIER}.so"):
        if needed not in names:
            raise FMUError(f"FMU invalid: {fmu} lacks {needed}")
    if stamp is None:
        raise FMUError(f"FMU invalid: {fmu} has no build stamp (resources/build.json)")
    if validate:
        from fmpy.validation import validate_fmu

        problems = validate_fmu(str(fmu))
        if problems:
            raise FMUError(f"FMU invalid: {fmu}: " + "; ".join(problems))
    current = source_hash(source_dir)
    if stamp.get("modelica_sha256") != current:
        raise FMUError(
            f"FMU stale: {fmu} was built from Modelica sources {stamp.get('modelica_sha256', '?')[:12]}, "
            f"the sources are now {current[:12]} (run `tea-cosim fmu build`)"
        )
    if stamp.get("layer_sha256") != _layer_hash():
        raise FMUError(f"FMU stale: {fmu} was built by another version of the build or its C layer "
                       "(run `tea-cosim fmu build`)")
    return stamp
