"""The robot measures the branch stiffness ``k = dFz / dZ`` (Motokura et al. 2020, section III-A).

The paper's robot grips the leaf, measures the vertical force on its hand, lifts the hand by about 1 cm, measures
again and divides the force change by the lift; each force is an average over about 1 s, because the force
estimate fluctuates even when the hand stands still. Here the whole procedure runs through the co-simulation
(:class:`~tea_cosim.cosim.CoSimulation`), so the arm's tracking error, the hand's compliance and the force
sensor's bias and noise are all in the result:

1. the trial starts with the leaf gripped at the grasp pose; the measured Fz is sampled at ``sample_rate``
   (10 Hz) for ``averaging_time`` (1 s) and averaged;
2. the hand's reference rises by ``lift`` (1 cm) along a minimum-jerk ramp of ``lift_time`` (0.5 s);
3. after ``settle_time`` (0.5 s) the force is sampled and averaged again over ``averaging_time``.

**Force limit.** A stiff branch (1000 N/m) lifted by 1 cm would pull 10 N: more than the default grip holds
(``gripFriction * gripNormalForce`` = 5 N) and more than a petiole's tensile strength (6 N), so the measurement
would itself pluck or drop the leaf. Like a careful real robot, the lift therefore watches the measured force at
every control period (100 Hz) and stops raising its reference, holding the height the joints have reached, as soon
as ``|Fz - Fz_before|`` exceeds ``max_force`` (2.5 N, half the default grip). The lift ``dZ`` is then whatever the
hand actually rose. This is :class:`ForceLimitedLift`, an online :class:`~tea_cosim.cosim.Reference`. The pull
overshoots the limit, because the force estimate lags the true force (its 10 Hz filter and one control period) and
the arm takes a few periods to stop: with the defaults the peak pull was 2.9 N on a 300 N/m branch, 4.7 N on
1000 N/m and 4.9 N on 1500 N/m; from about 2000 N/m the peak passes the default grip's 5 N and the measurement
fails with ``"slip"``. A slower lift (``lift_time``) or a lower ``max_force`` extends the range.

**What the robot knows.** The force is the arm's estimate (``ArmState.measured_wrench``, from the joint torque
sensors). The height is the joint-encoder pose (``ArmState.joint_pose[2]``) corrected by the hand's compliance
with the measured force, ``z = z_joint + Fz_measured / k_hand`` (the leaf pulls the fingertips below where the
joints put them, see :mod:`tea_cosim.robot.compliance`). This assumes the hand's compliance ``k_hand`` is
calibrated; by default the arm model's own value is used, i.e. a perfect calibration, and ``hand_stiffness`` lets a
caller study a wrong one (``numpy.inf`` ignores the compliance). The true displacement of the grasp point, which a
robot could not measure, is kept beside it (:attr:`StiffnessMeasurement.true_lift`) for comparison.

**Uncertainty.** The standard error of ``k`` is the first-order (delta-method) propagation of the sample
covariance of the force and height averages: ``dF`` and ``dZ`` are differences of two independent window means,
and within a window the height estimate shares the force's noise through the compliance correction, so the
covariance of (force, height) in each window is used, not only the variances (it raises the standard error by the
factor ``1 + k / k_hand``, 20 % at 1000 N/m: so the lift's uncertainty is included, not neglected). The samples at 10 Hz are taken as
independent (the force filter's time constant is 16 ms).

**Failures** raise :class:`StiffnessMeasurementError` (a :class:`~tea_cosim.errors.TeaCosimError` carrying the
trial's record): the leaf came off (any plant flag), it slipped in the fingers (more than :data:`SLIP_TOLERANCE_M`:
a check the simulation can make and a robot could not, which is why the force limit keeps the load well inside the
grip), the lift is too small to divide by (below :data:`MIN_LIFT_M` or five of its standard errors), or the force
change is not positive (a branch too soft for the sensor's noise). Bad arguments raise
:class:`~tea_cosim.errors.InputError`; a co-simulation failure propagates as
:class:`~tea_cosim.cosim.CoSimulationError`.

The study helpers (:func:`measure_branches`, :func:`population_study`, :func:`averaging_error_study`) serve
``notebooks/01_stiffness_measurement.ipynb``. Their branch population, k log-uniform in 30..1000 N/m with every
other leaf property at the plant's defaults, is an assumption of that notebook (the paper gives no k range).

Examples
--------
>>> from tea_cosim.cosim import CoSimulation
>>> from tea_cosim.stiffness import measure_stiffness
>>> m = measure_stiffness(CoSimulation(), leaf={"branchStiffness": 200.0}, random_state=1)   # doctest: +SKIP
>>> round(m.stiffness), round(m.true_stiffness)                                              # doctest: +SKIP
(196, 199)
"""

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np

from ._validation import as_finite_array, check_positive
from .cosim import CoSimulation, Reference, StopCondition
from .errors import InputError, TeaCosimError
from .robot import Jaco2
from .robot.sensing import as_generator

__all__ = [
    "StiffnessProcedure",
    "PAPER_PROCEDURE",
    "StiffnessMeasurement",
    "StiffnessMeasurementError",
    "ForceLimitedLift",
    "measure_stiffness",
    "stiffness_from_samples",
    "series_stiffness",
    "leaf_stiffness",
    "log_uniform_stiffnesses",
    "measure_branches",
    "population_study",
    "averaging_error_study",
    "SLIP_TOLERANCE_M",
    "MIN_LIFT_M",
    "MAX_AVERAGING_TIME_S",
    "MAX_SAMPLE_RATE_HZ",
    "POPULATION_K_RANGE",
]

#: Slip of the leaf in the fingers (m) above which a measurement is rejected: 0.1 % of the 1 cm lift.
SLIP_TOLERANCE_M = 1e-5
#: Smallest lift (m) a stiffness is computed from: 1 % of the nominal lift; below it the force-limited lift of a
#: very stiff branch says little more than "stiffer than max_force / MIN_LIFT_M".
MIN_LIFT_M = 1e-4
#: Longest averaging window (s). The paper's is 1 s and the error of the mean stops shrinking after a few
#: seconds (notebook 01 goes up to 3 s); a minute keeps a measurement's simulation and memory small, where
#: ``averaging_time = 1e9`` would have asked for 74 GiB before simulating anything.
MAX_AVERAGING_TIME_S = 60.0
#: Highest force sampling rate (Hz), the co-simulation's 1 kHz at the finest; the paper logs at 10 Hz.
MAX_SAMPLE_RATE_HZ = 1000.0
#: The notebook's assumed range of branch stiffness (N/m), sampled log-uniformly.
POPULATION_K_RANGE = (30.0, 1000.0)
_EPS_T = 1e-9  # s, tolerance when comparing the master's time grid with sample instants


class StiffnessMeasurementError(TeaCosimError, RuntimeError):
    """A stiffness measurement gave no usable result.

    Parameters
    ----------
    message : str
        What went wrong, for the reader.
    reason : str
        Kept as the ``reason`` attribute.
    record : tea_cosim.cosim.TrialRecord, optional
        Kept as the ``record`` attribute.

    Attributes
    ----------
    reason : str
        ``"detached"``, ``"torn"``, ``"pulledOut"``, ``"slip"``, ``"lift too small"`` or ``"no force change"``.
    record : tea_cosim.cosim.TrialRecord
        The measurement's trial.
    """

    def __init__(self, message, reason, record=None):
        super().__init__(message)
        self.reason = reason
        self.record = record

    def __reduce__(self):
        # rebuilt from its own arguments, so that it crosses process boundaries (Dask, multiprocessing) intact
        return type(self), (str(self), self.reason, self.record)


@dataclass(frozen=True)
class StiffnessProcedure:
    """The measurement's timing and limits.

    Parameters
    ----------
    averaging_time : float
        Length of each force-averaging window (s); the paper's "experimentally determined" 1 s. At most
        :data:`MAX_AVERAGING_TIME_S`.
    sample_rate : float
        Rate at which the measured force is sampled for the averages (Hz); the paper's 10 Hz data rate. Each
        window holds ``floor(averaging_time * sample_rate)`` samples, at least 2. At most
        :data:`MAX_SAMPLE_RATE_HZ`.
    lift : float
        Nominal lift of the hand (m); the paper's "approximately 1 cm".
    lift_time : float
        Duration of the minimum-jerk lift (s).
    settle_time : float
        Wait between the end of the lift and the second window (s), for the arm, the branch and the force filter
        to settle; 0 is allowed (and biases the result).
    max_force : float or None
        Force limit of the lift (N): the reference stops rising once the measured force has changed by more than
        this from the first average. None lifts the full ``lift`` whatever the force, as the paper's procedure
        is written (:data:`PAPER_PROCEDURE`); that needs a world whose stiffest branches pull less than the grip
        and the petiole hold at 1 cm. The default, 2.5 N, is half of what the default grip holds (5 N) and well
        below the petiole's tensile strength (6 N), leaving room for the overshoot of the filtered, lagging force.

    Examples
    --------
    >>> p = StiffnessProcedure()
    >>> p.samples_per_window, p.duration
    (10, 3.0)
    """

    averaging_time: float = 1.0
    sample_rate: float = 10.0
    lift: float = 0.01
    lift_time: float = 0.5
    settle_time: float = 0.5
    max_force: float = 2.5

    def __post_init__(self):
        for name in ("averaging_time", "sample_rate", "lift", "lift_time"):
            object.__setattr__(self, name, check_positive(getattr(self, name), name))
        if self.max_force is not None:
            object.__setattr__(self, "max_force", check_positive(self.max_force, "max_force"))
        object.__setattr__(self, "settle_time", check_positive(self.settle_time, "settle_time", allow_zero=True))
        if self.lift < MIN_LIFT_M:
            raise InputError(f"Parameter `lift`: must be at least MIN_LIFT_M = {MIN_LIFT_M:g} m, got {self.lift!r}")
        # bounded before anything is sized from them
        if self.averaging_time > MAX_AVERAGING_TIME_S:
            raise InputError(f"Parameter `averaging_time`: must be at most MAX_AVERAGING_TIME_S = "
                             f"{MAX_AVERAGING_TIME_S:g} s, got {self.averaging_time!r}")
        if self.sample_rate > MAX_SAMPLE_RATE_HZ:
            raise InputError(f"Parameter `sample_rate`: must be at most MAX_SAMPLE_RATE_HZ = "
                             f"{MAX_SAMPLE_RATE_HZ:g} Hz, got {self.sample_rate!r}")
        if self.samples_per_window < 2:
            raise InputError(
                f"Parameter `averaging_time`: {self.averaging_time} s at {self.sample_rate} Hz gives "
                f"{self.samples_per_window} sample(s) per window; at least 2 are needed for a standard error"
            )

    @property
    def samples_per_window(self):
        """Samples in each averaging window."""
        return int(math.floor(self.averaging_time * self.sample_rate + 1e-9))

    @property
    def lift_start(self):
        """Time the lift begins (s): the end of the first window."""
        return self.averaging_time

    @property
    def second_window_start(self):
        """Time the second window begins (s)."""
        return self.averaging_time + self.lift_time + self.settle_time

    @property
    def duration(self):
        """Length of the whole procedure (s)."""
        return self.second_window_start + self.averaging_time

    @property
    def sample_times(self):
        """Sample instants (s) of the two windows, shape (2, samples_per_window)."""
        i = np.arange(1, self.samples_per_window + 1) / self.sample_rate
        return np.vstack([i, self.second_window_start + i])


#: The measurement as section III-A writes it: a 1 cm lift with no force limit, 1 s averaging windows.
PAPER_PROCEDURE = StiffnessProcedure(max_force=None)


class ForceLimitedLift(Reference):
    """The measurement's hand reference: hold, lift by a minimum-jerk ramp unless the force limit trips, hold.

    It also plays the robot's data logger: at each sample instant it records the measured Fz and the joint pose's
    z from the arm state the master passes to :meth:`at` (the state at that instant).

    Parameters
    ----------
    procedure : StiffnessProcedure

    Attributes
    ----------
    samples : numpy.ndarray, shape (2 * samples_per_window, 3)
        (time s, measured Fz N, joint-pose z m) at each sample instant, NaN until taken.
    taken : int
        Number of samples taken so far.
    force_before : float or None
        Mean measured Fz of the first window, once complete (N).
    limit_time : float or None
        When the force limit tripped (s), None if it did not.
    held_lift : float or None
        The lift reference held after the limit tripped (m): the joint pose's height at that instant.
    """

    def __init__(self, procedure):
        if not isinstance(procedure, StiffnessProcedure):
            raise InputError(f"Parameter `procedure`: expected a StiffnessProcedure, got {type(procedure).__name__}")
        self.procedure = procedure
        self.duration = procedure.duration
        self._instants = procedure.sample_times.ravel()
        self._n = procedure.samples_per_window
        self.samples = np.full((self._instants.size, 3), np.nan)
        self.taken = 0
        self.force_before = None
        self.limit_time = None
        self.held_lift = None

    def at(self, t, state):
        """Log a sample if ``t`` is a sample instant, then the reference and its rate at ``t``.

        Parameters
        ----------
        t : float
            Time since the start of the measurement (s).
        state : tea_cosim.robot.ArmState
            The arm at ``t``: its measured Fz and joint-pose z are what is logged and what the force limit
            watches.

        Returns
        -------
        (numpy.ndarray, numpy.ndarray)
            Shapes (3,) and (3,): the reference (y, z, theta_x) = (0, z, 0) (m, m, rad) and its rate; z is 0
            before the lift, the minimum-jerk ramp to ``procedure.lift`` during it, and ``held_lift`` once the
            force limit has tripped.
        """
        p = self.procedure
        fz = float(state.measured_wrench[1])
        if self.taken < self._instants.size and t >= self._instants[self.taken] - _EPS_T:
            self.samples[self.taken] = (t, fz, state.joint_pose[2])
            self.taken += 1
            if self.taken == self._n:
                self.force_before = float(np.mean(self.samples[: self._n, 1]))
        s = (t - p.lift_start) / p.lift_time
        if s <= 0.0:
            z, v = 0.0, 0.0
        elif self.held_lift is not None:
            z, v = self.held_lift, 0.0
        elif (s < 1.0 and p.max_force is not None and self.force_before is not None
              and abs(fz - self.force_before) > p.max_force):
            # hold where the joints are now, not the last command: the arm lags its reference by a few mm at the
            # ramp's speed, and catching up would add that lag times k to the pull
            self.held_lift, self.limit_time = float(state.joint_pose[2]), float(t)
            z, v = self.held_lift, 0.0
        elif s >= 1.0:
            z, v = p.lift, 0.0
        else:
            z = p.lift * s**3 * (10.0 - 15.0 * s + 6.0 * s * s)
            v = p.lift / p.lift_time * 30.0 * s * s * (1.0 - s) ** 2
        return np.array([0.0, z, 0.0]), np.array([0.0, v, 0.0])


@dataclass(frozen=True, eq=False)
class StiffnessMeasurement:
    """Result of :func:`measure_stiffness`.

    Forces follow the plant's convention: Fz is the leaf's reaction on the hand, negative when the leaf pulls
    the hand down, so lifting makes Fz more negative and ``k = (force_before - force_after) / lift``.

    Attributes
    ----------
    stiffness : float
        Measured k (N/m).
    standard_error : float
        Its standard error (N/m), see the module's notes.
    force_before, force_after : float
        Mean measured Fz of the two windows (N).
    lift : float
        dZ, the lift as the robot estimates it (joint pose plus calibrated compliance correction) (m).
    lift_standard_error : float
        Standard error of ``lift`` (m).
    samples_before, samples_after : numpy.ndarray, shape (n,)
        The measured Fz samples averaged (N).
    heights_before, heights_after : numpy.ndarray, shape (n,)
        The estimated hand heights at those samples (m).
    sample_times_before, sample_times_after : numpy.ndarray, shape (n,)
        Their times (s).
    true_lift : float
        dZ from the true grasp-point displacement, deflection included (m): not available to a real robot.
    true_stiffness : float
        The leaf's ``branchStiffness`` in series with its ``petioleAxialStiffness`` (N/m), from the trial's
        parameters and the plant's defaults; NaN if the plant has no such parameters.
    force_limited : bool
        Whether the force limit stopped the lift.
    limit_time : float or None
        When it did (s).
    record : tea_cosim.cosim.TrialRecord
        The trial.
    procedure : StiffnessProcedure
    hand_stiffness : float
        The hand compliance used for the height correction (N/m; inf for none).
    """

    stiffness: float
    standard_error: float
    force_before: float
    force_after: float
    lift: float
    lift_standard_error: float
    samples_before: np.ndarray
    samples_after: np.ndarray
    heights_before: np.ndarray
    heights_after: np.ndarray
    sample_times_before: np.ndarray
    sample_times_after: np.ndarray
    true_lift: float
    true_stiffness: float
    force_limited: bool
    limit_time: object
    record: object
    procedure: StiffnessProcedure
    hand_stiffness: float

    @property
    def force_change(self):
        """Increase of the leaf's pull on the hand, ``force_before - force_after`` (N)."""
        return self.force_before - self.force_after

    @property
    def relative_error(self):
        """``stiffness / true_stiffness - 1``."""
        return self.stiffness / self.true_stiffness - 1.0

    @property
    def stiffness_from_true_lift(self):
        """k from the measured force change and the true lift (N/m): what a perfect height sensor would give."""
        return self.force_change / self.true_lift


def series_stiffness(*stiffnesses):
    """Stiffness of springs in series, ``1 / sum(1 / k_i)``.

    Parameters
    ----------
    *stiffnesses : float or array_like
        Each > 0 (N/m); arrays broadcast.

    Returns
    -------
    float or numpy.ndarray

    Examples
    --------
    >>> round(series_stiffness(1000.0, 30000.0), 2)
    967.74
    """
    if not stiffnesses:
        raise InputError("Parameter `stiffnesses`: give at least one stiffness")
    ks = [as_finite_array(k, "stiffnesses") for k in stiffnesses]
    if any(np.any(k <= 0) for k in ks):
        raise InputError("Parameter `stiffnesses`: every stiffness must be > 0")
    out = 1.0 / sum(1.0 / k for k in ks)
    return float(out) if np.ndim(out) == 0 else out


def leaf_stiffness(plant, leaf=None):
    """The vertical stiffness a lift of the gripped leaf meets: branch and petiole in series (N/m).

    Parameters
    ----------
    plant : tea_cosim.plant.Plant
        For the defaults of the parameters ``leaf`` leaves out.
    leaf : dict, optional
        Leaf parameters.

    Returns
    -------
    float
        NaN when the plant has no ``branchStiffness`` / ``petioleAxialStiffness`` parameters.
    """
    values = dict(plant.parameter_defaults)
    values.update(leaf or {})
    try:
        return series_stiffness(float(values["branchStiffness"]), float(values["petioleAxialStiffness"]))
    except KeyError:
        return float("nan")


def stiffness_from_samples(force_before, force_after, height_before, height_after):
    """k and its standard error from the two windows' samples.

    Parameters
    ----------
    force_before, force_after : array_like, shape (n,) and (m,)
        Measured Fz samples (N), reaction on the hand (negative when pulled down).
    height_before, height_after : array_like, shape (n,) and (m,)
        Hand heights at the same samples (m).

    Returns
    -------
    dict
        ``stiffness`` (N/m), ``standard_error`` (N/m), ``force_change`` (N, the pull's increase),
        ``force_change_se`` (N), ``lift`` (m), ``lift_se`` (m).

    Notes
    -----
    ``dF = mean(F_before) - mean(F_after)``, ``dZ = mean(z_after) - mean(z_before)``, ``k = dF / dZ``. The
    covariance ``C`` of (dF, dZ) is the sum over the two windows of the samples' covariance matrix over their count,
    with the sign of the force-height term flipped (dF is before minus after); the delta method then gives
    ``var k = g C g^T`` with ``g = (1 / dZ, -dF / dZ^2)``. With the compliance correction a force noise moves the
    estimated height against the force change, which raises the standard error of k by the factor
    ``1 + k / k_hand``.

    Examples
    --------
    >>> r = stiffness_from_samples([0.0, 0.0], [-1.0, -1.0], [0.0, 0.0], [0.005, 0.005])
    >>> r["stiffness"], r["standard_error"]
    (200.0, 0.0)
    """
    fb = as_finite_array(force_before, "force_before", ndim=1)
    fa = as_finite_array(force_after, "force_after", ndim=1)
    zb = as_finite_array(height_before, "height_before", shape=(fb.size,))
    za = as_finite_array(height_after, "height_after", shape=(fa.size,))
    if fb.size < 2 or fa.size < 2:
        raise InputError("Parameter `force_before`: each window needs at least 2 samples")
    d_f = float(fb.mean() - fa.mean())
    d_z = float(za.mean() - zb.mean())
    cov = np.cov(np.vstack([fb, zb])) / fb.size + np.cov(np.vstack([fa, za])) / fa.size
    # dF is before - after but dZ after - before: their covariance is minus the windows' force-height covariance
    cov[0, 1] = cov[1, 0] = -cov[0, 1]
    if d_z == 0.0:
        k, se = float("inf") if d_f else float("nan"), float("nan")
    else:
        g = np.array([1.0 / d_z, -d_f / d_z**2])
        k, se = d_f / d_z, float(np.sqrt(max(g @ cov @ g, 0.0)))
    return {"stiffness": k, "standard_error": se, "force_change": d_f, "force_change_se": float(np.sqrt(cov[0, 0])),
            "lift": d_z, "lift_se": float(np.sqrt(cov[1, 1]))}


def _check_cosim(cosim):
    if not isinstance(cosim, CoSimulation):
        raise InputError(f"Parameter `cosim`: expected a CoSimulation, got {type(cosim).__name__}")
    return cosim


def _check_leaf(leaf):
    if leaf is None:
        return {}
    if not isinstance(leaf, Mapping):
        raise InputError(f"Parameter `leaf`: expected a dict of plant parameters, got {type(leaf).__name__}")
    return dict(leaf)


def measure_stiffness(cosim, leaf=None, procedure=None, random_state=None, hand_stiffness=None):
    """Measure a branch's stiffness through the co-simulation, as the paper's robot does.

    Parameters
    ----------
    cosim : tea_cosim.cosim.CoSimulation
        The arm and plant; its arm's sensing model sets the force noise.
    leaf : dict, optional
        Plant parameters of the trial (``branchStiffness`` among them); the plant's defaults for the rest. The
        plant checks them (``branchStiffness=-1`` raises :class:`~tea_cosim.errors.InputError`).
    procedure : StiffnessProcedure, optional
        Default :class:`StiffnessProcedure()`.
    random_state : numpy.random.Generator or int, optional
        The arm's sensor bias and noise for the trial; None uses the co-simulation's default seed (0).
    hand_stiffness : float, optional
        Vertical hand stiffness the robot corrects its height with (N/m); the arm's own (a calibrated compliance)
        by default, ``numpy.inf`` for no correction.

    Returns
    -------
    StiffnessMeasurement

    Raises
    ------
    InputError
        For bad arguments, or a ``sample_rate`` faster than the co-simulation's robot period.
    StiffnessMeasurementError
        When the leaf came off or slipped, the lift is too small or the force change is not positive.
    tea_cosim.cosim.CoSimulationError
        When the co-simulation fails.
    """
    cosim = _check_cosim(cosim)
    leaf = _check_leaf(leaf)
    procedure = StiffnessProcedure() if procedure is None else procedure
    if not isinstance(procedure, StiffnessProcedure):
        raise InputError(f"Parameter `procedure`: expected a StiffnessProcedure, got {type(procedure).__name__}")
    period = cosim.robot_period
    if procedure.sample_rate * period > 1.0 + 1e-9:
        raise InputError(f"Parameter `procedure`: sample_rate {procedure.sample_rate:g} Hz is faster than the "
                         f"co-simulation's robot period {period:g} s")
    if hand_stiffness is None:
        k_hand = float(cosim.arm.compliance.stiffness_z)
    elif isinstance(hand_stiffness, (int, float, np.floating)) and hand_stiffness == np.inf:
        k_hand = float("inf")
    else:
        k_hand = check_positive(hand_stiffness, "hand_stiffness")

    reference = ForceLimitedLift(procedure)
    # end the trial on any flag at once; hold two periods so the master asks for the last sample instant
    stop = StopCondition(after_event=0.0, hold=2.0 * period)
    record = cosim.run(reference, leaf=leaf, random_state=random_state, stop=stop)
    data = record.data

    for flag in record.flags:
        if data[flag].any():
            t_flag = float(data["time"][np.argmax(data[flag])])
            raise StiffnessMeasurementError(
                f"the leaf came off during the stiffness measurement ({flag} at t = {t_flag:.3g} s)", flag, record)
    if "slip" in data:
        slip = float(np.max(np.abs(data["slip"])))
        if slip > SLIP_TOLERANCE_M:
            raise StiffnessMeasurementError(
                f"the leaf slipped {slip * 1e3:.3g} mm in the fingers during the measurement (tolerance "
                f"{SLIP_TOLERANCE_M * 1e3:g} mm): lower `max_force` or grip harder", "slip", record)
    n = procedure.samples_per_window
    if reference.taken < 2 * n:  # pragma: no cover - the stop condition above always reaches the last instant
        raise StiffnessMeasurementError(f"only {reference.taken} of {2 * n} samples taken", "incomplete", record)

    times, forces, joint_z = reference.samples.T
    heights = joint_z + forces / k_hand  # the leaf's pull (Fz < 0) deflects the fingertips below the joint pose
    est = stiffness_from_samples(forces[:n], forces[n:], heights[:n], heights[n:])
    rows = np.searchsorted(data["time"], times - _EPS_T)
    pose_z = data["pose_z"][rows]
    true_lift = float(pose_z[n:].mean() - pose_z[:n].mean())
    d_z, d_z_se = est["lift"], est["lift_se"]
    if not d_z > max(MIN_LIFT_M, 5.0 * d_z_se):
        raise StiffnessMeasurementError(
            f"the measured lift {d_z * 1e3:.3g} mm (standard error {d_z_se * 1e3:.2g} mm) is too small to divide by "
            f"(at least {MIN_LIFT_M * 1e3:g} mm and 5 standard errors): the force limit stopped it; the branch is "
            f"too stiff for max_force = {procedure.max_force:g} N, or max_force is within the force noise",
            "lift too small", record)
    if not est["force_change"] > 0.0:
        raise StiffnessMeasurementError(
            f"the measured force change {est['force_change']:.3g} N (standard error {est['force_change_se']:.2g} N) "
            "is not positive: the branch is too soft for the force sensor's noise", "no force change", record)
    return StiffnessMeasurement(
        stiffness=est["stiffness"],
        standard_error=est["standard_error"],
        force_before=float(forces[:n].mean()),
        force_after=float(forces[n:].mean()),
        lift=d_z,
        lift_standard_error=d_z_se,
        samples_before=forces[:n].copy(),
        samples_after=forces[n:].copy(),
        heights_before=heights[:n].copy(),
        heights_after=heights[n:].copy(),
        sample_times_before=times[:n].copy(),
        sample_times_after=times[n:].copy(),
        true_lift=true_lift,
        true_stiffness=leaf_stiffness(cosim.plant, leaf),
        force_limited=reference.limit_time is not None,
        limit_time=reference.limit_time,
        record=record,
        procedure=procedure,
        hand_stiffness=k_hand,
    )


def log_uniform_stiffnesses(n, random_state, low=POPULATION_K_RANGE[0], high=POPULATION_K_RANGE[1]):
    """Branch stiffnesses drawn log-uniformly in ``[low, high]`` (N/m).

    Parameters
    ----------
    n : int
        How many, >= 1.
    random_state : numpy.random.Generator or int
    low, high : float
        Range (N/m), ``0 < low < high``.

    Returns
    -------
    numpy.ndarray, shape (n,)

    Examples
    --------
    >>> k = log_uniform_stiffnesses(5, 0)
    >>> bool(((k >= 30) & (k <= 1000)).all())
    True
    """
    n = _check_count(n, "n")
    low, high = check_positive(low, "low"), check_positive(high, "high")
    if not high > low:
        raise InputError(f"Parameter `high`: must exceed low = {low:g}, got {high:g}")
    rng = as_generator(random_state)
    return np.exp(rng.uniform(np.log(low), np.log(high), n))


def _check_count(n, name):
    if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer)) or n < 1:
        raise InputError(f"Parameter `{name}`: expected an integer >= 1, got {n!r}")
    return int(n)


def _seeds(random_state, shape):
    # one integer seed per branch (and repeat): the same seed is reused across procedures and noise levels, so
    # their comparison is not blurred by different noise draws (common random numbers)
    return as_generator(random_state).integers(0, 2**63 - 1, size=shape)


_FIELDS = ("stiffness", "standard_error", "lift", "true_lift", "force_change")


def measure_branches(cosim, stiffnesses, random_state, procedure=None, leaf=None, on_failure="raise", seeds=None):
    """Measure each of several branches once.

    Parameters
    ----------
    cosim : tea_cosim.cosim.CoSimulation
    stiffnesses : array_like, shape (m,)
        ``branchStiffness`` of each branch (N/m).
    random_state : numpy.random.Generator or int
        Source of one seed per branch (ignored when ``seeds`` is given).
    procedure : StiffnessProcedure, optional
    leaf : dict, optional
        Further leaf parameters shared by all branches.
    on_failure : {"raise", "nan"}
        On a :class:`StiffnessMeasurementError`, raise it, or record NaN and mark the branch ``failed``.
    seeds : array_like of int, shape (m,), optional
        Explicit per-branch seeds.

    Returns
    -------
    dict of numpy.ndarray, each shape (m,)
        ``branch_stiffness``, ``true_stiffness``, ``stiffness``, ``standard_error``, ``relative_error``
        (measured / true - 1), ``lift``, ``true_lift`` (m), ``force_change`` (N), ``force_noise`` (N, mean sample
        standard deviation of Fz in the two windows), ``force_limited`` and ``failed`` (bool).
    """
    cosim = _check_cosim(cosim)
    ks = as_finite_array(stiffnesses, "stiffnesses", ndim=1)
    if on_failure not in ("raise", "nan"):
        raise InputError(f"Parameter `on_failure`: expected 'raise' or 'nan', got {on_failure!r}")
    leaf = _check_leaf(leaf)
    seeds = _seeds(random_state, ks.size) if seeds is None else np.asarray(seeds).reshape(ks.size)
    out = {name: np.full(ks.size, np.nan) for name in _FIELDS + ("force_noise",)}
    out["force_limited"] = np.zeros(ks.size, dtype=bool)
    out["failed"] = np.zeros(ks.size, dtype=bool)
    out["branch_stiffness"] = ks.copy()
    out["true_stiffness"] = np.array([leaf_stiffness(cosim.plant, dict(leaf, branchStiffness=k)) for k in ks])
    for i, k in enumerate(ks):
        try:
            m = measure_stiffness(cosim, dict(leaf, branchStiffness=float(k)), procedure,
                                  np.random.default_rng(int(seeds[i])))
        except StiffnessMeasurementError:
            if on_failure == "raise":
                raise
            out["failed"][i] = True
            continue
        for name in _FIELDS:
            out[name][i] = getattr(m, name)
        out["force_noise"][i] = 0.5 * (np.std(m.samples_before, ddof=1) + np.std(m.samples_after, ddof=1))
        out["force_limited"][i] = m.force_limited
    out["relative_error"] = out["stiffness"] / out["true_stiffness"] - 1.0
    return out


def population_study(cosim, n_branches, random_state, k_range=POPULATION_K_RANGE, procedure=None, leaf=None):
    """Measured against true k over a simulated population of branches.

    The population, k log-uniform in ``k_range`` with every other leaf property at the plant's defaults (or
    ``leaf``), is an assumption of the study notebook, not data.

    Parameters
    ----------
    cosim : tea_cosim.cosim.CoSimulation
    n_branches : int
    random_state : numpy.random.Generator or int
        Draws the stiffnesses, then one sensor seed per branch.
    k_range : (float, float)
        (N/m).
    procedure : StiffnessProcedure, optional
    leaf : dict, optional

    Returns
    -------
    dict
        Everything :func:`measure_branches` returns, plus the summary floats ``bias`` (mean relative error),
        ``median_abs_error`` and ``rms_error`` (relative), and ``coverage`` (share of branches whose true k lies
        within two standard errors of the measured one).
    """
    rng = as_generator(random_state)
    if len(k_range) != 2:
        raise InputError(f"Parameter `k_range`: expected (low, high), got {k_range!r}")
    ks = log_uniform_stiffnesses(n_branches, rng, *k_range)
    out = measure_branches(cosim, ks, rng, procedure=procedure, leaf=leaf)
    err = out["relative_error"]
    out["bias"] = float(np.mean(err))
    out["median_abs_error"] = float(np.median(np.abs(err)))
    out["rms_error"] = float(np.sqrt(np.mean(err**2)))
    out["coverage"] = float(np.mean(np.abs(out["stiffness"] - out["true_stiffness"]) <= 2 * out["standard_error"]))
    return out


def _arm_with_noise(arm, scale):
    """A copy of ``arm``'s design whose per-tick torque noise is ``scale`` times its own (bias unchanged)."""
    # replace, not rebuild: the firmware model's mass ratio and inertia compensation must carry over
    sensing = replace(arm.sensing, noise_std=arm.sensing.noise_std * scale)
    return Jaco2(grasp_pose=arm.grasp_pose, dt_control=arm.dt_control, gains=arm.gains, servo=arm.servo,
                 compliance=arm.compliance, sensing=sensing, command_delay=arm.command_delay, backend=arm.backend)


def averaging_error_study(cosim, stiffnesses, averaging_times, noise_scales, random_state, repeats=1,
                          procedure=None, leaf=None):
    """Measurement error against the averaging time and the force sensor's noise.

    Every combination of averaging time and noise scale measures the same branches with the same seeds
    (common random numbers), so the curves differ by the procedure and the noise level only.

    Parameters
    ----------
    cosim : tea_cosim.cosim.CoSimulation
        Its plant and step are used; its arm's design is copied with the torque noise scaled.
    stiffnesses : array_like, shape (m,)
        Branch stiffnesses (N/m).
    averaging_times : array_like, shape (a,)
        Averaging windows (s).
    noise_scales : array_like, shape (b,)
        Factors (>= 0) on the arm's per-tick torque-sensor noise (its ``ForceSensing.noise_std``); 0 leaves the
        bias only, which cancels in the force difference.
    random_state : numpy.random.Generator or int
        Draws one seed per branch and repeat.
    repeats : int
        Measurements of each branch per combination.
    procedure : StiffnessProcedure, optional
        The other settings (default :class:`StiffnessProcedure()`); its ``averaging_time`` is replaced.
    leaf : dict, optional

    Returns
    -------
    dict
        ``averaging_time`` (a,), ``noise_scale`` (b,), ``stiffness`` (m,) (the branches' ``branchStiffness``),
        ``true_stiffness`` (m,), ``procedure_time`` (a,) (s, the whole measurement); ``relative_error`` and
        ``relative_standard_error`` (a, b, m, repeats), NaN where ``failed`` (a, b, m, repeats) is True;
        ``force_noise`` (b,) (N, the measured Fz's sample standard deviation at 10 Hz, averaged); and the summaries
        ``rms_error``, ``median_abs_error``, ``bias`` (a, b) over the branches and repeats that gave a result,
        ``rms_error_by_branch`` (a, b, m) over the repeats of each branch, and ``failure_rate`` (a, b), the share
        of measurements that gave none (a short, noisy window can measure no force change on a soft branch).
        Pooled over branches, the RMS is dominated by the softest ones (the error scales as 1 / k until the force
        limit), so per-branch curves are the steadier view of the trend.
    """
    cosim = _check_cosim(cosim)
    ks = as_finite_array(stiffnesses, "stiffnesses", ndim=1)
    times = as_finite_array(averaging_times, "averaging_times", ndim=1)
    scales = as_finite_array(noise_scales, "noise_scales", ndim=1)
    if np.any(scales < 0):
        raise InputError(f"Parameter `noise_scales`: must be >= 0, got {scales}")
    repeats = _check_count(repeats, "repeats")
    base = StiffnessProcedure() if procedure is None else procedure
    if not isinstance(base, StiffnessProcedure):
        raise InputError(f"Parameter `procedure`: expected a StiffnessProcedure, got {type(base).__name__}")
    procedures = [replace(base, averaging_time=float(t)) for t in times]  # validates each time
    seeds = _seeds(random_state, (ks.size, repeats))
    shape = (times.size, scales.size, ks.size, repeats)
    err, rse = np.full(shape, np.nan), np.full(shape, np.nan)
    failed = np.zeros(shape, dtype=bool)
    noise = np.zeros((scales.size, times.size, repeats))
    true_k = None
    for b, scale in enumerate(scales):
        sub = CoSimulation(plant=cosim.plant, arm=_arm_with_noise(cosim.arm, float(scale)), step=cosim.step)
        for a, proc in enumerate(procedures):
            for r in range(repeats):
                res = measure_branches(sub, ks, None, procedure=proc, leaf=leaf, on_failure="nan",
                                       seeds=seeds[:, r])
                true_k = res["true_stiffness"]
                err[a, b, :, r] = res["relative_error"]
                rse[a, b, :, r] = res["standard_error"] / res["true_stiffness"]
                failed[a, b, :, r] = res["failed"]
                noise[b, a, r] = np.nanmean(res["force_noise"]) if not res["failed"].all() else np.nan
    with np.errstate(invalid="ignore"):
        flat = err.reshape(times.size, scales.size, -1)
        ok = ~np.isnan(flat)
        count = ok.sum(axis=2)
        filled = np.where(ok, flat, 0.0)
        mean = np.where(count > 0, filled.sum(axis=2) / np.maximum(count, 1), np.nan)
        rms = np.where(count > 0, np.sqrt((filled**2).sum(axis=2) / np.maximum(count, 1)), np.nan)
        ok_r = ~np.isnan(err)
        count_r = ok_r.sum(axis=3)
        rms_branch = np.where(count_r > 0, np.sqrt((np.where(ok_r, err, 0.0) ** 2).sum(axis=3)
                                                   / np.maximum(count_r, 1)), np.nan)
        med = np.array([[np.median(np.abs(flat[a, b][ok[a, b]])) if count[a, b] else np.nan
                         for b in range(scales.size)] for a in range(times.size)])
    return {
        "averaging_time": times.copy(),
        "noise_scale": scales.copy(),
        "stiffness": ks.copy(),
        "true_stiffness": true_k,
        "procedure_time": np.array([p.duration for p in procedures]),
        "relative_error": err,
        "relative_standard_error": rse,
        "failed": failed,
        "force_noise": _nanmean_rows(noise.reshape(scales.size, -1)),
        "rms_error": rms,
        "rms_error_by_branch": rms_branch,
        "median_abs_error": med,
        "bias": mean,
        "failure_rate": failed.reshape(times.size, scales.size, -1).mean(axis=2),
    }


def _nanmean_rows(x):
    ok = ~np.isnan(x)
    count = ok.sum(axis=1)
    return np.where(count > 0, np.where(ok, x, 0.0).sum(axis=1) / np.maximum(count, 1), np.nan)
