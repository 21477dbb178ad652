"""A Dask scheduler and Dask workers for imitate, run in the foreground (``imitate scheduler``, ``imitate
worker``).

Both stop on SIGTERM or SIGINT. Security defaults: the scheduler listens on loopback unless told otherwise,
its HTTP endpoint (Dask's health and metrics routes) listens on the same host at a free port, and there is no
dashboard unless ``dashboard_address`` is given. TLS settings come from Dask's configuration
(``distributed.comm.tls``; see the README, "Scaling out on a Dask cluster").
"""

from __future__ import annotations

import asyncio
import os
import signal
import socket
import sys
from collections.abc import Callable

from engine.cluster import ClusterError

WORKER_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
              "NUMEXPR_NUM_THREADS": "1"}
"""Environment of the worker processes: one BLAS thread each (a worker thread is one core)."""


def _http_host(host: str) -> str:
    return f"[{host}]" if ":" in host and not host.startswith("[") else host


async def _until_signal() -> None:
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for s in (signal.SIGTERM, signal.SIGINT):
        loop.add_signal_handler(s, stop.set)
    await stop.wait()


def run_scheduler(host: str = "127.0.0.1", port: int = 8786, dashboard_address: str | None = None,
                  protocol: str = "tcp", on_ready: Callable[[str], None] | None = None) -> int:
    """Serve a Dask scheduler on ``protocol://host:port`` until a signal; ``on_ready(address)`` once it
    listens."""
    from distributed import Scheduler

    async def main() -> None:
        sched = Scheduler(host=host, port=port, protocol=protocol, dashboard=dashboard_address is not None,
                          dashboard_address=dashboard_address or f"{_http_host(host)}:0")
        try:
            await sched
        except OSError as e:
            raise ClusterError(f"cannot listen on {protocol}://{host}:{port}: {e}") from None
        try:
            if on_ready:
                on_ready(sched.address)
            await _until_signal()
        finally:
            await sched.close()

    asyncio.run(main())
    return 0


def run_workers(address: str, nworkers: int, nthreads: int = 1, host: str | None = None,
                timeout_s: float = 30.0, memory_limit: str = "auto",
                on_ready: Callable[[list[str]], None] | None = None) -> int:
    """Serve ``nworkers`` Dask worker processes (each with a nanny that restarts it if it dies) for the
    scheduler at ``address`` until a signal. ``host``: the address they listen on (None: the one that
    reaches the scheduler). :class:`ClusterError` if the scheduler does not answer within ``timeout_s``."""
    from distributed import Nanny

    base = f"{socket.gethostname()}-{os.getpid()}"

    async def main() -> None:
        nannies = [Nanny(address, nthreads=nthreads, host=host, name=f"{base}-{i}", env=dict(WORKER_ENV),
                         death_timeout=timeout_s, memory_limit=memory_limit, dashboard=False)
                   for i in range(nworkers)]
        try:
            await asyncio.wait_for(asyncio.gather(*(n.start() for n in nannies)), timeout_s)
        except (OSError, TimeoutError) as e:
            for n in nannies:
                await n.close(timeout=5)
            raise ClusterError(f"the Dask scheduler at {address} did not answer within {timeout_s:g} s "
                               f"({type(e).__name__}); start it first (`imitate scheduler`)") from None
        try:
            if on_ready:
                on_ready([str(n.worker_address) for n in nannies])
            await _until_signal()
        finally:
            await asyncio.gather(*(n.close(timeout=10) for n in nannies), return_exceptions=True)

    asyncio.run(main())
    sys.stdout.flush()
    return 0
