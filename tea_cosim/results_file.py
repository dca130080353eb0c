"""A trial table on disk: CSV with a JSON sidecar holding the run's configuration and column types.

Both files are written atomically (:func:`tea_cosim._atomic.write_atomic`), so an interrupted write leaves the
previous files intact; :func:`read_results` restores the column types and ``attrs["config"]``.
"""

import json
import os
import tempfile
from pathlib import Path

import numpy as np

from ._atomic import write_atomic
from .errors import InputError

__all__ = ["write_results", "read_results", "check_results_path"]

def check_results_path(path, create=True):
    """Check, before any trial runs, that a trial table and its sidecar can be written at ``path``.

    Parameters
    ----------
    path : path-like
        The CSV path to be given to :func:`write_results`.
    create : bool
        Create the folder if it is missing (the check that it is writable then covers it).

    Returns
    -------
    pathlib.Path

    Raises
    ------
    InputError
        ``path`` ends in ``.json`` (the CSV would overwrite its own sidecar), is a folder, its folder is missing
        (with ``create=False``) or cannot be created, or nothing can be written there. Nothing is left on disk.
    """
    path = Path(path)
    if path.suffix.lower() == ".json":
        raise InputError(f"Parameter `path`: {str(path)!r} ends in .json, the name of the run's own sidecar; "
                         "give the table a .csv name")
    if path.is_dir():
        raise InputError(f"Parameter `path`: {str(path)!r} is a folder; give a file name such as trials.csv")
    for other in (path, path.with_suffix(".json")):
        if other.exists() and not os.access(other, os.W_OK):
            raise InputError(f"Parameter `path`: {str(other)!r} exists and is not writable")
    if not path.parent.is_dir():
        if not create:
            raise InputError(f"Parameter `path`: folder {path.parent} does not exist")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"Parameter `path`: cannot create the folder {path.parent} ({exc.strerror})") from exc
    try:  # the real test of writability (os.access is fooled by read-only mounts and root)
        fd, probe = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".probe", dir=path.parent)
    except OSError as exc:
        raise InputError(f"Parameter `path`: cannot write into {path.parent} ({exc.strerror})") from exc
    os.close(fd)
    os.unlink(probe)
    return path


def write_results(table, path, metadata=None):
    """Write a trial table as CSV with its configuration and seeds in a JSON sidecar, each file atomically.

    Each file is written to a temporary file in the same folder and moved into place (``os.replace``), so an
    interrupted write leaves the previous file intact.

    Parameters
    ----------
    table : pandas.DataFrame
        A table from :func:`run_trials` (or any tidy table).
    path : path-like
        The CSV path; the sidecar is ``path`` with suffix ``.json``.
    metadata : dict, optional
        Written to the sidecar; ``table.attrs["config"]`` by default.

    Returns
    -------
    (pathlib.Path, pathlib.Path)
        The CSV and the JSON paths.
    """
    import pandas as pd

    if not isinstance(table, pd.DataFrame):
        raise InputError(f"Parameter `table`: expected a pandas DataFrame, got {type(table).__name__}")
    path = check_results_path(path, create=False)
    meta = dict(table.attrs.get("config", {}) if metadata is None else metadata)
    meta["columns"] = {c: str(t) for c, t in table.dtypes.items()}
    sidecar = path.with_suffix(".json")
    text = table.to_csv(index=False)  # built in memory first: a failing conversion touches no file
    previous_sidecar = sidecar.read_bytes() if sidecar.is_file() else None
    write_atomic(sidecar, json.dumps(_jsonable(meta), indent=2, sort_keys=True) + "\n")
    try:
        write_atomic(path, text)
    except BaseException:  # no sidecar without its table: put the previous one back, or remove the new one
        if previous_sidecar is None:
            sidecar.unlink(missing_ok=True)
        else:
            write_atomic(sidecar, previous_sidecar)
        raise
    return path, sidecar


def read_results(path):
    """Read a table written by :func:`write_results`.

    Parameters
    ----------
    path : path-like
        The CSV file; its JSON sidecar, if present, restores the column types and ``attrs["config"]``.

    Returns
    -------
    pandas.DataFrame
    """
    import pandas as pd

    path = Path(path)
    if not path.is_file():
        raise InputError(f"Parameter `path`: {path} does not exist")
    sidecar = path.with_suffix(".json")
    meta = json.loads(sidecar.read_text()) if sidecar.is_file() else {}
    columns = meta.get("columns", {})
    # pandas >= 3 parses floats with round-trip precision by default (its float_precision is deprecated)
    table = pd.read_csv(path, keep_default_na=False,
                        na_values={c: ["", "NaN", "nan"] for c, t in columns.items() if t.startswith("float")})
    for c, t in columns.items():
        if c in table and t in ("bool", "int64", "float64", "object"):
            table[c] = table[c].astype(t)
    meta.pop("columns", None)
    table.attrs["config"] = meta
    return table



def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return obj

