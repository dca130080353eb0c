"""Hand compliance: the grasp point gives way under the leaf's reaction wrench.

The joints put the grasp frame at the *joint pose*; the fingers and their pads are not rigid, so the fingertips
(and the petiole they hold) sit at ``joint pose + wrench / stiffness`` on the three axes the plant acts on:

    dy = Fy / k_y,   dz = Fz / k_z,   dtheta_x = Mx / k_rot.

The wrench is the reaction *on the hand*, so the hand yields in its direction (a leaf resisting an upward pull,
Fz < 0, leaves the fingertips a little below where the joints put them). The deflection is quasi-static (the
finger pads' own dynamics are far faster than the 10 ms step).

Stiffness values are assumptions of the study (no public data for the Jaco2's 3-finger hand):

- translational 5000 N/m (:data:`HAND_TRANSLATIONAL_STIFFNESS_N_M`): the underactuated fingers are driven through
  non-backdrivable worm gears, so the grasp yields mostly in the 1-2 mm silicone pads; a pad of ~1 cm^2 and a few
  MPa of effective modulus over 1-2 mm gives 10^3..10^4 N/m. 1 N then moves the fingertips by 0.2 mm;
- rotational 20 N m/rad (:data:`HAND_ROTATIONAL_STIFFNESS_NM_RAD`): the same pads seen from the grasp centre at a
  lever of about 6 cm, k_t r^2 = 5000 * 0.063^2 ~ 20 N m/rad.

With tea-leaf stiffnesses of tens to hundreds of N/m, the hand is 10 to 100 times stiffer than the leaf, so the
explicit coupling in the co-simulation loop (the deflection uses the wrench of the previous step) is stable.
"""

from dataclasses import dataclass

import numpy as np

from .._validation import as_finite_array, check_positive

__all__ = [
    "HAND_TRANSLATIONAL_STIFFNESS_N_M",
    "HAND_ROTATIONAL_STIFFNESS_NM_RAD",
    "HandCompliance",
]

HAND_TRANSLATIONAL_STIFFNESS_N_M = 5000.0
HAND_ROTATIONAL_STIFFNESS_NM_RAD = 20.0


@dataclass(frozen=True)
class HandCompliance:
    """Cartesian stiffness of the grasp on (y, z, theta_x).

    Parameters
    ----------
    stiffness_y, stiffness_z : float
        Translational stiffness (N/m).
    stiffness_theta_x : float
        Rotational stiffness about the world X axis (N m/rad).

    Examples
    --------
    >>> from tea_cosim.robot.compliance import HandCompliance
    >>> HandCompliance().deflection([1.0, -2.0, 0.02])
    array([ 0.0002, -0.0004,  0.001 ])
    """

    stiffness_y: float = HAND_TRANSLATIONAL_STIFFNESS_N_M
    stiffness_z: float = HAND_TRANSLATIONAL_STIFFNESS_N_M
    stiffness_theta_x: float = HAND_ROTATIONAL_STIFFNESS_NM_RAD

    def __post_init__(self):
        check_positive(self.stiffness_y, "stiffness_y")
        check_positive(self.stiffness_z, "stiffness_z")
        check_positive(self.stiffness_theta_x, "stiffness_theta_x")

    @property
    def stiffness(self):
        """Stiffness (k_y, k_z, k_rot), shape (3,)."""
        return np.array([self.stiffness_y, self.stiffness_z, self.stiffness_theta_x])

    def deflection(self, wrench):
        """Deflection (dy m, dz m, dtheta_x rad), shape (3,), under ``wrench`` (Fy N, Fz N, Mx N m), shape (3,)."""
        return as_finite_array(wrench, "wrench", shape=(3,)) / self.stiffness
