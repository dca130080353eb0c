"""The Kinova Jaco2 (j2n6s300) holding a tea leaf: kinematics, inverse kinematics, servo, controller, sensing.

The co-simulation master uses :class:`Jaco2`::

    arm = Jaco2()                       # default grasp pose, designed gains
    state = arm.reset(rng)              # numpy Generator (or int seed): sensor bias and noise of the trial
    state = arm.step(reference, reference_velocity, wrench, dt=0.01)
    state.displacement, state.velocity  # (y, z, theta_x) of the hand relative to the grasp, and its rate
    state.measured_wrench               # (Fy, Fz, Mx) as the arm estimates it

Modules, one idea each: :mod:`.kinematics` (DH model, FK, Jacobian, limits), :mod:`.ik` (IPOPT inverse
kinematics), :mod:`.grasp` (the grasp pose), :mod:`.dynamics` (gravity and joint inertia), :mod:`.servo` (joint
velocity loop with saturations), :mod:`.controller` (tracking law and its design), :mod:`.compliance` (hand
stiffness), :mod:`.sensing` (force estimate from joint torques), :mod:`.step` (one control period as a CasADi
Function), :mod:`.codegen` (compiling it), :mod:`.arm` (the stepping API).
"""

from .arm import ArmState, Jaco2
from .compliance import HandCompliance
from .controller import TrackingGains, design_tracking_controller, tracking_loop
from .grasp import DEFAULT_GRASP_Q, GraspPose, default_grasp_pose
from .ik import solve_ik
from .kinematics import (
    GRASP_OFFSET_M,
    HOME_Q,
    JOINT_LOWER_RAD,
    JOINT_UPPER_RAD,
    TORQUE_LIMITS_NM,
    VELOCITY_LIMITS_RAD_S,
    forward_kinematics,
    geometric_jacobian,
)
from .sensing import ForceSensing, estimate_wrench
from .servo import SERVO_TIME_CONSTANT_S, ServoModel

__all__ = [
    "ArmState",
    "Jaco2",
    "HandCompliance",
    "TrackingGains",
    "design_tracking_controller",
    "tracking_loop",
    "DEFAULT_GRASP_Q",
    "GraspPose",
    "default_grasp_pose",
    "solve_ik",
    "GRASP_OFFSET_M",
    "HOME_Q",
    "JOINT_LOWER_RAD",
    "JOINT_UPPER_RAD",
    "TORQUE_LIMITS_NM",
    "VELOCITY_LIMITS_RAD_S",
    "forward_kinematics",
    "geometric_jacobian",
    "ForceSensing",
    "estimate_wrench",
    "SERVO_TIME_CONSTANT_S",
    "ServoModel",
]
