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
import shutil
import tempfile
import weakref
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import FMICallError, FMUError, InputError
from .modelica.build import check_fmu, default_fmu_path

__all__ = ["Plant", "SignalMap", "INPUTS", "OUTPUTS", "FLAGS", "LEAF_PARAMETERS"]

#: Real inputs of the plant, in the order :meth:`Plant.step` sets them.
INPUTS = ("y", "z", "thetaX", "dz")
#: Real outputs read after every step, in this order (see :meth:`Plant.outputs`).
OUTPUTS = (
    "Fy", "Fz", "Mx", "petioleTension", "petioleBaseMoment", "fractureCriterion", "petioleDamage",
    "slip", "gripLateralForce", "tearDamage", "branchLift",
)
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


@dataclass(frozen=True)
class SignalMap:
    """Which FMU variables carry the robot's signals: data, so that another FMU can be plugged in.

    Parameters
    ----------
    pose : tuple of 3 str
        Real inputs fed the hand's (y, z, theta_x) displacement from the grasp pose.
    pose_rate : tuple of 3 (str or None)
        Real inputs fed the rates of (y, z, theta_x), or None where the FMU takes none.
    outputs : tuple of str
        Real outputs read after every step; :meth:`Plant.read_outputs` returns them in this order.
    wrench : tuple of 3 str
        The outputs, among ``outputs``, that are the reaction (Fy, Fz, Mx) on the hand.
    flags : tuple of str
        Boolean outputs that say how the leaf came off (any of them ends the load path).
    """

    pose: tuple = ("y", "z", "thetaX")
    pose_rate: tuple = (None, "dz", None)
    outputs: tuple = OUTPUTS
    wrench: tuple = ("Fy", "Fz", "Mx")
    flags: tuple = FLAGS

    def __post_init__(self):
        if len(self.pose) != 3 or len(self.pose_rate) != 3 or len(self.wrench) != 3:
            raise InputError("Parameter `signals`: pose, pose_rate and wrench each need 3 entries")
        missing = [w for w in self.wrench if w not in self.outputs]
        if missing:
            raise InputError(f"Parameter `signals`: wrench outputs {missing} are not among `outputs`")

    @property
    def inputs(self):
        """All Real inputs the master sets, in the order :meth:`Plant.step` fills them."""
        return tuple(self.pose) + tuple(r for r in self.pose_rate if r is not None)

    @property
    def wrench_index(self):
        """Positions of the wrench within ``outputs``."""
        return [self.outputs.index(w) for w in self.wrench]


def _cleanup(slave, tmpdir):
    # the finalizer holds the slave itself (not the Plant, which must stay collectable): a weak reference
    # would already be dead when this runs, and the instance and library would never be freed
    try:
        slave.freeInstance()  # fmpy's freeInstance also unloads the library
    except Exception:  # pragma: no cover - best effort at interpreter exit
        pass
    shutil.rmtree(tmpdir, ignore_errors=True)


class Plant:
    """A co-simulation instance of the leaf-on-branch FMU.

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
        Names of the FMU variables that carry the robot's signals; the project FMU's by default.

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
        self.signals = SignalMap() if signals is None else signals
        if not isinstance(self.signals, SignalMap):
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
        sig = self.signals
        expected = [(n, "input") for n in sig.inputs] + [(n, "output") for n in sig.outputs + sig.flags]
        for name, causality in expected:
            var = self._vars.get(name)
            if var is None or var.causality != causality:
                raise FMUError(f"FMU {self.fmu_path.name} has no {causality} named {name!r} "
                               f"(SignalMap names it); its {causality}s are "
                               + ", ".join(v.name for v in md.modelVariables if v.causality == causality))
        self.parameter_defaults = {
            v.name: float(v.start) for v in md.modelVariables
            if v.causality == "parameter" and v.type == "Real" and v.name != "internalStepSize"
        }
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
        self._vr_inputs = vr(sig.inputs)
        self._n_inputs = len(sig.inputs)
        self._rate_slots = [i for i, r in enumerate(sig.pose_rate) if r is not None]
        self._vr_outputs = vr(sig.outputs)
        self._n_outputs = len(sig.outputs)
        self._vr_flags = vr(sig.flags)
        self._n_flags = len(sig.flags)
        self._vr_derivs = vr(sig.pose)
        self._order = (ctypes.c_int * 3)(1, 1, 1)
        self._in_buf = (ctypes.c_double * self._n_inputs)()
        self._der_buf = (ctypes.c_double * 3)()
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
        self._fast = None  # see _fast_functions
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
        buf[0], buf[1], buf[2] = y, z, theta_x
        rates = (vy, vz, wx)
        for k, slot in enumerate(self._rate_slots):
            buf[3 + k] = rates[slot]
        c = self._component
        status = self._set_real_fn(c, self._vr_inputs, self._n_inputs, buf)
        if status > _STATUS_OK_MAX:
            self._raise("fmi2SetReal", status)
        if self._interpolates:
            der = self._der_buf
            der[0], der[1], der[2] = vy, vz, wx
            status = self._set_der_fn(c, self._vr_derivs, 3, self._order, der)
            if status > _STATUS_OK_MAX:
                self._raise("fmi2SetRealInputDerivatives", status)
        status = self._do_step_fn(c, self.time, dt, 1)
        if status > _STATUS_OK_MAX:
            self._raise("fmi2DoStep", status)
        self.time += dt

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
        rates = np.column_stack([np.diff(a) / dt for a in arrays])  # (n - 1, 3): vy, vz, wx
        # every step's inputs as one row: the pose, then the rates the FMU takes as inputs
        u = np.ascontiguousarray(np.column_stack([a[:-1] for a in arrays] + [rates[:, k] for k in self._rate_slots]))
        out = np.empty((t.size, self._n_outputs))
        flags = np.zeros((t.size, self._n_flags), dtype=np.intc)
        out[0] = self.read_outputs()
        flags[0] = self.read_flags_array()
        self._run_steps(dt, u, np.ascontiguousarray(rates), out, flags)
        flags = flags.astype(bool)
        result = {"time": t}
        result.update({n: out[:, k] for k, n in enumerate(self.signals.outputs)})
        result.update({n: flags[:, k] for k, n in enumerate(self.signals.flags)})
        return result

    def _run_steps(self, dt, u, rates, out, flags):
        """Step through rows of inputs, writing each step's outputs into rows 1.. of ``out`` and ``flags``.

        The hot loop of :meth:`run`: the FMI functions are called through pointer-typed prototypes with row
        addresses, so a step costs five foreign calls and no Python object beyond the floats. ``dt`` has
        shape (n - 1,), ``u`` (n - 1, n_inputs), ``rates`` (n - 1, 3); ``out`` (n, n_outputs) float64 and
        ``flags`` (n, n_flags) intc, all C-contiguous.
        """
        fn = self._fast_functions()
        set_real, set_der, do_step, get_real, get_bool = fn
        c = self._component
        vr_in, n_in, vr_der, order = self._vr_inputs, self._n_inputs, self._vr_derivs, self._order
        vr_out, n_out, vr_flags, n_flags = self._vr_outputs, self._n_outputs, self._vr_flags, self._n_flags
        u_addr, u_stride = u.ctypes.data, u.strides[0]
        r_addr, r_stride = rates.ctypes.data, rates.strides[0]
        o_addr, o_stride = out.ctypes.data + out.strides[0], out.strides[0]
        f_addr, f_stride = flags.ctypes.data + flags.strides[0], flags.strides[0]
        interpolates = self._interpolates
        # communication points accumulated as Plant.step does (numpy's cumsum adds in order)
        points = np.concatenate(([self.time], self.time + np.cumsum(dt))).tolist()
        for i, h in enumerate(dt.tolist()):
            status = set_real(c, vr_in, n_in, u_addr + i * u_stride)
            if status > _STATUS_OK_MAX:
                self.time = points[i]
                self._raise("fmi2SetReal", status)
            if interpolates:
                status = set_der(c, vr_der, 3, order, r_addr + i * r_stride)
                if status > _STATUS_OK_MAX:
                    self.time = points[i]
                    self._raise("fmi2SetRealInputDerivatives", status)
            status = do_step(c, points[i], h, 1)
            if status > _STATUS_OK_MAX:
                self.time = points[i]
                self._raise("fmi2DoStep", status)
            status = get_real(c, vr_out, n_out, o_addr + i * o_stride)
            if status > _STATUS_OK_MAX:
                self.time = points[i + 1]
                self._raise("fmi2GetReal", status)
            status = get_bool(c, vr_flags, n_flags, f_addr + i * f_stride)
            if status > _STATUS_OK_MAX:
                self.time = points[i + 1]
                self._raise("fmi2GetBoolean", status)
        self.time = points[-1]

    def _fast_functions(self):
        """The five stepping functions of the loaded library with address (void *) arguments."""
        if self._fast is None:
            vp, ct = ctypes.c_void_p, ctypes
            real_io = ct.CFUNCTYPE(ct.c_int, vp, vp, ct.c_size_t, vp)
            der = ct.CFUNCTYPE(ct.c_int, vp, vp, ct.c_size_t, vp, vp)
            step = ct.CFUNCTYPE(ct.c_int, vp, ct.c_double, ct.c_double, ct.c_int)
            dll = self._slave.dll
            self._fast = (real_io(("fmi2SetReal", dll)), der(("fmi2SetRealInputDerivatives", dll)),
                          step(("fmi2DoStep", dll)), real_io(("fmi2GetReal", dll)), real_io(("fmi2GetBoolean", dll)))
        return self._fast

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
