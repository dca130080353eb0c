"""The numbers that survive in the text of Motokura et al. (2020), for showing beside ours.

Their figures are missing from the text, so the counts behind Fig. 8, the stiffness range of Figs. 5 and 9,
the group means k1 and k2 and the basis settings are unknown; nothing here stands in for them.
"""

from .timing import PAPER_LAW

__all__ = ["PAPER_LAW", "TABLE_II", "N_LOW", "N_HIGH", "N_TRIALS", "SAMPLE_RATE_HZ", "QUALITATIVE_FIG8",
           "STIFFNESS_PROCEDURE"]

#: Motion-time law, eq. (10): T = 14.3 k^0.275 - 18.6 (k in N/m, T in 10 Hz steps).
PAPER_LAW = PAPER_LAW

#: Table II: RMSE of the final displacement against held-out taught motions, (Y m, Z m, thetaX rad).
TABLE_II = {
    "probabilistic": (0.0168, 0.0119, 0.622),
    "non_probabilistic": (0.0171, 0.0120, 0.747),
}

#: Taught motions used for learning.
N_LOW, N_HIGH = 9, 14
#: Robot trials per strategy in the experiment.
N_TRIALS = 20
#: Sampling of the taught motions (Hz).
SAMPLE_RATE_HZ = 10.0

#: What the paper says of Fig. 8 (the counts themselves are not in the text).
QUALITATIVE_FIG8 = {
    "probabilistic": "highest success rate and lowest failure rate",
    "non_probabilistic": "more partial successes and fewer successes than the proposal (larger Y: the leaf slips "
                         "and tears at the fingers)",
    "y_z": "several partial successes (pulled diagonally without rotation, torn at the grip)",
    "z": "several failures (the leaf slips, the pull is not enough); any success is Kakitsumi-quality",
}

#: The measurement of section III-A: lift about 1 cm, average Fz about 1 s before and after.
STIFFNESS_PROCEDURE = {"lift_m": 0.01, "averaging_s": 1.0}
