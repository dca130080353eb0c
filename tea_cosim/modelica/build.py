"""Build, stamp and check the plant FMU.

``build_fmu`` turns the Modelica package in ``fmus/TeaPlucking`` into ``fmus/LeafOnBranch.fmu``: an FMI 2.0
Co-Simulation and Model Exchange FMU with a compiled Linux binary, its C sources, and a stamp
(``resources/build.json`` inside the archive, and ``fmus/LeafOnBranch.fmu.json`` beside it) recording the
SHA-256 of the Modelica sources, what else went into the build (:func:`build_inputs`) and the hash of every
other member of the archive. The archive is byte-reproducible: the same inputs give the same bytes.
``check_fmu`` says whether an FMU is missing, invalid (a member modified) or stale.
"""

import ast
import functools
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
    "build_inputs",
    "CFLAGS",
    "MODEL_NAME",
    "LARGE_ANGLE_MODEL_NAME",
    "large_angle_fmu_path",
    "INTERNAL_STEP_DEFAULT",
    "INTERNAL_STEP_MIN",
    "MAX_SUBSTEPS",
]

MODEL_NAME = "TeaPlucking.LeafOnBranch"
MODEL_IDENTIFIER = "LeafOnBranch"
#: The same leaf with the large-rotation petiole (``Components.PetioleLargeAngle``).
LARGE_ANGLE_MODEL_NAME = "TeaPlucking.LeafOnBranchLargeAngle"
#: Fixed step of the FMU's internal RK4 (s): the node's fast axial mode is near 160 Hz, so 0.5 ms keeps
#: omega*h below 0.6 and the slip law's time constant above 1.5 steps. It is also the largest step allowed:
#: larger ones leave the RK4 stability region at the corners of the parameter bounds.
INTERNAL_STEP_DEFAULT = 5e-4
#: Smallest internal step the FMU accepts (s): below it a 10 ms communication step costs over 10^4 substeps.
INTERNAL_STEP_MIN = 1e-6
#: Most internal steps one fmi2DoStep may take (a bound on its run time, and on the substep counter).
MAX_SUBSTEPS = 1e7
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


def large_angle_fmu_path():
    """Path of the large-rotation petiole's plant (``<repo>/fmus/LeafOnBranchLargeAngle.fmu``)."""
    return _repo_root() / "fmus" / "LeafOnBranchLargeAngle.fmu"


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


#: Compiler flags. Symbols are hidden unless the FMI headers export them, so the binary exports the fmi2*
#: functions alone (CasADi's generated functions stay private to it).
CFLAGS = ("-shared", "-fPIC", "-O2", "-std=c99", "-fvisibility=hidden")
_BUILD_CODE = ("flatten.py", "explicit.py", "build.py")
_TOOLCHAIN = ("casadi", "pymoca", "cc")
_STAMP_MEMBER = "resources/build.json"
_FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")


def _code_digest(path):
    """SHA-256 of a Python file's syntax tree less its docstrings: comments and documentation do not count,
    any change to the code does (the tree's form is that of the running Python's ``ast`` module)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if (isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and body
                and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)):
            node.body = body[1:] or [ast.Pass()]
    return hashlib.sha256(ast.dump(tree).encode()).hexdigest()


def _sha256_bytes(data):
    return hashlib.sha256(data).hexdigest()


@functools.lru_cache(maxsize=None)
def _compiler_version(cc):
    """First line of ``cc --version``, or None when there is no such compiler."""
    if shutil.which(cc) is None:
        return None
    proc = subprocess.run([cc, "--version"], capture_output=True, text=True)
    return proc.stdout.splitlines()[0].strip() if proc.returncode == 0 and proc.stdout else None


def _compiler():
    return os.environ.get("CC", "gcc")


def build_inputs():
    """Everything besides the Modelica sources that goes into the FMU, as recorded in its stamp.

    Returns
    -------
    dict of str to str or None
        ``c_layer_sha256`` (``fmi2_cosim.c``), ``build_code_sha256`` (the syntax trees of ``flatten.py``,
        ``explicit.py`` and ``build.py`` less their docstrings), ``fmi_headers_sha256`` (fmpy's FMI 2.0
        headers), ``cflags``, and the versions of ``casadi``, ``pymoca`` and the C compiler ``cc`` (the first
        line of ``$CC --version``; None when there is no compiler).
    """
    from importlib.metadata import version

    code = hashlib.sha256()
    for name in _BUILD_CODE:
        code.update(f"{name}\0{_code_digest(_HERE / name)}\0".encode())
    return {
        "c_layer_sha256": _sha256_bytes(_C_LAYER.read_bytes()),
        "build_code_sha256": code.hexdigest(),
        "fmi_headers_sha256": _sha256_files([_fmi_headers() / h for h in _FMI_HEADERS], _fmi_headers()),
        "cflags": " ".join(CFLAGS),
        "casadi": ca.__version__,
        "pymoca": version("pymoca"),
        "cc": _compiler_version(_compiler()),
    }


def _inputs_digest(inputs):
    return _sha256_bytes(json.dumps(inputs, sort_keys=True).encode())


# ---------------------------------------------------------------------------------------------- layout
def _layout(model):
    """Value references: parameters, inputs, states, algebraics, the internal step, the derivatives (all Real),
    then the Booleans."""
    n_p, n_u, n_x, n_a = len(model.parameters), len(model.inputs), len(model.states), len(model.algebraics)
    vr = {"param0": 0, "input0": n_p, "state0": n_p + n_u, "alg0": n_p + n_u + n_x}
    vr["step"] = vr["alg0"] + n_a
    vr["der0"] = vr["step"] + 1  # the states' derivatives, for Model Exchange
    # Booleans after every Real, so that no Boolean reference is also a Real one (fmi2GetReal on it fails)
    vr["bool0"] = vr["der0"] + n_x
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
        f"#define VR_BOOL0 {vr['bool0']}u",
        f"#define N_EVENTS {model.n_events}",
        f"#define INTERNAL_STEP_START {_num(INTERNAL_STEP_DEFAULT)}",
        f"#define INTERNAL_STEP_MIN {_num(INTERNAL_STEP_MIN)}",
        f"#define INTERNAL_STEP_MAX {_num(INTERNAL_STEP_DEFAULT)}",
        f"#define MAX_SUBSTEPS {_num(MAX_SUBSTEPS)}",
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
    text += _c_array("BOOLEAN_NAMES", "char *const", [_c_string(model.algebraics[i].name) for i in booleans])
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
            variables.append((_scalar(a.name, vr["bool0"] + n_bool, a.description, causality, "discrete", "calculated",
                                      "<Boolean/>"), a.is_output))
            n_bool += 1
        else:
            variables.append((_scalar(a.name, vr["alg0"] + i, a.description, causality, "continuous",
                                      "calculated", _real(a, None, with_bounds=False)), a.is_output))
    # larger steps than the default leave the RK4 stability region at the corners of the parameter bounds
    step_var = type("V", (), {"quantity": "Time", "unit": "s", "min": INTERNAL_STEP_MIN,
                              "max": INTERNAL_STEP_DEFAULT})()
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
        f"  variableNamingConvention=\"structured\" numberOfEventIndicators=\"{model.n_events}\">\n"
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
    """Write model.c with the CasADi functions (Co-Simulation and Model Exchange forms); return the work-array
    sizes."""
    gen = ca.CodeGenerator("model.c", {"with_header": False})
    work, iwork = 0, 0
    for fn in (model.rhs, model.algebraics_fn, model.checks, model.rhs_frozen, model.algebraics_frozen,
               model.events):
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
    cc = _compiler()
    if shutil.which(cc) is None:
        raise BuildError(f"no C compiler: `{cc}` is not on PATH (set CC or install gcc)")
    # relative source names, run inside the sources folder: no temporary path ends up in the binary
    cmd = [cc, *CFLAGS, "-I", ".", "model.c", "fmi2_cosim.c", "-o", str(binary), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=src)
    if proc.returncode != 0:
        raise BuildError(f"compiling the FMU failed ({' '.join(cmd)}):\n{proc.stderr[-4000:]}")


def _zip(folder, out):
    # fixed member order, timestamps and permissions: the same inputs give the same bytes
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
    inputs = build_inputs()
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL,
                                f"tea_cosim:{model_name}:{digest}:{_inputs_digest(inputs)}")) + "}"
    with tempfile.TemporaryDirectory(prefix="tea_fmu_") as tmp:
        root = Path(tmp) / "fmu"
        src = root / "sources"
        src.mkdir(parents=True)
        work, iwork = _generate_c(model, src)
        (src / "model_info.h").write_text(_model_info_h(model, guid, work, iwork))
        shutil.copy(_C_LAYER, src / "fmi2_cosim.c")
        for h in _FMI_HEADERS:
            shutil.copy(_fmi_headers() / h, src / h)
        (root / "modelDescription.xml").write_text(
            _model_description(model, guid, digest, ["model.c", "fmi2_cosim.c"]), encoding="utf-8"
        )
        bindir = root / "binaries" / "linux64"
        bindir.mkdir(parents=True)
        _compile(src, bindir / f"{MODEL_IDENTIFIER}.so")
        # the stamp names every other member with its hash, the binary included (no build time: the same
        # inputs give the same bytes)
        members = {path.relative_to(root).as_posix(): _sha256_bytes(path.read_bytes())
                   for path in sorted(root.rglob("*")) if path.is_file()}
        stamp = {
            "model": model_name,
            "modelica_sha256": digest,
            "build": inputs,
            "guid": guid,
            "members_sha256": members,
        }
        (root / "resources").mkdir()
        (root / _STAMP_MEMBER).write_text(json.dumps(stamp, indent=2) + "\n")
        out.parent.mkdir(parents=True, exist_ok=True)
        _zip(root, out)
    stamp_path = out.with_name(out.name + ".json")
    tmp_stamp = stamp_path.with_name(stamp_path.name + ".tmp")
    tmp_stamp.write_text(json.dumps(stamp, indent=2) + "\n")
    os.replace(tmp_stamp, stamp_path)
    return out


def check_fmu(fmu=None, source_dir=None, validate=True, toolchain=True):
    """Raise :class:`~tea_cosim.errors.FMUError` unless the FMU exists, is intact, valid and current.

    What is checked: the archive reads; every member matches the SHA-256 its stamp (``resources/build.json``)
    records, the compiled ``.so`` included, and no member is missing or added; the Modelica sources hash as
    when it was built; so do the build's own inputs (see :func:`build_inputs`: the C layer, the syntax of the
    build's Python code, fmpy's FMI headers, the compiler flags) and, with ``toolchain``, the versions of
    CasADi, pymoca and the C compiler. Not covered: the C library the binary links at run time.

    Parameters
    ----------
    fmu : path-like, optional
        The FMU; :func:`default_fmu_path` by default.
    source_dir : path-like, optional
        Its Modelica sources; :func:`default_source_dir` by default.
    validate : bool
        Also run ``fmpy.validate_fmu`` (a few tens of milliseconds).
    toolchain : bool
        Also compare the CasADi, pymoca and C compiler versions (a machine without a C compiler skips the
        compiler's). Leave it off to run an intact FMU built elsewhere.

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
            stamp = json.loads(zf.read(_STAMP_MEMBER)) if _STAMP_MEMBER in names else None
            hashes = {n: _sha256_bytes(zf.read(n)) for n in names if not n.endswith("/")} if bad is None else {}
    except (zipfile.BadZipFile, OSError, ValueError) as exc:
        raise FMUError(f"FMU invalid: {fmu} is not a readable FMU archive ({exc})") from exc
    if bad is not None:
        raise FMUError(f"FMU invalid: {fmu} has a corrupt member {bad}")
    for needed in ("modelDescription.xml", f"binaries/linux64/{MODEL_IDENTIFIER}.so"):
        if needed not in names:
            raise FMUError(f"FMU invalid: {fmu} lacks {needed}")
    if stamp is None:
        raise FMUError(f"FMU invalid: {fmu} has no build stamp ({_STAMP_MEMBER})")
    recorded = stamp.get("members_sha256")
    if not isinstance(recorded, dict) or not isinstance(stamp.get("build"), dict):
        raise FMUError(f"FMU stale: {fmu} has a build stamp of an older format, without member hashes "
                       "(run `tea-cosim fmu build`)")
    hashes.pop(_STAMP_MEMBER, None)
    for name in sorted(set(recorded) | set(hashes)):
        if name not in hashes:
            raise FMUError(f"FMU invalid: {fmu} lacks {name}, which its build stamp lists")
        if name not in recorded:
            raise FMUError(f"FMU invalid: {fmu} holds {name}, which its build stamp does not list")
        if hashes[name] != recorded[name]:
            raise FMUError(f"FMU invalid: {fmu}: {name} has sha256 {hashes[name][:12]}, its build stamp "
                           f"records {recorded[name][:12]} (modified after the build)")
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
    now = build_inputs()
    keys = [k for k in now if toolchain or k not in _TOOLCHAIN]
    if now["cc"] is None:
        keys = [k for k in keys if k != "cc"]
    changed = [f"{k} {stamp['build'].get(k)!s:.20} -> {now[k]!s:.20}" for k in keys if stamp["build"].get(k) != now[k]]
    if changed:
        raise FMUError(f"FMU stale: {fmu} was built by other build inputs ({'; '.join(changed)}) "
                       "(run `tea-cosim fmu build`)")
    return stamp
