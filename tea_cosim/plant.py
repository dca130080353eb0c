"""The plant FMU as a Python object: open once, set a leaf, reset, step, read.

Every FMI call goes through :meth:`Plant._call`, which raises :class:`~tea_cosim.errors.FMICallError` naming
the call, its status, the simulation time and what the FMU logged. The stepping path calls the ctypes
functions fmpy loaded with arrays allocated once, so a step costs four foreign calls and no Python
allocation beyond the outputs' array.

Examples
--------
>>> from tea_cosim.plant import Plant
>>> with Plant() as plant:                                   # doctest: +SKIP
...     plant.reset(branchStiffness=500.0)
...     for i in range(100):
...         plant.step(0.01, y=0.0, z=0.0001 * i, theta_x=0.0, vz=0.01)
...     plant.outputs()["Fz"]
"""

import ctypes
import dataclasses
import operator
import shutil
import tempfile
import weakref
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import FMICallError, FMUError, InputError
from .modelica.build import check_fmu, default_fmu_path

__all__ = ["Plant", "SignalMap", "SignalMapError", "INPUTS", "OUTPUTS", "OPTIONAL_OUTPUTS", "FLAGS",
           "LEAF_PARAMETERS"]

#: Real inputs of the plant, in the order :meth:`Plant.step` sets them.
INPUTS = ("y", "z", "thetaX", "dz")
#: Real outputs read after every step, in this order (see :meth:`Plant.outputs`).
OUTPUTS = (
    "Fy", "Fz", "Mx", "petioleTension", "petioleBaseMoment", "fractureCriterion", "petioleDamage",
    "slip", "gripLateralForce", "tearDamage", "branchLift",
)
#: Real outputs of the leaf read too when its FMU has them (newer builds): the bending share of the petiole's
#: fracture damage, which labels a break's harvest quality (:class:`~tea_cosim.outcome.QualityRule`).
OPTIONAL_OUTPUTS = ("fractureBendingShare",)
#: Boolean outputs: how the leaf came off.
FLAGS = ("detached", "pulledOut", "torn")
#: The leaf and branch properties a trial may set (the FMU's parameters, less the solver's step).
LEAF_PARAMETERS = (
    "branchStiffness", "branchLateralStiffness", "branchMass", "branchDamping", "petioleLength",
    "petioleAxialStiffness", "petioleAxialDamping", "petioleBendingStiffness", "petioleTensileStrength",
    "petioleBendingStrength", "petioleFractureTime", "gripNormalForce", "gripFriction", "gripSlipViscosity",
    "gripLength", "bladeTearStrength", "bladeTearTime", "bladeTearEnergy",
)

_STATUS_OK_MAX = 1  # fmi2OK, fmi2Warning


class SignalMapError(InputError, FMUError):
    """A :class:`SignalMap` names a variable the FMU does not have, or has with another causality or type.

    Both an :class:`~tea_cosim.errors.InputError` (the map is a parameter) and an
    :class:`~tea_cosim.errors.FMUError` (the FMU lacks the variable).
    """


_HAND = ("y", "z", "theta_x")


def _names(value, what, slots=None):
    """A tuple of names (None allowed in the fixed-size hand slots)."""
    if isinstance(value, str) or not isinstance(value, (tuple, list)):
        raise InputError(f"Parameter `signals`: {what} must be a tuple of names, got {value!r}")
    value = tuple(value)
    if slots is not None and len(value) != slots:
        raise InputError(f"Parameter `signals`: pose, pose_rate and wrench each need 3 entries (None where the "
                         f"FMU takes or gives none); {what} has {len(value)}")
    for v in value:
        if not (isinstance(v, str) and v) and not (slots is not None and v is None):
            raise InputError(f"Parameter `signals`: {what} must hold non-empty variable names"
                             + (" or None" if slots else "") + f", got {v!r}")
    return value


def _duplicates(names):
    seen, dup = set(), []
    for n in names:
        if n is not None and n in seen and n not in dup:
            dup.append(n)
        seen.add(n)
    return dup


@dataclass(frozen=True)
class SignalMap:
    """Which FMU variables the co-simulation sets and reads, by name: data, so that any FMU can be plugged in.

    The map is checked on its own when built (shapes, duplicates, the hand's slots among the inputs) and against
    the FMU's model description when a :class:`Plant` opens it (every name exists with the right causality and
    type). The defaults are the project leaf's; :meth:`generic` and :meth:`from_model_description` build maps
    for other FMUs.

    Parameters
    ----------
    pose : tuple of 3 (str or None)
        The Real inputs fed the hand's (y, z, theta_x) displacement from the grasp pose, None where the FMU takes
        none.
    pose_rate : tuple of 3 (str or None)
        Real inputs fed the rates of (y, z, theta_x), or None where the FMU takes none.
    outputs : tuple of str
        Real outputs read after every step; :meth:`Plant.read_outputs` returns them in this order.
    wrench : tuple of 3 (str or None)
        The outputs, among ``outputs``, that are the reaction (Fy, Fz, Mx) on the hand, None where the FMU gives
        none (the arm then feels 0 there).
    flags : tuple of str
        Boolean outputs (for the leaf, how it came off: any of them ends the load path).
    inputs : tuple of str, optional
        Every Real input the master sets, in the order :meth:`Plant.step_inputs` takes them. By default the
        non-None names of ``pose`` then ``pose_rate``; inputs beyond those are held at the value last given to
        :meth:`Plant.step_inputs` (their start value after :meth:`Plant.reset`).

    Raises
    ------
    InputError
        For a malformed entry, a name given twice (among the inputs, or among the outputs and flags), or a pose,
        rate or wrench name missing from ``inputs`` / ``outputs``.

    Examples
    --------
    A plant driven by one position, giving back one force and one flag, stepped by the robot's vertical motion:

    >>> signals = SignalMap(pose=(None, "u", None), pose_rate=(None, None, None), outputs=("x", "F"),
    ...                     wrench=(None, "F", None), flags=("over",))
    >>> signals.inputs
    ('u',)
    """

    pose: tuple = ("y", "z", "thetaX")
    pose_rate: tuple = (None, "dz", None)
    outputs: tuple = OUTPUTS
    wrench: tuple = ("Fy", "Fz", "Mx")
    flags: tuple = FLAGS
    inputs: tuple | None = None

    def __post_init__(self):
        pose = _names(self.pose, "pose", 3)
        rate = _names(self.pose_rate, "pose_rate", 3)
        wrench = _names(self.wrench, "wrench", 3)
        outputs = _names(self.outputs, "outputs")
        flags = _names(self.flags, "flags")
        hand = [n for n in pose + rate if n is not None]
        inputs = tuple(hand) if self.inputs is None else _names(self.inputs, "inputs")
        for what, names in (("pose and pose_rate", pose + rate), ("wrench", wrench), ("inputs", inputs),
                            ("outputs and flags", outputs + flags)):
            dup = _duplicates(names)
            if dup:
                raise InputError(f"Parameter `signals`: {what} name {dup} more than once")
        missing = [n for n in hand if n not in inputs]
        if missing:
            raise InputError(f"Parameter `signals`: pose inputs {missing} are not among `inputs`")
        missing = [w for w in wrench if w is not None and w not in outputs]
        if missing:
            raise InputError(f"Parameter `signals`: wrench outputs {missing} are not among `outputs`")
        for name, value in (("pose", pose), ("pose_rate", rate), ("wrench", wrench), ("outputs", outputs),
                            ("flags", flags), ("inputs", inputs)):
            object.__setattr__(self, name, value)

    @classmethod
    def generic(cls, inputs=(), outputs=(), flags=()):
        """A map with no hand: the inputs are set by :meth:`Plant.step_inputs`, nothing feeds the arm.

        Parameters
        ----------
        inputs : tuple of str
            Real inputs, in the order :meth:`Plant.step_inputs` takes them.
        outputs : tuple of str
            Real outputs to read.
        flags : tuple of str
            Boolean outputs to read.

        Returns
        -------
        SignalMap
        """
        none = (None, None, None)
        return cls(pose=none, pose_rate=none, outputs=outputs, wrench=none, flags=flags, inputs=inputs)

    @classmethod
    def from_model_description(cls, model_description):
        """Every Real input, Real output and Boolean output of an FMU, in its order, with no hand.

        Parameters
        ----------
        model_description : fmpy.model_description.ModelDescription
            The FMU's model description (``fmpy.read_model_description``).

        Returns
        -------
        SignalMap
        """
        variables = model_description.modelVariables
        pick = lambda causality, kind: tuple(v.name for v in variables  # noqa: E731
                                             if v.causality == causality and v.type == kind)
        return cls.generic(inputs=pick("input", "Real"), outputs=pick("output", "Real"),
                           flags=pick("output", "Boolean"))

    def check(self, model_description, fmu_name="the FMU"):
        """Raise :class:`SignalMapError` unless every name is a variable of the FMU of the right kind.

        Parameters
        ----------
        model_description : fmpy.model_description.ModelDescription
            The FMU's model description.
        fmu_name : str
            The FMU's name in the messages.

        Returns
        -------
        SignalMap
            This map.

        Raises
        ------
        SignalMapError
            Naming the variable and listing the FMU's variables of that causality and type.
        """
        variables = {v.name: v for v in model_description.modelVariables}
        wanted = [(n, "input", "Real") for n in self.inputs] + [(n, "output", "Real") for n in self.outputs]
        wanted += [(n, "output", "Boolean") for n in self.flags]
        for name, causality, kind in wanted:
            var = variables.get(name)
            if var is not None and var.causality == causality and var.type == kind:
                continue
            same = [v.name for v in model_description.modelVariables if v.causality == causality and v.type == kind]
            listing = ", ".join(same) if same else "none"
            if var is None:
                why = "(SignalMap names it)"
            elif var.causality != causality:
                why = f"({name!r} is {_article(var.causality)} {var.causality})"
            else:
                why = f"({name!r} is a {var.type} {causality})"
            label = "Boolean output" if kind == "Boolean" else causality
            raise SignalMapError(f"Parameter `signals`: {fmu_name} has no {label} named {name!r} {why}; its "
                                 f"{kind} {causality}s are {listing}")
        return self

    @property
    def wrench_index(self):
        """Positions of the wrench within ``outputs`` (None where the map gives no wrench component)."""
        return [None if w is None else self.outputs.index(w) for w in self.wrench]


def _article(word):
    return "an" if word[:1] in "aeiou" else "a"


def _getter(indices):
    """A function picking ``indices`` out of a tuple, always as a tuple (itemgetter alone unpacks one)."""
    if len(indices) == 1:
        k = indices[0]
        return lambda values: (values[k],)
    return operator.itemgetter(*indices) if indices else (lambda values: ())


def _cleanup(slave, tmpdir):
    # the finalizer holds the slave itself (not the Plant, which must stay collectable): a weak reference
    # would already be dead when this runs, and the instance and library would never be freed
    try:
        slave.freeInstance()  # fmpy's freeInstance also unloads the library
    except Exception:  # pragma: no cover - best effort at interpreter exit
        pass
    shutil.rmtree(tmpdir, ignore_errors=True)


class Plant:
    """A co-simulation instance of an FMI 2.0 FMU: the leaf-on-branch plant by default, or any other.

    Parameters
    ----------
    fmu_path : path-like, optional
        The FMU; the project's committed ``fmus/LeafOnBranch.fmu`` by default. Any FMI 2.0 Co-Simulation FMU
        whose variables match ``signals`` can be used.
    internal_step : float, optional
        The FMU's internal RK4 step (s), set through its ``internalStepSize`` parameter and refused outside
        that parameter's declared bounds ([1e-6, 5e-4] s for the project FMU); the FMU's default (0.5 ms)
        when None.
    check : bool, optional
        Check that the FMU is present, valid and built from the current Modelica sources; by default only
        for the project's own FMU.
    instance_name : str
        Name the FMU uses in its log messages.
    signals : SignalMap, optional
        Names of the FMU variables the master sets and reads, checked against the FMU's model description
        (:class:`SignalMapError` for a missing name, a wrong causality or type). By default the leaf's map if
        the FMU has the leaf's variables (with those of :data:`OPTIONAL_OUTPUTS` it has), else
        :meth:`SignalMap.from_model_description` (every Real input, Real output and Boolean output, no hand).

    Attributes
    ----------
    fmu_path : pathlib.Path
    model_description : fmpy.model_description.ModelDescription
    parameter_defaults : dict of str to float
        The FMU's start values of its Real parameters (``internalStepSize`` excluded).
    time : float
        Current simulation time (s).
    """

    def __init__(self, fmu_path=None, internal_step=None, check=None, instance_name="plant", signals=None):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, defaultCallbacks

        self.fmu_path = Path(fmu_path or default_fmu_path())
        if signals is not None and not isinstance(signals, SignalMap):
            raise InputError(f"Parameter `signals`: expected a SignalMap, got {type(signals).__name__}")
        if not self.fmu_path.is_file():
            raise FMUError(f"Parameter `fmu_path`: FMU missing: {self.fmu_path} does not exist")
        if check is None:
            check = self.fmu_path.resolve() == default_fmu_path().resolve()
        if check:
            check_fmu(self.fmu_path, validate=False, toolchain=False)
        try:
            md = read_model_description(str(self.fmu_path))
        except Exception as exc:
            raise FMUError(f"Parameter `fmu_path`: {self.fmu_path} is not a readable FMU ({exc})") from exc
        if md.coSimulation is None:
            raise FMUError(f"FMU {self.fmu_path} offers no Co-Simulation interface")
        self.model_description = md
        self._vars = {v.name: v for v in md.modelVariables}
        if signals is None:
            # the leaf's map when the FMU has the leaf's signals, else every Real input and output it has
            try:
                signals = SignalMap().check(md)
            except SignalMapError:
                signals = SignalMap.from_model_description(md)
            else:
                extra = tuple(n for n in OPTIONAL_OUTPUTS if n not in signals.outputs and n in self._vars
                              and self._vars[n].causality == "output" and self._vars[n].type == "Real")
                if extra:
                    signals = dataclasses.replace(signals, outputs=signals.outputs + extra)
        self.signals = sig = signals.check(md, self.fmu_path.name)
        self.parameter_defaults = {
            v.name: float(v.start) for v in md.modelVariables
            if v.causality == "parameter" and v.type == "Real" and v.name != "internalStepSize"
            and v.start is not None
        }
        self._input_starts = [float(self._vars[n].start) if self._vars[n].start is not None else 0.0
                              for n in sig.inputs]
        self._interpolates = bool(md.coSimulation.canInterpolateInputs)
        self._tmpdir = tempfile.mkdtemp(prefix="tea_plant_")
        try:
            extract(str(self.fmu_path), self._tmpdir)
            self._slave = FMU2Slave(
                guid=md.guid, unzipDirectory=self._tmpdir, modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName=instance_name,
            )
        except Exception as exc:
            shutil.rmtree(self._tmpdir, ignore_errors=True)
            raise FMUError(f"cannot load the binary of {self.fmu_path}: {exc}") from exc
        self._messages = messages = []

        # the logger must not refer to the Plant: the slave keeps it, and the finalizer keeps the slave
        def logger(env, name, status, category, message):
            messages.append(message.decode("utf-8", "replace") if message else "")
            del messages[:-20]

        self._logger = fmi2CallbackLoggerTYPE(logger)  # kept alive with the instance
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = self._logger
        self._callbacks.allocateMemory = defaultCallbacks.allocateMemory
        self._callbacks.freeMemory = defaultCallbacks.freeMemory
        try:
            self._slave.instantiate(callbacks=self._callbacks)
        except Exception as exc:
            shutil.rmtree(self._tmpdir, ignore_errors=True)
            raise FMICallError("fmi2Instantiate", 3, message="; ".join(self._messages) or str(exc)) from exc
        self._finalizer = weakref.finalize(self, _cleanup, self._slave, self._tmpdir)
        self._fn = self._slave._functions
        self._component = self._slave.component
        vr = lambda names: (ctypes.c_uint * len(names))(*[self._vars[n].valueReference for n in names])  # noqa: E731
        # internally the inputs the hand drives come first, so that step() fills them with one slice
        # assignment: (y, z, theta_x, vy, vz, wx)[source] for each
        hand = [(n, j) for j, n in enumerate(sig.pose) if n is not None]
        hand += [(n, 3 + j) for j, n in enumerate(sig.pose_rate) if n is not None]
        self._input_order = [n for n, _ in hand] + [n for n in sig.inputs if n not in dict(hand)]
        self._input_slot = {n: i for i, n in enumerate(self._input_order)}
        self._n_hand = len(hand)
        self._hand_values = _getter([src for _, src in hand])
        self._vr_inputs = vr(self._input_order)
        self._n_inputs = len(sig.inputs)
        self._vr_outputs = vr(sig.outputs)
        self._n_outputs = len(sig.outputs)
        self._vr_flags = vr(sig.flags)
        self._n_flags = len(sig.flags)
        # the pose inputs get the hand's rates as input derivatives (when the FMU interpolates inputs)
        posed = [(n, 3 + j) for j, n in enumerate(sig.pose) if n is not None]
        self._n_derivs = len(posed)
        self._vr_derivs = vr([n for n, _ in posed])
        self._deriv_values = _getter([src for _, src in posed])
        self._order = (ctypes.c_int * len(posed))(*[1] * len(posed))
        self._all_order = (ctypes.c_int * self._n_inputs)(*[1] * self._n_inputs)
        self._in_buf = (ctypes.c_double * self._n_inputs)()
        self._all_der_buf = (ctypes.c_double * self._n_inputs)()
        self._der_buf = (ctypes.c_double * len(posed))()
        self._reset_inputs()
        self._out = np.zeros(self._n_outputs)
        self._out_ptr = self._out.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        self._flag_buf = (ctypes.c_int * self._n_flags)()
        self._flags = np.frombuffer(self._flag_buf, dtype=np.intc)
        # the hot path calls these ctypes functions directly (argtypes set by fmpy)
        self._set_real_fn = self._fn["fmi2SetReal"]
        self._set_der_fn = self._fn["fmi2SetRealInputDerivatives"]
        self._do_step_fn = self._fn["fmi2DoStep"]
        self._get_real_fn = self._fn["fmi2GetReal"]
        self._get_bool_fn = self._fn["fmi2GetBoolean"]
        if internal_step is not None:
            var = self._vars.get("internalStepSize")
            if var is None:
                self.close()
                raise InputError(f"Parameter `internal_step`: {self.fmu_path.name} has no internalStepSize parameter")
            lo = float(var.min) if var.min is not None else 0.0
            hi = float(var.max) if var.max is not None else np.inf
            ok = isinstance(internal_step, (int, float)) and not isinstance(internal_step, bool)
            if not (ok and np.isfinite(internal_step) and lo <= internal_step <= hi and internal_step > 0):
                self.close()
                raise InputError(f"Parameter `internal_step`: must be a number within [{lo:g}, {hi:g}] s "
                                 f"(the FMU's declared bounds), got {internal_step!r}")
        self._internal_step = internal_step
        self.time = 0.0
        self._initialized = False
        self.parameters = dict(self.parameter_defaults)

    # ------------------------------------------------------------------ FMI plumbing
    def _reset_inputs(self):
        for name, start in zip(self.signals.inputs, self._input_starts):
            self._in_buf[self._input_slot[name]] = start

    def _call(self, name, *args):
        status = self._fn[name](self._component, *args)
        if status > _STATUS_OK_MAX:
            self._raise(name, status)
        return status

    def _raise(self, name, status):
        message = "; ".join(self._messages[-3:])
        self._messages.clear()
        raise FMICallError(name, status, time=self.time, message=message)

    def _set_real(self, names, values):
        vrs = (ctypes.c_uint * len(names))(*[self._vars[n].valueReference for n in names])
        vals = (ctypes.c_double * len(names))(*values)
        self._call("fmi2SetReal", vrs, len(names), vals)

    # ------------------------------------------------------------------ public API
    def reset(self, **parameters):
        """Start a new trial at t = 0 with the given leaf parameters (the rest at the FMU's defaults).

        Parameters
        ----------
        **parameters : float
            Any of the FMU's Real parameters (for the project FMU, :data:`LEAF_PARAMETERS`), by name.

        Raises
        ------
        InputError
            For an unknown name, a non-finite value or one outside the variable's bounds.
        FMICallError
            If the FMU refuses the parameters (its asserts).
        """
        values = dict(self.parameter_defaults)
        for name, value in parameters.items():
            if name not in self.parameter_defaults:
                raise InputError(
                    f"Parameter `{name}`: not a parameter of {self.fmu_path.name}; expected one of "
                    + ", ".join(self.parameter_defaults)
                )
            try:
                v = float(value)
            except (TypeError, ValueError) as exc:
                raise InputError(f"Parameter `{name}`: expected a number, got {value!r}") from exc
            var = self._vars[name]
            lo = float(var.min) if var.min is not None else -np.inf
            hi = float(var.max) if var.max is not None else np.inf
            if not np.isfinite(v) or v < lo or v > hi:
                unit = f" {var.unit}" if var.unit else ""
                raise InputError(f"Parameter `{name}`: must be finite and within [{lo:g}, {hi:g}]{unit}, got {value!r}")
            values[name] = v
        # always from a fresh instance: the FMU's state machine allows setting parameters only before
        # initialization, and a failed attempt may have left it in initialization mode or in error
        self._call("fmi2Reset")
        self._reset_inputs()
        self._initialized = False
        self.time = 0.0
        self._call("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0)
        names = list(values)
        vals = [values[n] for n in names]
        if self._internal_step is not None:
            names.append("internalStepSize")
            vals.append(float(self._internal_step))
        self._set_real(names, vals)
        self._call("fmi2EnterInitializationMode")
        self._call("fmi2ExitInitializationMode")
        self._initialized = True
        self.parameters = values
        return self

    def step(self, dt, y, z, theta_x, vy=0.0, vz=0.0, wx=0.0):
        """Advance by ``dt`` with the hand at (y, z, theta_x) moving at (vy, vz, wx).

        The pose is set at the start of the step and extrapolated linearly with the velocities over it
        (FMI input derivatives), so a coarse step follows a moving hand.

        Parameters
        ----------
        dt : float
            Communication step (s), > 0.
        y, z : float
            Grasp point displacement from the grasp pose (m).
        theta_x : float
            Hand rotation about X from the grasp pose (rad).
        vy, vz : float
            Their rates (m/s); ``vz`` also feeds the petiole's damping.
        wx : float
            Rate of ``theta_x`` (rad/s).
        """
        if not self._initialized:
            raise FMUError("Plant.step called before Plant.reset")
        buf = self._in_buf
        hand = (y, z, theta_x, vy, vz, wx)
        if self._n_hand:
            buf[:self._n_hand] = self._hand_values(hand)
        c = self._component
        status = self._set_real_fn(c, self._vr_inputs, self._n_inputs, buf)
        if status > _STATUS_OK_MAX:
            self._raise("fmi2SetReal", status)
        if self._interpolates and self._n_derivs:
            der = self._der_buf
            der[:] = self._deriv_values(hand)
            status = self._set_der_fn(c, self._vr_derivs, self._n_derivs, self._order, der)
            if status > _STATUS_OK_MAX:
                self._raise("fmi2SetRealInputDerivatives", status)
        status = self._do_step_fn(c, self.time, dt, 1)
        if status > _STATUS_OK_MAX:
            self._raise("fmi2DoStep", status)
        self.time += dt

    def _input_vector(self, values, name):
        """Values by input name (a mapping) or in ``signals.inputs`` order (a sequence) -> [(slot, float)]."""
        inputs = self.signals.inputs
        if isinstance(values, dict):
            unknown = [n for n in values if n not in self._input_slot]
            if unknown:
                raise InputError(f"Parameter `{name}`: {unknown} are not inputs of the signal map; its inputs are "
                                 + (", ".join(inputs) or "none"))
            pairs = list(values.items())
        else:
            arr = np.asarray(values, dtype=float)
            if arr.shape != (len(inputs),):
                raise InputError(f"Parameter `{name}`: expected shape ({len(inputs)},) in the order "
                                 f"{inputs}, got {arr.shape}")
            pairs = list(zip(inputs, arr.tolist()))
        out = []
        for n, v in pairs:
            try:
                v = float(v)
            except (TypeError, ValueError) as exc:
                raise InputError(f"Parameter `{name}`: input {n!r} expects a number, got {v!r}") from exc
            if not np.isfinite(v):
                raise InputError(f"Parameter `{name}`: input {n!r} must be finite, got {v!r}")
            out.append((self._input_slot[n], v))
        return out

    def step_inputs(self, dt, values=None, rates=None):
        """Advance by ``dt`` with the signal map's inputs set by name: the generic form of :meth:`step`.

        Parameters
        ----------
        dt : float
            Communication step (s), > 0.
        values : dict of str to float or array_like of shape (len(signals.inputs),), optional
            Input values at the start of the step, by name or in ``signals.inputs`` order; inputs not given keep
            their last value (their start value after :meth:`reset`).
        rates : dict of str to float or array_like of shape (len(signals.inputs),), optional
            Their time derivatives over the step (FMI input derivatives; ignored by an FMU that cannot
            interpolate inputs); inputs not given are held constant.

        Raises
        ------
        InputError
            For an unknown input name, a wrong shape, a non-finite value or ``dt <= 0``.
        FMICallError
            When the FMU refuses a call.
        """
        if not self._initialized:
            raise FMUError("Plant.step_inputs called before Plant.reset")
        if isinstance(dt, bool) or not isinstance(dt, (int, float, np.floating)) or not (np.isfinite(dt) and dt > 0):
            raise InputError(f"Parameter `dt`: must be a finite number > 0, got {dt!r}")
        for slot, v in self._input_vector({} if values is None else values, "values"):
            self._in_buf[slot] = v
        status = self._set_real_fn(self._component, self._vr_inputs, self._n_inputs, self._in_buf)
        if status > _STATUS_OK_MAX:
            self._raise("fmi2SetReal", status)
        if rates is not None and self._interpolates and self._n_inputs:
            der = self._all_der_buf
            for k in range(self._n_inputs):
                der[k] = 0.0
            for slot, v in self._input_vector(rates, "rates"):
                der[slot] = v
            status = self._set_der_fn(self._component, self._vr_inputs, self._n_inputs, self._all_order, der)
            if status > _STATUS_OK_MAX:
                self._raise("fmi2SetRealInputDerivatives", status)
        status = self._do_step_fn(self._component, self.time, float(dt), 1)
        if status > _STATUS_OK_MAX:
            self._raise("fmi2DoStep", status)
        self.time += float(dt)

    def run_inputs(self, time, inputs=None, **parameters):
        """Reset with ``parameters`` and drive the plant with sampled inputs, by name: the generic :meth:`run`.

        Between samples each input is ramped linearly (its slope is passed as the input derivative).

        Parameters
        ----------
        time : array_like, shape (n,)
            Strictly increasing sample times (s), starting at 0.
        inputs : dict of str to array_like of shape (n,), optional
            Samples of any of ``signals.inputs``; the others stay at their start values.
        **parameters : float
            FMU parameters for :meth:`reset`.

        Returns
        -------
        dict of str to numpy.ndarray
            ``time`` and every name of ``signals.outputs`` and ``signals.flags``, each of shape (n,).
        """
        from ._validation import as_finite_array

        t = as_finite_array(time, "time", ndim=1)
        if t.size < 2 or np.any(np.diff(t) <= 0):
            raise InputError("Parameter `time`: expected at least 2 strictly increasing samples")
        inputs = {} if inputs is None else inputs
        if not isinstance(inputs, dict):
            raise InputError("Parameter `inputs`: expected a dict of input name to samples, got "
                             f"{type(inputs).__name__}")
        self._input_vector({n: 0.0 for n in inputs}, "inputs")  # names checked before any step
        series = {n: as_finite_array(a, n, shape=(t.size,)) for n, a in inputs.items()}
        self.reset(**parameters)
        dt = np.diff(t)
        slopes = {n: np.diff(a) / dt for n, a in series.items()}
        out = np.empty((t.size, self._n_outputs))
        flags = np.zeros((t.size, self._n_flags), dtype=bool)
        out[0] = self.read_outputs()
        flags[0] = self.read_flags_array()
        for i in range(t.size - 1):
            self.step_inputs(float(dt[i]), {n: a[i] for n, a in series.items()},
                             {n: r[i] for n, r in slopes.items()})
            out[i + 1] = self.read_outputs()
            flags[i + 1] = self.read_flags_array()
        result = {"time": t}
        result.update({n: out[:, k] for k, n in enumerate(self.signals.outputs)})
        result.update({n: flags[:, k] for k, n in enumerate(self.signals.flags)})
        return result

    def read_outputs(self):
        """The Real outputs as an array of shape (len(signals.outputs),), in that order (a view refreshed by
        each call: copy it to keep it)."""
        status = self._get_real_fn(self._component, self._vr_outputs, self._n_outputs, self._out_ptr)
        if status > _STATUS_OK_MAX:
            self._raise("fmi2GetReal", status)
        return self._out

    def read_flags(self):
        """The Boolean outputs as a tuple of bool, in the order of ``signals.flags``."""
        return tuple(bool(v) for v in self.read_flags_array())

    def read_flags_array(self):
        """The Boolean outputs as an int array of shape (len(signals.flags),) (a view refreshed by each call)."""
        status = self._get_bool_fn(self._component, self._vr_flags, self._n_flags, self._flag_buf)
        if status > _STATUS_OK_MAX:
            self._raise("fmi2GetBoolean", status)
        return self._flags

    def outputs(self):
        """All outputs by name (Real and Boolean)."""
        out = dict(zip(self.signals.outputs, self.read_outputs().tolist()))
        out.update(zip(self.signals.flags, self.read_flags()))
        return out

    def run(self, time, y, z, theta_x, **parameters):
        """Reset with ``parameters`` and drive the plant along sampled hand trajectories.

        Parameters
        ----------
        time : array_like, shape (n,)
            Strictly increasing sample times (s), starting at 0.
        y, z, theta_x : array_like, shape (n,)
            The hand's displacement at those times; velocities are taken as the slopes between samples.
        **parameters : float
            Leaf parameters for :meth:`reset`.

        Returns
        -------
        dict of str to numpy.ndarray
            ``time`` and every name of ``signals.outputs`` and ``signals.flags``, each of shape (n,).
        """
        from ._validation import as_finite_array

        t = as_finite_array(time, "time", ndim=1)
        arrays = [as_finite_array(a, n, shape=(t.size,)) for a, n in ((y, "y"), (z, "z"), (theta_x, "theta_x"))]
        if t.size < 2 or np.any(np.diff(t) <= 0):
            raise InputError("Parameter `time`: expected at least 2 strictly increasing samples")
        self.reset(**parameters)
        dt = np.diff(t)
        rates = [np.diff(a) / dt for a in arrays]
        out = np.empty((t.size, self._n_outputs))
        flags = np.zeros((t.size, self._n_flags), dtype=bool)
        out[0] = self.read_outputs()
        flags[0] = self.read_flags()
        y_, z_, th_ = (a.tolist() for a in arrays)
        vy, vz, wx = (r.tolist() for r in rates)
        dts = dt.tolist()
        for i in range(t.size - 1):
            self.step(dts[i], y_[i], z_[i], th_[i], vy[i], vz[i], wx[i])
            out[i + 1] = self.read_outputs()
            flags[i + 1] = self.read_flags_array()
        result = {"time": t}
        result.update({n: out[:, k] for k, n in enumerate(self.signals.outputs)})
        result.update({n: flags[:, k] for k, n in enumerate(self.signals.flags)})
        return result

    def model_description_unit(self, name):
        """Unit of an FMU variable as its model description declares it (``"1"`` when it has none).

        Parameters
        ----------
        name : str
            The variable's name in the FMU's model description, for instance ``"Fz"``.

        Returns
        -------
        str
            The variable's own unit, else that of its declared type.

        Raises
        ------
        InputError
            If the FMU has no variable ``name``.
        """
        var = self._vars.get(name)
        if var is None:
            raise InputError(f"Parameter `name`: {self.fmu_path.name} has no variable {name!r}")
        if var.unit:
            return var.unit
        declared = getattr(var.declaredType, "unit", None) if var.declaredType is not None else None
        return declared or "1"

    def close(self):
        """Free the FMU instance and delete its extracted files (also done when the object is collected)."""
        self._finalizer()

    @property
    def closed(self):
        return not self._finalizer.alive

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
