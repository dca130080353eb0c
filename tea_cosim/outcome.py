"""How a trial ended, read from the plant's own outputs, by rules that are data.

An :class:`OutcomeRules` says which plant outputs are *events* (a Boolean flag turning true, or a Real output
crossing a threshold), which outcome each event means, which event decides when several occurred, which force
output a step-size study compares, and how a successful trial's harvest quality is labelled. The project
leaf's rules (:data:`LEAF_RULES`, the default everywhere) are:

=============  ==================================================  =========================================
outcome        plant flags                                         meaning
=============  ==================================================  =========================================
``success``    ``detached`` and not ``torn``                       the petiole broke; the whole leaf is held
``partial``    ``torn``                                            the blade tore at the fingers
``failure``    ``pulledOut``, or no flag at the end                nothing harvested
=============  ==================================================  =========================================

The leaf raises at most one of its flags: each of them ends the load path, so damage stops growing the
moment the first one is set, and the flags never fall again. The outcome is therefore a function of the flags
alone, never of the motion that produced them.

**Harvest quality.** The paper calls a pull that breaks the petiole by bending *Oritsumi* (a clean break,
what a hand plucker does by turning the shoot) and a straight pull that breaks it by tension *Kakitsumi*-like
(a damaged cut surface). The leaf reports ``fractureBendingShare``, the share of its fracture damage that
accumulated under bending (0..1); :class:`QualityRule` labels a successful trial Oritsumi when that share, read
when ``detached`` first turns true, is at least :data:`ORITSUMI_BENDING_SHARE`, else Kakitsumi. The petiole's
damage freezes once the leaf is off (no load passes it), so the share read at the break is the final one.
Trials that did not succeed, and records of an FMU without that output, get no label (None).
"""

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from .errors import InputError

__all__ = [
    "Outcome",
    "EventRule",
    "QualityRule",
    "OutcomeRules",
    "LEAF_RULES",
    "ORITSUMI_BENDING_SHARE",
    "classify",
    "first_event",
]

#: Bending share of the petiole's fracture damage at and above which a break is labelled Oritsumi: the
#: break is then mostly a bending break (turning the shoot), below it mostly a tensile one (a straight pull).
#: 0.5 is where neither mechanism dominates; it is a convention of this study, not a value from the paper.
ORITSUMI_BENDING_SHARE = 0.5


class Outcome(enum.IntEnum):
    """Outcome of one plucking trial (ordered from best to worst)."""

    SUCCESS = 0
    PARTIAL = 1
    FAILURE = 2

    @property
    def label(self):
        return {0: "success", 1: "partial", 2: "failure"}[int(self)]


def _as_outcome(value, name):
    if isinstance(value, Outcome):
        return value
    if isinstance(value, str):
        for o in Outcome:
            if o.label == value:
                return o
    raise InputError(f"Parameter `{name}`: expected an Outcome or one of 'success', 'partial', 'failure', "
                     f"got {value!r}")


def _check_name(value, name):
    if not isinstance(value, str) or not value:
        raise InputError(f"Parameter `{name}`: expected a non-empty output name, got {value!r}")
    return value


def _column(data, name, n=None):
    if name not in data:
        raise InputError(f"Parameter `data`: no column {name!r} (named by the outcome rules); the record has "
                         + ", ".join(sorted(data)))
    col = np.asarray(data[name])
    if col.ndim != 1 or (n is not None and col.shape != (n,)):
        raise InputError(f"Parameter `{name}`: expected shape ({n},), got {col.shape}")
    return col


@dataclass(frozen=True)
class EventRule:
    """One way a trial can end: a plant output that becomes true, or crosses a threshold.

    Parameters
    ----------
    output : str
        The plant output (a Boolean flag, or a Real output when ``threshold`` is given).
    outcome : Outcome or str
        What the event means (``"success"``, ``"partial"`` or ``"failure"``).
    threshold : float, optional
        None: the event is the output being true (non-zero). A number: the event is the output reaching it
        (``>= threshold``, or ``<= threshold`` with ``below``).
    below : bool
        With a ``threshold``, the event is the output falling to it or below.
    """

    output: str
    outcome: Outcome
    threshold: float | None = None
    below: bool = False

    def __post_init__(self):
        _check_name(self.output, "output")
        object.__setattr__(self, "outcome", _as_outcome(self.outcome, "outcome"))
        if self.threshold is not None:
            if isinstance(self.threshold, bool) or not isinstance(self.threshold, (int, float, np.floating)) \
                    or not math.isfinite(self.threshold):
                raise InputError(f"Parameter `threshold`: expected a finite number or None, got {self.threshold!r}")
            object.__setattr__(self, "threshold", float(self.threshold))
        if not isinstance(self.below, (bool, np.bool_)):
            raise InputError(f"Parameter `below`: expected a bool, got {self.below!r}")

    def holds(self, values):
        """Where the event's condition holds.

        Parameters
        ----------
        values : array_like, shape (n,)
            The output's samples.

        Returns
        -------
        numpy.ndarray of bool, shape (n,)
        """
        v = np.asarray(values)
        if self.threshold is None:
            return v.astype(bool)
        v = v.astype(float)
        return v <= self.threshold if self.below else v >= self.threshold


@dataclass(frozen=True)
class QualityRule:
    """How a successful trial's harvest quality is labelled from a plant output at the break.

    Parameters
    ----------
    output : str
        The Real output read (the leaf's ``fractureBendingShare``, 0..1).
    threshold : float
        At or above it, the first label; below it, the second (:data:`ORITSUMI_BENDING_SHARE` by default).
    at_event : str
        The event (one of the rules' event outputs) at whose first occurrence the output is read.
    labels : tuple of 2 str
        The labels at / above and below the threshold.
    applies_to : Outcome or str
        The only outcome that gets a label.
    """

    output: str = "fractureBendingShare"
    threshold: float = ORITSUMI_BENDING_SHARE
    at_event: str = "detached"
    labels: tuple = ("Oritsumi", "Kakitsumi")
    applies_to: Outcome = Outcome.SUCCESS

    def __post_init__(self):
        _check_name(self.output, "output")
        _check_name(self.at_event, "at_event")
        if isinstance(self.threshold, bool) or not isinstance(self.threshold, (int, float, np.floating)) \
                or not math.isfinite(self.threshold):
            raise InputError(f"Parameter `threshold`: expected a finite number, got {self.threshold!r}")
        object.__setattr__(self, "threshold", float(self.threshold))
        labels = tuple(self.labels) if isinstance(self.labels, (tuple, list)) else None
        if labels is None or len(labels) != 2 or not all(isinstance(s, str) and s for s in labels) \
                or labels[0] == labels[1]:
            raise InputError(f"Parameter `labels`: expected two different non-empty strings, got {self.labels!r}")
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "applies_to", _as_outcome(self.applies_to, "applies_to"))


def _default_events():
    return (EventRule("torn", Outcome.PARTIAL), EventRule("detached", Outcome.SUCCESS),
            EventRule("pulledOut", Outcome.FAILURE))


@dataclass(frozen=True)
class OutcomeRules:
    """Which plant outputs decide a trial's outcome and quality: data, so that another FMU can be plugged in.

    Parameters
    ----------
    events : tuple of EventRule
        The events, each an output and the outcome it means, in order of precedence: with
        ``decide="precedence"`` the first listed that occurred gives the outcome, and the order breaks ties in
        :meth:`first_event` (two events first seen in the same sample). The leaf's: ``torn`` (partial: a torn
        blade is a partial harvest even if the petiole broke too), ``detached`` (success), ``pulledOut``
        (failure).
    decide : {"precedence", "first"}
        ``"precedence"``: the outcome is that of the first event in ``events`` that occurred at any time;
        ``"first"``: that of the earliest event.
    default : Outcome or str
        The outcome when no event occurred (``"failure"``).
    force : str
        The Real output a step-size study compares (its peak, after ``force_sign``): the leaf's ``Fz``.
    force_sign : float
        +1 or -1: the leaf's pull on the hand is a negative ``Fz``.
    quality : QualityRule or None
        How a trial's harvest quality is labelled; None for no label.

    Examples
    --------
    >>> import numpy as np
    >>> rules = OutcomeRules(events=(EventRule("over", "success", threshold=0.1),), force="F", force_sign=1.0,
    ...                      quality=None)
    >>> rules.outcome({"time": np.array([0.0, 0.1, 0.2]), "over": np.array([0.0, 0.05, 0.12])}).label
    'success'
    """

    events: tuple = field(default_factory=_default_events)
    decide: str = "precedence"
    default: Outcome = Outcome.FAILURE
    force: str = "Fz"
    force_sign: float = -1.0
    quality: QualityRule | None = field(default_factory=QualityRule)

    def __post_init__(self):
        events = tuple(self.events) if isinstance(self.events, (tuple, list)) else None
        if not events or not all(isinstance(e, EventRule) for e in events):
            raise InputError(f"Parameter `events`: expected a non-empty tuple of EventRule, got {self.events!r:.80}")
        names = [e.output for e in events]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise InputError(f"Parameter `events`: outputs {dup} appear more than once")
        object.__setattr__(self, "events", events)
        if self.decide not in ("precedence", "first"):
            raise InputError(f"Parameter `decide`: expected 'precedence' or 'first', got {self.decide!r}")
        object.__setattr__(self, "default", _as_outcome(self.default, "default"))
        _check_name(self.force, "force")
        if self.force_sign not in (1, -1) or isinstance(self.force_sign, bool):
            raise InputError(f"Parameter `force_sign`: expected +1 or -1, got {self.force_sign!r}")
        object.__setattr__(self, "force_sign", float(self.force_sign))
        if self.quality is not None and not isinstance(self.quality, QualityRule):
            raise InputError(f"Parameter `quality`: expected a QualityRule or None, got {type(self.quality).__name__}")
        if self.quality is not None and self.quality.at_event not in names:
            raise InputError(f"Parameter `quality`: its at_event {self.quality.at_event!r} is not one of the "
                             f"events' outputs {names}")

    @property
    def outputs(self):
        """The plant outputs the events need (tuple of str, in the order of ``events``)."""
        return tuple(e.output for e in self.events)

    def check_outputs(self, available):
        """Raise unless every event output is among ``available`` (the plant's outputs and flags).

        Parameters
        ----------
        available : iterable of str
            The names a plant reports.

        Raises
        ------
        InputError
            Naming the missing outputs and listing the available ones.
        """
        available = list(available)
        missing = [n for n in self.outputs if n not in available]
        if missing:
            raise InputError(f"Parameter `rules`: event outputs {missing} are not among the plant's outputs ("
                             + ", ".join(available) + "); give OutcomeRules that name this FMU's outputs")
        return self

    def event_times(self, data):
        """First time each event's condition holds.

        Parameters
        ----------
        data : dict of str to array_like
            ``time``, shape (n,), and every event output, shape (n,) each.

        Returns
        -------
        dict of str to (float or None)
            By event output, in the order of ``events``; None for an event that did not occur.
        """
        t = np.asarray(_column(data, "time"), dtype=float)
        out = {}
        for e in self.events:
            hit = e.holds(_column(data, e.output, t.size))
            out[e.output] = float(t[np.argmax(hit)]) if hit.any() else None
        return out

    def first_event(self, data):
        """Name and time of the earliest event, or ``(None, None)``; ties go to the earlier in ``events``.

        Parameters
        ----------
        data : dict of str to array_like
            As in :meth:`event_times`.

        Returns
        -------
        (str or None, float or None)
        """
        best = (None, None)
        for name, te in self.event_times(data).items():
            if te is not None and (best[1] is None or te < best[1]):
                best = (name, te)
        return best

    def outcome(self, data):
        """The trial's :class:`Outcome`.

        Parameters
        ----------
        data : dict of str to array_like
            As in :meth:`event_times`.

        Returns
        -------
        Outcome
        """
        by_name = {e.output: e for e in self.events}
        if self.decide == "first":
            name, _ = self.first_event(data)
            return self.default if name is None else by_name[name].outcome
        for name, te in self.event_times(data).items():
            if te is not None:
                return by_name[name].outcome
        return self.default

    def quality_of(self, data, outcome=None):
        """The trial's quality label, or None (no rule, another outcome, or the output is missing).

        Parameters
        ----------
        data : dict of str to array_like
            As in :meth:`event_times`, plus the quality rule's output.
        outcome : Outcome, optional
            The trial's outcome if already known (computed otherwise).

        Returns
        -------
        str or None
        """
        q = self.quality
        if q is None or q.output not in data:
            return None
        outcome = self.outcome(data) if outcome is None else outcome
        if outcome != q.applies_to:
            return None
        t = np.asarray(_column(data, "time"), dtype=float)
        event = next(e for e in self.events if e.output == q.at_event)
        hit = event.holds(_column(data, q.at_event, t.size))
        if not hit.any():
            return None
        value = float(_column(data, q.output, t.size)[np.argmax(hit)])
        if not math.isfinite(value):
            return None
        return q.labels[0] if value >= q.threshold else q.labels[1]

    def peak_force(self, data):
        """The largest ``force_sign * force`` over the record (NaN when the record has no such output).

        Parameters
        ----------
        data : dict of str to array_like

        Returns
        -------
        float
        """
        if self.force not in data:
            return float("nan")
        return float(np.max(self.force_sign * np.asarray(data[self.force], dtype=float)))


#: The project leaf's rules: the flags of the module's table, the pull ``-Fz``, and the Oritsumi label.
LEAF_RULES = OutcomeRules()


def classify(detached, torn, pulled_out):
    """Outcome from the plant's final flags.

    Parameters
    ----------
    detached, torn, pulled_out : bool or array_like of bool
        The flags at the end of the trial (arrays give one outcome per element).

    Returns
    -------
    Outcome or numpy.ndarray of int
        An :class:`Outcome` for scalar flags, else an int array of outcome codes with the flags' shape.

    Examples
    --------
    >>> classify(True, False, False)
    <Outcome.SUCCESS: 0>
    >>> classify(False, False, False).label
    'failure'
    """
    d, t, p = (np.asarray(a) for a in (detached, torn, pulled_out))
    for name, arr in (("detached", d), ("torn", t), ("pulled_out", p)):
        if arr.dtype != bool and not np.all(np.isin(arr, (0, 1))):
            raise InputError(f"Parameter `{name}`: expected booleans, got {arr!r:.60}")
    d, t = d.astype(bool), t.astype(bool)
    codes = np.where(t, int(Outcome.PARTIAL), np.where(d, int(Outcome.SUCCESS), int(Outcome.FAILURE)))
    if codes.ndim == 0:
        return Outcome(int(codes))
    return codes


def first_event(time, detached, torn, pulled_out):
    """Name and time of the first flag raised in a recorded trial, or ``(None, None)``.

    Parameters
    ----------
    time : array_like, shape (n,)
    detached, torn, pulled_out : array_like of bool, shape (n,)

    Returns
    -------
    (str or None, float or None)
    """
    t = np.asarray(time, dtype=float)
    best = (None, None)
    for name, flags in (("detached", detached), ("torn", torn), ("pulledOut", pulled_out)):
        f = np.asarray(flags, dtype=bool)
        if f.shape != t.shape:
            raise InputError(f"Parameter `{name}`: expected shape {t.shape}, got {f.shape}")
        if f.any():
            te = float(t[np.argmax(f)])
            if best[1] is None or te < best[1]:
                best = (name, te)
    return best
