"""What the study's figures share: strategy labels, outcome colours, a fresh figure, input checks."""

import numpy as np

from ..errors import InputError

#: How each of the paper's motions is named in a figure (two lines where space is short).
LABELS = {"probabilistic": "Probabilistic\n(proposal)", "non_probabilistic": "Non-\nprobabilistic",
          "y_z": "Y + Z", "z": "Z", "contextual": "Contextual"}
#: Colour of each outcome.
OUTCOME_COLORS = {"success": "tab:green", "partial": "tab:orange", "failure": "tab:red"}


def label(strategy, short=False):
    """The display name of a strategy (one line when ``short``); unknown names are shown as they are."""
    text = LABELS.get(strategy, strategy)
    return text.replace("-\n", "-").replace("\n", " ") if short else text


def new_figure(figsize, layout="tight"):
    """A figure not registered with pyplot: it is shown only where a notebook displays it, and never leaks."""
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, layout=layout)


def require_columns(table, columns, name="table"):
    """Raise InputError unless ``table`` is a non-empty DataFrame with ``columns``."""
    import pandas as pd

    if not isinstance(table, pd.DataFrame):
        raise InputError(f"Parameter `{name}`: expected a pandas DataFrame, got {type(table).__name__}")
    missing = [c for c in columns if c not in table]
    if missing:
        raise InputError(f"Parameter `{name}`: missing columns {missing}")
    if table.empty:
        raise InputError(f"Parameter `{name}`: it has no rows")


def require_keys(data, keys, name):
    """Raise InputError unless the mapping ``data`` has ``keys``."""
    if not hasattr(data, "keys"):
        raise InputError(f"Parameter `{name}`: expected a dict of arrays, got {type(data).__name__}")
    missing = [k for k in keys if k not in data]
    if missing:
        raise InputError(f"Parameter `{name}`: missing {missing}")


def error_bars(rate, low, high, scale=100.0):
    """Asymmetric error bars ``[[below], [above]]`` from a rate and its interval, scaled (percent by default)."""
    rate, low, high = (np.asarray(v, dtype=float) for v in (rate, low, high))
    return [(rate - low) * scale, (high - rate) * scale]
