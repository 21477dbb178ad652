"""A Dask scheduler and Dask workers for imitate, run in the foreground (``imitate scheduler``, ``imitate
worker``).

Both stop on SIGTERM or SIGINT. Security defaults: the scheduler listens on loopback unless told otherwise,
its HTTP endpoint (Dask's health and metrics routes) listens on the same host at a free port, and there is no
dashboard unless ``dashboard_address`` is given. TLS settings come from Dask's configuration
(``distributed.comm.tls``; see ``docs/cluster.md``).

Recovery: when the scheduler goes away, Dask closes each worker and its nanny. :func:`run_workers` then
starts them again, trying to rejoin the scheduler at the same address for up to ``rejoin_s`` seconds (a
restarted scheduler is found again without a hand on the workers); after that it raises
:class:`ClusterError` (``imitate worker`` exits 2) so that a supervisor (systemd, a batch system) can restart
it. Dask's own INFO lines are not shown (``DASK_LOGGING__DISTRIBUTED=warning`` unless set): errors are one
line.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import signal
import socket
import sys
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

from engine.cluster import ClusterError

if TYPE_CHECKING:
    from distributed import Nanny

WORKER_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
              "NUMEXPR_NUM_THREADS": "1"}
"""Environment of the worker processes: one BLAS thread each (a worker thread is one core)."""
LOSS_POLL_S = 0.5
"""How often (s) the worker command checks that its nannies still run."""
REJOIN_RETRY_S = 1.0
"""Pause (s) between two attempts to rejoin a lost scheduler."""

log = logging.getLogger("imitate.cluster")


def _quiet_dask() -> None:
    """Dask's log at WARNING (its INFO lines would bury a one-line error), in this process and the worker
    processes, unless the user configured it (``DASK_LOGGING__DISTRIBUTED``)."""
    quiet = "DASK_LOGGING__DISTRIBUTED" not in os.environ
    if quiet:
        os.environ["DASK_LOGGING__DISTRIBUTED"] = "warning"  # read by the worker processes' Dask
    import distributed  # noqa: F401 - configures its loggers on import

    if quiet:
        logging.getLogger("distributed").setLevel(logging.WARNING)


def _http_host(host: str) -> str:
    return f"[{host}]" if ":" in host and not host.startswith("[") else host


def _signal_event() -> asyncio.Event:
    """An event set by SIGTERM or SIGINT."""
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for s in (signal.SIGTERM, signal.SIGINT):
        loop.add_signal_handler(s, stop.set)
    return stop


def _reason(e: BaseException) -> str:
    """The first line of the innermost cause of ``e`` (Dask wraps an ``OSError`` in "failed to start")."""
    while e.__cause__ is not None and not isinstance(e, TimeoutError):
        e = e.__cause__
    text = str(e).splitlines()[0] if str(e) else ""
    return f"{type(e).__name__}: {text}" if text else type(e).__name__


def _check_tls(role: str) -> None:
    """:class:`ClusterError` when Dask's configuration lacks the CA file or ``role``'s certificate."""
    from distributed.security import Security

    sec = Security()
    if not (getattr(sec, "tls_ca_file", None) and getattr(sec, f"tls_{role}_cert", None)):
        raise ClusterError(f"--tls needs Dask's TLS configuration on this machine (distributed.comm.tls: "
                           f"ca-file and the {role}'s cert and key, e.g. "
                           f"DASK_DISTRIBUTED__COMM__TLS__CA_FILE and "
                           f"DASK_DISTRIBUTED__COMM__TLS__{role.upper()}__CERT); see docs/cluster.md")


def run_scheduler(host: str = "127.0.0.1", port: int = 8786, dashboard_address: str | None = None,
                  protocol: str = "tcp", on_ready: Callable[[str], None] | None = None) -> int:
    """Serve a Dask scheduler on ``protocol://host:port`` until a signal; ``on_ready(address)`` once it
    listens. :class:`ClusterError` (one line) when it cannot listen or TLS is not configured."""
    _quiet_dask()
    if protocol == "tls":
        _check_tls("scheduler")
    from distributed import Scheduler

    async def main() -> None:
        stop = _signal_event()
        sched = Scheduler(host=host, port=port, protocol=protocol, dashboard=dashboard_address is not None,
                          dashboard_address=dashboard_address or f"{_http_host(host)}:0")
        try:
            await sched
        except (OSError, RuntimeError, ValueError) as e:  # Dask: RuntimeError("failed to start") from OSError
            with contextlib.suppress(Exception):
                await sched.close()
            raise ClusterError(f"cannot listen on {protocol}://{host}:{port}: {_reason(e)}") from None
        try:
            if on_ready:
                on_ready(sched.address)
            await stop.wait()
        finally:
            await sched.close()

    asyncio.run(main())
    return 0


class _Workers:
    """The nannies of one ``imitate worker`` command (each restarts its worker process if it dies)."""

    def __init__(self, address: str, nworkers: int, nthreads: int, host: str | None, timeout_s: float,
                 memory_limit: str) -> None:
        self.address, self.nworkers, self.nthreads, self.host = address, nworkers, nthreads, host
        self.timeout_s, self.memory_limit = timeout_s, memory_limit
        self.base = f"{socket.gethostname()}-{os.getpid()}"
        self.nannies: list[Nanny] = []

    async def start(self, stop: asyncio.Event, timeout_s: float) -> bool:
        """Start the nannies and wait until every worker has joined the scheduler; False when a signal
        came first. :class:`ClusterError` if the scheduler did not answer within ``timeout_s``."""
        from distributed import Nanny

        self.nannies = [Nanny(self.address, nthreads=self.nthreads, host=self.host, name=f"{self.base}-{i}",
                              env=dict(WORKER_ENV), death_timeout=self.timeout_s,
                              memory_limit=self.memory_limit, dashboard=False)
                        for i in range(self.nworkers)]
        started = asyncio.ensure_future(asyncio.wait_for(asyncio.gather(*(n.start() for n in self.nannies)),
                                                         timeout_s))
        stopped = asyncio.ensure_future(stop.wait())
        await asyncio.wait([started, stopped], return_when=asyncio.FIRST_COMPLETED)
        stopped.cancel()
        if not started.done():
            started.cancel()
            await self.close()
            return False
        try:
            started.result()
        except (OSError, TimeoutError, RuntimeError) as e:
            await self.close()
            raise ClusterError(f"the Dask scheduler at {self.address} did not answer within {timeout_s:g} s "
                               f"({_reason(e)}); start it first (`imitate scheduler`)") from None
        return True

    def lost(self) -> bool:
        """Whether a nanny has closed (Dask closes them when the scheduler goes away)."""
        from distributed.core import Status

        return any(n.status in (Status.closing, Status.closed, Status.failed) for n in self.nannies)

    async def close(self) -> None:
        await asyncio.gather(*(n.close(timeout=10) for n in self.nannies), return_exceptions=True)
        self.nannies = []


async def _wait_stop_or_loss(stop: asyncio.Event, workers: _Workers) -> bool:
    """Wait for a signal (returns False) or the loss of the scheduler (True)."""
    while not stop.is_set():
        if workers.lost():
            return True
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(stop.wait(), LOSS_POLL_S)
    return False


async def _rejoin(stop: asyncio.Event, workers: _Workers, rejoin_s: float) -> bool:
    """Start the workers again until they join (True) or a signal comes (False); :class:`ClusterError`
    after ``rejoin_s`` seconds of failed attempts."""
    deadline = time.monotonic() + rejoin_s
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            raise ClusterError(f"lost the Dask scheduler at {workers.address} and could not rejoin it within "
                               f"{rejoin_s:g} s; exiting so that a supervisor can restart the workers")
        try:
            return await workers.start(stop, min(workers.timeout_s, max(left, 1.0)))
        except ClusterError:
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(stop.wait(), REJOIN_RETRY_S)
            if stop.is_set():
                return False


def run_workers(address: str, nworkers: int, nthreads: int = 1, host: str | None = None,
                timeout_s: float = 30.0, memory_limit: str = "auto",
                on_ready: Callable[[list[str]], None] | None = None, rejoin_s: float = 300.0,
                on_rejoin: Callable[[str], None] | None = None) -> int:
    """Serve ``nworkers`` Dask worker processes (each with a nanny that restarts it if it dies) for the
    scheduler at ``address`` until a signal. ``host``: the address they listen on (None: the one that
    reaches the scheduler). :class:`ClusterError` if the scheduler does not answer within ``timeout_s``, or
    once lost, cannot be rejoined within ``rejoin_s`` (see the module docstring). ``on_rejoin(line)`` is told
    of each loss and each rejoin."""
    _quiet_dask()
    workers = _Workers(address, nworkers, nthreads, host, timeout_s, memory_limit)

    async def main() -> None:
        stop = _signal_event()
        if not await workers.start(stop, timeout_s):
            return
        try:
            if on_ready:
                on_ready([str(n.worker_address) for n in workers.nannies])
            while await _wait_stop_or_loss(stop, workers):
                await workers.close()
                if on_rejoin:
                    on_rejoin(f"lost the Dask scheduler at {address}: rejoining (for up to {rejoin_s:g} s)")
                if not await _rejoin(stop, workers, rejoin_s):
                    return
                if on_rejoin:
                    on_rejoin(f"rejoined the Dask scheduler at {address} with {nworkers} worker(s)")
        finally:
            await workers.close()

    asyncio.run(main())
    sys.stdout.flush()
    return 0
