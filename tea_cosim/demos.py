"""Taught plucking motions: the :class:`Demonstration` type and its file formats.

A demonstration is the hand's motion during one teaching, sampled at 10 Hz (Motokura et al. 2020,
Section III-A): the displacements ``y``, ``z`` (m) and the rotation ``theta_x`` (rad) relative to the grasp
pose, together with the branch stiffness ``k`` (N/m) measured before teaching, and free metadata.

CSV format
----------
UTF-8 text (a leading byte-order mark is accepted). First, comment lines starting with ``#``; those of the form
``# key: value`` carry data:

* ``# stiffness_N_per_m: 320.5`` (required) — the stiffness, > 0; repeating it with another value is an
  error;
* ``# key: value`` — metadata; a value that reads as a finite number becomes an ``int`` or ``float``,
  anything else stays a string (surrounding spaces stripped).

Comment lines without a colon are free text. Then the header row, exactly ``time_s,y_m,z_m,theta_x_rad``
(the units are part of the column names), then one row per sample with four numbers. Blank lines are
ignored. Times must be strictly increasing and uniformly spaced at 0.1 s (within 1e-6 s)::

    # tea_cosim demonstration, format 1
    # stiffness_N_per_m: 320.5
    # operator: A
    time_s,y_m,z_m,theta_x_rad
    0.0,0.0,0.0,0.0
    0.1,0.0004,0.0011,0.021

Values are checked for plausible units: a hand displacement beyond :data:`PLAUSIBLE_DISPLACEMENT_M` or a
rotation beyond :data:`PLAUSIBLE_ROTATION_RAD` looks like millimetres or degrees under the m / rad header and
raises an :class:`ImplausibleUnitWarning` naming the file and the column.

Binary format
-------------
A NumPy ``.npz`` archive (no pickles) with arrays ``time``, ``y``, ``z``, ``theta_x``, scalar ``stiffness``,
``format_version`` (1) and ``metadata_json`` (the metadata as a JSON string, so types round-trip exactly).

Both writers are atomic: they write a temporary file in the target folder and ``os.replace`` it.
"""

from __future__ import annotations

import dataclasses
import json
import math
import numbers
import os
import tempfile
import warnings
import zipfile
from pathlib import Path

import numpy as np

from ._atomic import atomic_write
from ._validation import as_finite_array, check_positive
from .errors import InputError

__all__ = [
    "SAMPLE_RATE_HZ",
    "TIME_TOLERANCE_S",
    "CSV_HEADER",
    "Demonstration",
    "write_csv",
    "read_csv",
    "write_npz",
    "read_npz",
    "load_folder",
    "split_by_stiffness",
    "ImplausibleUnitWarning",
    "PLAUSIBLE_DISPLACEMENT_M",
    "PLAUSIBLE_ROTATION_RAD",
    "MAX_LENGTH_RATIO",
]

#: Largest |y| or |z| (m) read without a warning: a plucking motion moves the hand by centimetres, so half a
#: metre is already far beyond one, while the same motion logged in millimetres exceeds it.
PLAUSIBLE_DISPLACEMENT_M = 0.5
#: Largest |theta_x| (rad) read without a warning: a full turn; a rotation logged in degrees exceeds it as soon
#: as it passes 6.3 degrees.
PLAUSIBLE_ROTATION_RAD = 2 * math.pi
#: :func:`load_folder` refuses a demonstration longer than this many times the median length of the folder's
#: demonstrations: every primitive is padded to the longest one, so one log left running would stretch them all.
MAX_LENGTH_RATIO = 10.0


class ImplausibleUnitWarning(UserWarning):
    """A demonstration's values look like millimetres or degrees under the m / rad header."""

#: Sampling rate of taught motions (the paper's 10 Hz).
SAMPLE_RATE_HZ = 10.0
#: Tolerance on each time step (s).
TIME_TOLERANCE_S = 1e-6
#: Header row of the CSV format.
CSV_HEADER = ("time_s", "y_m", "z_m", "theta_x_rad")
_STIFFNESS_KEY = "stiffness_N_per_m"
_NPZ_VERSION = 1


def _time_grid_problem(time):
    """None if ``time`` is strictly increasing at 1/SAMPLE_RATE_HZ, else (index, description)."""
    dt = np.diff(time)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        return i, f"time must be strictly increasing, but time[{i}] = {time[i]!r} <= time[{i - 1}] = {time[i - 1]!r}"
    step = 1.0 / SAMPLE_RATE_HZ
    bad = np.flatnonzero(np.abs(dt - step) > TIME_TOLERANCE_S)
    if bad.size:
        i = int(bad[0]) + 1
        return i, (f"time must be sampled at {SAMPLE_RATE_HZ:g} Hz (step {step:g} s within {TIME_TOLERANCE_S:g} s), "
                   f"but the step from index {i - 1} to {i} is {dt[i - 1]:.9g} s")
    return None


def _check_metadata(metadata):
    if not isinstance(metadata, dict):
        raise InputError(f"Parameter `metadata`: expected a dict of str -> str/number, got {type(metadata).__name__}")
    clean = {}
    for key, value in metadata.items():
        if not isinstance(key, str) or not key.strip() or key != key.strip() or any(c in key for c in ":\n\r#"):
            raise InputError(f"Parameter `metadata`: key {key!r} must be a non-empty str without ':', '#', "
                             "line breaks or surrounding spaces")
        if key == _STIFFNESS_KEY:
            raise InputError(f"Parameter `metadata`: key {key!r} is reserved for the stiffness")
        if isinstance(value, bool) or not isinstance(value, (str, numbers.Real)):
            raise InputError(f"Parameter `metadata`: value of {key!r} must be a str or a number, got {value!r}")
        if isinstance(value, str) and any(c in value for c in "\n\r"):
            raise InputError(f"Parameter `metadata`: value of {key!r} must not contain line breaks")
        if isinstance(value, numbers.Real) and not isinstance(value, numbers.Integral) and not math.isfinite(value):
            raise InputError(f"Parameter `metadata`: value of {key!r} must be finite, got {value!r}")
        if isinstance(value, numbers.Integral):
            value = int(value)
        elif isinstance(value, numbers.Real):
            value = float(value)
        clean[key] = value
    return clean


@dataclasses.dataclass(frozen=True, eq=False)
class Demonstration:
    """One taught motion, relative to the grasp pose.

    Parameters
    ----------
    time : array_like, shape (n,)
        Sample times (s), strictly increasing at :data:`SAMPLE_RATE_HZ` within :data:`TIME_TOLERANCE_S`.
    y, z : array_like, shape (n,)
        Hand displacements (m).
    theta_x : array_like, shape (n,)
        Hand rotation about X (rad).
    stiffness : float
        Branch stiffness ``k = dFz / dZ`` measured before teaching (N/m), > 0.
    metadata : dict of str -> str or number, optional
        Free information (operator, leaf id...).

    Raises
    ------
    InputError
        Unequal lengths, fewer than 2 samples, non-finite values, a bad time grid (the message names the
        index), ``stiffness <= 0`` or bad metadata.

    Examples
    --------
    >>> d = Demonstration.from_positions(np.zeros((25, 3)), stiffness=320.5, metadata={"operator": "A"})
    >>> d.motion_time, round(d.duration, 3), d.positions.shape
    (25, 2.4, (25, 3))
    """

    time: np.ndarray
    y: np.ndarray
    z: np.ndarray
    theta_x: np.ndarray
    stiffness: float
    metadata: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        arrays = {}
        for name in ("time", "y", "z", "theta_x"):
            arr = as_finite_array(getattr(self, name), name, ndim=1).copy()
            arr.flags.writeable = False
            arrays[name] = arr
        n = arrays["time"].size
        for name in ("y", "z", "theta_x"):
            if arrays[name].size != n:
                raise InputError(f"Parameter `{name}`: expected {n} samples like `time`, got {arrays[name].size}")
        if n < 2:
            raise InputError(f"Parameter `time`: need at least 2 samples, got {n}")
        problem = _time_grid_problem(arrays["time"])
        if problem is not None:
            raise InputError(f"Parameter `time`: {problem[1]}")
        for name, arr in arrays.items():
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "stiffness", check_positive(self.stiffness, "stiffness"))
        object.__setattr__(self, "metadata", _check_metadata(self.metadata))

    @classmethod
    def from_positions(cls, positions, stiffness, metadata=None, start_time=0.0):
        """Build a demonstration from an ``(n, 3)`` array on the 10 Hz grid starting at ``start_time``.

        Parameters
        ----------
        positions : array_like, shape (n, 3)
            Columns ``y`` (m), ``z`` (m), ``theta_x`` (rad).
        stiffness : float
            Branch stiffness (N/m), > 0.
        metadata : dict, optional
        start_time : float, optional
            Time of the first sample (s).

        Returns
        -------
        Demonstration
        """
        pos = as_finite_array(positions, "positions", shape=(None, 3))
        t0 = float(as_finite_array(start_time, "start_time", shape=()))
        time = t0 + np.arange(pos.shape[0]) / SAMPLE_RATE_HZ
        return cls(time, pos[:, 0], pos[:, 1], pos[:, 2], stiffness, {} if metadata is None else dict(metadata))

    @property
    def motion_time(self):
        """Number of time steps ``T = n`` (the paper's motion time)."""
        return int(self.time.size)

    @property
    def duration(self):
        """Time from the first to the last sample, ``(n - 1) / 10`` s."""
        return float(self.time[-1] - self.time[0])

    @property
    def positions(self):
        """``[y, z, theta_x]`` per sample, shape (n, 3)."""
        return np.column_stack([self.y, self.z, self.theta_x])

    def __eq__(self, other):
        if not isinstance(other, Demonstration):
            return NotImplemented
        return (self.stiffness == other.stiffness and self.metadata == other.metadata
                and all(np.array_equal(getattr(self, f), getattr(other, f)) for f in ("time", "y", "z", "theta_x")))

    __hash__ = None


# ----------------------------------------------------------------------------------------------- files
def _format_value(value):
    return repr(value) if isinstance(value, float) else str(value)


def _parse_value(text):
    for conv in (int, float):
        try:
            value = conv(text)
        except ValueError:
            continue
        if math.isfinite(value):
            return value
    return text


def write_csv(demo, path):
    """Write a demonstration in the CSV format of the module docstring (atomically).

    Parameters
    ----------
    demo : Demonstration
    path : str or os.PathLike
        Target file; its folder must exist.

    Returns
    -------
    pathlib.Path
        The written file.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = Demonstration.from_positions(np.zeros((3, 3)), stiffness=320.5)
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     p = write_csv(d, pathlib.Path(tmp) / "demo.csv")
    ...     read_csv(p) == d
    True
    """
    if not isinstance(demo, Demonstration):
        raise InputError(f"Parameter `demo`: expected a Demonstration, got {type(demo).__name__}")
    lines = ["# tea_cosim demonstration, format 1", f"# {_STIFFNESS_KEY}: {demo.stiffness!r}"]
    lines += [f"# {key}: {_format_value(value)}" for key, value in demo.metadata.items()]
    lines.append(",".join(CSV_HEADER))
    data = np.column_stack([demo.time, demo.y, demo.z, demo.theta_x]).tolist()
    lines += [",".join(repr(v) for v in row) for row in data]  # repr: shortest exact round trip
    return atomic_write(path, lambda fh: fh.write("\n".join(lines) + "\n"), "w")


def read_csv(path):
    """Read a demonstration from the CSV format of the module docstring.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    Demonstration

    Raises
    ------
    InputError
        Missing file, missing, invalid or conflicting stiffness lines, wrong header or units, a row that is not
        four finite numbers, a time grid not at 10 Hz; the message names the file and the line.

    Warns
    -----
    ImplausibleUnitWarning
        A column whose values look like millimetres or degrees (see the module docstring).
    """
    path = Path(path)
    where = f"file {str(path)!r}"
    if not path.is_file():
        raise InputError(f"Parameter `path`: {where} does not exist or is not a file")
    try:
        text = path.read_text(encoding="utf-8-sig")  # a byte-order mark, as spreadsheet programs write, is dropped
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"Parameter `path`: cannot read {where}: {exc}") from exc
    stiffness, stiffness_line, first_stiffness, metadata = None, None, None, {}
    header_seen, rows, row_lines = False, [], []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            if header_seen:
                raise InputError(f"Parameter `path`: {where}, line {lineno}: comment after the header row")
            body = line[1:].strip()
            if ":" not in body:
                continue
            key, value = (s.strip() for s in body.split(":", 1))
            if key == _STIFFNESS_KEY:
                try:
                    stiffness = float(value)
                except ValueError:
                    stiffness = None
                if stiffness is None or not math.isfinite(stiffness) or stiffness <= 0:
                    raise InputError(f"Parameter `path`: {where}, line {lineno}: {_STIFFNESS_KEY} must be a "
                                     f"finite number > 0, got {value!r}")
                if stiffness_line is not None and stiffness != first_stiffness:
                    raise InputError(f"Parameter `path`: {where}: two different {_STIFFNESS_KEY} lines, "
                                     f"{first_stiffness!r} (line {stiffness_line}) and {stiffness!r} (line {lineno})")
                if stiffness_line is None:
                    first_stiffness, stiffness_line = stiffness, lineno
            elif key:
                metadata[key] = _parse_value(value)
            continue
        if not header_seen:
            columns = tuple(c.strip() for c in line.split(","))
            if columns != CSV_HEADER:
                raise InputError(f"Parameter `path`: {where}, line {lineno}: expected the header "
                                 f"{','.join(CSV_HEADER)!r} (columns and units), got {line!r}")
            header_seen = True
            continue
        fields = line.split(",")
        if len(fields) != len(CSV_HEADER):
            raise InputError(f"Parameter `path`: {where}, line {lineno}: expected {len(CSV_HEADER)} values, "
                             f"got {len(fields)}")
        try:
            values = [float(f) for f in fields]
        except ValueError:
            raise InputError(f"Parameter `path`: {where}, line {lineno}: not a number in {line!r}") from None
        if not all(math.isfinite(v) for v in values):
            raise InputError(f"Parameter `path`: {where}, line {lineno}: values must be finite, got {line!r}")
        rows.append(values)
        row_lines.append(lineno)
    if stiffness_line is None:
        raise InputError(f"Parameter `path`: {where}: missing the '# {_STIFFNESS_KEY}: <value>' line")
    if not header_seen:
        raise InputError(f"Parameter `path`: {where}: missing the header row {','.join(CSV_HEADER)!r}")
    if len(rows) < 2:
        raise InputError(f"Parameter `path`: {where}: need at least 2 data rows, got {len(rows)}")
    data = np.array(rows)
    problem = _time_grid_problem(data[:, 0])
    if problem is not None:
        raise InputError(f"Parameter `path`: {where}, line {row_lines[problem[0]]}: {problem[1]}")
    _warn_on_implausible_units(data, where)
    try:
        return Demonstration(data[:, 0], data[:, 1], data[:, 2], data[:, 3], stiffness, metadata)
    except InputError as exc:
        raise InputError(f"Parameter `path`: {where}: {exc}") from exc


def _warn_on_implausible_units(data, where):
    """Warn once per column whose largest magnitude looks like mm or degrees; ``data`` has shape (n, 4)."""
    for j, (column, limit, unit) in enumerate(((CSV_HEADER[1], PLAUSIBLE_DISPLACEMENT_M, "millimetres"),
                                               (CSV_HEADER[2], PLAUSIBLE_DISPLACEMENT_M, "millimetres"),
                                               (CSV_HEADER[3], PLAUSIBLE_ROTATION_RAD, "degrees")), start=1):
        largest = float(np.max(np.abs(data[:, j])))
        if largest > limit:
            warnings.warn(ImplausibleUnitWarning(
                f"{where}, column {column}: |value| reaches {largest:.4g}, beyond the plausible {limit:.3g}; "
                f"are these {unit}? The column must be in {column.rsplit('_', 1)[1]}"), stacklevel=3)


def write_npz(demo, path):
    """Write a demonstration in the binary ``.npz`` format of the module docstring (atomically).

    Parameters
    ----------
    demo : Demonstration
    path : str or os.PathLike
        Target file (written as given, no suffix added).

    Returns
    -------
    pathlib.Path

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = Demonstration.from_positions(np.ones((4, 3)), stiffness=80.0, metadata={"trial": 3})
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     read_npz(write_npz(d, pathlib.Path(tmp) / "demo.npz")) == d
    True
    """
    if not isinstance(demo, Demonstration):
        raise InputError(f"Parameter `demo`: expected a Demonstration, got {type(demo).__name__}")
    arrays = {
        "format_version": np.array(_NPZ_VERSION),
        "time": demo.time, "y": demo.y, "z": demo.z, "theta_x": demo.theta_x,
        "stiffness": np.array(demo.stiffness),
        "metadata_json": np.array(json.dumps(demo.metadata)),
    }
    return atomic_write(path, lambda fh: np.savez(fh, **arrays), "wb")


def read_npz(path):
    """Read a demonstration written by :func:`write_npz`, validating it like the constructor.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    Demonstration

    Raises
    ------
    InputError
        Missing or corrupt file, missing arrays, wrong version or invalid content; names the file.
    """
    path = Path(path)
    where = f"file {str(path)!r}"
    if not path.is_file():
        raise InputError(f"Parameter `path`: {where} does not exist or is not a file")
    try:
        with np.load(path, allow_pickle=False) as npz:
            contents = {name: npz[name] for name in npz.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise InputError(f"Parameter `path`: {where} is not a readable .npz archive: {exc}") from exc
    needed = ("format_version", "time", "y", "z", "theta_x", "stiffness", "metadata_json")
    missing = [name for name in needed if name not in contents]
    if missing:
        raise InputError(f"Parameter `path`: {where}: missing array(s) {missing}")
    if contents["format_version"].shape != () or int(contents["format_version"]) != _NPZ_VERSION:
        raise InputError(f"Parameter `path`: {where}: unsupported format_version {contents['format_version']!r}")
    try:
        metadata = json.loads(str(contents["metadata_json"]))
    except json.JSONDecodeError as exc:
        raise InputError(f"Parameter `path`: {where}: metadata_json is not valid JSON: {exc}") from exc
    try:
        return Demonstration(contents["time"], contents["y"], contents["z"], contents["theta_x"],
                             float(contents["stiffness"]) if contents["stiffness"].shape == () else
                             contents["stiffness"], metadata)
    except (InputError, TypeError) as exc:
        raise InputError(f"Parameter `path`: {where}: {exc}") from exc


def load_folder(directory):
    """Read every ``*.csv`` demonstration of a folder, in name order.

    Parameters
    ----------
    directory : str or os.PathLike

    Returns
    -------
    list of Demonstration

    Raises
    ------
    InputError
        Not a folder, no CSV file in it, a file that does not read (see :func:`read_csv`), or (with 3 files or
        more) a demonstration longer than :data:`MAX_LENGTH_RATIO` times the median length, named. It is
        refused rather than warned about because it changes every learned primitive, not only its own fit.
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise InputError(f"Parameter `directory`: {str(directory)!r} is not a folder")
    files = sorted(p for p in directory.glob("*.csv") if p.is_file())
    if not files:
        raise InputError(f"Parameter `directory`: no *.csv demonstration in {str(directory)!r}")
    demos = [read_csv(p) for p in files]
    lengths = np.array([d.motion_time for d in demos])
    typical = float(np.median(lengths))
    if len(demos) >= 3 and lengths.max() > MAX_LENGTH_RATIO * typical:
        i = int(np.argmax(lengths))
        raise InputError(f"Parameter `directory`: {str(files[i])!r} has {lengths[i]} samples, more than "
                         f"{MAX_LENGTH_RATIO:g} times the median {typical:g} of the folder's demonstrations; every "
                         "primitive is padded to the longest demonstration, so trim or remove it")
    return demos


def split_by_stiffness(demos, threshold):
    """Split demonstrations into low- and high-stiffness groups (the operator's classification).

    Parameters
    ----------
    demos : sequence of Demonstration
    threshold : float
        Stiffness (N/m), > 0: ``k < threshold`` is low, ``k >= threshold`` is high.

    Returns
    -------
    low, high : list of Demonstration
        In the input order; either may be empty.

    Examples
    --------
    >>> ds = [Demonstration.from_positions(np.zeros((2, 3)), k) for k in (50.0, 900.0, 60.0)]
    >>> [len(g) for g in split_by_stiffness(ds, 300.0)]
    [2, 1]
    """
    threshold = check_positive(threshold, "threshold")
    demos = list(demos)
    for i, d in enumerate(demos):
        if not isinstance(d, Demonstration):
            raise InputError(f"Parameter `demos`: item {i} is a {type(d).__name__}, not a Demonstration")
    return [d for d in demos if d.stiffness < threshold], [d for d in demos if d.stiffness >= threshold]
