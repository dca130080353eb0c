"""Generate C for a CasADi Function, compile it once, and call it through ctypes without copies.

Calling a CasADi Function from Python costs ~30 us, mostly argument conversion; the compiled robot step itself
takes ~4 us. :class:`CompiledFunction` calls the generated C entry point directly on numpy buffers whose pointers
are prepared once, so a call costs about a microsecond.

The shared library is cached on disk, keyed by a hash of the generated source and the compiler command, in
``$TEA_COSIM_CACHE_DIR`` or ``$XDG_CACHE_HOME/tea_cosim`` (``~/.cache/tea_cosim``), falling back to the system's
temporary directory. Writes are atomic (rename), so parallel workers can share the cache.
"""

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from ..errors import SolverError

__all__ = ["CompiledFunction", "find_c_compiler", "cache_directory", "compile_function"]

_CFLAGS = ("-O2", "-fPIC", "-shared")
_LOADED = {}  # path -> ctypes.CDLL, so a library is opened once per process
_COMPILED = {}  # id(function) -> (function, path): skips regenerating the C of a Function already compiled


def find_c_compiler():
    """Path of a C compiler (``$CC``, ``cc``, ``gcc`` or ``clang``), or ``None``."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name:
            path = shutil.which(name)
            if path:
                return path
    return None


def cache_directory():
    """Directory of the compiled libraries (created if needed)."""
    base = os.environ.get("TEA_COSIM_CACHE_DIR")
    if base:
        candidates = [Path(base)]
    else:
        xdg = os.environ.get("XDG_CACHE_HOME")
        home = Path(xdg) if xdg else Path.home() / ".cache"
        candidates = [home / "tea_cosim", Path(tempfile.gettempdir()) / "tea_cosim_cache"]
    for d in candidates:
        try:
            d.mkdir(parents=True, exist_ok=True)
            probe = d / f".probe-{os.getpid()}"
            probe.write_bytes(b"")
            probe.unlink()
            return d
        except OSError:
            continue
    raise SolverError(f"No writable cache directory for compiled code among {[str(c) for c in candidates]}")


def compile_function(function, compiler=None):
    """Generate C for ``function`` and compile it into a shared library (cached).

    Parameters
    ----------
    function : casadi.Function
        An SX Function (no memory objects needed by its C code).
    compiler : str, optional
        C compiler; default :func:`find_c_compiler`.

    Returns
    -------
    pathlib.Path
        The shared library.

    Raises
    ------
    SolverError
        If no compiler is found or compilation fails.
    """
    cc = compiler or find_c_compiler()
    known = _COMPILED.get((id(function), cc))
    if known is not None and known[0] is function and Path(known[1]).exists():
        return known[1]
    if cc is None:
        raise SolverError("No C compiler found (set $CC or install gcc) to compile the robot step")
    name = function.name()
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(
            f"{name}.c", {"with_header": False, "casadi_real": "double", "casadi_int": "long long int"}
        )
        cg.add(function)
        cg.generate(tmp + os.sep)
        source = Path(tmp, f"{name}.c").read_bytes()
        key = hashlib.sha256(source + repr((Path(cc).name, _CFLAGS, ca.__version__)).encode()).hexdigest()[:16]
        target = cache_directory() / f"{name}-{key}.so"
        if target.exists():
            _COMPILED[(id(function), cc)] = (function, target)
            return target
        partial = target.with_suffix(f".{os.getpid()}.tmp")
        cmd = [cc, *_CFLAGS, "-o", str(partial), str(Path(tmp, f"{name}.c")), "-lm"]
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        except (OSError, subprocess.TimeoutExpired) as exc:
            raise SolverError(f"Compiling {name} with {cc} failed: {exc}") from exc
        if proc.returncode != 0:
            partial.unlink(missing_ok=True)
            raise SolverError(f"Compiling {name} with {cc} failed (exit {proc.returncode}): {proc.stderr[-2000:]}")
        os.replace(partial, target)
    _COMPILED[(id(function), cc)] = (function, target)
    return target


class CompiledFunction:
    """A compiled CasADi Function bound to fixed numpy buffers.

    Parameters
    ----------
    function : casadi.Function
        The Function (dense inputs and outputs).
    library : path-like, optional
        Its compiled library; compiled (or found in the cache) when omitted.

    Attributes
    ----------
    inputs : list of numpy.ndarray
        One float64 buffer per input, shape (numel,); write the inputs here before :meth:`call`.
    outputs : list of numpy.ndarray
        One buffer per output, filled by :meth:`call`.

    Examples
    --------
    >>> import casadi as ca
    >>> from tea_cosim.robot.codegen import CompiledFunction
    >>> x = ca.SX.sym("x", 2)
    >>> f = CompiledFunction(ca.Function("twice", [x], [2 * x]))
    >>> f.inputs[0][:] = [1.0, 2.0]
    >>> f.call()
    >>> f.outputs[0]
    array([2., 4.])
    """

    def __init__(self, function, library=None):
        for i in range(function.n_in()):
            if not function.sparsity_in(i).is_dense():
                raise SolverError(f"{function.name()}: input {i} is sparse; only dense inputs are supported")
        for i in range(function.n_out()):
            if not function.sparsity_out(i).is_dense():
                raise SolverError(f"{function.name()}: output {i} is sparse; only dense outputs are supported")
        path = str(library if library is not None else compile_function(function))
        lib = _LOADED.get(path)
        if lib is None:
            lib = _LOADED[path] = ctypes.CDLL(path)
        self.function = function
        self.library = path
        self._entry = getattr(lib, function.name())
        self._entry.restype = ctypes.c_int
        self._entry.argtypes = None  # pointers are passed as prepared ctypes objects: no per-call conversion
        self.inputs = [np.zeros(function.numel_in(i)) for i in range(function.n_in())]
        self.outputs = [np.zeros(function.numel_out(i)) for i in range(function.n_out())]
        self._iw = (ctypes.c_longlong * max(1, function.sz_iw()))()
        self._w = (ctypes.c_double * max(1, function.sz_w()))()
        self._default = self.bind(self.inputs, self.outputs)

    def bind(self, inputs, outputs):
        """Prepare a call on given buffers (e.g. to alternate two state buffers without copying).

        Parameters
        ----------
        inputs, outputs : sequence of numpy.ndarray
            One float64, C-contiguous buffer per argument, of the argument's size.

        Returns
        -------
        tuple
            An opaque binding for :meth:`call`; it keeps the buffers alive.
        """
        f = self.function
        if len(inputs) != f.n_in() or len(outputs) != f.n_out():
            raise SolverError(f"{f.name()}: expected {f.n_in()} input and {f.n_out()} output buffers")
        arg = (ctypes.c_void_p * max(1, f.sz_arg()))()
        res = (ctypes.c_void_p * max(1, f.sz_res()))()
        for i, buf in enumerate(inputs):
            arg[i] = self._checked(buf, f.numel_in(i)).ctypes.data
        for i, buf in enumerate(outputs):
            res[i] = self._checked(buf, f.numel_out(i)).ctypes.data
        return (arg, res, tuple(inputs), tuple(outputs))

    @staticmethod
    def _checked(buf, n):
        if not (isinstance(buf, np.ndarray) and buf.dtype == np.float64 and buf.flags.c_contiguous and buf.size == n):
            raise SolverError(f"CompiledFunction buffer must be a contiguous float64 array of {n} values")
        return buf

    def call(self, binding=None):
        """Evaluate the Function on the bound buffers (default: :attr:`inputs` into :attr:`outputs`).

        Parameters
        ----------
        binding : tuple, optional
            A binding returned by :meth:`bind`; None uses the default one, on :attr:`inputs` and
            :attr:`outputs`.

        Raises
        ------
        SolverError
            If the compiled function returns a non-zero status.
        """
        arg, res = (binding or self._default)[:2]
        if self._entry(arg, res, self._iw, self._w, 0):
            raise SolverError(f"{self.function.name()}: the compiled function returned an error")
