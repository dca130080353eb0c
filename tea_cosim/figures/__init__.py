"""The study's figures, one function per figure a notebook shows.

Every function takes what the package computes (a trial table, a statistic of it, a learned model, a study's
result) and returns a :class:`matplotlib.figure.Figure` that is not registered with pyplot: a notebook shows it by
displaying it (as a cell's last value or with ``display``), a script saves it with ``fig.savefig``. The modules
follow the notebooks: :mod:`~tea_cosim.figures.plant` (00), :mod:`~tea_cosim.figures.stiffness` (01),
:mod:`~tea_cosim.figures.timing` (02), :mod:`~tea_cosim.figures.combination` (03) and
:mod:`~tea_cosim.figures.experiment` (04).
"""

from .combination import DOF_LABELS, final_displacement_against_time, primitives_and_motions, regularizer_sensitivity
from .experiment import (arm_motion, final_displacement_by_k, monte_carlo_rates, outcome_against_stiffness,
                         outcome_counts, rates_by_stiffness, sensitivity_success, trial_trajectories)
from .plant import force_against_lift, outcome_maps, pull_at_break, vertical_pull
from .stiffness import (averaging_error, measured_against_true, measurement_traces, motion_time_error,
                        motion_time_error_figure, tracking_loop_response)
from .timing import motion_time_fits

__all__ = [
    # 00
    "force_against_lift", "pull_at_break", "outcome_maps", "vertical_pull",
    # 01
    "tracking_loop_response", "measurement_traces", "measured_against_true", "averaging_error",
    "motion_time_error", "motion_time_error_figure",
    # 02
    "motion_time_fits",
    # 03
    "DOF_LABELS", "primitives_and_motions", "final_displacement_against_time", "regularizer_sensitivity",
    # 04
    "outcome_counts", "outcome_against_stiffness", "trial_trajectories", "arm_motion", "monte_carlo_rates",
    "rates_by_stiffness", "final_displacement_by_k", "sensitivity_success",
]
