"""The Jaco2 arm as the co-simulation master sees it: reset, then step at the communication step.

:class:`Jaco2` holds the grasp pose, the controller's gains, the servo, compliance and sensing models, and the
trial's random state; :meth:`Jaco2.step` advances the arm by one or more 10 ms control periods (the arm's own
100 Hz loop) for a reference and the plant's wrench, and returns an :class:`ArmState`.

Conventions (shared with the plant):

- displacements are of the grasp point relative to the grasp pose, in the robot's base frame: ``y`` lateral and
  ``z`` vertical (m); the other coordinate, ``x``, is held at 0;
- ``theta_x`` (rad) is the hand's rotation about the world X axis relative to the grasp orientation: with
  ``R_rel = R_hand R_grasp^T = Rx(a) Ry(b) Rz(c)`` (fixed-axis rotations about Z, then Y, then X), ``theta_x = a``;
  the rotations about Y (``b``) and Z (``c``) are held at 0, so for the reference ``R_rel = Rx(theta_x)`` exactly;
- the wrench is the plant's reaction on the hand (Fy, Fz in N, Mx in N m about the world X axis at the grasp point);
- the displacement sent to the plant is the joint pose plus the hand's compliant deflection under that wrench.

Timing: the reference, its velocity and the wrench passed to :meth:`Jaco2.step` are those at the start of the step
(held over it); the returned state is at its end.

The period is one CasADi Function (:mod:`.step`) compiled to C and called through ctypes (:mod:`.codegen`):
about 8 us per 10 ms step including the Python around it (the C itself takes ~4 us, 1.2 us of it for the links'
inertial torques that the torque sensors see), against ~110 us through CasADi's own evaluator (``backend="casadi"``,
used when no C compiler is available). An arm pickles (for parallel workers): it is rebuilt from its parameters and
continues where it was.
"""

import functools
import logging
import math

import numpy as np

from .._validation import as_finite_array, check_positive
from ..errors import InputError, SolverError, TeaCosimError
from .codegen import CompiledFunction, find_c_compiler
from .compliance import HandCompliance
from .controller import TrackingGains, design_tracking_controller
from .dynamics import gravity_torque
from .grasp import GraspPose, default_grasp_pose
from .kinematics import GRASP_OFFSET_M, N_JOINTS, euler_xyz_from_rotation, forward_kinematics
from .sensing import ForceSensing, as_generator, estimate_wrench
from .servo import ServoModel
from .step import (
    INPUT_LAYOUT,
    OUTPUT_LAYOUT,
    PARAMETER_LAYOUT,
    STATE_LAYOUT,
    build_step_function,
    layout_size,
    layout_slices,
    step_parameters,
)

__all__ = ["ArmState", "Jaco2"]

_log = logging.getLogger(__name__)
_NS = layout_size(STATE_LAYOUT)
_NY = layout_size(OUTPUT_LAYOUT)
_S = layout_slices(STATE_LAYOUT)
_Y = {k: slice(v.start + _NS, v.stop + _NS) for k, v in layout_slices(OUTPUT_LAYOUT).items()}
_U = layout_slices(INPUT_LAYOUT)
_P = layout_slices(PARAMETER_LAYOUT)
_NOISE_BLOCK = 256  # torque-noise draws made at once (a Generator call per tick would cost ~1 us)


class ArmState:
    """The arm at one instant (read-only views of one array).

    Made by :meth:`Jaco2.reset` and :meth:`Jaco2.step`.

    Parameters
    ----------
    time : float
        Time since :meth:`Jaco2.reset` (s).
    data : numpy.ndarray, shape (53,)
        The step function's state (24 values, laid out by :data:`~tea_cosim.robot.step.STATE_LAYOUT`)
        followed by its outputs (29, :data:`~tea_cosim.robot.step.OUTPUT_LAYOUT`). It is made read-only in
        place, and the attributes below are views of it.

    Attributes
    ----------
    time : float
        Time since :meth:`Jaco2.reset` (s).
    q, qd : numpy.ndarray, shape (6,)
        Joint angles (rad) and speeds (rad/s).
    displacement : numpy.ndarray, shape (3,)
        Hand (grasp point) displacement (y m, z m, theta_x rad) relative to the grasp pose, deflection included:
        what is sent to the plant.
    velocity : numpy.ndarray, shape (3,)
        Its time derivative (m/s, m/s, rad/s): the joint pose's exact rate plus the deflection's change over the
        last period divided by its length.
    measured_wrench : numpy.ndarray, shape (3,)
        (Fy N, Fz N, Mx N m) as the arm estimates it from its joint torques.
    joint_pose : numpy.ndarray, shape (6,)
        (x, y, z, a, b, c) of the joint pose (no deflection) relative to the grasp pose; ``a = theta_x``.
    hold_error : numpy.ndarray, shape (3,)
        The held coordinates (x m, rotation about Y rad, rotation about Z rad) of the joint pose.
    command : numpy.ndarray, shape (6,)
        Joint-speed command computed in the last period (rad/s).
    torque : numpy.ndarray, shape (6,)
        Motor torques (N m).
    velocity_saturated, torque_saturated : bool
        Whether a speed / torque limit was active in the last period.
    """

    __slots__ = ("time", "_data")

    def __init__(self, time, data):
        self.time = float(time)
        data.flags.writeable = False
        self._data = data

    q = property(lambda self: self._data[_S["q"]])
    qd = property(lambda self: self._data[_S["qd"]])
    displacement = property(lambda self: self._data[_Y["displacement"]])
    velocity = property(lambda self: self._data[_Y["velocity"]])
    measured_wrench = property(lambda self: self._data[_Y["measured_wrench"]])
    joint_pose = property(lambda self: self._data[_Y["joint_pose"]])
    hold_error = property(lambda self: self._data[_Y["joint_pose"]][[0, 4, 5]])
    command = property(lambda self: self._data[_Y["command"]])
    torque = property(lambda self: self._data[_Y["torque"]])
    velocity_saturated = property(lambda self: bool(self._data[_Y["velocity_saturated"]][0]))
    torque_saturated = property(lambda self: bool(self._data[_Y["torque_saturated"]][0]))

    def as_dict(self):
        """All fields as a dict of floats, bools and (copied) arrays."""
        names = ("q", "qd", "displacement", "velocity", "measured_wrench", "joint_pose", "hold_error", "command",
                 "torque", "velocity_saturated", "torque_saturated")
        out = {"time": self.time}
        for n in names:
            v = getattr(self, n)
            out[n] = v.copy() if isinstance(v, np.ndarray) else v
        return out

    def __repr__(self):
        d = np.array2string(self.displacement, precision=5)
        w = np.array2string(self.measured_wrench, precision=3)
        return f"ArmState(time={self.time:.3f}, displacement={d}, measured_wrench={w})"


class Jaco2:
    """Kinova Jaco2 (j2n6s300) holding a leaf: Cartesian tracking at 100 Hz, servo, compliance, force sensing.

    Parameters
    ----------
    grasp_pose : GraspPose, optional
        Where the hand holds the petiole; default :func:`~.grasp.default_grasp_pose`.
    dt_control : float
        The arm's control period (s), 0.01 for the Jaco2.
    gains : TrackingGains, optional
        Controller gains; default :func:`~.controller.design_tracking_controller` for this servo and period.
    servo : ServoModel, optional
        Joint servo parameters (time constant, sub-steps).
    compliance : HandCompliance, optional
        Hand stiffness.
    sensing : ForceSensing, optional
        Torque-sensor noise model of the force estimate.
    command_delay : bool
        One sample of delay between a command's computation and its action (default True, as designed for).
    backend : {"auto", "compiled", "casadi"}
        ``"compiled"``: generated C through ctypes (needs a C compiler, compiled once and cached on disk);
        ``"casadi"``: CasADi's evaluator (~110 us a step); ``"auto"``: compiled when a compiler is found.
    random_state : numpy.random.Generator or int, optional
        If given, :meth:`reset` is called with it.

    Attributes
    ----------
    design_report : dict or None
        The control design report when the gains were designed here.

    Examples
    --------
    >>> import numpy as np
    >>> from tea_cosim.robot import Jaco2
    >>> arm = Jaco2()
    >>> state = arm.reset(np.random.default_rng(1))
    >>> state = arm.step([0.0, 0.001, 0.0], [0.0, 0.0, 0.0], [0.0, -0.5, 0.0], 0.01)
    >>> state.q.shape, state.displacement.shape
    ((6,), (3,))
    """

    def __init__(
        self,
        grasp_pose=None,
        dt_control=0.01,
        gains=None,
        servo=None,
        compliance=None,
        sensing=None,
        command_delay=True,
        backend="auto",
        random_state=None,
    ):
        self.grasp_pose = default_grasp_pose() if grasp_pose is None else grasp_pose
        if not isinstance(self.grasp_pose, GraspPose):
            raise InputError(f"Parameter `grasp_pose`: expected a GraspPose, got {type(grasp_pose).__name__}")
        self.dt_control = check_positive(dt_control, "dt_control")
        self.servo = ServoModel() if servo is None else servo
        self.compliance = HandCompliance() if compliance is None else compliance
        self.sensing = ForceSensing() if sensing is None else sensing
        for name, value, cls in (("servo", self.servo, ServoModel), ("compliance", self.compliance, HandCompliance),
                                 ("sensing", self.sensing, ForceSensing)):
            if not isinstance(value, cls):
                raise InputError(f"Parameter `{name}`: expected a {cls.__name__}, got {type(value).__name__}")
        self.command_delay = bool(command_delay)
        self.design_report = None
        if gains is None:
            gains, report = _default_design(self.servo.time_constant, self.dt_control, int(self.command_delay))
            self.design_report = dict(report)
        elif not isinstance(gains, TrackingGains):
            raise InputError(f"Parameter `gains`: expected a TrackingGains, got {type(gains).__name__}")
        self.gains = gains
        self.step_function = build_step_function(self.dt_control, int(self.servo.substeps), GRASP_OFFSET_M)
        self._parameters = step_parameters(
            self.grasp_pose.position,
            self.grasp_pose.rotation,
            gains,
            self.servo.time_constant,
            compliance=self.compliance,
            filter_coefficient=self.sensing.filter_coefficient(self.dt_control),
            command_delay=self.command_delay,
            sensing=self.sensing,
        )
        self.backend, self._compiled = self._choose_backend(backend)
        # Two state+output buffers used alternately: the state a call writes is read by the next call as is.
        self._buffers = (np.zeros(_NS + _NY), np.zeros(_NS + _NY))
        self._inputs = np.zeros(layout_size(INPUT_LAYOUT))
        self._u9 = self._inputs[:9]
        self._flip = 0
        self._bind()
        self._rng = None
        self._state = None
        self._time = 0.0
        if random_state is not None:
            self.reset(random_state)

    # --- configuration ------------------------------------------------------------------------------------
    def _bind(self):
        self._bindings = None
        if self.backend == "compiled":
            a, b = self._buffers
            self._bindings = tuple(
                self._compiled.bind([src[:_NS], self._inputs, self._parameters], [dst[:_NS], dst[_NS:]])
                for src, dst in ((a, b), (b, a))
            )

    def __getstate__(self):
        # ctypes objects do not pickle: drop them and rebuild on unpickling (the library is in the disk cache).
        state = self.__dict__.copy()
        for key in ("_compiled", "_bindings", "step_function"):
            state.pop(key, None)
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._u9 = self._inputs[:9]
        self.step_function = build_step_function(self.dt_control, int(self.servo.substeps), GRASP_OFFSET_M)
        self._compiled = CompiledFunction(self.step_function) if self.backend == "compiled" else None
        self._bind()

    def _choose_backend(self, backend):
        if backend not in ("auto", "compiled", "casadi"):
            raise InputError(f"Parameter `backend`: expected 'auto', 'compiled' or 'casadi', got {backend!r}")
        if backend == "casadi":
            return "casadi", None
        if backend == "auto" and find_c_compiler() is None:
            _log.info("No C compiler found: the robot step runs on CasADi's evaluator (slower)")
            return "casadi", None
        try:
            return "compiled", CompiledFunction(self.step_function)
        except SolverError as exc:
            if backend == "compiled":
                raise
            _log.info("Compiling the robot step failed, using CasADi's evaluator: %s", exc)
            return "casadi", None

    @property
    def parameters(self):
        """Copy of the step Function's parameter vector (see :data:`~.step.PARAMETER_LAYOUT`), shape (31,)."""
        return self._parameters.copy()

    @property
    def time(self):
        """Time since the last :meth:`reset` (s)."""
        return self._time

    @property
    def state(self):
        """The current :class:`ArmState` (``None`` before :meth:`reset`)."""
        return self._state

    # --- trial --------------------------------------------------------------------------------------------
    def reset(self, random_state):
        """Start a trial: the hand at the grasp pose, at rest, new sensor bias and noise stream.

        Parameters
        ----------
        random_state : numpy.random.Generator or int
            Source of the trial's sensor bias and noise (an int is a seed for ``numpy.random.default_rng``).

        Returns
        -------
        ArmState
            The state at time 0.
        """
        rng = as_generator(random_state)
        bias = self.sensing.draw_bias(rng)
        self._parameters[_P["torque_bias"]] = bias
        self._rng = rng
        self._noise = np.zeros((_NOISE_BLOCK, N_JOINTS))
        self._noise_index = _NOISE_BLOCK
        self._noisy = bool(np.any(self.sensing.noise_std > 0))
        q = self.grasp_pose.q
        buf = self._buffers[self._flip]
        buf[:] = 0.0
        buf[_S["q"]] = q
        # at rest only the gravity model's error adds to the bias; the filter starts settled
        gravity = gravity_torque(q)
        residual = self.sensing.unmodelled_torque(gravity, np.zeros(N_JOINTS))
        buf[_S["measured_wrench"]] = estimate_wrench(q, np.zeros(3), bias - residual)
        buf[_Y["measured_wrench"]] = buf[_S["measured_wrench"]]
        buf[_Y["joint_pose"]] = _pose_coordinates(q, self.grasp_pose)
        buf[_Y["displacement"]] = buf[_Y["joint_pose"]][[1, 2, 3]]
        buf[_Y["torque"]] = gravity
        self._time = 0.0
        self._state = ArmState(0.0, buf.copy())
        return self._state

    def step(self, reference, reference_velocity=None, wrench=None, dt=None):
        """Advance the arm over one communication step.

        Parameters
        ----------
        reference : array_like, shape (3,)
            Reference (y m, z m, theta_x rad) relative to the grasp pose, at the start of the step.
        reference_velocity : array_like, shape (3,), optional
            Its time derivative (feedforward); zero by default.
        wrench : array_like, shape (3,), optional
            The plant's reaction on the hand (Fy N, Fz N, Mx N m), held over the step; zero by default.
        dt : float, optional
            Step length (s), a whole number of control periods; default one period.

        Returns
        -------
        ArmState
            The state at the end of the step.

        Raises
        ------
        InputError
            On a non-finite or mis-shaped input, or a ``dt`` that is not a multiple of the control period.
        """
        if self._rng is None:
            raise TeaCosimError("Jaco2.step: call reset(random_state) first")
        n = 1 if dt is None or (type(dt) is float and dt == self.dt_control) else self._ticks(dt)
        u = self._inputs
        self._load(u, 0, reference, "reference")
        self._load(u, 3, reference_velocity, "reference_velocity")
        self._load(u, 6, wrench, "wrench")
        u9 = self._u9
        if not math.isfinite(u9.dot(u9)):
            # Slow path only to name the culprit (the fast check also trips on |values| > 1e154).
            as_finite_array(u[0:3], "reference")
            as_finite_array(u[3:6], "reference_velocity")
            as_finite_array(u[6:9], "wrench")
        noise = u[9:15]
        compiled = self.backend == "compiled"
        for _ in range(n):
            if self._noisy:
                if self._noise_index == _NOISE_BLOCK:
                    self._noise = self.sensing.draw_noise(self._rng, _NOISE_BLOCK)
                    self._noise_index = 0
                noise[:] = self._noise[self._noise_index]
                self._noise_index += 1
            if compiled:
                self._compiled.call(self._bindings[self._flip])
            else:
                src, dst = self._buffers[self._flip], self._buffers[1 - self._flip]
                s_next, y = self.step_function(src[:_NS], u, self._parameters)
                dst[:_NS] = np.asarray(s_next).ravel()
                dst[_NS:] = np.asarray(y).ravel()
            self._flip ^= 1
        self._time += n * self.dt_control
        self._state = ArmState(self._time, self._buffers[self._flip].copy())
        return self._state

    def track(self, reference, reference_velocity=None, wrench=None, dt=None):
        """Follow a whole reference trajectory against a prescribed wrench (no plant), from the current state.

        Parameters
        ----------
        reference : array_like, shape (n, 3)
            Reference (y, z, theta_x) at the start of each step.
        reference_velocity : array_like, shape (n, 3), optional
        wrench : array_like, shape (n, 3) or (3,), optional
            Wrench on the hand at each step (or constant).
        dt : float, optional
            Step length (s), default one control period.

        Returns
        -------
        dict of numpy.ndarray
            ``time`` (n,), and ``q``, ``qd`` (n, 6), ``displacement``, ``velocity``, ``measured_wrench``,
            ``hold_error`` (n, 3), ``joint_pose``, ``command``, ``torque`` (n, 6), ``velocity_saturated``,
            ``torque_saturated`` (n,) at the end of each step.

        Examples
        --------
        >>> import numpy as np
        >>> from tea_cosim.robot import Jaco2
        >>> arm = Jaco2(random_state=0)
        >>> out = arm.track(np.zeros((5, 3)))
        >>> out["displacement"].shape
        (5, 3)
        """
        ref = as_finite_array(reference, "reference", shape=(None, 3))
        n = ref.shape[0]
        vel = np.zeros((n, 3)) if reference_velocity is None else as_finite_array(
            reference_velocity, "reference_velocity", shape=(n, 3))
        w = np.zeros(3) if wrench is None else as_finite_array(wrench, "wrench")
        if w.shape == (3,):
            w = np.broadcast_to(w, (n, 3))
        elif w.shape != (n, 3):
            raise InputError(f"Parameter `wrench`: expected shape (3,) or ({n}, 3), got {w.shape}")
        rows = [self.step(ref[k], vel[k], w[k], dt) for k in range(n)]
        out = {"time": np.array([r.time for r in rows])}
        for name in ("q", "qd", "displacement", "velocity", "measured_wrench", "hold_error", "joint_pose",
                     "command", "torque"):
            out[name] = np.array([getattr(r, name) for r in rows]).reshape(n, -1)
        out["velocity_saturated"] = np.array([r.velocity_saturated for r in rows], dtype=bool)
        out["torque_saturated"] = np.array([r.torque_saturated for r in rows], dtype=bool)
        return out

    # --- helpers ------------------------------------------------------------------------------------------
    def _ticks(self, dt):
        try:
            dt = float(dt)
        except (TypeError, ValueError) as exc:
            raise InputError(f"Parameter `dt`: expected a number, got {dt!r}") from exc
        n = round(dt / self.dt_control) if math.isfinite(dt) else 0
        if n < 1 or abs(n * self.dt_control - dt) > 1e-9 * max(1.0, dt):
            raise InputError(
                f"Parameter `dt`: must be a positive multiple of the control period {self.dt_control:g} s, got {dt!r}"
            )
        return n

    @staticmethod
    def _load(u, i, value, name):
        if value is None:
            u[i:i + 3] = 0.0
        elif type(value) is np.ndarray and value.shape == (3,) and value.dtype.kind == "f":
            u[i:i + 3] = value  # fast path: casting to float, finiteness checked on the whole input
        else:
            try:
                arr = np.asarray(value, dtype=float)
            except (TypeError, ValueError) as exc:
                raise InputError(f"Parameter `{name}`: expected 3 numbers, got {value!r:.80}") from exc
            if arr.shape != (3,):
                raise InputError(f"Parameter `{name}`: expected shape (3,), got {arr.shape}")
            u[i:i + 3] = arr


@functools.lru_cache(maxsize=32)
def _default_design(time_constant, dt, delay_steps):
    # Cached: a Monte Carlo study builds many arms with the same servo.
    return design_tracking_controller(time_constant, dt, delay_steps=delay_steps)


def _pose_coordinates(q, grasp):
    """(x, y, z, a, b, c) of the grasp frame at ``q`` relative to ``grasp`` (numpy), shape (6,)."""
    T = forward_kinematics(q)
    return np.concatenate([T[:3, 3] - grasp.position, euler_xyz_from_rotation(T[:3, :3] @ grasp.rotation.T)])
