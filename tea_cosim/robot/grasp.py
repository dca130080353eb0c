"""The grasp pose: where the hand holds the petiole, the origin of the plant's displacements.

Default for the study (:data:`DEFAULT_GRASP_POSITION_M`, :data:`DEFAULT_GRASP_ROTATION`): a tea leaf in front of
the robot, 40 cm high (12 cm above the shoulder joint), at (0.30, -0.35, 0.40) m in the base frame (-y is the side
the arm faces at home), 46 cm from the base axis; the hand approaches the petiole from the side along the world
+X axis (hand z = world X), with its x axis along world Y and its y axis up (world Z), close to the orientation of
Kinova's home pose. In this pose joints 2, 3 and 6 have horizontal axes along world X, so the plucking motion
(y, z and theta_x about world X) is carried by them alone, far from singularities and joint limits: along
y in [-4, 4] cm, z in [-1, 7] cm, theta_x in [-0.3, 1.5] rad, the Jacobian's smallest singular value stays above
0.16 and joints 2 and 3 within 193..211 deg and 64..86 deg (limits 47..313 and 19..341 deg).
Its joint solution (IPOPT, seeded at home, residual < 1e-10 m) is :data:`DEFAULT_GRASP_Q`.
"""

from dataclasses import dataclass, field

import numpy as np

from .._validation import as_finite_array
from ..errors import InputError
from .ik import check_rotation_matrix, pose_error, solve_ik
from .kinematics import GRASP_OFFSET_M, HOME_Q, N_JOINTS, check_joint_limits

__all__ = [
    "DEFAULT_GRASP_POSITION_M",
    "DEFAULT_GRASP_ROTATION",
    "DEFAULT_GRASP_Q",
    "GraspPose",
    "default_grasp_pose",
]

DEFAULT_GRASP_POSITION_M = np.array([0.30, -0.35, 0.40])
#: Columns: hand x = world Y, hand y = world Z, hand z (approach) = world X.
DEFAULT_GRASP_ROTATION = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
DEFAULT_GRASP_Q = np.array(
    [4.699538300354071, 3.592355353455593, 1.267382014693518, 4.094686926801134, 1.8974185192213522,
     1.7161114676925928]
)
for _a in (DEFAULT_GRASP_POSITION_M, DEFAULT_GRASP_ROTATION, DEFAULT_GRASP_Q):
    _a.flags.writeable = False


@dataclass(frozen=True)
class GraspPose:
    """A grasp pose of the hand and its joint solution.

    Parameters
    ----------
    position : array_like, shape (3,)
        Grasp-point position in the base frame (m).
    rotation : array_like, shape (3, 3)
        Grasp-frame orientation (columns: hand x, y, z in the base frame).
    q : array_like, shape (6,), optional
        Joint solution; computed by :func:`~.ik.solve_ik` (seeded with ``seed``) when omitted, checked otherwise.
    seed : array_like, shape (6,), optional
        IK seed, default :data:`~.kinematics.HOME_Q`.

    Raises
    ------
    UnreachablePoseError
        If the pose is out of reach.

    Examples
    --------
    >>> from tea_cosim.robot.grasp import GraspPose
    >>> g = GraspPose([0.30, -0.35, 0.42], [[0, 0, 1], [1, 0, 0], [0, 1, 0]])
    >>> g.q.shape
    (6,)
    """

    position: np.ndarray
    rotation: np.ndarray
    q: np.ndarray = None
    seed: np.ndarray = field(default=None, repr=False, compare=False)

    def __post_init__(self):
        p = as_finite_array(self.position, "position", shape=(3,)).copy()
        R = check_rotation_matrix(self.rotation).copy()
        if self.q is None:
            seed = HOME_Q if self.seed is None else as_finite_array(self.seed, "seed", shape=(N_JOINTS,))
            q = solve_ik(p, R, seed=seed)
        else:
            q = check_joint_limits(self.q).copy()
            dp, dth = pose_error(q, p, R, GRASP_OFFSET_M)
            if dp > 1e-6 or dth > 1e-5:
                raise InputError(
                    f"Parameter `q`: it puts the grasp frame {dp * 1e3:.3g} mm and {np.rad2deg(dth):.3g} deg away "
                    "from the grasp pose"
                )
        for name, v in (("position", p), ("rotation", R), ("q", q)):
            v.flags.writeable = False
            object.__setattr__(self, name, v)


def default_grasp_pose():
    """The study's default grasp pose (see the module notes), with its stored joint solution.

    Returns
    -------
    GraspPose

    Examples
    --------
    >>> from tea_cosim.robot.grasp import default_grasp_pose
    >>> default_grasp_pose().position
    array([ 0.3 , -0.35,  0.4 ])
    """
    return GraspPose(DEFAULT_GRASP_POSITION_M, DEFAULT_GRASP_ROTATION, q=DEFAULT_GRASP_Q)
