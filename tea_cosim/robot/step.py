"""One 10 ms period of the whole robot as a single CasADi Function: controller, servo, sensing, compliance.

Building the period as *one* SX Function lets it be generated as C and compiled (:mod:`.codegen`), so a period
costs a few microseconds instead of the ~30 us of each CasADi call from Python. Everything that can change between
arms or trials (grasp pose, gains, servo lag, stiffness, filter, sensor bias) is an input, so one compiled library
serves every configuration.

Order of events in the period starting at t_k (state at t_k, inputs held over the period):

1. the controller reads q_k, computes the grasp frame and its Jacobian and the new joint-speed command for the
   reference at t_k (:func:`~.controller.tracking_command_expr`);
2. the servo follows the command computed one tick earlier (one sample of delay, ``command_delay = 1``; with 0
   the new command acts at once), with gravity, inertia and the wrench's joint torques at q_k
   (:func:`~.servo.servo_period_expr`);
3. the torque sensors see the wrench and the links' gravity and inertial torques at q_k, qd_k and the servo's
   acceleration at t_k (:func:`~.dynamics.inertial_torque_expr`); the estimate subtracts the firmware's model of
   them (:func:`~.sensing.unmodelled_torque_expr`, :func:`~.sensing.estimate_wrench_expr`) and is filtered;
4. the hand deflects under the wrench (:mod:`.compliance`); outputs are the pose and velocity at t_{k+1}.

Layouts (all flat vectors; see :data:`STATE_LAYOUT`, :data:`INPUT_LAYOUT`, :data:`PARAMETER_LAYOUT`,
:data:`OUTPUT_LAYOUT` for names and sizes, in order).
"""

import functools

import casadi as ca
import numpy as np

from .compliance import HandCompliance
from .controller import orientation_error_expr, tracking_command_expr
from .dynamics import gravity_torque_expr, inertia_diagonal_expr, inertial_torque_expr
from .kinematics import (
    GRASP_OFFSET_M,
    N_JOINTS,
    VELOCITY_LIMITS_RAD_S,
    euler_xyz_from_rotation,
    geometric_jacobian_expr,
    grasp_transform,
    rotation_x,
)
from .sensing import ForceSensing, estimate_wrench_expr, unmodelled_torque_expr, wrench6
from .servo import servo_period_expr

__all__ = [
    "STATE_LAYOUT",
    "INPUT_LAYOUT",
    "PARAMETER_LAYOUT",
    "OUTPUT_LAYOUT",
    "layout_slices",
    "layout_size",
    "pack",
    "pose_coordinates_expr",
    "build_step_function",
    "step_parameters",
]

STATE_LAYOUT = (
    ("q", 6),  # joint angles (rad)
    ("qd", 6),  # joint speeds (rad/s)
    ("command", 6),  # command computed at the previous tick, still to be applied (rad/s)
    ("measured_wrench", 3),  # filtered estimate (Fy, Fz, Mx)
    ("deflection", 3),  # hand deflection (y m, z m, theta_x rad)
)
INPUT_LAYOUT = (
    ("reference", 3),  # (y m, z m, theta_x rad) relative to the grasp pose
    ("reference_velocity", 3),
    ("wrench", 3),  # (Fy N, Fz N, Mx N m) reaction on the hand
    ("torque_noise", 6),  # N m, this tick's draw
)
PARAMETER_LAYOUT = (
    ("grasp_position", 3),
    ("grasp_rotation", 9),  # column-major 3x3
    ("kp_translation", 1),
    ("kp_rotation", 1),
    ("feedforward", 1),
    ("damping", 1),
    ("servo_time_constant", 1),
    ("command_delay", 1),  # 1: one sample of delay, 0: none
    ("stiffness", 3),  # (k_y, k_z, k_rot)
    ("filter_coefficient", 1),
    ("torque_bias", 6),
    ("gravity_model_error", 1),  # 1 - model_mass_ratio: the share of gravity left in the estimate
    ("inertia_model_error", 1),  # the share of the inertial torques left in it (ForceSensing.inertia_weight)
)
OUTPUT_LAYOUT = (
    ("displacement", 3),  # (y, z, theta_x) of the hand relative to the grasp pose, deflection included
    ("velocity", 3),  # its time derivative
    ("measured_wrench", 3),  # (Fy, Fz, Mx) as the arm reports it
    ("joint_pose", 6),  # (x, y, z, a, b, c) of the joint pose relative to the grasp pose, no deflection
    ("command", 6),  # joint-speed command computed this tick (rad/s)
    ("torque", 6),  # motor torques (N m)
    ("velocity_saturated", 1),  # 1 if the command was scaled down to the speed limits
    ("torque_saturated", 1),  # 1 if a torque limit cut the acceleration
)


def layout_slices(layout):
    """``{name: slice}`` of a layout."""
    out, i = {}, 0
    for name, n in layout:
        out[name] = slice(i, i + n)
        i += n
    return out


def layout_size(layout):
    """Total length of a layout."""
    return sum(n for _, n in layout)


def pack(layout, values):
    """Flat vector of a layout from ``{name: value}`` (every name required).

    Parameters
    ----------
    layout : tuple of (str, int)
    values : dict

    Returns
    -------
    numpy.ndarray, shape (layout_size(layout),)
    """
    out = np.empty(layout_size(layout))
    for name, sl in layout_slices(layout).items():
        out[sl] = np.asarray(values[name], dtype=float).ravel(order="F")
    return out


def _split(vec, layout):
    return {name: vec[sl] for name, sl in layout_slices(layout).items()}


def pose_coordinates_expr(q, grasp_position, grasp_rotation, grasp_offset=GRASP_OFFSET_M):
    """Pose of the grasp frame at ``q`` relative to the grasp pose (symbolic), shape (6,).

    ``(dx, dy, dz)`` is the position difference in the base frame (m); ``(a, b, c)`` are the XYZ angles of
    ``R_rel = R(q) R_grasp^T = Rx(a) Ry(b) Rz(c)`` (rad), so ``a`` is theta_x, the rotation about the world X axis,
    and ``b``, ``c`` the held rotations about Y and Z.

    Parameters
    ----------
    q : casadi.SX or casadi.MX, shape (6,)
        Joint angles (rad).
    grasp_position : casadi.SX or array_like, shape (3,)
        Grasp-point position of the grasp pose in the base frame (m).
    grasp_rotation : casadi.SX or numpy.ndarray, shape (3, 3)
        Grasp-frame orientation of the grasp pose (columns: hand x, y, z in the base frame).
    grasp_offset : float
        Fingertip distance beyond the end-effector frame (m).

    Returns
    -------
    casadi.SX or casadi.MX, shape (6,)
        ``(dx, dy, dz, a, b, c)``.
    """
    T = grasp_transform(q, grasp_offset)
    R_rel = ca.mtimes(T[:3, :3], grasp_rotation.T)
    return ca.vertcat(T[:3, 3] - grasp_position, euler_xyz_from_rotation(R_rel))


@functools.lru_cache(maxsize=None)
def build_step_function(dt=0.01, substeps=10, grasp_offset=GRASP_OFFSET_M):
    """The robot's control period as a CasADi SX Function.

    Parameters
    ----------
    dt : float
        Control period (s).
    substeps : int
        Servo integration sub-steps.
    grasp_offset : float
        Fingertip distance beyond the end-effector frame (m).

    Returns
    -------
    casadi.Function
        ``robot_step(state[24], inputs[15], params[31]) -> (state_next[24], outputs[29])``.

    Examples
    --------
    >>> from tea_cosim.robot.step import build_step_function
    >>> build_step_function().name()
    'robot_step'
    """
    s = ca.SX.sym("state", layout_size(STATE_LAYOUT))
    u = ca.SX.sym("inputs", layout_size(INPUT_LAYOUT))
    P = ca.SX.sym("params", layout_size(PARAMETER_LAYOUT))
    S, U, Q = _split(s, STATE_LAYOUT), _split(u, INPUT_LAYOUT), _split(P, PARAMETER_LAYOUT)
    p_g = Q["grasp_position"]
    R_g = ca.reshape(Q["grasp_rotation"], 3, 3)

    # Kinematic helpers as Functions of a pure symbol, called (and inlined) on expressions below.
    qs = ca.SX.sym("q", N_JOINTS)
    pg_s, Rg_s = ca.SX.sym("pg", 3), ca.SX.sym("Rg", 3, 3)
    T_s = grasp_transform(qs, grasp_offset)
    frame = ca.Function("frame", [qs], [T_s[:3, 3], T_s[:3, :3], geometric_jacobian_expr(qs, grasp_offset)])
    coords = pose_coordinates_expr(qs, pg_s, Rg_s, grasp_offset)
    qd_s = ca.SX.sym("qd", N_JOINTS)
    plant_coords = coords[[1, 2, 3]]
    pose_fn = ca.Function(
        "pose", [qs, qd_s, pg_s, Rg_s], [coords, ca.jtimes(plant_coords, qs, qd_s)]
    )
    loads = ca.Function("loads", [qs], [gravity_torque_expr(qs), inertia_diagonal_expr(qs)])
    qdd_s = ca.SX.sym("qdd", N_JOINTS)
    links = ca.Function("inertial", [qs, qd_s, qdd_s], [inertial_torque_expr(qs, qd_s, qdd_s)])

    # 1. controller at q_k
    q, qd = S["q"], S["qd"]
    p, R, J = frame(q)
    ref, ref_v = U["reference"], U["reference_velocity"]
    p_ref = p_g + ca.vertcat(0, ref[0], ref[1])
    R_ref = ca.mtimes(rotation_x(ref[2]), R_g)
    error = ca.vertcat(p_ref - p, orientation_error_expr(R_ref, R))
    v_ref = ca.vertcat(0, ref_v[0], ref_v[1], ref_v[2], 0, 0)
    command, scaled = tracking_command_expr(
        J, error, v_ref, Q["kp_translation"], Q["kp_rotation"], Q["feedforward"], Q["damping"],
        VELOCITY_LIMITS_RAD_S,
    )
    # 2. servo
    delay = Q["command_delay"]
    applied = delay * S["command"] + (1 - delay) * command
    w = U["wrench"]
    gravity, inertia = loads(q)
    load = gravity - ca.mtimes(J.T, wrench6(w))
    servo = servo_period_expr(q, qd, applied, dt, Q["servo_time_constant"], load, inertia, substeps)
    # 3. sensing
    unmodelled = unmodelled_torque_expr(gravity, links(q, qd, servo["acceleration"]), Q["gravity_model_error"],
                                        Q["inertia_model_error"])
    w_hat = estimate_wrench_expr(J, w, Q["torque_bias"] + U["torque_noise"] - unmodelled)
    alpha = Q["filter_coefficient"]
    measured = S["measured_wrench"] + alpha * (w_hat - S["measured_wrench"])
    # 4. compliance and outputs at t_{k+1}
    deflection = w / Q["stiffness"]
    coords1, rate1 = pose_fn(servo["q"], servo["qd"], p_g, R_g)
    displacement = coords1[[1, 2, 3]] + deflection
    velocity = rate1 + (deflection - S["deflection"]) / dt

    state_next = ca.vertcat(servo["q"], servo["qd"], command, measured, deflection)
    outputs = ca.vertcat(
        displacement, velocity, measured, coords1, command, servo["torque"], scaled, servo["torque_saturated"]
    )
    state_next, outputs = ca.cse([state_next, outputs])
    return ca.Function(
        "robot_step", [s, u, P], [state_next, outputs], ["state", "inputs", "params"], ["state_next", "outputs"]
    )


def step_parameters(grasp_position, grasp_rotation, gains, servo_time_constant, compliance=None,
                       filter_coefficient=1.0, torque_bias=None, command_delay=True, sensing=None):
    """Parameter vector of :func:`build_step_function` (see :data:`PARAMETER_LAYOUT`), shape (31,).

    Parameters
    ----------
    grasp_position : array_like, shape (3,)
        Grasp-point position of the grasp pose in the base frame (m).
    grasp_rotation : array_like, shape (3, 3)
        Grasp-frame orientation of the grasp pose (packed column-major).
    gains : tea_cosim.robot.controller.TrackingGains
        Supplies ``kp_translation``, ``kp_rotation``, ``feedforward`` and ``damping``.
    servo_time_constant : float
        Velocity-loop time constant of the joint servo (s), :attr:`~tea_cosim.robot.servo.ServoModel.time_constant`.
    compliance : tea_cosim.robot.compliance.HandCompliance, optional
        Supplies the hand's stiffness (k_y N/m, k_z N/m, k_rot N m/rad); default ``HandCompliance()``.
    filter_coefficient : float
        Weight of the new wrench estimate in the first-order filter applied each period,
        ``measured += filter_coefficient * (estimate - measured)``; 1 means no filtering (see
        :meth:`~tea_cosim.robot.sensing.ForceSensing.filter_coefficient`).
    torque_bias : array_like, shape (6,), optional
        Joint torque-sensor bias (N m); zero by default.
    command_delay : bool
        True: the servo applies the command computed one period earlier; False: the new command at once.
    sensing : tea_cosim.robot.sensing.ForceSensing, optional
        Supplies the firmware model's errors (``model_mass_ratio``, ``compensate_inertia``); default
        ``ForceSensing()``. Its noise, bias and filter are not read here (see ``filter_coefficient`` and
        ``torque_bias``).

    Returns
    -------
    numpy.ndarray, shape (31,)
    """
    compliance = HandCompliance() if compliance is None else compliance
    sensing = ForceSensing() if sensing is None else sensing
    return pack(
        PARAMETER_LAYOUT,
        {
            "grasp_position": grasp_position,
            "grasp_rotation": np.asarray(grasp_rotation, dtype=float),
            "kp_translation": gains.kp_translation,
            "kp_rotation": gains.kp_rotation,
            "feedforward": gains.feedforward,
            "damping": gains.damping,
            "servo_time_constant": servo_time_constant,
            "command_delay": 1.0 if command_delay else 0.0,
            "stiffness": compliance.stiffness,
            "filter_coefficient": filter_coefficient,
            "torque_bias": np.zeros(N_JOINTS) if torque_bias is None else torque_bias,
            "gravity_model_error": 1.0 - sensing.model_mass_ratio,
            "inertia_model_error": sensing.inertia_weight,
        },
    )
