"""The co-simulation master: the Jaco2 (CasADi) and the plant FMU coupled at a fixed communication step.

Coupling is Gauss-Seidel, robot first. Over each robot period ``[t, t + R]`` the arm tracks the reference
with the plant's wrench at ``t`` held; then the plant is stepped over the same interval, ``m`` communication
steps of ``h = R / m``, with the hand's pose interpolated linearly between the arm's two end poses (values
and FMI input derivatives), so the plant sees a continuous hand even at a coarse step. The wrench read at
``t + R`` feeds the next robot period. ``R`` is the arm's control period (10 ms) or, for a communication step
longer than that, the step itself.

The master knows nothing of strategies or leaves: it is given a :class:`Reference` and the plant's
parameters, and returns a :class:`TrialRecord`. FMU failures stop the run with a :class:`CoSimulationError`
that names the time, the FMI call and the FMU's message, and carries the record up to that point.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from ._validation import as_finite_array, check_positive
from .errors import FMICallError, InputError, TeaCosimError
from .outcome import LEAF_RULES, Outcome, OutcomeRules

__all__ = [
    "Reference",
    "TrajectoryReference",
    "StopCondition",
    "TrialRecord",
    "CoSimulation",
    "CoSimulationError",
    "step_size_study",
    "POSE_NAMES",
]

POSE_NAMES = ("y", "z", "theta_x")
_POSE_UNITS = ("m", "m", "rad")
_WRENCH_NAMES = ("Fy", "Fz", "Mx")
_WRENCH_UNITS = ("N", "N", "N.m")


class CoSimulationError(TeaCosimError):
    """The co-simulation could not go on; ``record`` holds what was recorded until then.

    Parameters
    ----------
    message : str
        What failed: the time, the part of the loop and the underlying error's message.
    record : TrialRecord, optional
        The trial up to the failure (stop reason ``"error"``); kept as the ``record`` attribute.
    """

    def __init__(self, message, record=None):
        super().__init__(message)
        self.record = record

    def __reduce__(self):
        # keeps the record when the error crosses a process boundary (Dask, multiprocessing)
        return type(self), (str(self), self.record)


class Reference:
    """A hand reference (y, z, theta_x) relative to the grasp pose, as a function of time and arm state.

    Subclasses implement :meth:`at`; a reference that does not depend on the state may also implement
    :meth:`sample` so the master evaluates it once for the whole grid.

    Attributes
    ----------
    duration : float
        End of the motion (s); the master holds the last reference afterwards.
    """

    duration = 0.0

    def at(self, t, state):
        """Reference and its rate at time ``t`` given the arm's :class:`~tea_cosim.robot.ArmState`.

        Parameters
        ----------
        t : float
            Time since the start of the trial (s).
        state : tea_cosim.robot.ArmState
            The arm at ``t`` (the state returned by the last reset or step).

        Returns
        -------
        (numpy.ndarray, numpy.ndarray)
            Shapes (3,) and (3,): the reference (y m, z m, theta_x rad) relative to the grasp pose and its
            rate (m/s, m/s, rad/s).
        """
        raise NotImplementedError

    def sample(self, times):
        """Reference and rate on a grid, shapes (n, 3) each, or None if it depends on the state.

        Parameters
        ----------
        times : array_like, shape (n,)
            Times since the start of the trial (s).

        Returns
        -------
        (numpy.ndarray, numpy.ndarray) or None
            Shapes (n, 3) and (n, 3), as in :meth:`at`; this base implementation returns None, so the
            master calls :meth:`at` at every robot period.
        """
        return None


class TrajectoryReference(Reference):
    """A sampled trajectory, interpolated linearly (positions) with piecewise-constant rates.

    Parameters
    ----------
    time : array_like, shape (n,)
        Strictly increasing sample times (s), from 0.
    positions : array_like, shape (n, 3)
        (y m, z m, theta_x rad) relative to the grasp pose.

    Examples
    --------
    >>> import numpy as np
    >>> ref = TrajectoryReference([0.0, 1.0], [[0, 0, 0], [0.0, 0.01, 0.5]])
    >>> ref.at(0.5, None)[0]
    array([0.   , 0.005, 0.25 ])
    """

    def __init__(self, time, positions):
        t = as_finite_array(time, "time", ndim=1)
        pos = as_finite_array(positions, "positions", shape=(t.size, 3))
        if t.size < 2 or np.any(np.diff(t) <= 0) or t[0] != 0.0:
            raise InputError("Parameter `time`: expected at least 2 strictly increasing samples starting at 0")
        self.time, self.positions = t, pos
        self.rates = np.diff(pos, axis=0) / np.diff(t)[:, None]
        self.duration = float(t[-1])

    def sample(self, times):
        """Reference and rate on a grid: positions interpolated linearly, rates piecewise constant.

        Parameters
        ----------
        times : array_like, shape (n,)
            Times since the start of the trial (s). Outside ``[0, duration]`` the positions are held at the
            first / last sample.

        Returns
        -------
        (numpy.ndarray, numpy.ndarray)
            Shapes (n, 3) and (n, 3): positions (y m, z m, theta_x rad) and the rate of the segment each time
            falls in (m/s, m/s, rad/s), zero from ``duration`` on.
        """
        times = np.asarray(times, dtype=float)
        ref = np.column_stack([np.interp(times, self.time, self.positions[:, j]) for j in range(3)])
        idx = np.clip(np.searchsorted(self.time, times, side="right") - 1, 0, self.rates.shape[0] - 1)
        rate = np.where((times < self.duration)[:, None], self.rates[idx], 0.0)
        return ref, rate

    def at(self, t, state):
        """Reference and rate at one time, as :meth:`sample` at ``[t]``.

        Parameters
        ----------
        t : float
            Time since the start of the trial (s).
        state : tea_cosim.robot.ArmState or None
            Ignored: a sampled trajectory does not depend on the arm's state.

        Returns
        -------
        (numpy.ndarray, numpy.ndarray)
            Shapes (3,) and (3,).
        """
        ref, rate = self.sample(np.array([t]))
        return ref[0], rate[0]


@dataclass(frozen=True)
class StopCondition:
    """When a trial ends.

    Parameters
    ----------
    on_flags : tuple of str
        Plant flags that end the trial (any of ``detached``, ``torn``, ``pulledOut``).
    after_event : float
        Time recorded after such a flag (s).
    hold : float
        Time held at the last reference after the motion ends, if no flag ended it first (s).
    """

    on_flags: tuple = ("detached", "torn", "pulledOut")
    after_event: float = 0.1
    hold: float = 1.0

    def __post_init__(self):
        check_positive(self.after_event, "after_event", allow_zero=True)
        check_positive(self.hold, "hold", allow_zero=True)


@dataclass
class TrialRecord:
    """Every exchanged signal at every robot period of one trial.

    Attributes
    ----------
    data : dict of str to numpy.ndarray
        Columns of equal length n: ``time``; ``ref_*`` and ``pose_*`` (y, z, theta_x); ``q1``..``q6``;
        the plant's outputs by name (the true wrench among them); ``measured_*``, the arm's sensed wrench named
        after the map's wrench outputs (``measured_Fy/Fz/Mx`` for the leaf, and for a component the map has
        not); the flags (bool).
    units : dict of str to str
        Unit of each column.
    stop_reason : str
        The flag that ended the trial (for the leaf ``"detached"``, ``"torn"`` or ``"pulledOut"``),
        ``"end of motion"`` or ``"error"``.
    parameters : dict
        The plant parameters of the trial.
    flags : tuple of str
        Names of the plant's flag columns in ``data``.
    rules : tea_cosim.outcome.OutcomeRules
        Which outputs decide :attr:`outcome` and :attr:`quality` (the leaf's by default).
    """

    data: dict
    units: dict
    stop_reason: str
    parameters: dict = field(default_factory=dict)
    flags: tuple = ("detached", "torn", "pulledOut")
    rules: OutcomeRules = LEAF_RULES

    @property
    def outcome(self):
        """:class:`~tea_cosim.outcome.Outcome` from the plant's outputs, by :attr:`rules`."""
        return self.rules.outcome(self.data)

    @property
    def first_event(self):
        """``(name, time)`` of the earliest event of :attr:`rules`, or ``(None, None)``."""
        return self.rules.first_event(self.data)

    @property
    def quality(self):
        """Harvest-quality label (for the leaf ``"Oritsumi"`` or ``"Kakitsumi"``) or None: see
        :class:`~tea_cosim.outcome.QualityRule`."""
        return self.rules.quality_of(self.data)

    def __len__(self):
        return len(self.data["time"])

    def to_frame(self):
        """The record as a pandas DataFrame (units in ``DataFrame.attrs["units"]``)."""
        import pandas as pd

        frame = pd.DataFrame(self.data)
        frame.attrs["units"] = dict(self.units)
        return frame


class CoSimulation:
    """Couple a :class:`~tea_cosim.robot.Jaco2` and a :class:`~tea_cosim.plant.Plant`.

    Parameters
    ----------
    plant : tea_cosim.plant.Plant, optional
        Opened once and reused by every trial (the project FMU by default).
    arm : tea_cosim.robot.Jaco2, optional
        The arm (default grasp pose and gains by default).
    step : float
        Communication step with the plant (s). Either a divisor of the arm's control period (10 ms) or a
        whole multiple of it.
    rules : tea_cosim.outcome.OutcomeRules, optional
        How a record's outcome and quality are read from the plant's outputs; the leaf's
        (:data:`~tea_cosim.outcome.LEAF_RULES`) by default. Its event outputs must be among the plant's.

    Examples
    --------
    >>> import numpy as np
    >>> from tea_cosim.cosim import CoSimulation, TrajectoryReference
    >>> cosim = CoSimulation()                                            # doctest: +SKIP
    >>> ref = TrajectoryReference([0, 2.0], [[0, 0, 0], [-0.01, 0.008, 0.8]])
    >>> record = cosim.run(ref, random_state=1)                           # doctest: +SKIP
    >>> record.outcome                                                    # doctest: +SKIP
    """

    def __init__(self, plant=None, arm=None, step=0.01, rules=None):
        from .plant import Plant
        from .robot import Jaco2

        self.plant = Plant() if plant is None else plant
        self.arm = Jaco2() if arm is None else arm
        self.step = check_positive(step, "step")
        control = self.arm.dt_control
        ratio = control / self.step
        if ratio >= 1:
            if abs(ratio - round(ratio)) > 1e-9:
                raise InputError(f"Parameter `step`: {step} s must divide the arm's control period {control} s")
            self.robot_period, self.substeps = control, int(round(ratio))
        else:
            inv = self.step / control
            if abs(inv - round(inv)) > 1e-9:
                raise InputError(f"Parameter `step`: {step} s must be a whole multiple of the control period {control} s")
            self.robot_period, self.substeps = self.step, 1
        sig = self.plant.signals
        if rules is not None and not isinstance(rules, OutcomeRules):
            raise InputError(f"Parameter `rules`: expected an OutcomeRules, got {type(rules).__name__}")
        self.rules = (LEAF_RULES if rules is None else rules).check_outputs(sig.outputs + sig.flags)
        # a wrench component the FMU does not give stays 0 for the arm
        self._wrench_slots = np.array([j for j, i in enumerate(sig.wrench_index) if i is not None], dtype=int)
        self._wrench_index = np.array([i for i in sig.wrench_index if i is not None], dtype=int)
        self._measured_names = tuple(w or d for w, d in zip(sig.wrench, _WRENCH_NAMES))
        self._flag_names = tuple(sig.flags)
        self._output_names = tuple(sig.outputs)

    def _wrench(self, out):
        wrench = np.zeros(3)
        wrench[self._wrench_slots] = out[self._wrench_index]
        return wrench

    def _columns(self):
        cols = ["time"] + [f"ref_{n}" for n in POSE_NAMES] + [f"pose_{n}" for n in POSE_NAMES]
        cols += [f"q{i}" for i in range(1, 7)] + list(self._output_names)
        cols += [f"measured_{w}" for w in self._measured_names] + list(self._flag_names)
        return cols

    def _units(self):
        units = {"time": "s"}
        for n, u in zip(POSE_NAMES, _POSE_UNITS):
            units[f"ref_{n}"] = units[f"pose_{n}"] = u
        units.update({f"q{i}": "rad" for i in range(1, 7)})
        for name in self._output_names:
            units[name] = self.plant.model_description_unit(name)
        for w, default_unit in zip(self._measured_names, _WRENCH_UNITS):
            units[f"measured_{w}"] = units.get(w, default_unit)
        units.update({f: "1" for f in self._flag_names})
        return units

    def run(self, reference, leaf=None, random_state=None, stop=None):
        """Run one trial.

        Parameters
        ----------
        reference : Reference
            The hand's reference relative to the grasp pose.
        leaf : dict, optional
            Plant parameters for the trial (the FMU's defaults for the rest).
        random_state : numpy.random.Generator or int, optional
            Source of the arm's sensor bias and noise; None means seed 0, so that a run is reproducible
            unless asked otherwise.
        stop : StopCondition, optional

        Returns
        -------
        TrialRecord

        Raises
        ------
        CoSimulationError
            When the FMU or the arm fails; the error's ``record`` holds the trial so far.
        """
        if not isinstance(reference, Reference):
            raise InputError(f"Parameter `reference`: expected a Reference, got {type(reference).__name__}")
        stop = StopCondition() if stop is None else stop
        leaf = dict(leaf or {})
        R, m, h = self.robot_period, self.substeps, self.robot_period / self.substeps
        # at least one period, so that even an empty motion with no hold is stepped and recorded once
        n_periods = max(1, int(math.ceil((reference.duration + stop.hold) / R - 1e-9)))
        times = np.arange(n_periods + 1) * R
        sampled = reference.sample(times)
        cols = self._columns()
        table = np.zeros((n_periods + 1, len(cols)))
        n_out = len(self._output_names)
        c_ref, c_pose, c_q, c_out = 1, 4, 7, 13
        c_meas, c_flags = c_out + n_out, c_out + n_out + 3
        stop_flags = [self._flag_names.index(f) for f in stop.on_flags if f in self._flag_names]

        plant, arm = self.plant, self.arm
        plant.reset(**leaf)
        state = arm.reset(0 if random_state is None else random_state)
        out = plant.read_outputs()
        wrench = self._wrench(out)
        pose0 = state.displacement.copy()
        table[0, c_pose:c_pose + 3] = pose0
        table[0, c_q:c_q + 6] = state.q
        table[0, c_out:c_meas] = out
        table[0, c_meas:c_flags] = state.measured_wrench
        stop_reason, stop_at = "end of motion", None
        k = 0
        phase = "Reference.at"  # named in the error message: which part of the loop failed
        try:
            for k in range(n_periods):
                t = times[k]
                if sampled is not None:
                    ref, rate = sampled[0][k], sampled[1][k]
                else:
                    phase = "Reference.at"
                    ref, rate = reference.at(t, state)
                phase = "the arm (Jaco2.step)"
                state = arm.step(ref, rate, wrench, R)  # checks the reference's shape and values first
                table[k, c_ref:c_ref + 3] = ref
                phase = "the plant FMU"
                pose1 = _unwrapped(state.displacement, pose0)
                vel = (pose1 - pose0) / R
                for j in range(m):
                    p = pose0 + vel * (j * h)
                    plant.step(h, p[0], p[1], p[2], vel[0], vel[1], vel[2])
                out = plant.read_outputs()
                flags = plant.read_flags_array()
                wrench = self._wrench(out)
                row = table[k + 1]
                row[0] = times[k + 1]
                row[c_pose:c_pose + 3] = pose1
                row[c_q:c_q + 6] = state.q
                row[c_out:c_meas] = out
                row[c_meas:c_flags] = state.measured_wrench
                row[c_flags:] = flags
                pose0 = pose1.copy()
                if stop_at is None:
                    for f in stop_flags:
                        if flags[f]:
                            stop_reason, stop_at = self._flag_names[f], times[k + 1] + stop.after_event
                            break
                # checked in the flag's own period too, so that after_event = 0 ends on the flag's row
                if stop_at is not None and times[k + 1] >= stop_at - 1e-12:
                    break
        except (FMICallError, TeaCosimError) as exc:
            record = self._record(table[: k + 1], cols, "error", leaf)
            raise CoSimulationError(f"co-simulation stopped at t = {times[k]:.4g} s in {phase}: {exc}", record) from exc
        n = k + 2
        if sampled is not None:
            table[n - 1, c_ref:c_ref + 3] = sampled[0][min(n - 1, n_periods)]
        else:
            table[n - 1, c_ref:c_ref + 3] = table[n - 2, c_ref:c_ref + 3]
        return self._record(table[:n], cols, stop_reason, leaf)

    def _record(self, table, cols, reason, leaf):
        data = {c: table[:, i].copy() for i, c in enumerate(cols)}
        for f in self._flag_names:
            data[f] = data[f] > 0.5
        return TrialRecord(data=data, units=self._units(), stop_reason=reason, parameters=dict(leaf),
                           flags=self._flag_names, rules=self.rules)


def _unwrapped(pose, previous):
    """The pose with theta_x continued from ``previous`` across the +-pi seam of the arm's Euler angle.

    Plucking turns the hand by up to ~3 rad, so the arm's angle wraps; the plant must see a continuous turn.
    """
    pose = np.array(pose, dtype=float)
    pose[2] = previous[2] + math.remainder(pose[2] - previous[2], 2.0 * math.pi)
    return pose


def step_size_study(reference, leaf=None, steps=(0.001, 0.002, 0.005, 0.01, 0.02), random_state=0, plant=None,
                    arm=None, rules=None):
    """Outcome, event time and peak force against the communication step.

    Parameters
    ----------
    reference : Reference
    leaf : dict, optional
    steps : sequence of float
        Communication steps (s).
    random_state : int
        The same seed for every step, so only the step differs.
    plant, arm : optional
        Shared instances (opened once).
    rules : tea_cosim.outcome.OutcomeRules, optional
        The events and the force compared (its ``force`` times ``force_sign``); the leaf's by default, whose
        force is the pull ``-Fz``.

    Returns
    -------
    list of dict
        One per step: ``step``, ``outcome`` (label), ``stop_reason``, ``event_time`` (s of the first event, or
        None) and ``peak_pull`` (the peak of the rules' force, in its unit: N for the leaf).
    """
    rows = []
    for step in steps:
        cosim = CoSimulation(plant=plant, arm=arm, step=step, rules=rules)
        plant, arm = cosim.plant, cosim.arm
        rec = cosim.run(reference, leaf=leaf, random_state=random_state)
        rows.append({
            "step": float(step),
            "outcome": Outcome(rec.outcome).label,
            "stop_reason": rec.stop_reason,
            "event_time": rec.first_event[1],
            "peak_pull": cosim.rules.peak_force(rec.data),
        })
    return rows
