"""How a trial ended, read from the plant's own flags.

The plant raises at most one of its flags: each of them ends the load path, so damage stops growing the
moment the first one is set. The outcome is therefore a function of the flags alone, never of the motion
that produced them:

=============  ==================================================  =========================================
outcome        plant flags                                         meaning
=============  ==================================================  =========================================
``success``    ``detached`` and not ``torn``                       the petiole broke; the whole leaf is held
``partial``    ``torn``                                            the blade tore at the fingers
``failure``    ``pulledOut``, or no flag at the end                nothing harvested
=============  ==================================================  =========================================
"""

import enum

import numpy as np

from .errors import InputError

__all__ = ["Outcome", "classify", "first_event"]


class Outcome(enum.IntEnum):
    """Outcome of one plucking trial (ordered from best to worst)."""

    SUCCESS = 0
    PARTIAL = 1
    FAILURE = 2

    @property
    def label(self):
        return {0: "success", 1: "partial", 2: "failure"}[int(self)]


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
