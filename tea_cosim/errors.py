"""Exception types shared by the whole package.

Every error a user can cause derives from :class:`TeaCosimError`, so a caller can catch the package's
errors without catching programming mistakes.
"""

__all__ = [
    "TeaCosimError",
    "InputError",
    "FMUError",
    "FMICallError",
    "UnreachablePoseError",
    "SolverError",
]


class TeaCosimError(Exception):
    """Base class of every error raised by tea_cosim."""


class InputError(TeaCosimError, ValueError):
    """A value given at a public boundary is invalid (NaN, wrong shape, out of range...)."""


class FMUError(TeaCosimError):
    """An FMU is missing, corrupt, stale or does not have the expected variables."""


class FMICallError(FMUError):
    """An FMI function returned a status other than OK.

    Parameters
    ----------
    call : str
        Name of the FMI function, for instance ``"fmi2DoStep"``.
    status : int
        The FMI status it returned.
    time : float, optional
        Simulation time at which the call was made (s).
    message : str, optional
        What the FMU logged, if anything.
    """

    STATUS_NAMES = {0: "OK", 1: "Warning", 2: "Discard", 3: "Error", 4: "Fatal", 5: "Pending"}

    def __init__(self, call, status, time=None, message=""):
        self.call = call
        self.status = int(status)
        self.time = time
        self.message = message
        name = self.STATUS_NAMES.get(self.status, "?")
        text = f"{call} failed with status {self.status} ({name})"
        if time is not None:
            text += f" at t = {time:.6g} s"
        if message:
            text += f": {message}"
        super().__init__(text)

    def __reduce__(self):
        # rebuilt from its own arguments, so that it crosses process boundaries (Dask, multiprocessing) intact
        return type(self), (self.call, self.status, self.time, self.message)


class UnreachablePoseError(TeaCosimError, ValueError):
    """An inverse-kinematics target lies outside the arm's workspace or joint limits."""


class SolverError(TeaCosimError, RuntimeError):
    """A numerical solver (IPOPT, a fit, an integrator) did not converge."""
