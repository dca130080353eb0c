"""A simulated human teacher, recording plucking demonstrations through the co-simulation.

The paper's teachers moved the Jaco2 by hand, in gravity-compensation mode, and the arm logged its pose at
10 Hz. Here a teacher is a model of such a person, every trait a named field of :class:`TeacherModel`:

* it **turns** the hand about X at a steady rate after a smooth onset, slower on stiffer branches
  (``rotation_rate`` at ``k_ref``, scaled by ``(k / k_ref) ** rotation_rate_exponent``);
* it **pulls**, in one of two ways (``pull_mode``): ``"felt_force"``, so that the pull it feels grows at a
  comfortable rate (``pull_force_rate`` N/s), which on a branch it perceives as ``k`` means lifting at
  ``pull_force_rate / k`` (the lift then shrinks with k); or ``"displacement"``, lifting the hand at a steady
  rate ``lift_rate`` m/s at ``k_ref``, scaled by ``(k / k_ref) ** lift_rate_exponent`` (a person moving the
  hand rather than dosing a force);
* it **moves sideways** with the rotation so as not to drag the leaf across the fingers, following the
  petiole's no-shear path as the person judges it (``coordination``): ``"small_angle"``, ``y = -g L theta / 2``
  (a beam's small-deflection offset), or ``"arc"``, ``y = -g L (1 - cos theta) / theta`` (the tip of a petiole
  bent by a pure moment into a circular arc); ``L`` is the free petiole length as the person judges it
  (``length_perception`` error) and ``g`` a personal coordination gain near 1;
* it **stops** a reaction time after the leaf comes off (``reaction_time``: a person notices the snap and
  then stops, so the taught motion runs slightly past the break); a demonstration in which the blade tore or
  the leaf slid out is discarded, as an operator selecting taught data would, and the leaf replaced; so is a leaf
  whose stiffness the robot could not measure.

Person-to-person variability draws each teacher's rates and coordination once (``person_scatter``);
trial-to-trial variability scatters them again for every demonstration (``trial_scatter``) and adds a slow
wobble. The robot measures the branch stiffness (``measure``) before each demonstration, and that measured k is
what the demonstration records.

All of this is an assumption of the study: the paper's teachers and leaves are not public.
"""

from dataclasses import asdict, dataclass, field

import numpy as np

from .cosim import CoSimulation, Reference, StopCondition, TrajectoryReference
from .demos import SAMPLE_RATE_HZ, Demonstration
from .errors import InputError, TeaCosimError
from .outcome import Outcome
from ._validation import as_generator
from .population import LeafPopulation, static_stiffness

__all__ = ["TeacherModel", "Person", "DemonstrationSet", "SimulatedTeacher", "YieldingReference", "teach_default_set",
           "no_shear_offset", "arc_foreshortening", "PULL_MODES", "COORDINATIONS", "SPREADS"]

def arc_foreshortening(theta, length):
    """How much nearer its base the tip of a petiole bent into an arc comes, ``L (1 - sin theta / theta)`` (m).

    Parameters
    ----------
    theta : array_like
        Bending rotation (rad).
    length : float
        Free petiole length (m).

    Returns
    -------
    numpy.ndarray
        Same shape as ``theta``, >= 0.

    Examples
    --------
    >>> float(arc_foreshortening(1.5, 0.025).round(5))
    0.00838
    """
    theta = np.asarray(theta, dtype=float)
    small = np.abs(theta) < 1e-4
    safe = np.where(small, 1.0, theta)
    # 1 - sin t / t = t^2/6 - t^4/120 + ..., used near 0
    return length * np.where(small, theta**2 / 6 - theta**4 / 120, 1.0 - np.sin(safe) / safe)


#: How a simulated teacher pulls, and which sideways path it follows while turning.
PULL_MODES = ("felt_force", "displacement")
COORDINATIONS = ("small_angle", "arc")
#: How the operator picks the taught branches within a band (see :meth:`SimulatedTeacher.teach`).
SPREADS = ("random", "stratified")


def no_shear_offset(theta, length, coordination="arc"):
    """Sideways offset of the grip that bends the petiole without shearing it, ``y(theta)`` (m).

    Parameters
    ----------
    theta : array_like
        Rotation of the hand about X (rad).
    length : float
        Free petiole length (m).
    coordination : {"arc", "small_angle"}
        ``"arc"``: the tip of a beam bent by a pure end moment, ``-L (1 - cos theta) / theta`` (exact at any
        angle); ``"small_angle"``: its first-order form ``-L theta / 2``.

    Returns
    -------
    numpy.ndarray
        Same shape as ``theta``.

    Examples
    --------
    >>> float(no_shear_offset(1.5, 0.025).round(5))
    -0.01549
    """
    theta = np.asarray(theta, dtype=float)
    if coordination == "small_angle":
        return -0.5 * length * theta
    if coordination != "arc":
        raise InputError(f"Parameter `coordination`: expected one of {COORDINATIONS}, got {coordination!r}")
    small = np.abs(theta) < 1e-4
    safe = np.where(small, 1.0, theta)
    # (1 - cos t) / t = t/2 - t^3/24 + ..., used near 0 where the quotient loses digits
    return -length * np.where(small, theta / 2 - theta**3 / 24, (1.0 - np.cos(safe)) / safe)


@dataclass(frozen=True)
class TeacherModel:
    """How the simulated teachers move (all rates at the reference stiffness ``k_ref``).

    Parameters
    ----------
    rotation_rate : float
        Steady turning rate (rad/s) on a branch of stiffness ``k_ref``.
    rotation_rate_exponent : float
        ``rate ~ (k / k_ref) ** exponent``; negative: slower on stiffer branches.
    pull_force_rate : float
        Rate at which the felt pull grows (N/s).
    pull_force_rate_exponent : float
        Its scaling with ``k / k_ref``.
    k_ref : float
        Reference stiffness (N/m).
    onset_time : tuple of float
        Uniform range of the time constant of the smooth start (s).
    stiffness_perception : float
        Log-normal error of the teacher's feel for k.
    length_perception : float
        Log-normal error of the teacher's judgement of the petiole length.
    person_scatter, trial_scatter : float
        Log-normal scatter of each person's rates, and of each trial's about the person's.
    coordination_scatter : float
        Standard deviation of a person's coordination gain about 1.
    wobble : float
        Relative amplitude of the slow wobble of the rates within a demonstration.
    n_people : int
        Number of teachers demonstrating in turn.
    reaction_time : float
        How long the person goes on moving after the leaf comes off (s).
    max_time : float
        A demonstration still attached after this long is abandoned (s).
    pull_mode : {"felt_force", "displacement"}
        How the person pulls (see the module docstring).
    lift_rate : float
        Steady lift rate at ``k_ref`` in the ``"displacement"`` mode (m/s).
    lift_rate_exponent : float
        Its scaling with ``k / k_ref``.
    coordination : {"small_angle", "arc"}
        The sideways path the person follows while turning (see the module docstring).
    foreshortening_compensation : float
        With ``"arc"``, the share (0 to 1) of the petiole's foreshortening ``L (1 - sin theta / theta)`` by which
        the person lowers the hand while turning: 0 turns at constant height (the turn alone stretches the
        petiole), 1 follows the bent petiole's tip exactly (only the deliberate lift pulls).
    lateral_yield : float or None
        Sideways stiffness of the person's hand (N/m): a person who teaches by moving the robot in gravity
        compensation feels the leaf's sideways pull and gives way to it, ``dy = Fy / lateral_yield`` (low-pass
        filtered with ``yield_time``). None: the person moves as planned, feeling nothing.
    yield_time : float
        Time constant of that giving way (s): how quickly the person's hand follows the felt force.
    """

    rotation_rate: float = 0.5
    rotation_rate_exponent: float = -0.2
    pull_force_rate: float = 1.0
    pull_force_rate_exponent: float = -0.05
    k_ref: float = 50.0
    onset_time: tuple = (0.2, 0.5)
    stiffness_perception: float = 0.1
    length_perception: float = 0.06
    person_scatter: float = 0.12
    trial_scatter: float = 0.08
    coordination_scatter: float = 0.04
    wobble: float = 0.05
    n_people: int = 3
    reaction_time: float = 0.25
    max_time: float = 15.0
    pull_mode: str = "felt_force"
    lift_rate: float = 0.004
    lift_rate_exponent: float = 0.0
    coordination: str = "small_angle"
    foreshortening_compensation: float = 0.0
    lateral_yield: object = None
    yield_time: float = 0.15

    def __post_init__(self):
        if self.lateral_yield is not None and not (np.isfinite(self.lateral_yield) and self.lateral_yield > 0):
            raise InputError(f"Parameter `lateral_yield`: must be None or finite and > 0, got {self.lateral_yield!r}")
        if not (np.isfinite(self.yield_time) and self.yield_time > 0):
            raise InputError(f"Parameter `yield_time`: must be finite and > 0, got {self.yield_time!r}")
        if not 0.0 <= self.foreshortening_compensation <= 1.0:
            raise InputError("Parameter `foreshortening_compensation`: must lie in [0, 1], got "
                             f"{self.foreshortening_compensation!r}")
        if self.pull_mode not in PULL_MODES:
            raise InputError(f"Parameter `pull_mode`: expected one of {PULL_MODES}, got {self.pull_mode!r}")
        if self.coordination not in COORDINATIONS:
            raise InputError(f"Parameter `coordination`: expected one of {COORDINATIONS}, got {self.coordination!r}")
        if not np.isfinite(self.reaction_time) or self.reaction_time < 0:
            raise InputError(f"Parameter `reaction_time`: must be finite and >= 0, got {self.reaction_time!r}")
        for name in ("rotation_rate", "pull_force_rate", "k_ref", "max_time", "lift_rate"):
            v = getattr(self, name)
            if not np.isfinite(v) or v <= 0:
                raise InputError(f"Parameter `{name}`: must be finite and > 0, got {v!r}")
        if not isinstance(self.n_people, int) or self.n_people < 1:
            raise InputError(f"Parameter `n_people`: expected a whole number >= 1, got {self.n_people!r}")


@dataclass(frozen=True)
class Person:
    """One teacher's own multipliers and coordination gain.

    Parameters
    ----------
    name : str
        The teacher's name (``"teacher1"``, ...), recorded in each demonstration's metadata.
    rotation_gain : float
        Multiplier of the model's turning rate for this person (log-normal about 1, ``person_scatter``).
    pull_gain : float
        Multiplier of the model's pull force rate for this person (log-normal about 1, ``person_scatter``).
    coordination : float
        Coordination gain ``g`` of the sideways motion ``y = -g L theta / 2`` (about 1,
        ``coordination_scatter``).
    """

    name: str
    rotation_gain: float
    pull_gain: float
    coordination: float


@dataclass
class DemonstrationSet:
    """Demonstrations for learning (low and high stiffness) and held out at intermediate stiffness.

    Parameters
    ----------
    low, high : list of Demonstration
        The low- and high-stiffness groups the primitives are learned from.
    heldout : list of Demonstration
        Demonstrations kept out of learning, for evaluation.
    k_ranges : dict of str to (float, float)
        Stiffness band (N/m) of each group as it was taught (``"low"``, ``"high"``, ``"heldout"``); for a set
        read by :func:`tea_cosim.pipeline.load_demonstrations`, ``{"threshold": (t, t)}`` with the split's
        threshold ``t``.
    discarded : dict of str to int
        Number of demonstrations discarded (the leaf tore or slid out, or its stiffness could not be measured)
        per group while teaching; empty when not taught.
    """

    low: list
    high: list
    heldout: list
    k_ranges: dict = field(default_factory=dict)
    discarded: dict = field(default_factory=dict)

    @property
    def learning(self):
        return list(self.low) + list(self.high)


def _measure_default(cosim, leaf, rng):
    from .stiffness import measure_stiffness

    return measure_stiffness(cosim, leaf=leaf, random_state=rng).stiffness


class YieldingReference(Reference):
    """A planned hand motion from which the person gives way sideways to the force felt from the leaf.

    The person's sideways offset follows ``Fy / lateral_yield`` (the measured force, as the arm reports it)
    through a first-order lag of ``yield_time``; z and theta_x are as planned.

    Parameters
    ----------
    time : numpy.ndarray, shape (n,)
        Plan times (s), increasing.
    positions : numpy.ndarray, shape (n, 3)
        Planned (y, z, theta_x).
    lateral_yield : float
        The person's sideways stiffness (N/m).
    yield_time : float
        Time constant of giving way (s).
    """

    def __init__(self, time, positions, lateral_yield, yield_time):
        self._plan = TrajectoryReference(time, positions)
        self.duration = self._plan.duration
        self.lateral_yield, self.yield_time = float(lateral_yield), float(yield_time)
        self._offset, self._rate, self._t = 0.0, 0.0, None

    def at(self, t, state):
        """The planned reference with the sideways give, and its rate.

        Parameters
        ----------
        t : float
            Time since the start (s).
        state : tea_cosim.robot.ArmState
            Its ``measured_wrench[0]`` is the sideways force the person feels.

        Returns
        -------
        (numpy.ndarray, numpy.ndarray)
            Shapes (3,) and (3,).
        """
        ref, rate = self._plan.sample(np.array([t]))
        ref, rate = ref[0].copy(), rate[0].copy()
        if self._t is not None and t > self._t:
            # exact first-order lag over the step, so the give is stable for any period
            a = 1.0 - np.exp(-(t - self._t) / self.yield_time)
            target = float(state.measured_wrench[0]) / self.lateral_yield
            new = self._offset + a * (target - self._offset)
            self._rate = (new - self._offset) / (t - self._t)
            self._offset = new
        self._t = t
        ref[0] += self._offset
        rate[0] += self._rate
        return ref, rate


class SimulatedTeacher:
    """Teachers demonstrating plucking on leaves of a population, through the co-simulation.

    Parameters
    ----------
    model : TeacherModel, optional
    population : LeafPopulation, optional
    measure : callable, optional
        ``measure(cosim, leaf_parameters, rng) -> k`` (N/m), the stiffness recorded with each demonstration;
        by default the robot's measurement procedure (:func:`tea_cosim.stiffness.measure_stiffness`).
    random_state : numpy.random.Generator or int, optional
        Draws the teachers' personal traits.
    """

    def __init__(self, model=None, population=None, measure=None, random_state=None):
        self.model = TeacherModel() if model is None else model
        self.population = LeafPopulation() if population is None else population
        self.measure = _measure_default if measure is None else measure
        rng = as_generator(random_state)
        m = self.model
        self.people = [
            Person(
                name=f"teacher{i + 1}",
                rotation_gain=float(np.exp(m.person_scatter * rng.standard_normal())),
                pull_gain=float(np.exp(m.person_scatter * rng.standard_normal())),
                coordination=float(1.0 + m.coordination_scatter * rng.standard_normal()),
            )
            for i in range(m.n_people)
        ]

    def intended_motion(self, leaf, person, rng, dt=0.01):
        """The hand motion the person means to make on this leaf, up to ``model.max_time``.

        Parameters
        ----------
        leaf : dict of str to float
            Plant parameters of the leaf; ``branchStiffness`` (N/m) and ``petioleLength`` (m) are used, as
            the person perceives them.
        person : Person
            Whose rates and coordination.
        rng : numpy.random.Generator
            Draws the perception errors, the trial's scatter, the onset time and the wobble.
        dt : float
            Sample interval of the returned motion (s).

        Returns
        -------
        (numpy.ndarray, numpy.ndarray)
            Times (n,) and positions (n, 3) of (y, z, theta_x).
        """
        m = self.model
        k_felt = leaf["branchStiffness"] * np.exp(m.stiffness_perception * rng.standard_normal())
        ratio = k_felt / m.k_ref
        rot = m.rotation_rate * ratio ** m.rotation_rate_exponent * person.rotation_gain
        if m.pull_mode == "felt_force":
            # the felt pull grows at pull_force_rate: on a branch felt as k_felt the hand lifts at pull / k_felt
            lift, per_k = m.pull_force_rate * ratio ** m.pull_force_rate_exponent * person.pull_gain, k_felt
        else:
            lift, per_k = m.lift_rate * ratio ** m.lift_rate_exponent * person.pull_gain, 1.0
        rot *= np.exp(m.trial_scatter * rng.standard_normal())
        lift *= np.exp(m.trial_scatter * rng.standard_normal())
        length = leaf["petioleLength"] * np.exp(m.length_perception * rng.standard_normal())
        onset = rng.uniform(*m.onset_time)
        t = np.arange(0.0, m.max_time + dt / 2, dt)
        # steady rates after a smooth start: the integral of (1 - exp(-t / onset))
        ramp = t - onset * (1.0 - np.exp(-t / onset))
        phase = rng.uniform(0, 2 * np.pi, size=2)
        wobble = 1.0 + m.wobble * np.sin(2 * np.pi * t / rng.uniform(2.0, 5.0) + phase[0])
        theta = rot * ramp * wobble
        z = lift / per_k * ramp * (1.0 + m.wobble * np.sin(2 * np.pi * t / rng.uniform(2.0, 5.0) + phase[1]))
        y = person.coordination * no_shear_offset(theta, length, m.coordination)
        if m.coordination == "arc" and m.foreshortening_compensation > 0:
            z = z - m.foreshortening_compensation * arc_foreshortening(theta, length)
        return t, np.column_stack([y, z, theta])

    def demonstrate(self, cosim, leaf, person, random_state=None):
        """One demonstration on one leaf, or None when the leaf did not come off cleanly.

        The robot first measures the stiffness (``measure``), then the person's intended motion is run in the
        co-simulation until a reaction time after a plant flag; the arm's pose is resampled at 10 Hz up to
        that time.

        Parameters
        ----------
        cosim : tea_cosim.cosim.CoSimulation
            Used for the measurement and the demonstration.
        leaf : dict of str to float
            Plant parameters of the leaf.
        person : Person
            Who demonstrates.
        random_state : numpy.random.Generator or int, optional
            Source of the measurement's, the person's and the arm's sensors' randomness.

        Returns
        -------
        (Demonstration or None, TrialRecord)
            The demonstration (with the measured stiffness, and the teacher, true stiffness and detach time in
            its metadata), None unless the outcome was a success; and the trial's record.
        """
        rng = as_generator(random_state)
        k_measured = float(self.measure(cosim, leaf, rng))
        t, pos = self.intended_motion(leaf, person, rng)
        m = self.model
        reference = (TrajectoryReference(t, pos) if m.lateral_yield is None
                     else YieldingReference(t, pos, m.lateral_yield, m.yield_time))
        record = cosim.run(reference, leaf=leaf, random_state=rng,
                           stop=StopCondition(on_flags=("detached", "torn", "pulledOut"),
                                              after_event=self.model.reaction_time, hold=0.0))
        if record.outcome != Outcome.SUCCESS:
            return None, record
        d = record.data
        t_off = float(d["time"][np.argmax(d["detached"])])
        # the arm logs at 10 Hz until the person stops, a reaction time after the leaf came off
        t_stop = min(t_off + self.model.reaction_time, float(d["time"][-1]))
        n = int(np.floor(t_stop * SAMPLE_RATE_HZ + 1e-9)) + 1
        grid = np.arange(n) / SAMPLE_RATE_HZ
        pose = np.column_stack([np.interp(grid, d["time"], d[f"pose_{c}"]) for c in ("y", "z", "theta_x")])
        meta = {
            "teacher": person.name,
            "true_stiffness_N_per_m": round(static_stiffness(leaf, cosim.plant.parameter_defaults), 3),
            "detach_time_s": round(t_off, 3),
            "simulated": "yes",
        }
        return Demonstration.from_positions(pose, stiffness=k_measured, metadata=meta), record

    def teach(self, cosim, n, k_low, k_high, random_state=None, max_attempts_per_demo=10, spread="random"):
        """``n`` clean demonstrations on leaves with branch stiffness in ``[k_low, k_high]``.

        The people take turns. Returns ``(demonstrations, n_discarded)``.

        Parameters
        ----------
        cosim : tea_cosim.cosim.CoSimulation
            The co-simulation to demonstrate through.
        n : int
            Number of clean demonstrations wanted, >= 1.
        k_low, k_high : float
            Range of the drawn leaves' branch stiffness (N/m), see
            :meth:`~tea_cosim.population.LeafPopulation.draw_in_range`.
        random_state : numpy.random.Generator or int, optional
            Source of the leaves and of the demonstrations' randomness.
        max_attempts_per_demo : int
            Leaves tried in a row for one demonstration before giving up.
        spread : {"random", "stratified"}
            How the operator picks the branches: ``"random"``, any leaf of the band as the population offers it;
            ``"stratified"``, demonstration ``i`` (and any leaf replacing a discarded one) from the ``i``-th of
            ``n`` equally likely strata of the band (:meth:`~tea_cosim.population.LeafPopulation.stratum_edges`),
            as an operator spreading the taught branches over the band would.

        Returns
        -------
        (list of Demonstration, int)
            The demonstrations and the number discarded.

        Raises
        ------
        TeaCosimError
            If ``max_attempts_per_demo`` leaves in a row did not come off cleanly (a leaf whose stiffness could not
            be measured counts as one that did not).
        """
        from .stiffness import StiffnessMeasurementError

        if not isinstance(n, (int, np.integer)) or n < 1:
            raise InputError(f"Parameter `n`: expected a whole number >= 1, got {n!r}")
        if spread not in SPREADS:
            raise InputError(f"Parameter `spread`: expected one of {SPREADS}, got {spread!r}")
        rng = as_generator(random_state)
        if spread == "stratified":
            edges = self.population.stratum_edges(int(n), k_low, k_high)
            bounds = list(zip(edges[:-1], edges[1:]))
        else:
            bounds = [(k_low, k_high)] * int(n)
        demos, discarded = [], 0
        for i, (lo, hi) in enumerate(bounds):
            person = self.people[i % len(self.people)]
            for _ in range(max_attempts_per_demo):
                leaf = self.population.draw_in_range(1, lo, hi, rng)[0].parameters
                try:
                    demo, _ = self.demonstrate(cosim, leaf, person, rng)
                except StiffnessMeasurementError:
                    # no k to record (the lift tore it, or the force change drowned in the sensor's noise):
                    # the operator takes another leaf, as after a torn demonstration
                    demo = None
                if demo is not None:
                    demos.append(demo)
                    break
                discarded += 1
            else:
                raise TeaCosimError(
                    f"teacher {person.name} failed {max_attempts_per_demo} times in a row on k in "
                    f"[{k_low}, {k_high}] N/m: the teacher model does not suit this population"
                )
        return demos, discarded

    def to_dict(self):
        """The teachers' settings and traits (for the record of a run)."""
        return {"model": asdict(self.model), "people": [asdict(p) for p in self.people]}


#: Stiffness bands of the default set (N/m): the operator's split into soft and stiff, and the middle held out.
DEFAULT_K_RANGES = {"low": (30.0, 110.0), "heldout": (110.0, 350.0), "high": (350.0, 1000.0)}


def teach_default_set(cosim=None, random_state=0, n_low=9, n_high=14, n_heldout=10, teacher=None,
                      k_ranges=None):
    """The study's default demonstrations: the paper's 9 soft and 14 stiff, plus held-out intermediate ones.

    Parameters
    ----------
    cosim : CoSimulation, optional
    random_state : int or numpy.random.Generator
        One seed for the teachers, the leaves and the sensors.
    n_low, n_high, n_heldout : int
    teacher : SimulatedTeacher, optional
    k_ranges : dict, optional
        ``{"low": (a, b), "high": (a, b), "heldout": (a, b)}`` in N/m; :data:`DEFAULT_K_RANGES` by default.

    Returns
    -------
    DemonstrationSet
    """
    rng = as_generator(random_state)
    cosim = CoSimulation() if cosim is None else cosim
    teacher = SimulatedTeacher(random_state=rng) if teacher is None else teacher
    ranges = dict(DEFAULT_K_RANGES if k_ranges is None else k_ranges)
    out, discarded = {}, {}
    for group, n in (("low", n_low), ("high", n_high), ("heldout", n_heldout)):
        if group == "heldout" and n == 0:  # a set for learning only
            out[group], discarded[group] = [], 0
            continue
        out[group], discarded[group] = teacher.teach(cosim, n, *ranges[group], random_state=rng)
    return DemonstrationSet(low=out["low"], high=out["high"], heldout=out["heldout"], k_ranges=ranges,
                            discarded=discarded)
