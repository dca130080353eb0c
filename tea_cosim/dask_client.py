"""The Dask client of the experiment: a local cluster, or a running scheduler checked before it is trusted.

Every wait is bounded: the address's form is checked without connecting, and a scheduler must complete Dask's
handshake within the timeout before a client is made.
"""

import math

import numpy as np

from .errors import InputError, TeaCosimError

__all__ = ["make_client", "check_scheduler_address", "SCHEDULER_SCHEMES"]


def make_client(address=None, n_workers=2, timeout=5.0):
    """A ``dask.distributed`` client: a local cluster of processes, or a running scheduler.

    Parameters
    ----------
    address : str, optional
        A scheduler address such as ``"tcp://host:8786"``; None starts a
        ``LocalCluster(n_workers, threads_per_worker=1, processes=True, dashboard_address=None)``. In a script,
        a local cluster must be started under ``if __name__ == "__main__":``.
    n_workers : int
        Workers of the local cluster (ignored with ``address``).
    timeout : float
        Seconds to wait for a scheduler at ``address`` to answer.

    Returns
    -------
    distributed.Client
        Close it (``client.close()``, or use it as a context manager) when done; a local cluster closes with it.

    Raises
    ------
    InputError
        A malformed address or worker count.
    TeaCosimError
        No scheduler answered at ``address`` within ``timeout``.
    """
    from distributed import Client

    if address is None:
        if isinstance(n_workers, (bool, np.bool_)) or not isinstance(n_workers, (int, np.integer)) or n_workers < 1:
            raise InputError(f"Parameter `n_workers`: expected a whole number >= 1, got {n_workers!r}")
        # no dashboard, and the scheduler's small HTTP server (health routes) on a free port: its default, 8787,
        # may be held by another cluster on the machine, which would only raise a warning (an error in the tests)
        return Client(n_workers=int(n_workers), threads_per_worker=1, processes=True, dashboard_address=None,
                      scheduler_kwargs={"dashboard": False, "dashboard_address": ":0"})
    check_scheduler_address(address)
    try:
        timeout = float(timeout)
    except (TypeError, ValueError) as exc:
        raise InputError(f"Parameter `timeout`: expected a number of seconds, got {timeout!r}") from exc
    if not (math.isfinite(timeout) and timeout > 0):
        raise InputError(f"Parameter `timeout`: must be finite and > 0, got {timeout!r}")
    _probe_scheduler(address, timeout)
    try:
        return Client(address, timeout=timeout)
    except (OSError, TimeoutError) as exc:
        raise TeaCosimError(
            f"Parameter `address`: no Dask scheduler answered at {address} within {timeout:g} s ({exc})"
        ) from exc


#: Address schemes :func:`make_client` accepts (Dask's TCP and TLS transports).
SCHEDULER_SCHEMES = ("tcp", "tls")


def check_scheduler_address(address):
    """Check the form ``SCHEME://HOST:PORT`` of a scheduler address, without connecting.

    Parameters
    ----------
    address : str
        For instance ``"tcp://host:8786"``; the scheme one of :data:`SCHEDULER_SCHEMES`.

    Returns
    -------
    str
        ``address``.

    Raises
    ------
    InputError
        Not a string, an unknown scheme, or no host or no valid port (1 to 65535).
    """
    if not isinstance(address, str) or "://" not in address:
        raise InputError(f"Parameter `address`: expected a scheduler address like 'tcp://host:8786', got {address!r}")
    scheme, _, location = address.partition("://")
    if scheme not in SCHEDULER_SCHEMES:
        raise InputError(f"Parameter `address`: unknown scheme {scheme!r} in {address!r}; expected one of "
                         + ", ".join(f"'{s}://'" for s in SCHEDULER_SCHEMES))
    host, _, port = location.rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise InputError(f"Parameter `address`: expected 'HOST:PORT' after {scheme}://, got {address!r}")
    return address


def _probe_scheduler(address, timeout):
    """Connect and complete Dask's handshake within ``timeout`` s, or raise :class:`TeaCosimError`.

    ``distributed``'s own connect does not bound the handshake: a server that accepts TCP but never answers
    made ``Client(address, timeout=2)`` wait forever. The probe runs in its own thread and event loop, so it
    also works where a loop is already running (a notebook).
    """
    import asyncio
    import concurrent.futures

    from distributed.comm import connect

    async def probe():
        comm = await asyncio.wait_for(connect(address, timeout=timeout), timeout)
        comm.abort()

    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        try:
            pool.submit(asyncio.run, probe()).result()
        except (OSError, TimeoutError, asyncio.TimeoutError) as exc:
            why = str(exc) or "no Dask handshake"
            raise TeaCosimError(f"Parameter `address`: no Dask scheduler answered at {address} within "
                                f"{timeout:g} s ({why})") from exc
        except ValueError as exc:
            raise InputError(f"Parameter `address`: {address!r} is not a usable scheduler address ({exc})") from exc
