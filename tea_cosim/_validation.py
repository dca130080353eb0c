"""Small input checks used at every public boundary; messages start with the parameter's name."""

import numbers

import numpy as np

from .errors import InputError

__all__ = ["as_finite_array", "check_positive", "as_generator"]


def as_finite_array(value, name, shape=None, ndim=None):
    """Return ``value`` as a float array, raising :class:`InputError` if it is not finite or mis-shaped.

    Parameters
    ----------
    value : array_like
        The value to check.
    name : str
        Parameter name used in the message.
    shape : tuple of (int or None), optional
        Expected shape; ``None`` entries match any length.
    ndim : int, optional
        Expected number of dimensions (ignored when ``shape`` is given).

    Returns
    -------
    numpy.ndarray
        A float64 array (a copy only when a conversion was needed).
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"Parameter `{name}`: expected numbers, got {value!r:.80}") from exc
    if shape is not None:
        if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
            want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
            raise InputError(f"Parameter `{name}`: expected shape {want}, got {arr.shape}")
    elif ndim is not None and arr.ndim != ndim:
        raise InputError(f"Parameter `{name}`: expected a {ndim}-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))
        first = tuple(int(i) for i in bad[0]) if arr.ndim else ()
        raise InputError(
            f"Parameter `{name}`: values must be finite, found {arr[first] if arr.ndim else arr} "
            f"at index {first} ({len(bad)} non-finite value(s))"
        )
    return arr


def check_positive(value, name, allow_zero=False):
    """Return ``value`` as a float after checking it is finite and > 0 (or >= 0)."""
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise InputError(f"Parameter `{name}`: expected a number, got {value!r}") from exc
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise InputError(f"Parameter `{name}`: must be finite and {bound}, got {value!r}")
    return v


def as_generator(random_state, name="random_state", allow_none=True):
    """A :class:`numpy.random.Generator` from a Generator (returned as is), an int seed or a SeedSequence.

    Parameters
    ----------
    random_state : numpy.random.Generator, int, numpy.random.SeedSequence or None
        The source of randomness; booleans and negative seeds are refused.
    name : str
        The parameter's name in the error message.
    allow_none : bool
        Accept None (fresh entropy); layers that must be seeded explicitly pass False.

    Returns
    -------
    numpy.random.Generator
    """
    if isinstance(random_state, np.random.Generator):
        return random_state
    seed_like = isinstance(random_state, (numbers.Integral, np.random.SeedSequence)) and not isinstance(
        random_state, (bool, np.bool_))
    if isinstance(random_state, numbers.Integral) and seed_like and random_state < 0:
        raise InputError(f"Parameter `{name}`: a seed must be a whole number >= 0, got {random_state!r}")
    if seed_like or (allow_none and random_state is None):
        return np.random.default_rng(random_state)
    expected = "a numpy Generator or an int seed" + (" or None" if allow_none else "")
    raise InputError(f"Parameter `{name}`: expected {expected}, got {random_state!r}")
