"""Hand compliance: the grasp point gives way under the leaf's reaction wrench.

The joints put the grasp frame at the *joint pose*; the fingers and their pads are not rigid, so the fingertips
(and the petiole they hold) sit at ``joint pose + wrench / stiffness`` on the three axes the plant acts on:

    dy = Fy / k_y,   dz = Fz / k_z,   dtheta_x = Mx / k_rot.

The wrench is the reaction *on the hand*, so the hand yields in its direction (a leaf resisting an upward pull,
Fz < 0, leaves the fingertips a little below where the joints put them). The deflection is quasi-static (the
finger pads' own dynamics are far faster than the 10 ms step).

Stiffness values are assumptions of the study (no public data for the Jaco2's 3-finger hand); what yields is the
hand's structure between the last joint and the fingertips, the plant's ``Grip`` taking the contact itself as rigid
across the leaf:

- translational 5000 N/m (:data:`HAND_TRANSLATIONAL_STIFFNESS_N_M`): the fingers are driven through
  non-backdrivable worm gears, so a sideways load bends the three plastic finger links (in parallel) and squeezes
  their pads. A petiole pressed over ~1 cm of a soft pad (E ~ 0.5 MPa, 1.5 mm thick, ~2e-5 m^2 of contact) gives
  E A / t ~ 7e3 N/m, the finger links in series bring it down: a few 10^3 N/m. 1 N moves the fingertips 0.2 mm;
- rotational 20 N m/rad (:data:`HAND_ROTATIONAL_STIFFNESS_NM_RAD`): at the default grasp theta_x turns the hand about
  its own axis, which the same finger stiffness resists at the radius r of the finger bases around the palm
  (3.5 to 6 cm): k_t r^2 ~ 5000 * (0.035..0.063)^2 ~ 6..20 N m/rad. The upper end is taken (a firm grasp); a
  petiole's bending moment of 0.01-0.1 N m then turns the hand by 0.5-5 mrad.

With tea-leaf stiffnesses of tens to hundreds of N/m, the hand is 10 to 100 times stiffer than the leaf, so the
explicit coupling in the co-simulation loop (the deflection uses the wrench of the previous step) is stable: its
per-step gain is k_leaf / k_hand, which must stay below 1.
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
